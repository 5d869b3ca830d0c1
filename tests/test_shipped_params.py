"""The parameter files that ship with the sim and the detector start their nodes: every key is one the node
declares (each node refuses an unknown or out-of-range value at start with one line), and the intrinsics
file is valid for the sim's default camera."""

from pathlib import Path

import yaml
from segame_common.parameter_docs import declared_parameters
from segame_detector.intrinsics import load_intrinsics

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"


NODES = {"segame_sim/segame_sim/sim_node.py": "segame_sim.sim_node:SimNode",
         "segame_detector/segame_detector/detector_node.py": "segame_detector.detector_node:DetectorNode",
         "segame_ptz/segame_ptz/ptz_driver_node.py": "segame_ptz.ptz_driver_node:PtzDriverNode"}


def declared(module: Path) -> set[str]:
    """The names the node's `_declare` declares (run against a recorder, as the parameter docs are)."""
    return {d.name for d in declared_parameters(NODES[str(module.relative_to(SRC))])}


def test_shipped_sim_and_detector_params_name_only_declared_parameters():
    sim = yaml.safe_load((SRC / "segame_sim/config/sim.yaml").read_text())["sim"]["ros__parameters"]
    assert set(sim) <= declared(SRC / "segame_sim/segame_sim/sim_node.py"), set(sim) - declared(
        SRC / "segame_sim/segame_sim/sim_node.py")
    names = declared(SRC / "segame_detector/segame_detector/detector_node.py")
    for block in yaml.safe_load((SRC / "segame_detector/config/detector.yaml").read_text()).values():
        assert set(block["ros__parameters"]) <= names, set(block["ros__parameters"]) - names


def test_shipped_intrinsics_match_the_sims_default_camera():
    intrinsics = load_intrinsics(SRC / "segame_detector/config/intrinsics_sim_640x360.yaml")
    sim = yaml.safe_load((SRC / "segame_sim/config/sim.yaml").read_text())["sim"]["ros__parameters"]
    assert (intrinsics.width, intrinsics.height) == (sim["video_width"], sim["video_height"])
    assert intrinsics.hfov_by_zoom[0] == sim["video_hfov"]


def test_the_sim_facilitys_intrinsics_match_its_cameras_and_its_calibration_the_sims_axis():
    """facility_detector.yaml's intrinsics are the camera facility_sim.yaml serves (size, hfov), and the
    calibration facility_ptz_driver.yaml names (measured by ptz_calibrate) is the sim's pan axis: its counts per
    degree and the fake's speed table (segame_sim's pan model) within 2 %."""
    from segame_ptz.calibration import load
    from segame_sim.fakes.pan_model import PanModelConfig, tier_speed

    config = SRC / "segame_bringup/config"
    repo = SRC.parents[1]
    sim = yaml.safe_load((SRC / "segame_sim/config/sim.yaml").read_text())["sim"]["ros__parameters"]
    sim.update(yaml.safe_load((config / "facility_sim.yaml").read_text())["sim"]["ros__parameters"])
    detector = yaml.safe_load((config / "facility_detector.yaml").read_text())["/**"]["ros__parameters"]
    intrinsics = load_intrinsics(repo / detector["intrinsics_file"])
    assert (intrinsics.width, intrinsics.height) == (sim["video_width"], sim["video_height"])
    assert intrinsics.hfov_by_zoom[detector.get("zoom_level", 0)] == sim["video_hfov"]
    driver = yaml.safe_load((config / "facility_ptz_driver.yaml").read_text())["/**"]["ros__parameters"]
    cal = load(repo / driver["calibration_file"])
    assert abs(cal.counts_per_degree / PanModelConfig().counts_per_degree - 1) < 0.02
    for level, speed in zip(cal.levels, cal.speeds, strict=True):
        assert abs(speed / tier_speed(level) - 1) < 0.02, (level, speed)


def test_the_sim_facility_films_the_wedge_its_plan_sweeps():
    """facility_sim.yaml's camera view is its site's directional field of view (the wedge the planner sweeps and
    the model scores), and the intrinsics file facility_detector.yaml names is that camera's: size and view."""
    import math

    config = SRC / "segame_bringup/config"
    sim = yaml.safe_load((config / "facility_sim.yaml").read_text())["sim"]["ros__parameters"]
    detector = yaml.safe_load((config / "facility_detector.yaml").read_text())["/**"]["ros__parameters"]
    intrinsics = load_intrinsics(SRC.parents[1] / detector["intrinsics_file"])
    assert (intrinsics.width, intrinsics.height) == (sim["video_width"], sim["video_height"])
    assert intrinsics.hfov_by_zoom[0] == sim["video_hfov"]
    site = yaml.safe_load((SRC.parents[1] / sim["site_file"]).read_text())
    assert math.isclose(math.radians(site["sensor_types"]["directional"]["fov_deg"]), sim["video_hfov"])


def test_the_sim_facilitys_per_camera_templates_render_to_declared_parameters(tmp_path):
    """config/facility_ptz_driver.yaml and facility_detector.yaml, rendered for a camera as the sim writes it."""
    from segame_bringup.cameras import CamerasFile, camera_fields, render_params_file

    cameras = CamerasFile(plan_id="p", site_hash="h", cameras={"ptzcam01": {
        "address": "http://127.0.0.1:8000", "rtsp_url": "rtsp://127.0.0.1:8001/h264Preview_01_main",
        "flv_path": "/flv?port=1935&app=bcs&stream=channel0_main.bcs&user={user}&password={password}",
        "home_heading": 1.25, "mount": [1.0, 2.0, 4.0], "width": 640, "height": 360, "hfov": 1.5}})
    config = SRC / "segame_bringup/config"
    for template, node in (("facility_ptz_driver.yaml", "segame_ptz/segame_ptz/ptz_driver_node.py"),
                           ("facility_detector.yaml", "segame_detector/segame_detector/detector_node.py")):
        out = render_params_file(config / template, camera_fields("ptzcam01", cameras, "n", tmp_path),
                                 tmp_path / template)
        params = yaml.safe_load(out.read_text())["/**"]["ros__parameters"]
        assert set(params) <= declared(SRC / node), set(params) - declared(SRC / node)
        assert params["camera_id"] == "ptzcam01"
    assert params["video_url"].startswith("http://127.0.0.1:8000/flv?") and "{password}" in params["video_url"]


def test_the_real_facility_templates_load_and_render_to_declared_parameters(tmp_path):
    """real_facility.template.yaml with its cameras file and params templates, as a user copies them."""
    import shutil

    from segame_bringup.cameras import camera_fields, read_cameras_file, render_params_file
    from segame_bringup.description import load_description

    config = SRC / "segame_bringup/config"
    for name in ("real_facility", "real_cameras", "real_ptz_driver", "real_detector"):
        shutil.copy(config / f"{name}.template.yaml", tmp_path)
    (tmp_path / "planner.yaml").write_text("planner:\n  ros__parameters: {site_file: site.yaml}\n")
    facility = load_description(tmp_path / "real_facility.template.yaml")
    assert [n.name for n in facility.nodes] == ["planner", "ptz_${camera}", "detector_${camera}"]
    cameras = read_cameras_file(tmp_path / "real_cameras.template.yaml")
    for template, node in (("real_ptz_driver", "segame_ptz/segame_ptz/ptz_driver_node.py"),
                           ("real_detector", "segame_detector/segame_detector/detector_node.py")):
        out = render_params_file(tmp_path / f"{template}.template.yaml",
                                 camera_fields("ptzcam02", cameras, "n", tmp_path), tmp_path / f"{template}.yaml")
        params = yaml.safe_load(out.read_text())["/**"]["ros__parameters"]
        assert set(params) <= declared(SRC / node), set(params) - declared(SRC / node)
    assert params["video_url"] == "rtsp://{user}:{password}@192.0.2.22:554/h264Preview_01_main"
    assert params["credentials_file"] == "/etc/segame/ptzcam02.yaml"
