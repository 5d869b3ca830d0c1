"""ROS 2 message definitions in the `ros2msg` schema encoding that MCAP (rosbag2's storage plugin) and
Foxglove read: the type's .msg text, then each type it uses, once, after a line of 80 '=' and
`MSG: package/Type` (https://mcap.dev/spec/registry#ros2msg). No ROS import: the caller says where each
package's installed .msg files are."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80
MAX_DEFINITION_BYTES = 256 * 1024


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"type {type_name!r}: not package/msg/Type")


def _used_types(text: str, package: str) -> list[str]:
    """The non-primitive field types a .msg text names, package-qualified (constants are primitives)."""
    used = []
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) < 2:
            continue
        base = re.sub(r"(\[[^\]]*\]|<=\d+)$", "", tokens[0])
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if base == "Header":
            base = "std_msgs/Header"
        used.append(base if "/" in base else f"{package}/{base}")
    return used


def ros2msg_definition(type_name: str, share_dir: Callable[[str], Path]) -> str:
    """The full definition of `type_name` ("pkg/msg/Type" or "pkg/Type"); `share_dir(pkg)` is the
    package's installed share directory. OSError or ValueError name the type that could not be read."""
    package, name = _split(type_name)
    done: set[str] = set()
    parts: list[str] = []
    queue = [(package, name)]
    while queue:
        pkg, msg = queue.pop(0)
        key = f"{pkg}/{msg}"
        if key in done:
            continue
        done.add(key)
        path = share_dir(pkg) / "msg" / f"{msg}.msg"
        text = path.read_text()
        if len(parts) and sum(map(len, parts)) > MAX_DEFINITION_BYTES:
            raise ValueError(f"type {type_name!r}: definition larger than {MAX_DEFINITION_BYTES} bytes")
        parts.append(text if not parts else f"{SEPARATOR}\nMSG: {key}\n{text}")
        queue.extend(_split(t) for t in _used_types(text, pkg))
    return "\n".join(p.rstrip("\n") for p in parts) + "\n"
