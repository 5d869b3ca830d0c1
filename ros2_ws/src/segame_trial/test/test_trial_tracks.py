import math

import numpy as np
from segame_trial.scoring import TrackState, Truth, score_tracker


def test_tracker_score_counts_tracks_and_measures_3d_states_against_truth():
    truth = Truth(np.array([0.0, 10.0]), np.array([[0.0, 0.0, 3.0], [10.0, 0.0, 3.0]]), {}, 0.0, 10.0)
    states = [TrackState(1.0, 7, False, False, (0.0, 0.0, 0.0)),  # a ray: counted, no position
              TrackState(2.0, 7, True, False, (2.0, 0.3, 3.0)),  # 0.3 m off truth at t = 2 (2, 0, 3)
              TrackState(4.0, 7, True, True, (4.0, 0.0, 3.4)),  # 0.4 m off
              TrackState(20.0, 7, True, True, (99.0, 0.0, 3.0)),  # after the flight: not scored
              TrackState(5.0, 9, False, False, (0.0, 0.0, 0.0))]
    score = score_tracker(states, truth)
    assert (score.tracks, score.fused, score.confirmed) == (2, 1, 1)
    assert math.isclose(score.fused_position_rms, math.sqrt((0.3**2 + 0.4**2) / 2))
    assert score_tracker(states[:1], truth).fused_position_rms is None
