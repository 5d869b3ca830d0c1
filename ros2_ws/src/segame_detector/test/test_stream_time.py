"""The detector's background learns in stream time: a scene change learnt for one second of capture stamps moves
the model as far whether the detector judged 15 frames of it or 3 (a loaded machine's reader), the closed form
(1 - (1 - alpha)^(15 fps x 1 s)) of the change either way."""

import numpy as np
import pytest
from segame_detector.background import BackgroundConfig
from segame_detector.detector import Detector
from segame_detector.intrinsics import CameraGeometry
from segame_detector.stream_time import StreamClock

SKY, STEP = 120, 8  # [grey levels] the scene, and a patch that brightens by less than the background's floor
PATCH = (slice(80, 100), slice(150, 170))


def learnt_step(fps: float, before: float = 2.0, after: float = 1.0) -> float:
    """[grey levels] how much of the patch's step the background has learnt `after` seconds into it, the still
    camera judged at `fps`."""
    detector = Detector(CameraGeometry(320, 180, 160.0, 159.5, 89.5, 0.0))
    still = np.full((180, 320), SKY, np.uint8)
    stepped = still.copy()
    stepped[PATCH] = SKY + STEP
    n_before, n_after = round(before * fps), round(after * fps)
    for k in range(n_before + n_after):
        detector.process(still if k < n_before else stepped, k / fps, 0.0)
    k = detector.background.config.scale  # the model is kept at 1/k of the frame's pixels
    rows, cols = PATCH
    patch = detector.background._mean[rows.start // k:rows.stop // k, cols.start // k:cols.stop // k]
    return float(np.mean(patch)) - SKY


def test_a_second_of_stream_time_teaches_the_background_as_much_at_3_fps_as_at_15():
    kept = (1.0 - BackgroundConfig().alpha) ** 15  # of the old scene after 15 frames at 15 fps
    expected = STEP * (1.0 - kept)
    assert learnt_step(15.0) == pytest.approx(expected, abs=0.05)
    assert learnt_step(3.0) == pytest.approx(expected, abs=0.05)


def test_counts_of_frames_at_15_fps_become_the_frames_of_the_same_stream_time():
    clock = StreamClock()
    assert clock.frames(6, least=3) == 6  # the interval not known yet: the count itself
    for k in range(10):
        clock.tick(k / 3.0)
    assert (clock.frames(4), clock.frames(6, least=3), clock.frames(30)) == (1, 3, 6)  # 0.27, 0.4, 2 s
