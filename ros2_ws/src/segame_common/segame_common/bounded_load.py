"""Reading YAML and JSON from users, files and devices with bounds set before any parsing.

A hostile or broken input must cost a one-line error, never minutes or gigabytes: the byte size is
capped before parsing; YAML is scanned event by event first, so that aliases (the "billion laughs"
expansion) and deep nesting are refused before a single node is built; mappings with a repeated
key are errors (YAML and JSON both keep the last value silently otherwise); JSON's NaN and
Infinity are refused. Every error is a LoadError naming what was being read.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

MAX_DEPTH = 32  # nesting of mappings and sequences
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_BRACKETS = re.compile(r"[\[\]{}]")


class LoadError(ValueError):
    """The input cannot be read; `field` names what was being read (a file, a parameter, a reply)."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser where PyYAML has it: 4x faster


class _UniqueKeyLoader(_SAFE_LOADER):
    """SafeLoader whose mappings refuse a key given twice."""


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    mapping: dict = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, "a mapping key must be a plain value",
                                                    key_node.start_mark) from None
        if key in mapping:
            raise yaml.constructor.ConstructorError(None, None, f"key {key!r} is given twice", key_node.start_mark)
        mapping[key] = loader.construct_object(value_node, deep=deep)
    return mapping


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)
# PyYAML follows YAML 1.1, where a float needs a dot: 1e-5 would be the string '1e-5' and a tolerance
# written that way would be refused as "not a number". YAML 1.2 reads it as a float, and so does this.
_UniqueKeyLoader.add_implicit_resolver("tag:yaml.org,2002:float",
                                       re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
                                       list("-+0123456789"))


def _one_line(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"


def _check_events(text: str, field: str, max_depth: int) -> None:
    depth = 0
    for event in yaml.parse(text, Loader=_SAFE_LOADER):
        if isinstance(event, yaml.AliasEvent):
            raise LoadError(field, f"uses a YAML alias (*{event.anchor}); write the value out instead")
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > max_depth:
                raise LoadError(field, f"is nested deeper than {max_depth} levels")
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _text(data: bytes | str, field: str, max_bytes: int) -> str:
    size = len(data.encode() if isinstance(data, str) else data)
    if size > max_bytes:
        raise LoadError(field, f"is {size} bytes, more than the {max_bytes} allowed")
    if isinstance(data, str):
        return data
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise LoadError(field, "is not UTF-8 text (a binary file?)") from None


def load_yaml(data: bytes | str, field: str, max_bytes: int, max_depth: int = MAX_DEPTH) -> Any:
    """YAML text or bytes -> plain Python data, within the bounds; LoadError otherwise."""
    text = _text(data, field, max_bytes)
    try:
        _check_events(text, field, max_depth)
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise LoadError(field, f"is not valid YAML: {_one_line(exc)}") from None


def _refuse_constant(name: str) -> None:
    raise ValueError(f"{name} is not a number JSON allows")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text} overflows a 64-bit float")
    return value


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict:
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"key {key!r} is given twice")
        out[key] = value
    return out


def load_json(data: bytes | str, field: str, max_bytes: int, max_depth: int = MAX_DEPTH) -> Any:
    """JSON text or bytes -> plain Python data, within the bounds; LoadError otherwise."""
    text = _text(data, field, max_bytes)
    depth = 0
    for bracket in _BRACKETS.findall(_JSON_STRING.sub('""', text)):  # nesting counted before json recurses
        depth += 1 if bracket in "[{" else -1
        if depth > max_depth:
            raise LoadError(field, f"is nested deeper than {max_depth} levels")
    try:
        return json.loads(text, object_pairs_hook=_unique_pairs, parse_constant=_refuse_constant,
                          parse_float=_finite_float)
    except (ValueError, RecursionError) as exc:
        raise LoadError(field, f"is not valid JSON: {str(exc).splitlines()[0]}") from None


def read_bounded(path: str | Path, field: str, max_bytes: int) -> bytes:
    """A regular file's bytes, refusing one larger than `max_bytes` without reading it whole. A FIFO, a
    device or a directory is refused before a byte is read: opening a FIFO blocks until a writer comes
    (a node that never starts and ignores SIGINT), /dev/zero never ends. It is opened non-blocking and
    checked on the open descriptor, so what is checked is what is read."""
    path = Path(path)
    named = "" if str(path) in field else f"{path} "  # the file once in the line, whatever the field says
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise LoadError(field, f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise LoadError(field, f"{named}is not a regular file (a FIFO, a device or a directory)")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise LoadError(field, f"cannot read {path}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise LoadError(field, f"{named}is larger than the {max_bytes} bytes allowed")
    return data
