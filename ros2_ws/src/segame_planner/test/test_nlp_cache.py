"""A site's NLPs kept on disk (nlp_cache.py): a later solver of the same site loads them and answers bit for bit as
the one that built them; anything else that goes into them (a moved sensor, another tolerance) builds anew; a
damaged entry is built again; SEGAME_NLP_CACHE=off keeps nothing; the key changes with segame_common's pan law."""

from pathlib import Path

import numpy as np
import pytest
from segame_planner import attacker, defender, nlp_cache
from segame_planner.bilevel import GameSolver
from segame_planner.nlp_cache import CACHE_VARIABLE, entry_key
from segame_planner.options import SolverOptions
from segame_planner.site import parse_site
from segame_testing.sites import modified, tiny_site_dict

OPTIONS = SolverOptions(max_rounds=3, max_reinitializations=0, descent_rounds=0)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "nlp"))
    return tmp_path / "nlp"


@pytest.fixture
def builds(monkeypatch):
    """The kinds of NLP built (not loaded), in order."""
    built = []
    for cls in (attacker.AttackerNlp, defender.DefenderNlp):
        original = cls._functions

        def counted(self, *args, _original=original, _kind=cls.__name__):
            built.append(_kind)
            return _original(self, *args)

        monkeypatch.setattr(cls, "_functions", counted)
    return built


def site(steps: int = 6, sensor_y: float = 5.0):
    return parse_site(modified(tiny_site_dict(steps=steps), "sensors.0.position", [4.0, sensor_y]))


def answer(solver: GameSolver) -> tuple:
    s = solver.solve()
    return s.path, s.positions, s.detection_probability, [(r.attacker_iterations, r.defender_iterations)
                                                          for r in s.history]


def same(a: tuple, b: tuple) -> bool:
    return np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2:] == b[2:]


def test_a_second_solver_of_the_site_loads_its_nlps_and_answers_the_same(cache, builds):
    first = answer(GameSolver(site(), OPTIONS))
    assert builds == ["AttackerNlp", "DefenderNlp"]
    assert len(list(cache.glob("*.pickle"))) == 2
    second = answer(GameSolver(site(), OPTIONS))
    assert builds == ["AttackerNlp", "DefenderNlp"], "the second solver built its NLPs again"
    assert same(first, second)


def test_what_the_nlps_are_built_from_builds_them_anew(cache, builds):
    GameSolver(site(), OPTIONS)
    GameSolver(site(sensor_y=4.5), OPTIONS)  # a sensor moved along its wall
    GameSolver(site(), SolverOptions(ipopt_tolerance=1e-7))
    assert builds == ["AttackerNlp", "DefenderNlp"] * 3


def test_a_damaged_entry_is_built_again(cache, builds):
    first = answer(GameSolver(site(), OPTIONS))
    for entry in cache.glob("*.pickle"):
        entry.write_bytes(entry.read_bytes()[:1000])
    again = answer(GameSolver(site(), OPTIONS))
    assert builds == ["AttackerNlp", "DefenderNlp"] * 2
    assert same(first, again)


def test_off_keeps_nothing(tmp_path, monkeypatch, builds):
    monkeypatch.setenv(CACHE_VARIABLE, "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("HOME", str(tmp_path))
    GameSolver(site(), OPTIONS)
    GameSolver(site(), OPTIONS)
    assert builds == ["AttackerNlp", "DefenderNlp"] * 2
    assert not list(tmp_path.rglob("*.pickle"))


def test_the_key_covers_the_pan_law_of_segame_common(monkeypatch):
    before = entry_key("attacker", ("arguments",))
    read = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: read(self) + (b"#" if self.name == "pan_schedule.py" else b""))
    nlp_cache._code_digest.cache_clear()
    try:
        assert entry_key("attacker", ("arguments",)) != before
    finally:
        monkeypatch.undo()
        nlp_cache._code_digest.cache_clear()
