"""per_camera templates on small real processes: a writer of a cameras file (as the sim is), one node per camera
with params rendered from a template, nodes after a template waiting for every camera, cameras added later."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import pytest
import yaml
from segame_bringup.cameras import TemplateError, read_cameras_file, render
from segame_bringup.description import DescriptionError, load_description
from segame_bringup.supervisor import Facility, FacilityError

# Writes the cameras file to the path its `cameras_file` parameter names (the last params file given wins),
# as the sim does; with MORE_AFTER set, a third camera that many seconds later.
WRITER = f"""#!{sys.executable}
import os, signal, sys, time, yaml
signal.signal(signal.SIGINT, lambda *a: sys.exit(0))
params = {{}}
for i, arg in enumerate(sys.argv):
    if arg == "--params-file":
        for block in yaml.safe_load(open(sys.argv[i + 1])).values():
            params.update(block["ros__parameters"])
print("params", sorted(params.items()), flush=True)
def cam(port, heading):
    return {{"address": f"http://127.0.0.1:{{port}}", "rtsp_url": f"rtsp://127.0.0.1:{{port + 1}}/h264Preview_01_main",
            "flv_path": "/flv?port=1935&user={{user}}&password={{password}}", "home_heading": heading,
            "mount": [1.5, -2.0, 4.0], "width": 320, "height": 180, "hfov": 1.5}}
def write(cameras):
    tmp = params["cameras_file"] + ".tmp"
    with open(tmp, "w") as f:
        yaml.safe_dump({{"plan_id": "p7", "site_hash": "abc", "cameras": cameras}}, f)
    os.replace(tmp, params["cameras_file"])
cameras = {{"camB": cam(9100, -1.25), "camA": cam(9000, 0.5)}}
time.sleep(0.3)
write(cameras)
if os.environ.get("MORE_AFTER"):
    time.sleep(float(os.environ["MORE_AFTER"]))
    cameras["camC"] = cam(9200, 3.0)
    write(cameras)
while True:
    time.sleep(0.05)
"""

SLEEPER = f"""#!{sys.executable}
import signal, sys, time
signal.signal(signal.SIGINT, lambda *a: sys.exit(0))
print("args", sys.argv[1:], flush=True)
while True:
    time.sleep(0.05)
"""

TEMPLATE = """/**:
  ros__parameters:
    camera_id: ${camera}
    address: ${address}
    home_heading: ${home_heading}
    video_url: ${flv_url}
    credentials_file: /etc/segame/${camera}.yaml
    note: "camera ${camera} of plan ${plan_id}, ${width}x${height}"
    frame_id: map
"""


def _install(tmp_path: Path) -> Path:
    lib = tmp_path / "install" / "fakepkg" / "lib" / "fakepkg"
    lib.mkdir(parents=True)
    for name, text in (("writer", WRITER), ("sleeper", SLEEPER)):
        (lib / name).write_text(text)
        (lib / name).chmod(0o755)
    return tmp_path / "install"


def _facility(tmp_path: Path, more_after: str = "") -> Path:
    (tmp_path / "ptz.yaml").write_text(TEMPLATE)
    (tmp_path / "det.yaml").write_text("/**:\n  ros__parameters:\n    camera_id: ${camera}\n    url: ${rtsp_url}\n")
    path = tmp_path / "facility.yaml"
    env = f"env: {{MORE_AFTER: '{more_after}'}}" if more_after else ""
    path.write_text(f"""
nodes:
  - {{name: sim, package: fakepkg, executable: writer, cameras_parameter: cameras_file, {env}}}
  - name: ptz_${{camera}}
    package: fakepkg
    executable: sleeper
    per_camera: {{of: sim}}
    params_file: ptz.yaml
    ros_args: ["-r", "__node:=${{node}}"]
    after: [sim]
  - name: det_${{camera}}
    package: fakepkg
    executable: sleeper
    per_camera: {{of: sim}}
    params_file: det.yaml
    after: ["ptz_${{camera}}"]
    ready: {{after_s: 0.2}}
  - {{name: tracker, package: fakepkg, executable: sleeper, after: ["det_${{camera}}"]}}
""")
    return path


def _log(tmp_path: Path, name: str, text: str, timeout: float = 30.0) -> str:
    log = tmp_path / "logs" / f"{name}.log"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text():
            return log.read_text()
        time.sleep(0.05)
    raise AssertionError(f"{log} did not print {text!r}")


def test_one_node_per_camera_with_rendered_params_in_camera_order(tmp_path):
    install = _install(tmp_path)
    overrides = {"sim": {"seed": 4}, "det_${camera}": {"solver.rounds": 2}}
    with Facility.from_file(_facility(tmp_path), tmp_path / "logs", install=install, overrides=overrides) as facility:
        facility.wait_ready(30.0)
        assert facility.start_order == ["sim", "ptz_camA", "ptz_camB", "det_camA", "det_camB", "tracker"]
        params = yaml.safe_load((tmp_path / "logs" / "params" / "ptz_camB.yaml").read_text())["/**"]
        rendered = params["ros__parameters"]
        assert rendered["home_heading"] == -1.25 and isinstance(rendered["home_heading"], float)
        assert rendered["address"] == "http://127.0.0.1:9100" and rendered["camera_id"] == "camB"
        # {user} and {password} stay for the detector to fill from its credentials file
        assert rendered["video_url"] == "http://127.0.0.1:9100/flv?port=1935&user={user}&password={password}"
        assert rendered["credentials_file"] == "/etc/segame/camB.yaml"
        assert rendered["note"] == "camera camB of plan p7, 320x180"
        args = _log(tmp_path, "ptz_camB", "args")
        assert "__node:=ptz_camB" in args and str(tmp_path / "logs" / "params" / "ptz_camB.yaml") in args
        assert facility.node("det_camA").camera == "camA"
        sim_log = _log(tmp_path, "sim", "params")
        assert "('seed', 4)" in sim_log and str(facility.cameras_file("sim")) in sim_log
        det = yaml.safe_load((tmp_path / "logs" / "params" / "det_camA.supervisor.yaml").read_text())
        assert det == {"/**": {"ros__parameters": {"solver": {"rounds": 2}}}}
        cameras = read_cameras_file(facility.cameras_file("sim"))
        assert sorted(cameras.cameras) == ["camA", "camB"] and math.isclose(cameras.cameras["camA"].home_heading, 0.5)
    assert facility.alive() == []


def test_cameras_that_appear_later_get_their_nodes(tmp_path):
    install = _install(tmp_path)
    with Facility.from_file(_facility(tmp_path, more_after="1.0"), tmp_path / "logs", install=install) as facility:
        facility.wait_ready(30.0)
        deadline = time.monotonic() + 30.0
        while "det_camC" not in facility.alive() and time.monotonic() < deadline:
            facility.poll()
            time.sleep(0.05)
        assert {"ptz_camC", "det_camC"} <= set(facility.alive())
        assert facility.start_order.index("det_camC") > facility.start_order.index("ptz_camC")


def test_a_bad_cameras_file_fails_the_start_with_one_line(tmp_path):
    install = _install(tmp_path)
    text = WRITER.replace('"home_heading": heading', '"home_heading": "north"')
    (install / "fakepkg" / "lib" / "fakepkg" / "writer").write_text(text)
    with Facility.from_file(_facility(tmp_path), tmp_path / "logs", install=install) as facility:
        with pytest.raises(FacilityError) as err:
            facility.wait_ready(30.0)
    message = str(err.value)
    assert "\n" not in message and "cameras.camA.home_heading: must be a number" in message, message
    assert facility.start_order == ["sim"]


@pytest.mark.parametrize(
    ("template", "extra", "field", "words"),
    [
        ("/**:\n  ros__parameters:\n    address: ${adress}\n", "", "ros__parameters.address", "${adress}"),
        ("/**:\n  ros__parameters:\n    list: [1, '${nope}']\n", "", "ros__parameters.list[1]", "${nope}"),
        ("/**:\n  ros__parameters: {}\n  ros_parameter: {}\n", "", "ros_parameter", "did you mean"),
        ("/**:\n  ros__parameters: {}\n", "    per_camera: {of: tracker}\n", "nodes[1].per_camera.of", "listed before"),
        ("/**:\n  ros__parameters: {}\n", "    per_camera: {of: sim, file: c.yaml}\n", "nodes[1].per_camera", "one of"),
        ("/**:\n  ros__parameters: {}\n", "    per_camera: {file: nosuch.yaml}\n", "nodes[1].per_camera.file",
         "nosuch.yaml"),
        ("/**:\n  ros__parameters: {}\n", "    ros_args: ['-p', 'password:=hunter2']\n", "nodes[1].ros_args",
         "credentials_file"),
    ],
)
def test_template_errors_are_one_line_naming_the_field(tmp_path, template, extra, field, words):
    install = _install(tmp_path)
    (tmp_path / "t.yaml").write_text(template)
    per_camera = "" if "per_camera" in extra else "    per_camera: {of: sim}\n"
    path = tmp_path / "facility.yaml"
    path.write_text("nodes:\n  - {name: sim, package: fakepkg, executable: writer, cameras_parameter: cameras_file}\n"
                    "  - name: ptz_${camera}\n    package: fakepkg\n    executable: sleeper\n    params_file: t.yaml\n"
                    + per_camera + extra)
    with pytest.raises(DescriptionError) as err:
        load_description(path, install=install)
    message = str(err.value)
    assert "\n" not in message and field in err.value.field and words in message, message
    assert "hunter2" not in message


def test_names_hold_camera_exactly_in_templates(tmp_path):
    install = _install(tmp_path)
    path = tmp_path / "facility.yaml"
    path.write_text("nodes:\n  - {name: \"ptz_${camera}\", package: fakepkg, executable: sleeper}\n")
    with pytest.raises(DescriptionError, match=r"nodes\[0\]\.name: .*per_camera"):
        load_description(path, install=install)


def test_a_static_cameras_file_expands_without_a_writer(tmp_path):
    """A real facility's cameras file, written by hand: the same schema, expanded when the facility starts."""
    install = _install(tmp_path)
    (tmp_path / "cams.yaml").write_text("cameras:\n  gate:\n    address: http://192.0.2.10\n    home_heading: 1.0\n"
                                        "    mount: [0, 0, 5]\n    width: 1280\n    height: 720\n    hfov: 1.5\n")
    (tmp_path / "t.yaml").write_text("/**:\n  ros__parameters:\n    address: ${address}\n")
    path = tmp_path / "facility.yaml"
    path.write_text("nodes:\n  - name: ptz_${camera}\n    package: fakepkg\n    executable: sleeper\n"
                    "    params_file: t.yaml\n    per_camera: {file: cams.yaml}\n")
    with Facility.from_file(path, tmp_path / "logs", install=install) as facility:
        facility.wait_ready(20.0)
        assert facility.alive() == ["ptz_gate"]


def test_render_keeps_types_and_names_unknown_fields():
    fields = {"camera": "c1", "home_heading": 0.25}
    assert render({"a": "${home_heading}", "b": "x${home_heading}", "${camera}": ["${camera}"]}, fields) == {
        "a": 0.25, "b": "x0.25", "c1": ["c1"]}
    with pytest.raises(TemplateError, match=r"^p\.q: \$\{mount\} is not a camera field"):
        render({"q": "${mount}"}, fields, "p")
