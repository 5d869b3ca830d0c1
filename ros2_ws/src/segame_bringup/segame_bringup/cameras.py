"""Per-camera nodes: a cameras file (what the sim writes, or a real facility's by hand) and node templates.

A description's node with `per_camera` is a template: once its cameras file exists (the one the node
named in `per_camera.of` writes, or a static `per_camera.file`), it becomes one node per camera. Each
camera's node gets its own params file, rendered from the template's params file into the log dir:
every string that names a field as `${field}` gets it (a string that is exactly one `${field}` takes the
field's own type, number or text; inside longer text the value is formatted in). Braces without the
dollar (`{user}`, `{password}` in a stream URL) are left for the node to fill from its credentials file.

The fields (`CAMERA_FIELDS`): camera, node, address, onvif_address, rtsp_url, rtsp_sub_url, flv_url,
home_heading, mount_x, mount_y, mount_z, width, height, hfov, plan_id, site_hash, log_dir.
The cameras file holds no credentials; the rendered params name the credentials_file path only.

API (stable; the trial builds its flights on it):
  read_cameras_file(path) -> CamerasFile
  camera_fields(camera_id, cameras, node, log_dir) -> dict[str, object]
  render(value, fields, where) -> value           # ${field} substitution, recursive
  render_params_file(template, fields, out) -> out
  check_template_file(template) -> None           # every ${field} known, before anything starts
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field
from segame_common.bounded_load import LoadError, load_yaml, read_bounded
from segame_common.validation import SchemaError, validate

MAX_CAMERAS_BYTES = 256 * 1024
MAX_PARAMS_BYTES = 256 * 1024
CAMERA_ID = r"^[A-Za-z][A-Za-z0-9_]*$"  # a node-name part: the plan's sensor_id
PLACEHOLDER = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")
Finite = Annotated[float, Field(strict=False, allow_inf_nan=False)]


class CameraEntry(BaseModel):
    """One camera as the cameras file gives it: where its driver and its detector reach it, and how it is mounted."""

    model_config = ConfigDict(extra="forbid")
    address: str = Field(pattern=r"^https?://\S+$", max_length=512, description="HTTP API base URL")
    onvif_address: str = Field("", pattern=r"^(https?://\S+)?$", max_length=512)
    rtsp_url: str = Field("", pattern=r"^(rtsps?://\S+)?$", max_length=512, description="main stream")
    rtsp_sub_url: str = Field("", pattern=r"^(rtsps?://\S+)?$", max_length=512)
    flv_path: str = Field("", pattern=r"^(/\S*)?$", max_length=512, description="HTTP-FLV path after the address")
    home_heading: Finite = Field(ge=-2 * math.pi, le=2 * math.pi, description="[rad] map heading of pan 0, CCW")
    mount: tuple[Finite, Finite, Finite] = Field(description="[m] map-frame position of the camera")
    width: int = Field(ge=16, le=8192, description="[px] main stream")
    height: int = Field(ge=16, le=8192)
    hfov: Finite = Field(gt=0.01, lt=3.0, description="[rad] horizontal field of view")


class CamerasFile(BaseModel):
    """The cameras file: which plan the cameras serve and each camera by its plan's sensor_id."""

    model_config = ConfigDict(extra="forbid")
    plan_id: str = Field("", max_length=256)
    site_hash: str = Field("", max_length=128)
    cameras: dict[Annotated[str, Field(pattern=CAMERA_ID, max_length=64)], CameraEntry] = Field(max_length=256)


class TemplateError(ValueError):
    """A template that cannot be rendered; one line `where: problem` with the dotted path in the params file."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


def read_cameras_file(path: str | Path) -> CamerasFile:
    """The cameras file at `path`; TemplateError (one line naming the field) when it cannot be used."""
    name = str(path)
    try:
        data = load_yaml(read_bounded(path, name, MAX_CAMERAS_BYTES), name, MAX_CAMERAS_BYTES)
        return validate(CamerasFile, data, name, error=SchemaError)
    except (LoadError, SchemaError) as exc:
        raise TemplateError(exc.field, exc.problem) from None


CAMERA_FIELDS = ("camera", "node", "address", "onvif_address", "rtsp_url", "rtsp_sub_url", "flv_url", "home_heading",
                 "mount_x", "mount_y", "mount_z", "width", "height", "hfov", "plan_id", "site_hash", "log_dir")


def camera_fields(camera_id: str, cameras: CamerasFile, node: str, log_dir: str | Path) -> dict[str, Any]:
    """What `${field}` stands for in the params of camera `camera_id`'s node named `node`."""
    entry = cameras.cameras[camera_id]
    return {
        "camera": camera_id, "node": node, "address": entry.address, "onvif_address": entry.onvif_address,
        "rtsp_url": entry.rtsp_url, "rtsp_sub_url": entry.rtsp_sub_url,
        "flv_url": entry.address.rstrip("/") + entry.flv_path if entry.flv_path else "",
        "home_heading": entry.home_heading, "mount_x": entry.mount[0], "mount_y": entry.mount[1],
        "mount_z": entry.mount[2], "width": entry.width, "height": entry.height, "hfov": entry.hfov,
        "plan_id": cameras.plan_id, "site_hash": cameras.site_hash, "log_dir": str(log_dir),
    }


def _render_text(text: str, fields: dict[str, Any], where: str) -> Any:
    for name in PLACEHOLDER.findall(text):
        if name not in fields:
            raise TemplateError(where, f"${{{name}}} is not a camera field; known: {', '.join(CAMERA_FIELDS)}")
    whole = PLACEHOLDER.fullmatch(text)
    if whole:
        return fields[whole.group(1)]
    return PLACEHOLDER.sub(lambda m: str(fields[m.group(1)]), text)


def _child(where: str, key: object) -> str:
    """The dotted path of mapping entry `key` under `where`: plain names bare, others quoted ('/**')."""
    text = str(key)
    part = text if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", text) else repr(text[:40])
    return f"{where}.{part}" if where else part


def render(value: Any, fields: dict[str, Any], where: str = "") -> Any:
    """`value` with every `${field}` in its strings (mapping keys too) replaced; `where` names it in errors."""
    if isinstance(value, str):
        return _render_text(value, fields, where or "value")
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            path = _child(where, key)
            out[_render_text(key, fields, path) if isinstance(key, str) else key] = render(item, fields, path)
        return out
    if isinstance(value, list):
        return [render(item, fields, f"{where}[{i}]") for i, item in enumerate(value)]
    return value


class _ParamsBlock(BaseModel):
    model_config = ConfigDict(extra="forbid")
    ros__parameters: dict[str, Any]


def read_params_template(path: str | Path) -> dict[str, Any]:
    """A ROS 2 params file (`node: {ros__parameters: {...}}` blocks) as a mapping; TemplateError otherwise."""
    name = str(path)
    try:
        data = load_yaml(read_bounded(path, name, MAX_PARAMS_BYTES), name, MAX_PARAMS_BYTES)
        if not isinstance(data, dict) or not data:
            raise SchemaError("input", "must be a mapping of node names to {ros__parameters: {...}}")
        for key, block in data.items():
            validate(_ParamsBlock, block, _child("", key), error=SchemaError)
    except LoadError as exc:
        raise TemplateError(exc.field, exc.problem) from None
    except SchemaError as exc:
        raise TemplateError(f"{name}: {exc.field}", exc.problem) from None
    return data


def _render_file(path: str | Path, fields: dict[str, Any]) -> Any:
    data = read_params_template(path)
    try:
        return render(data, fields)
    except TemplateError as exc:
        raise TemplateError(f"{path}: {exc.field}", exc.problem) from None


def check_template_file(path: str | Path) -> None:
    """Every `${field}` of the params template at `path` is a camera field (TemplateError naming it otherwise)."""
    _render_file(path, {name: "" for name in CAMERA_FIELDS})


def render_params_file(template: str | Path, fields: dict[str, Any], out: str | Path) -> Path:
    """Render the params template for one camera's node to `out` (written whole, then renamed)."""
    rendered = _render_file(template, fields)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    scratch = out.with_name(out.name + ".tmp")
    scratch.write_text(yaml.safe_dump(rendered, sort_keys=False))
    scratch.replace(out)
    return out
