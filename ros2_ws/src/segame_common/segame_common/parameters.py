"""Descriptors of parameters a node reads once at start (the link, the camera, the world are built from
them, so a runtime set is refused), with the ranges ROS checks on every set."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def read_only_text(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True)


def read_only_float(description: str, lo: float, hi: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])


def read_only_int(description: str, lo: int, hi: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               integer_range=[IntegerRange(from_value=lo, to_value=hi, step=1)])
