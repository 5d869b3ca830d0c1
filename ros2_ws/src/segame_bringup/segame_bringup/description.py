"""The facility description file: which nodes, from which installed executables, with which params, in which order.

One schema (pydantic), read through bounded_load; every error is one line `field: problem` with the
dotted path of the first bad entry. Paths are resolved here, once, so the supervisor only runs what
this module has checked exists.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator
from segame_common.bounded_load import LoadError, load_yaml, read_bounded
from segame_common.validation import SchemaError, validate

MAX_DESCRIPTION_BYTES = 256 * 1024
_NAME = r"^[A-Za-z][A-Za-z0-9_]*$"
_SECRET_WORDS = re.compile(r"PASS|SECRET|TOKEN|CREDENTIAL|KEY", re.IGNORECASE)


class DescriptionError(ValueError):
    """A description that cannot be run; the message is one line naming the field."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


class Readiness(BaseModel):
    """When a started node counts as ready for the nodes listed `after` it: every condition given must hold."""

    model_config = ConfigDict(extra="forbid")
    after_s: float = Field(0.0, ge=0.0, le=3600.0, description="[s] the process has run this long")
    file: str = Field("", description="this file exists (relative to the workdir), e.g. the sim's cameras_file")
    timeout_s: float = Field(60.0, gt=0.0, le=3600.0, description="[s] not ready by then: the start fails")


class NodeSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=_NAME)
    package: str = Field(pattern=_NAME)
    executable: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    params_file: str = ""
    ros_args: list[str] = Field(default_factory=list, max_length=64)
    env: dict[str, str] = Field(default_factory=dict, max_length=64)
    after: list[str] = Field(default_factory=list, max_length=64)
    ready: Readiness = Field(default_factory=Readiness)

    @field_validator("env")
    @classmethod
    def _no_credentials(cls, env: dict[str, str]) -> dict[str, str]:
        for key in env:
            if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
                raise ValueError(f"{key!r} is not an environment variable name")
            if _SECRET_WORDS.search(key):
                raise ValueError(f"{key!r} looks like a credential; put credentials in a credentials_file")
            if key == "ROS_DOMAIN_ID":
                raise ValueError("ROS_DOMAIN_ID is the facility's, set with ros_domain_id")
        return env


class StopDeadlines(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sigint_s: float = Field(5.0, gt=0.0, le=120.0, description="[s] after SIGINT before SIGTERM")
    sigterm_s: float = Field(3.0, gt=0.0, le=120.0, description="[s] after SIGTERM before SIGKILL")
    sigkill_s: float = Field(2.0, gt=0.0, le=120.0, description="[s] after SIGKILL before it is reported stuck")


class FacilityDescription(BaseModel):
    model_config = ConfigDict(extra="forbid")
    workdir: str = Field(".", description="every node's working directory, relative to this file's folder")
    stop: StopDeadlines = Field(default_factory=StopDeadlines)
    nodes: list[NodeSpec] = Field(min_length=1, max_length=256)


@dataclass(frozen=True)
class ResolvedNode:
    """A node with every path checked: what the supervisor runs."""

    spec: NodeSpec
    executable: Path
    params_file: Path | None
    ready_file: Path | None

    @property
    def name(self) -> str:
        return self.spec.name

    def argv(self) -> list[str]:
        ros_args = (["--params-file", str(self.params_file)] if self.params_file else []) + list(self.spec.ros_args)
        return [str(self.executable)] + (["--ros-args", *ros_args] if ros_args else [])


@dataclass(frozen=True)
class CheckedDescription:
    """A checked description: nodes in start order, the working directory and the stop deadlines."""

    nodes: tuple[ResolvedNode, ...]
    workdir: Path
    stop: StopDeadlines


def install_prefix(install: str | Path | None = None) -> Path:
    """The colcon install tree the executables come from: `install`, else $SEGAME_INSTALL."""
    value = install if install is not None else os.environ.get("SEGAME_INSTALL", "")
    if not value:
        raise DescriptionError("SEGAME_INSTALL", "is not set (source scripts/env.sh) and no install tree was given")
    return Path(value)


def _resolve_order(nodes: list[NodeSpec]) -> None:
    seen: set[str] = set()
    for i, node in enumerate(nodes):
        if node.name in seen:
            raise DescriptionError(f"nodes[{i}].name", f"{node.name!r} is given twice")
        for j, dep in enumerate(node.after):
            if dep not in seen:
                raise DescriptionError(f"nodes[{i}].after[{j}]", f"{dep!r} is not a node listed before {node.name!r}")
        seen.add(node.name)


def _resolve_node(i: int, node: NodeSpec, base: Path, workdir: Path, install: Path) -> ResolvedNode:
    exe = install / node.package / "lib" / node.package / node.executable
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        raise DescriptionError(f"nodes[{i}].executable", f"{exe} is not an installed executable")
    params = None
    if node.params_file:
        params = (base / node.params_file).resolve()
        if not params.is_file():
            raise DescriptionError(f"nodes[{i}].params_file", f"{params} does not exist")
    ready_file = (workdir / node.ready.file) if node.ready.file else None
    return ResolvedNode(node, exe, params, ready_file)


def check(description: FacilityDescription, base: Path, install: Path) -> CheckedDescription:
    _resolve_order(description.nodes)
    workdir = (base / description.workdir).resolve()
    if not workdir.is_dir():
        raise DescriptionError("workdir", f"{workdir} is not a directory")
    nodes = tuple(_resolve_node(i, n, base, workdir, install) for i, n in enumerate(description.nodes))
    return CheckedDescription(nodes, workdir, description.stop)


def load_description(path: str | Path, install: str | Path | None = None) -> CheckedDescription:
    """Read, validate and resolve one description file; DescriptionError (one line) otherwise."""
    path = Path(path)
    try:
        data = load_yaml(read_bounded(path, str(path), MAX_DESCRIPTION_BYTES), str(path), MAX_DESCRIPTION_BYTES)
        description = validate(FacilityDescription, data, error=SchemaError)
    except (LoadError, SchemaError) as exc:
        raise DescriptionError(exc.field, exc.problem) from None
    return check(description, path.resolve().parent, install_prefix(install))
