"""Path sources: the plan's waypoints, a0, a CSV; sampling at constant velocity between waypoints."""

import numpy as np
import pytest
from segame_redteam.path import path_from_waypoints, read_path_csv, straight_path


def test_sample_between_and_beyond_waypoints():
    path = path_from_waypoints([10.0, 14.0, 16.0], [[0, 0, 0], [4, 0, 0], [4, 3, 5]], altitude=2.0)
    assert path.times.tolist() == [0.0, 4.0, 6.0]  # shifted so z_0 is at 0
    p, v = path.sample(1.0)
    assert p.tolist() == [1.0, 0.0, 2.0] and v.tolist() == [1.0, 0.0, 0.0]  # z = 0 flies at the altitude
    p, v = path.sample(5.0)
    assert np.allclose(p, [4.0, 1.5, 3.5]) and np.allclose(v, [0.0, 1.5, 1.5])
    assert path.sample(-1.0)[0].tolist() == [0.0, 0.0, 2.0] and path.sample(99.0)[0].tolist() == [4.0, 3.0, 5.0]
    assert path.sample(99.0)[1].tolist() == [0.0, 0.0, 0.0]
    assert path.max_speed() == pytest.approx(np.hypot(1.5, 1.5))


def test_straight_path_is_a0():
    path = straight_path((5.0, 5.0), (95.0, 95.0), 100.0, 3.0)
    p, v = path.sample(50.0)
    assert np.allclose(p, [50.0, 50.0, 3.0]) and np.allclose(v, [0.9, 0.9, 0.0])


def test_csv(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("t_s,x_m,y_m,z_m\n0,1,2,\n2,3,2,4\n")
    path = read_path_csv(f, altitude=2.5)
    assert path.points.tolist() == [[1.0, 2.0, 2.5], [3.0, 2.0, 4.0]]


@pytest.mark.parametrize("text, message", [
    ("t,x,y\n0,0,0\n", "header must name t_s, x_m, y_m"),
    ("t_s,x_m,y_m\n0,0,0\n1,abc,0\n", r":3\.x_m: must be a"),
    ("t_s,x_m,y_m\n0,0,0\n1,nan,0\n", r":3\.x_m: must be a"),
    ("t_s,x_m,y_m\n0,0,0\n0,1,0\n", "increase strictly"),
    ("t_s,x_m,y_m\n0,0,0\n", ">= 2 waypoints"),
])
def test_bad_csv_names_the_field(tmp_path, text, message):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_path_csv(f, altitude=2.0)


def test_missing_csv(tmp_path):
    with pytest.raises(ValueError, match="No such file"):
        read_path_csv(tmp_path / "none.csv", altitude=2.0)
