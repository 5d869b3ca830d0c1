import math

import numpy as np
from segame_trial.frames import frames_from_rows, hit_miss_records, longest_in_view, seconds_in_view
from segame_trial.scoring import Sighting, Truth


def test_in_view_time_counts_frames_at_the_span():
    rows = [{"stream": client, "time_s": f"{0.1 * i:.6f}", "yaw_rad": 0.0,
             "status": "in_view" if 5 <= i < 30 else "no_drone", "size_px": 3.0 if i < 10 else 6.0}
            for i in range(40) for client in ("1", "2")]  # two clients of the camera: every instant twice
    frames = frames_from_rows(rows[::-1])
    assert len(frames) == 40 and all(a.time < b.time for a, b in zip(frames, frames[1:], strict=False))
    assert math.isclose(seconds_in_view(frames, 4.0), 2.0)
    assert math.isclose(seconds_in_view(frames, 2.0), 2.5)


def test_in_view_time_is_stream_time_whatever_the_frames_drawn():
    # the same 2 s in view (1.0-3.0 s), drawn at 10 fps and, on a loaded machine, at irregular 2-6 fps
    def frames_at(times):
        return frames_from_rows([{"time_s": f"{t:.6f}", "yaw_rad": 0.0, "size_px": 6.0,
                                  "status": "in_view" if 1.0 <= t < 3.0 else "no_drone"} for t in times])

    steady = frames_at(0.1 * np.arange(40))
    rng = np.random.default_rng(4)
    starved = frames_at(np.cumsum(np.r_[0.0, rng.choice([0.17, 0.25, 0.5], 20), 0.01]))
    assert math.isclose(seconds_in_view(steady), 2.0)
    in_view = [f.time for f in starved if f.status == "in_view"]
    after = min(f.time for f in starved if f.time > in_view[-1])
    assert math.isclose(seconds_in_view(starved), after - in_view[0])
    assert abs(seconds_in_view(starved) - 2.0) <= 0.5  # within a frame interval at each end
    gap = frames_at([0.0, 1.0, 1.1, 5.0])  # a stream that stopped counts at most MAX_FRAME_GAP
    assert math.isclose(seconds_in_view(gap), 0.1 + 1.0)


def test_the_longest_stretch_in_view_by_hand():
    # frames at these times [s]; in view where marked, the one at 1.2 at 3 px. Stretches at >= 4 px: 0.0-0.5-1.0
    # (1.0 s: the frame at 0.5 counts until 1.0), then 2.0 until 2.4 (0.4 s), 2.4 until the frame at 5.0 (the
    # gap capped at 1 s) and 5.0 until 5.5 (0.5 s): 1.9 s
    times = [0.0, 0.5, 1.0, 1.2, 1.3, 2.0, 2.4, 5.0, 5.5, 6.0]
    shown = [1, 1, 0, 1, 0, 1, 1, 1, 0, 0]
    sizes = [6, 6, 6, 6, 6, 6, 6, 6, 6, 6]
    sizes[3] = 3  # 1.2 is in view but too small: 0.0 s there
    frames = frames_from_rows([{"time_s": t, "yaw_rad": 0.0, "status": "in_view" if s else "out_of_frame",
                                "size_px": z} for t, s, z in zip(times, shown, sizes, strict=True)])
    assert math.isclose(longest_in_view(frames), 1.9)
    assert math.isclose(seconds_in_view(frames), 1.0 + 1.9)  # the pieces summed
    assert math.isclose(longest_in_view(frames, min_px=2.0), 1.9)  # 1.2 now counts, but 1.3 does not show it
    assert math.isclose(longest_in_view(frames, max_gap=3.0), 0.4 + 2.6 + 0.5)
    # a loaded sim's frames 1.6 s apart, five in a row in view: five capped frames, not one
    slow = frames_from_rows([{"time_s": 1.6 * i, "yaw_rad": 0.0, "status": "in_view" if 2 <= i < 7 else "no_drone",
                              "size_px": 6.0} for i in range(10)])
    assert math.isclose(longest_in_view(slow), 5.0)
    assert longest_in_view(frames[:1]) == 0.0


def test_frames_in_line_of_sight_become_records_hit_by_matching_sightings():
    t = np.array([0.0, 10.0])
    truth = Truth(t, np.array([[30.0, 0.0, 3.0], [30.0, 40.0, 3.0]]), {"cam": (0.0, 0.0, 4.0)}, 0.0, 10.0)
    frames = frames_from_rows([{"time_s": 0.5 * i, "yaw_rad": 0.2, "status": "occluded" if i == 4 else "in_view",
                                "size_px": 5.0} for i in range(8)])

    def bearing(ti):
        return math.atan2(4.0 * ti, 30.0)

    sightings = [Sighting("cam", 1.02, bearing(1.02), 0, 0.01, 0.01, 1),  # frame at 1.0 s
                 Sighting("cam", 2.5, bearing(2.5) + 0.5, 0, 0.01, 0.01, 2)]  # off truth: no hit
    records = hit_miss_records("cam", frames, truth, sightings)
    assert [r.time for r in records] == [0.0, 0.5, 1.0, 1.5, 2.5, 3.0, 3.5]  # the occluded frame left out
    assert [r.hit for r in records] == [False, False, True, False, False, False, False]
    r = records[2]
    assert math.isclose(r.distance, math.hypot(30.0, 4.0))
    assert math.isclose(r.off_axis, abs(math.atan2(4.0, 30.0) - 0.2))
