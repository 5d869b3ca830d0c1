"""bench_tracker_live's choice of where to fly the drone, judged by the sim's own camera model: the point both
cameras must see lies inside both frames at the pan that faces it (segame_sim's PinholeCamera, not the bench's
formula). The facility's cameras see 30 deg across 16:9 and do not tilt; a drone 1 m below two cameras 3.9 m
away (the bench's old fixed 3 m altitude on the two-camera site) is 14 deg below the horizon, out of both frames."""

import math

import numpy as np
import pytest
import yaml
from harness import load_bench
from segame_planner.site import load_site
from segame_sim.render.pinhole import PinholeCamera

HFOV = math.radians(30.0)
WIDTH, HEIGHT = 320, 180
MOUNTS = [(17.0, 16.48, 4.0), (23.0, 16.48, 4.0)]  # where the planner put the two-camera site's cameras


@pytest.fixture(scope="module")
def bench():
    return load_bench("bench_tracker_live")


@pytest.mark.parametrize("altitude", [None, 3.0])
def test_the_common_point_is_inside_both_frames(bench, tmp_path, altitude):
    site_file = tmp_path / "two_cameras.yaml"
    site_file.write_text(yaml.safe_dump(bench.two_camera_site()))
    schedules = [(math.radians(250.0), math.radians(10.0), 20.0, 0.0), (math.radians(290.0), math.radians(10.0),
                                                                         20.0, 0.0)]
    radius = 0.6
    centre, _ = bench.common_point(load_site(site_file), MOUNTS, schedules, HFOV, WIDTH, 12.0, altitude, 4.0,
                                   HEIGHT, radius)
    on_circle = centre + radius * np.array([[math.cos(a), math.sin(a), 0.0] for a in np.linspace(0, 2 * math.pi, 16)])
    for mount in MOUNTS:
        facing = math.atan2(centre[1] - mount[1], centre[0] - mount[0])
        uv, depth = PinholeCamera(WIDTH, HEIGHT, HFOV, mount, facing).project(on_circle)
        assert np.all(depth > 0)
        assert np.all((uv[:, 1] >= 0) & (uv[:, 1] <= HEIGHT - 1)), (mount, centre, uv[:, 1])
