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

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from segame_common.bounded_load import LoadError, load_yaml, read_bounded
from segame_common.validation import SchemaError, validate

from segame_bringup.cameras import CAMERA_FIELDS, TemplateError, check_template_file, read_cameras_file, render

MAX_DESCRIPTION_BYTES = 256 * 1024
_NAME = r"^[A-Za-z][A-Za-z0-9_]*$"
_SECRET_WORDS = re.compile(r"PASS|SECRET|TOKEN|CREDENTIAL|KEY", re.IGNORECASE)
CAMERA_IN_NAME = "${camera}"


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


class PerCamera(BaseModel):
    """The node is a template: one node per camera of a cameras file (segame_bringup/cameras.py)."""

    model_config = ConfigDict(extra="forbid")
    of: str = Field("", description="a node listed before, with cameras_parameter: the cameras file it writes")
    file: str = Field("", description="or a cameras file, relative to the description's folder (a real facility)")

    @model_validator(mode="after")
    def _one_source(self) -> PerCamera:
        if bool(self.of) == bool(self.file):
            raise ValueError("give one of 'of' (a node writing its cameras file) or 'file'")
        return self


class NodeSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(max_length=128)
    package: str = Field(pattern=_NAME)
    executable: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    params_file: str = ""
    args: list[str] = Field(default_factory=list, max_length=64, description="arguments before --ros-args")
    ros_args: list[str] = Field(default_factory=list, max_length=64)
    env: dict[str, str] = Field(default_factory=dict, max_length=64)
    after: list[str] = Field(default_factory=list, max_length=64)
    ready: Readiness = Field(default_factory=Readiness)
    cameras_parameter: str = Field("", pattern=r"^([A-Za-z][A-Za-z0-9_.]*)?$",
                                   description="the node writes its cameras file to this parameter's path, "
                                               "which the supervisor sets; ready once the file is written")
    per_camera: PerCamera | None = None
    nice: int = Field(0, ge=0, le=19, description="added to the supervisor's niceness: a consumer of a simulated "
                                                  "device below the device's process (the sim stands for hardware)")

    @field_validator("ros_args", "args")
    @classmethod
    def _no_secret_values(cls, args: list[str]) -> list[str]:
        for arg in args:
            name = arg.split(":=", 1)[0]
            if ":=" in arg and _SECRET_WORDS.search(name) and not name.endswith("_file"):
                raise ValueError(f"{name!r} looks like a credential; put credentials in a credentials_file")
        return args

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
    """A node with every path checked: what the supervisor runs (or, with `per_camera`, expands)."""

    spec: NodeSpec
    executable: Path
    params_file: Path | None
    ready_file: Path | None
    cameras_file: Path | None = None  # per_camera.file, resolved

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def is_template(self) -> bool:
        return self.spec.per_camera is not None

    def argv(self, more_params: tuple[Path, ...] = ()) -> list[str]:
        """The command line; params files in order (a later file's value wins: ROS 2's rule)."""
        files = ([self.params_file] if self.params_file else []) + list(more_params)
        ros_args = [a for f in files for a in ("--params-file", str(f))] + list(self.spec.ros_args)
        return [str(self.executable), *self.spec.args] + (["--ros-args", *ros_args] if ros_args else [])


@dataclass(frozen=True)
class CheckedDescription:
    """A checked description: nodes in start order, the working directory, the stop deadlines, the install tree."""

    nodes: tuple[ResolvedNode, ...]
    workdir: Path
    stop: StopDeadlines
    install: Path | None = None


def install_prefix(install: str | Path | None = None) -> Path:
    """The colcon install tree the executables come from: `install`, else $SEGAME_INSTALL."""
    value = install if install is not None else os.environ.get("SEGAME_INSTALL", "")
    if not value:
        raise DescriptionError("SEGAME_INSTALL", "is not set (source scripts/env.sh) and no install tree was given")
    return Path(value)


def _check_name(i: int, node: NodeSpec) -> None:
    """A template's name (and only a template's) holds ${camera}; with it filled in, it is a plain name."""
    template = node.per_camera is not None
    if template != (CAMERA_IN_NAME in node.name):
        raise DescriptionError(f"nodes[{i}].name", f"{CAMERA_IN_NAME} belongs in a per_camera node's name and only "
                                                   f"there, e.g. ptz_{CAMERA_IN_NAME}")
    if not re.fullmatch(_NAME, node.name.replace(CAMERA_IN_NAME, "x")):
        raise DescriptionError(f"nodes[{i}].name", f"{node.name!r} is not a node name (letters, digits and _)")


def _resolve_order(nodes: list[NodeSpec]) -> None:
    seen: dict[str, NodeSpec] = {}
    for i, node in enumerate(nodes):
        _check_name(i, node)
        if node.name in seen:
            raise DescriptionError(f"nodes[{i}].name", f"{node.name!r} is given twice")
        for j, dep in enumerate(node.after):
            if dep not in seen:
                raise DescriptionError(f"nodes[{i}].after[{j}]", f"{dep!r} is not a node listed before {node.name!r}")
        source = node.per_camera.of if node.per_camera else ""
        if source and (source not in seen or not seen[source].cameras_parameter):
            raise DescriptionError(f"nodes[{i}].per_camera.of", f"{source!r} is not a node listed before "
                                                                f"{node.name!r} with a cameras_parameter")
        seen[node.name] = node


def _check_template(i: int, node: NodeSpec, base: Path, params: Path | None) -> Path | None:
    """A template's params file and args render for any camera; its static cameras file (if any) reads."""
    probe = {name: "" for name in CAMERA_FIELDS}
    try:
        if params is not None:
            check_template_file(params)
        render(node.args, probe, f"nodes[{i}].args")
        render(node.ros_args, probe, f"nodes[{i}].ros_args")
        render(node.after, probe, f"nodes[{i}].after")
    except TemplateError as exc:
        raise DescriptionError(exc.field, exc.problem) from None
    if not node.per_camera.file:
        return None
    cameras = (base / node.per_camera.file).resolve()
    try:
        read_cameras_file(cameras)
    except TemplateError as exc:
        raise DescriptionError(f"nodes[{i}].per_camera.file", str(exc)) from None
    return cameras


def resolve_node(i: int, node: NodeSpec, base: Path, workdir: Path, install: Path) -> ResolvedNode:
    """One node's paths checked: `i` names it in errors, `base` is where its relative params_file lies."""
    exe = install / node.package / "lib" / node.package / node.executable
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        raise DescriptionError(f"nodes[{i}].executable", f"{exe} is not an installed executable")
    params = None
    if node.params_file:
        params = (base / node.params_file).resolve()
        if not params.is_file():
            raise DescriptionError(f"nodes[{i}].params_file", f"{params} does not exist")
    ready_file = (workdir / node.ready.file) if node.ready.file else None
    cameras = _check_template(i, node, base, params) if node.per_camera is not None else None
    return ResolvedNode(node, exe, params, ready_file, cameras)


def check(description: FacilityDescription, base: Path, install: Path) -> CheckedDescription:
    """Resolve a description (e.g. one a program built): names, order, executables, params files, templates."""
    _resolve_order(description.nodes)
    workdir = (base / description.workdir).resolve()
    if not workdir.is_dir():
        raise DescriptionError("workdir", f"{workdir} is not a directory")
    nodes = tuple(resolve_node(i, n, base, workdir, install) for i, n in enumerate(description.nodes))
    return CheckedDescription(nodes, workdir, description.stop, install)


def load_description(path: str | Path, install: str | Path | None = None) -> CheckedDescription:
    """Read, validate and resolve one description file; DescriptionError (one line) otherwise."""
    path = Path(path)
    try:
        data = load_yaml(read_bounded(path, str(path), MAX_DESCRIPTION_BYTES), str(path), MAX_DESCRIPTION_BYTES)
        description = validate(FacilityDescription, data, error=SchemaError, show_input=False)  # may hold a secret
    except (LoadError, SchemaError) as exc:
        raise DescriptionError(exc.field, exc.problem) from None
    return check(description, path.resolve().parent, install_prefix(install))
