"""ROS parameters declared from a settings dataclass's fields (description, range in their metadata), so
the defaults, the ranges and the core agree in one place."""

from __future__ import annotations

from dataclasses import MISSING, fields

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from segame_common.parameters import read_only_float, read_only_int, read_only_text


def declare_from(node: Node, settings_type: type):
    values = {}
    for f in fields(settings_type):
        lo, hi = f.metadata["range"]
        desc = f.metadata["description"]
        default = f.default if f.default is not MISSING else f.default_factory()
        if isinstance(default, tuple):
            descriptor = ParameterDescriptor(description=desc, read_only=True,
                                             type=ParameterType.PARAMETER_STRING_ARRAY)
            values[f.name] = tuple(node.declare_parameter(f.name, list(default), descriptor).value)
            continue
        if isinstance(default, str):
            descriptor = read_only_text(desc)
        elif isinstance(default, int):
            descriptor = read_only_int(desc, lo, hi)
        else:
            descriptor = read_only_float(desc, lo, hi)
        values[f.name] = node.declare_parameter(f.name, default, descriptor).value
    return settings_type(**values)
