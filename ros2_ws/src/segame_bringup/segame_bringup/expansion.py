"""A per_camera template made into one camera's node: its name, args and after filled in, its params rendered.

`expand_template` is what the supervisor calls once a template's cameras file exists; a program building
its own facility (the trial) calls it the same way. See segame_bringup/cameras.py for the fields.
"""

from __future__ import annotations

from pathlib import Path

from segame_bringup.cameras import CamerasFile, camera_fields, render, render_params_file
from segame_bringup.description import CAMERA_IN_NAME, ResolvedNode


def expanded_name(template: ResolvedNode, camera_id: str) -> str:
    return template.name.replace(CAMERA_IN_NAME, camera_id)


def expand_template(template: ResolvedNode, camera_id: str, cameras: CamerasFile, params_dir: str | Path,
                    log_dir: str | Path) -> ResolvedNode:
    """Camera `camera_id`'s node of `template`; its params file rendered to <params_dir>/<node>.yaml.

    TemplateError (one line, the dotted path in the params file) when a field cannot be filled in."""
    name = expanded_name(template, camera_id)
    fields = camera_fields(camera_id, cameras, name, log_dir)
    params = None
    if template.params_file is not None:
        params = render_params_file(template.params_file, fields, Path(params_dir) / f"{name}.yaml")
    spec = template.spec.model_copy(update={
        "name": name,
        "params_file": str(params or ""),
        "args": [str(a) for a in render(template.spec.args, fields, f"{template.name}.args")],
        "ros_args": [str(a) for a in render(template.spec.ros_args, fields, f"{template.name}.ros_args")],
        "after": [str(a) for a in render(template.spec.after, fields, f"{template.name}.after")],
        "per_camera": None,
    })
    return ResolvedNode(spec, template.executable, params, template.ready_file)
