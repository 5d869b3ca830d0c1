"""The parameter files that ship with the sim and the detector start their nodes: every key is one the node
declares (each node refuses an unknown or out-of-range value at start with one line), and the intrinsics
file is valid for the sim's default camera."""

import re
from pathlib import Path

import yaml
from segame_detector.intrinsics import load_intrinsics

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"


def declared(module: Path) -> set[str]:
    return set(re.findall(r'declare_parameter\(\s*"([^"]+)"', module.read_text()))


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
