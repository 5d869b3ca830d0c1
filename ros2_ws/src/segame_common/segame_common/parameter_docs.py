"""The parameter tables in docs/, written from the nodes' own declarations, so docs and nodes cannot differ.

A table sits in a Markdown file between two markers naming the node class:

    <!-- parameters: segame_detector.detector_node:DetectorNode -->
    ...
    <!-- end parameters -->

`python -m segame_common.parameter_docs docs/*.md` rewrites every such table; `--check` only reports the
files whose tables differ (exit 1). The declarations are read by running the class's `_declare` against a
recorder, not a node: no ROS context, no parameter values, nothing started.
"""

from __future__ import annotations

import argparse
import importlib
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from rcl_interfaces.msg import ParameterDescriptor

BLOCK = re.compile(r"(<!-- parameters: (?P<target>[\w.]+:\w+) -->\n)(?P<table>.*?)(<!-- end parameters -->)", re.S)


@dataclass(frozen=True)
class Declared:
    name: str
    default: object
    descriptor: ParameterDescriptor


class _Recorder:
    """Stands where the node would in `_declare`: keeps each declaration in order."""

    def __init__(self) -> None:
        self.declared: list[Declared] = []

    def declare_parameter(self, name: str, value: object = None, descriptor: ParameterDescriptor | None = None,
                          ignore_override: bool = False) -> None:
        self.declared.append(Declared(name, value, descriptor or ParameterDescriptor()))


def declared_parameters(target: str) -> list[Declared]:
    """The parameters `module:Class` declares in its `_declare`, in declaration order."""
    module, cls = target.split(":")
    node_class = getattr(importlib.import_module(module), cls)
    recorder = _Recorder()
    node_class._declare(recorder)
    return recorder.declared


def _value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return str(value)


def _type(value: object) -> str:
    if isinstance(value, list | tuple):
        return f"{_type(value[0]) if value else 'string'}[]"
    return {bool: "bool", int: "int", float: "float", str: "string"}[type(value)]


def _range(d: ParameterDescriptor) -> str:
    ranges = [*d.floating_point_range, *d.integer_range]
    if not ranges:
        return ""
    lo, hi = ranges[0].from_value, ranges[0].to_value
    if isinstance(lo, float) and math.isfinite(lo) and math.isfinite(hi):
        return f"{lo:.6g} to {hi:.6g}"
    return f"{lo} to {hi}"


def table(target: str) -> str:
    """The Markdown table of the node's parameters (ends with a newline)."""
    rows = ["| parameter | type | default | range | description |", "|---|---|---|---|---|"]
    for p in declared_parameters(target):
        description = re.sub(r"([|<>])", r"\\\1", p.descriptor.description)
        rows.append(f"| `{p.name}` | {_type(p.default)} | `{_value(p.default)}` | {_range(p.descriptor)} | "
                    f"{description} |")
    return "\n".join(rows) + "\n"


def render(text: str) -> str:
    """The Markdown text with every parameter table written again from its node."""
    return BLOCK.sub(lambda m: m.group(1) + table(m.group("target")) + m.group(4), text)


def targets(text: str) -> list[str]:
    return [m.group("target") for m in BLOCK.finditer(text)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when a table differs")
    args = ap.parse_args(argv)
    stale = []
    for path in args.files:
        text = path.read_text()
        new = render(text)
        if new != text:
            stale.append(path)
            if not args.check:
                path.write_text(new)
    for path in stale:
        print(f"{path}: parameter table {'differs from' if args.check else 'written from'} the node's declarations")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
