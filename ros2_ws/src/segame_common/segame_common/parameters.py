"""Descriptors of parameters a node reads once at start (the link, the camera, the world are built from
them, so a runtime set is refused), with the ranges ROS checks on every set."""

from __future__ import annotations

from dataclasses import Field, fields

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType


def read_only_text(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True)


def read_only_float(description: str, lo: float, hi: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])


def read_only_int(description: str, lo: int, hi: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               integer_range=[IntegerRange(from_value=lo, to_value=hi, step=1)])


def settable(descriptor: ParameterDescriptor) -> ParameterDescriptor:
    """The same descriptor for a parameter a node takes at runtime too (its ranges still checked on every set)."""
    descriptor.read_only = False
    return descriptor


def settings_descriptor(f: Field) -> ParameterDescriptor:
    """The read-only descriptor of a settings field (segame_common.settings.setting): its description, and its
    range unless it is text, a flag or unbounded."""
    lo, hi = f.metadata["range"]
    description = f.metadata["description"]
    if isinstance(f.default, tuple):  # a list of names (topics, patterns)
        return ParameterDescriptor(description=description, read_only=True, type=ParameterType.PARAMETER_STRING_ARRAY)
    if lo is None or isinstance(f.default, bool | str):
        return read_only_text(description)
    if isinstance(f.default, int):
        return read_only_int(description, lo, hi)
    return read_only_float(description, float(lo), float(hi))


def declare_settings(node, settings_class: type, prefix: str = "") -> None:
    """One read-only parameter `prefix + field` per field of a settings dataclass, its default the field's."""
    for f in fields(settings_class):
        default = list(f.default) if isinstance(f.default, tuple) else f.default  # ROS arrays are lists
        node.declare_parameter(prefix + f.name, default, settings_descriptor(f))


def read_settings(node, settings_class: type, prefix: str = ""):
    """The settings dataclass built from the node's parameters declared by `declare_settings`."""
    values = {}
    for f in fields(settings_class):
        value = node.get_parameter(prefix + f.name).value
        values[f.name] = tuple(value) if isinstance(f.default, tuple) else value
    return settings_class(**values)
