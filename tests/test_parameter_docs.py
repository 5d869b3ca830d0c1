"""The parameter tables of docs/detector.md, docs/sim.md and docs/ptz.md are the nodes' own declarations: names,
types, defaults, ranges and descriptions (segame_common.parameter_docs writes them)."""

from pathlib import Path

import pytest
from segame_common.parameter_docs import render, targets

DOCS = Path(__file__).resolve().parents[1] / "docs"
TABLES = {"detector.md": "segame_detector.detector_node:DetectorNode", "sim.md": "segame_sim.sim_node:SimNode",
          "ptz.md": "segame_ptz.ptz_driver_node:PtzDriverNode"}


@pytest.mark.parametrize("page", sorted(TABLES))
def test_parameter_table_matches_the_node(page):
    text = (DOCS / page).read_text()
    assert TABLES[page] in targets(text), f"docs/{page} has no parameter table of {TABLES[page]}"
    assert render(text) == text, (f"docs/{page}'s parameter table differs from the node's declarations: run "
                                  f"python -m segame_common.parameter_docs docs/{page}")

