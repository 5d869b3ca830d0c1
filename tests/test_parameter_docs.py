"""Every node's parameter table in docs/ is the node's own declarations: names, types, defaults, ranges and
descriptions (segame_common.parameter_docs writes them)."""

from pathlib import Path

import pytest
from segame_common.parameter_docs import render, targets

DOCS = Path(__file__).resolve().parents[1] / "docs"
TABLES = [("detector.md", "segame_detector.detector_node:DetectorNode"),
          ("sim.md", "segame_sim.sim_node:SimNode"),
          ("ptz.md", "segame_ptz.ptz_driver_node:PtzDriverNode"),
          ("planner.md", "segame_planner.planner_node:PlannerNode"),
          ("tracker.md", "segame_tracker.tracker_node:TrackerNode"),
          ("redteam.md", "segame_redteam.redteam_node:RedteamNode"),
          ("viewer.md", "segame_viewer.viewer_node:ViewerNode"),
          ("viewer.md", "segame_viewer.recorder_node:RecorderNode")]


@pytest.mark.parametrize(("page", "node"), TABLES)
def test_parameter_table_matches_the_node(page, node):
    text = (DOCS / page).read_text()
    assert node in targets(text), f"docs/{page} has no parameter table of {node}"
    assert render(text) == text, (f"docs/{page}'s parameter table differs from the node's declarations: run "
                                  f"python -m segame_common.parameter_docs docs/{page}")

