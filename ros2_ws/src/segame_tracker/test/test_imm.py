"""The IMM filter (segame_tracker.imm): with both modes alike it is the single constant-velocity filter, and a
sharp corner moves the probability onto the manoeuvring mode."""

import numpy as np
from segame_tracker import kalman
from segame_tracker.geometry import angles
from segame_tracker.imm import ImmModel, ImmState, update_angles

CAMERAS = (np.zeros(3), np.array([30.0, 0.0, 0.0]))
SIGMA = 0.005  # [rad]
R = np.diag([SIGMA ** 2, SIGMA ** 2])


def sightings(points: np.ndarray, dt: float, seed: int = 0) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(time, camera origin, noisy angles) of `points` seen alternately by the two cameras, dt apart."""
    rng = np.random.default_rng(seed)
    out = []
    for k, point in enumerate(points):
        origin = CAMERAS[k % 2]
        out.append((k * dt, origin, angles(point[None], origin)[0] + rng.normal(0.0, SIGMA, 2)))
    return out


def start(point: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate((point, velocity)), np.diag([0.3 ** 2] * 3 + [1.0] * 3)


def test_an_imm_of_two_equal_modes_is_the_single_filter():
    q, dt = 0.3, 0.1
    truth = np.array([15.0, 20.0, 8.0]) + np.outer(np.arange(60) * dt, [2.0, -0.5, 0.1])
    x, p = start(truth[0], np.zeros(3))
    model = ImmModel((q, q), quiet_time=3.0, manoeuvre_time=0.7)
    state = ImmState.start(x, p, np.array([0.8, 0.2]))
    last = 0.0
    for t, origin, z in sightings(truth, dt)[1:]:
        x, p = kalman.predict(x, p, t - last, q)
        x, p, _ = kalman.update_angles(x, p, origin, z, R)
        state = update_angles(model, state, t - last, origin, z, R)
        last = t
        combined_x, combined_p = state.combined()
        np.testing.assert_allclose(combined_x, x, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(combined_p, p, rtol=0.0, atol=1e-12)
    assert float(model.effective_noise(state.mu, 0.37)) == q


def test_the_mode_chain_is_the_closed_form_markov_chain():
    model = ImmModel((0.01, 5.0), quiet_time=4.0, manoeuvre_time=1.0)
    pi = model.transition(0.25)
    np.testing.assert_allclose(pi @ pi, model.transition(0.5), atol=1e-15)  # Chapman-Kolmogorov
    np.testing.assert_allclose(model.stationary() @ pi, model.stationary(), atol=1e-15)
    assert abs(pi[0, 1] - 0.25 / 4.0) < 0.01 and abs(pi[1, 0] - 0.25 / 1.0) < 0.05  # rates 1 / mean time


def test_a_sharp_corner_raises_the_manoeuvring_modes_probability():
    dt = 1.0 / 15.0
    leg = np.arange(45) * dt * 2.0  # 3 s at 2 m/s
    corner = np.array([15.0, 20.0, 8.0])
    before = corner + np.outer(leg - leg[-1], [1.0, 0.0, 0.0])
    after = corner + np.outer(leg[1:], [0.0, 1.0, 0.0])  # a 90 deg corner taken at once
    x, p = start(before[0], np.array([2.0, 0.0, 0.0]))
    model = ImmModel((0.01, 5.0), quiet_time=10.0, manoeuvre_time=2.0)
    state, last, high = ImmState.start(x, p, model.stationary()), 0.0, []
    for t, origin, z in sightings(np.vstack((before, after)), dt, seed=1)[1:]:
        state = update_angles(model, state, t - last, origin, z, R)
        last = t
        high.append(state.mu[1])
    straight, turned = max(high[30:44]), max(high[44:60])
    assert straight < 0.2 < 0.8 < turned
    assert high[-1] < 0.2  # back on a straight leg, the quiet mode again
