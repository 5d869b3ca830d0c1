"""Interacting multiple model (IMM) filter of two constant-velocity models: a quiet one (low q, straight
legs) and a manoeuvring one (high q, turns), after Blom and Bar-Shalom (IEEE Trans. Autom. Control 33(8),
1988; Bar-Shalom, Li and Kirubarajan, Estimation with Applications to Tracking and Navigation, ch. 11.6).

The mode is a two-state continuous-time Markov chain: the drone leaves the quiet mode at rate
1 / quiet_time and the manoeuvre at rate 1 / manoeuvre_time, so the transition matrix over dt is
exp(dt Lambda), in closed form for two states. Each step mixes the two modes' estimates by the
probabilities of where each mode came from, predicts and updates each with its own q, weighs the modes by
their innovations' likelihoods, and publishes the combined moments (the mixture's mean and covariance).

The combined prediction needs no mixing: mixing keeps the combined mean and covariance, and both modes
share F, so the combined estimate predicted by dt is the single filter's prediction with
q = sum_j c_j q_j, c = mu Pi(dt) (`effective_noise`): gating and publication use that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kalman


@dataclass(frozen=True)
class ImmModel:
    noises: tuple[float, float]  # q of the quiet and the manoeuvring mode [m^2/s^3]
    quiet_time: float  # mean time in the quiet mode before a manoeuvre [s]
    manoeuvre_time: float  # mean duration of a manoeuvre [s]

    def _rates_and_leave(self, dt: np.ndarray | float) -> tuple[float, float, np.ndarray]:
        """The rates out of each mode [1/s] and (1 - exp(-(a + b) dt)) / (a + b) [s], the chain's closed form."""
        a, b = 1.0 / self.quiet_time, 1.0 / self.manoeuvre_time
        return a, b, -np.expm1(-(a + b) * np.maximum(np.asarray(dt, dtype=float), 0.0)) / (a + b)

    def transition(self, dt: float) -> np.ndarray:
        """Pi(dt)[i, j]: probability of mode j at t + dt given mode i at t."""
        a, b, leave = self._rates_and_leave(dt)
        return np.array([[1.0 - a * leave, a * leave], [b * leave, 1.0 - b * leave]])

    def stationary(self) -> np.ndarray:
        """The chain's long-run mode probabilities: a new track's prior."""
        return np.array([self.quiet_time, self.manoeuvre_time]) / (self.quiet_time + self.manoeuvre_time)

    def effective_noise(self, mu: np.ndarray, dt: np.ndarray | float) -> np.ndarray:
        """q of the combined estimate's prediction by dt (scalar or (n,)) from mode probabilities mu ((2,) or
        (n, 2))."""
        a, b, leave = self._rates_and_leave(dt)
        mu = np.asarray(mu, dtype=float)
        high = mu[..., 1] * (1.0 - b * leave) + mu[..., 0] * a * leave
        return self.noises[0] + (self.noises[1] - self.noises[0]) * high


@dataclass(frozen=True)
class ImmState:
    xs: np.ndarray  # (2, 6) each mode's state
    ps: np.ndarray  # (2, 6, 6) each mode's covariance
    mu: np.ndarray  # (2,) mode probabilities

    @staticmethod
    def start(x: np.ndarray, p: np.ndarray, mu: np.ndarray) -> ImmState:
        return ImmState(np.stack((x, x)), np.stack((p, p)), np.asarray(mu, dtype=float))

    def combined(self) -> tuple[np.ndarray, np.ndarray]:
        """The mixture's mean and covariance: what the tracker publishes."""
        x = self.mu @ self.xs
        d = self.xs - x
        p = np.einsum("j,jab->ab", self.mu, self.ps) + np.einsum("j,ja,jb->ab", self.mu, d, d)
        return x, 0.5 * (p + p.T)


def _mixed(state: ImmState, pi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each mode's mixed initial estimate and the predicted mode probabilities c."""
    c = state.mu @ pi
    w = state.mu[:, None] * pi / np.maximum(c[None, :], 1e-300)  # w[i, j] = P(mode i before | mode j now)
    xs = w.T @ state.xs
    ps = np.empty_like(state.ps)
    for j in range(2):
        d = state.xs - xs[j]
        ps[j] = np.einsum("i,iab->ab", w[:, j], state.ps) + np.einsum("i,ia,ib->ab", w[:, j], d, d)
    return xs, ps, c


def update_angles(model: ImmModel, state: ImmState, dt: float, origin: np.ndarray, z: np.ndarray,
                  r: np.ndarray) -> ImmState:
    """One IMM cycle: mix, predict each mode by dt [s], update each with the (bearing, elevation) z [rad] seen
    from origin with noise r, and reweigh the modes by their innovations' likelihoods."""
    xs0, ps0, c = _mixed(state, model.transition(dt))
    xs, ps, log_like = np.empty_like(xs0), np.empty_like(ps0), np.empty(2)
    for j in range(2):
        x, p = kalman.predict(xs0[j], ps0[j], dt, model.noises[j])
        xs[j], ps[j], nis, s = kalman.update_angles_with_innovation(x, p, origin, z, r)
        log_like[j] = -0.5 * (nis + math.log(np.linalg.det(2.0 * math.pi * s)))
    weights = c * np.exp(log_like - log_like.max())
    return ImmState(xs, ps, weights / weights.sum())
