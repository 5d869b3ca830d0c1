"""The sim's cameras on the planner's own plans: `segame solve` places every mount (on the bundled airfield
and case study), and each camera, swept by its plan's schedule psi(t), sees the drone flying the plan's path
in every frame where the drone is in the picture and nothing but another building is in the way.

Visibility is checked against a brute force independent of the renderer's clip: points sampled along the
line of sight, each tested for lying inside a building's prism; for the camera's own building (the nearest
boundary, found from sampled boundary points) the line is moved onto the wall's face, where the camera is."""

import json
import math

import numpy as np
import pytest
from segame_common.pan_schedule import pan_angle
from segame_sim.render.frame import render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import WALL_TOLERANCE, Clutter, Drone
from segame_sim.world.site import load_world

WIDTH, HEIGHT, HFOV, ALTITUDE = 320, 180, math.radians(87.0), 3.0


GRAZE = 0.05  # [m] a line of sight passing this near a building's corner or edge is not judged


def depth_inside(points: np.ndarray, footprint: np.ndarray, height: float) -> np.ndarray:
    """How deep [m] each point (n, 3) lies inside a convex counter-clockwise prism (negative: outside)."""
    a, b = footprint[None], np.roll(footprint, -1, axis=0)[None]
    p = points[:, None, :2]
    cross = (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])
    walls = np.min(cross / np.linalg.norm(b - a, axis=-1), axis=1)
    return np.minimum(walls, np.minimum(points[:, 2], height - points[:, 2]))


def seen_by_brute_force(eye: np.ndarray, target: np.ndarray, world, own: int, onto_wall: np.ndarray) -> bool | None:
    """True: clear; False: blocked; None: grazing (within GRAZE of another building, or within 6 deg of the
    camera's own wall, where sampling cannot tell). The line is judged for the camera's own building from
    where the camera is, on that wall: from 1 cm out, any depth inside is a line into the building."""
    points = eye + np.linspace(0.0, 1.0, 8000)[1:-1, None] * (target - eye)  # 1 cm apart at 80 m
    others = max(float(depth_inside(points, b.footprint, b.height).max())
                 for k, b in enumerate(world.buildings) if k != own)
    b = world.buildings[own]
    from_wall = points[np.linalg.norm(points - eye, axis=1) >= 0.01] + onto_wall
    own_depth = float(depth_inside(from_wall, b.footprint, b.height).max())
    if abs(others) < GRAZE or -0.001 <= own_depth <= 0.005:
        return None
    return others < 0.0 and own_depth < 0.0


def own_wall(world, xy) -> tuple[int, np.ndarray]:
    """The building whose boundary is nearest the mount and the shift [m] (x, y, 0) from the mount onto it
    (by boundary points 1 mm apart, not the sim's code)."""
    best = (math.inf, -1, None)
    for k, b in enumerate(world.buildings):
        f = b.footprint
        edges = [(f[i], f[(i + 1) % len(f)] - f[i]) for i in range(len(f))]
        points = np.concatenate([a + np.linspace(0, 1, int(np.linalg.norm(e) * 1000))[:, None] * e for a, e in edges])
        distance = np.linalg.norm(points - xy, axis=1)
        if distance.min() < best[0]:
            best = (float(distance.min()), k, points[int(np.argmin(distance))])
    assert best[0] <= WALL_TOLERANCE, f"mount {xy} is {best[0]:.3f} m from any building"
    return best[1], np.array([*(best[2] - xy), 0.0])


@pytest.mark.parametrize("site_name", ["airfield", "case_study"])
def test_the_drone_shows_wherever_it_is_in_view_on_the_planners_plan(repo, solved, site_name):
    site = repo / "ros2_ws" / "src" / "segame_planner" / "sites" / f"{site_name}.yaml"
    run = solved(site_name)  # `segame solve` of the bundled copy of this site
    assert run.proc.returncode == 0, run.proc.stderr
    solution = json.loads(run.solution.read_text())
    world = load_world(site)
    path = np.array(solution["path"]["waypoints"], dtype=float)
    times = np.array(solution["path"]["times"], dtype=float)
    clutter = Clutter(seed=0, clouds=0, flocks=0, trees=0, area=world.area)
    shown = compared = 0
    for sensor in (s for s in solution["sensors"] if s["kind"] == "directional"):
        eye = np.array([*sensor["position"], world.mount_heights[sensor["id"]]])
        own, onto_wall = own_wall(world, eye[:2])
        for t in np.arange(0.0, times[-1], 0.2):
            drone = Drone(np.array([np.interp(t, times, path[:, 0]), np.interp(t, times, path[:, 1]), ALTITUDE]))
            yaw = float(pan_angle(t, sensor["psi0"], sensor["half_sweep"], sensor["period"]))
            cam = PinholeCamera(WIDTH, HEIGHT, HFOV, tuple(eye), yaw)
            (u, v), depth = cam.project(drone.position)
            if depth <= 0.5 or not (3 <= u < WIDTH - 3 and 3 <= v < HEIGHT - 3):
                continue  # out of the picture
            frame, truth = render_frame(cam, t, list(world.buildings), drone, clutter, noise=0.0)
            empty, _ = render_frame(cam, t, list(world.buildings), None, clutter, noise=0.0)
            window = (slice(int(v) - 2, int(v) + 3), slice(int(u) - 2, int(u) + 3))
            change = float(np.abs(frame[window].astype(float) - empty[window]).max())
            # a drone spanning half a pixel or more shows at full contrast; a smaller one darkens the frame by its
            # true area (render/frame.py), faint against a wall, but any change at all where it is in view
            drawn = change > (20.0 if truth.size >= 0.5 else 0.0)
            expected = seen_by_brute_force(eye, drone.position, world, own, onto_wall)
            if expected is None:
                continue
            assert (truth.status == "in_view") == expected, (sensor["id"], t, truth, sensor["position"])
            assert drawn == expected, (sensor["id"], t, truth)
            compared += 1
            shown += expected
    assert shown >= 3, f"the drone was in the picture and unoccluded in only {shown} of {compared} frames"
