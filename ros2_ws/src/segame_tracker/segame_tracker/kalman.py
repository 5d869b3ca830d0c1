"""Constant-velocity Kalman filter in 3-D, updated with a camera's (bearing, elevation).

State x = (x, y, z, vx, vy, vz) [m, m/s], map frame. The model is the continuous white-noise
acceleration model: each axis' acceleration is white with spectral density q [m^2/s^3], so over dt

    F = [[I, dt I], [0, I]],   Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]].

A sighting measures h(x) = (atan2(dy, dx), atan2(dz, hypot(dx, dy))) of d = p - origin: an extended
Kalman update (iterated when it moves the state far from where it was linearised), the covariance in
Joseph form so it stays symmetric and positive definite whatever the gain's rounding. Written here
rather than taken from a library (none is installed; the filter is these few lines, and
test_kalman.py checks it against the closed form of a constant-velocity case).
"""

from __future__ import annotations

import numpy as np

from .geometry import angle_jacobian, angles, wrap

STATE_SIZE = 6
RELINEARISE = 0.02  # an update moving the position this fraction of the range is iterated


_AXES = np.arange(3)


def transition(dt: float) -> np.ndarray:
    f = np.eye(STATE_SIZE)
    f[_AXES, _AXES + 3] = dt
    return f


def process_noise(dt: float, q: float) -> np.ndarray:
    m = np.zeros((STATE_SIZE, STATE_SIZE))
    m[_AXES, _AXES] = q * dt ** 3 / 3.0
    m[_AXES, _AXES + 3] = m[_AXES + 3, _AXES] = q * dt ** 2 / 2.0
    m[_AXES + 3, _AXES + 3] = q * dt
    return m


def predict(x: np.ndarray, p: np.ndarray, dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    f = transition(dt)
    return f @ x, f @ p @ f.T + process_noise(dt, q)


def position_covariance(p: np.ndarray, dt: float, q: float | np.ndarray) -> np.ndarray:
    """The position block of the covariance `p` (..., 6, 6) predicted by `dt` and with noise `q` (each scalar or
    (...,)) [s]."""
    dt = np.asarray(dt, dtype=float)[..., None, None]
    q = np.asarray(q, dtype=float)[..., None, None]
    return (p[..., 0:3, 0:3] + dt * (p[..., 0:3, 3:6] + p[..., 3:6, 0:3]) + dt * dt * p[..., 3:6, 3:6]
            + (q * dt ** 3 / 3.0) * np.eye(3))


def update_linear(x: np.ndarray, p: np.ndarray, z: np.ndarray, h: np.ndarray, r: np.ndarray,
                  residual: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Kalman update with measurement matrix `h` and noise `r`; `residual` overrides z - h x (the
    linearised update passes its own, wrapped). Returns the state, the covariance and the NIS."""
    nu = z - h @ x if residual is None else residual
    s = h @ p @ h.T + r
    s_inv = np.linalg.inv(s)
    k = p @ h.T @ s_inv
    i_kh = np.eye(len(x)) - k @ h
    p_new = i_kh @ p @ i_kh.T + k @ r @ k.T
    return x + k @ nu, 0.5 * (p_new + p_new.T), float(nu @ s_inv @ nu)


def angle_residual(x: np.ndarray, origin: np.ndarray, z: np.ndarray) -> np.ndarray:
    nu = z - angles(x[None, 0:3], origin)[0]
    nu[0] = float(wrap(nu[0]))
    return nu


def update_angles(x: np.ndarray, p: np.ndarray, origin: np.ndarray, z: np.ndarray, r: np.ndarray,
                  iterations: int = 8, relinearise: float = RELINEARISE) -> tuple[np.ndarray, np.ndarray, float]:
    """`update_angles_with_innovation` without the innovation covariance."""
    x_new, p_new, nis, _ = update_angles_with_innovation(x, p, origin, z, r, iterations, relinearise)
    return x_new, p_new, nis


def update_angles_with_innovation(x: np.ndarray, p: np.ndarray, origin: np.ndarray, z: np.ndarray, r: np.ndarray,
                                  iterations: int = 8, relinearise: float = RELINEARISE
                                  ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Extended Kalman update with one (bearing, elevation) `z` [rad] seen from `origin`, noise `r` (2x2).

    The angles' Jacobian scales as 1 / range, so an update that moves the position by more than
    `relinearise` of the range has been linearised at the wrong place: that update is iterated
    (Gauss-Newton on the posterior, relinearised at each new estimate, up to `iterations` passes).
    It happens when a second camera first sees a track that one camera has held for a while (its
    prior long along that camera's ray): the plain update then moves it metres and comes out
    overconfident. Small updates stay single-pass: iterating them lets the noise of one camera's
    angles walk a track along its ray. Returns the state, the covariance and the NIS linearised at
    the last point (the plain NIS for a linear h; chi-square with 2 dof for the true track) and the innovation
    covariance S (2x2) there."""
    xi = x
    for _ in range(iterations):
        h = np.zeros((2, STATE_SIZE))
        h[:, 0:3] = angle_jacobian(xi[None, 0:3], origin)[0]
        nu = angle_residual(xi, origin, z) - h @ (x - xi)
        s = h @ p @ h.T + r
        s_inv = np.linalg.inv(s)
        k = p @ h.T @ s_inv
        x_next = x + k @ nu
        moved = float(np.linalg.norm(x_next[0:3] - xi[0:3]))
        xi = x_next
        if moved <= relinearise * float(np.linalg.norm(xi[0:3] - origin)):
            break
    i_kh = np.eye(len(x)) - k @ h
    p_new = i_kh @ p @ i_kh.T + k @ r @ k.T
    return xi, 0.5 * (p_new + p_new.T), float(nu @ s_inv @ nu), s


def gate_angles(xs: np.ndarray, ps: np.ndarray, dts: np.ndarray, q: float | np.ndarray, origin: np.ndarray,
                z: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Normalised innovation squared of one sighting against many tracks at once.

    xs (n, 6) and ps (n, 6, 6) are the tracks' states, predicted by dts (n,) [s] to the sighting's time
    (only their position blocks are needed), q scalar or (n,).
    Returns NIS (n,), chi-square with 2 dof for the true track.
    """
    if len(xs) == 0:
        return np.zeros(0)
    pos = xs[:, 0:3] + dts[:, None] * xs[:, 3:6]
    p_pos = position_covariance(ps, dts, q)
    h = angle_jacobian(pos, origin)  # (n, 2, 3)
    s = np.einsum("nij,njk,nlk->nil", h, p_pos, h) + r[None]
    nu = z[None, :] - angles(pos, origin)
    nu[:, 0] = wrap(nu[:, 0])
    return np.einsum("ni,nij,nj->n", nu, np.linalg.inv(s), nu)
