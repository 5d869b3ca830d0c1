"""What the renderer draws, pinned: eight frames of a busy scene (six buildings, trees, clouds, birds in the
frame, the drone, panning and still exposures, sensor noise) hash to the digest the renderer gave before its
per-frame work was cut (the birds' frame test before their line of sight). A change to any pixel of them fails
here: a speed-up must draw the same frames; a change meant to alter the picture updates the digest with a
reason."""

import hashlib
import math

import numpy as np
import segame_sim.render.frame as frame
from segame_sim.render.frame import Exposure, render_frame
from segame_sim.render.pinhole import PinholeCamera
from segame_sim.world.objects import Clutter, Drone
from segame_testing.render_scenes import busy_buildings

DIGEST = "5c7559cf63f6369c3e53c1d647dbccd056644d784467648ecb4669ea00e96217"


def test_the_frames_of_a_busy_scene_are_the_pinned_ones(monkeypatch):
    buildings, clutter = busy_buildings(), Clutter(seed=11, area=(0.0, 100.0, 0.0, 100.0))
    cam = PinholeCamera(320, 180, math.radians(80.0), (50.0, 0.5, 6.0), yaw=math.radians(90), tilt=0.0)
    drawn = []  # (drone?, in the frame?) of every target composited: the scene must exercise birds and the drone
    composite = frame.composite_target

    def counted(img, view, exposure, parts, extent, colour, arms=False, wings=None):
        drawn.append((arms, frame._target_window(view, exposure, parts[0][0], extent) is not None))
        composite(img, view, exposure, parts, extent, colour, arms, wings)

    monkeypatch.setattr(frame, "composite_target", counted)
    digest = hashlib.sha256()
    for k in range(8):
        view = cam.with_pose(cam.yaw + math.radians(9.0) * k)
        img, _ = render_frame(view, 1000.0 + 7.3 * k, buildings, Drone(np.array([50.0 + 3 * k, 40.0, 6.0]), 0.3),
                              clutter, Exposure(1 / 60, math.radians(6.0) * (k % 2)), frame_seed=k)
        digest.update(img.tobytes())
    assert sum(1 for arms, inside in drawn if not arms and inside) >= 20  # birds in the frame
    assert sum(1 for arms, inside in drawn if arms and inside) >= 4  # the drone
    assert digest.hexdigest() == DIGEST
