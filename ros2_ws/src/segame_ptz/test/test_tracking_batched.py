"""The tracker's batched command choice against the per-candidate one it replaced, on random states.

`PerCandidateTracker` is that earlier version, kept here as the reference: it predicts and scores each candidate
command A in turn (its held path, then every 'A, then B after a delay' plan). The batched choice must pick the same
command on every state, and score every plan within 1e-9 deg^2 (the sums run in another order).
"""

from collections.abc import Callable

import numpy as np
import pytest
from segame_ptz.calibration import Calibration
from segame_ptz.tracking import STOP, HeldPlans, PanTracker, Prediction, Samples, caught_up


class PerCandidateTracker(PanTracker):
    def _squared(self, err: np.ndarray) -> np.ndarray:
        """Each instant's squared error, and its excess beyond the cap squared times the cap's weight."""
        excess = np.maximum(np.abs(err) - self.error_cap, 0.0) if self.error_cap else np.zeros_like(err)
        return err * err + self.error_cap_weight * excess * excess

    def _one_plan_costs(self, now: float, held: Prediction, held_path: np.ndarray, samples: Samples) -> np.ndarray:
        """Cost [deg^2] of every plan 'this command (whose held path at the sample times is `held_path`), then
        candidate B after each delay' (delays x candidates): weighted mean squared error and missed extremes."""
        times = samples.times
        effect = now + self._delays + self.cal.latency  # when B acts [s]
        v_b = self._velocities
        reverses = (held.velocity != 0.0) & ((v_b == 0.0) | (np.sign(v_b) != np.sign(held.velocity)))
        follows = effect[:, None] < held.coast_end  # B acts during A's own coast: it follows that coast
        coasts = reverses[None, :] & ~follows  # B stops or reverses A: A's coast first, then B
        start_b = np.where(coasts, effect[:, None] + held.coast, effect[:, None])
        start_b = np.where(follows, held.coast_end, start_b)
        leaves = np.where(coasts, effect[:, None], start_b)  # where the path leaves A's held path
        p0 = held.at(leaves)
        t = times[None, None, :]
        since = t - leaves[:, :, None]
        path = np.repeat(p0[:, :, None], len(times), axis=2)
        turning = np.flatnonzero(coasts.any(axis=0))  # only these second commands coast: the rest skip the shape
        if len(turning):
            fraction = self.cal.coast_fraction(since[:, turning, :] / max(held.coast, 1e-9))
            path[:, turning, :] += np.where(coasts[:, turning, None],
                                            np.sign(held.velocity) * held.coast_distance * fraction, 0.0)
        path += v_b[None, :, None] * np.maximum(t - start_b[:, :, None], 0.0)
        path = np.where(since <= 0.0, held_path[None, None, :], path)
        err = np.minimum(np.maximum(path, 0.0), self.cal.pan_range) - samples.goal
        if self.turn_scoring == "extreme":
            err = caught_up(err, times[None, None, :] > start_b[:, :, None], coasts[:, :, None],
                            np.sign(v_b)[None, :, None])
        cost = np.sum(samples.weights * self._squared(err), axis=2)
        if len(samples.turn_signs):
            # where B's coast ends the path turns (or halts); before `leaves` it is A's, whose corners are its own
            peaks = p0 + np.where(coasts, np.sign(held.velocity) * held.coast_distance, 0.0)
            cost += self._one_missed_extremes(held, path, leaves, start_b, p0, peaks, samples)
        return cost


    def _one_missed_extremes(self, held: Prediction, path: np.ndarray, leaves: np.ndarray, start_b: np.ndarray,
                         p0: np.ndarray, peaks: np.ndarray, samples: Samples) -> np.ndarray:
        """Extreme penalty of each plan (delays x candidates). A plan's path is monotone between its corners: A's
        segment starts before it leaves A, where it leaves, where B's coast ends, and the window's two ends; its
        extreme over a turn's window is the furthest of these."""
        total = np.zeros(leaves.shape)
        for j, sign in enumerate(samples.turn_signs):
            w0, w1 = samples.window_times[j]
            i0, i1 = samples.window_samples[j]
            inside = (held.starts > w0) & (held.starts < w1)
            corner_t, corner_p = held.starts[inside], held.positions[inside]
            a_corners = np.where(corner_t[None, None, :] < leaves[:, :, None], sign * corner_p, -np.inf)
            furthest = np.maximum(sign * path[:, :, i0], sign * path[:, :, i1])
            if a_corners.shape[2]:
                furthest = np.maximum(furthest, a_corners.max(axis=2))
            furthest = np.maximum(furthest, np.where((leaves >= w0) & (leaves <= w1), sign * p0, -np.inf))
            furthest = np.maximum(furthest, np.where((start_b >= w0) & (start_b <= w1), sign * peaks, -np.inf))
            total += self._extreme_penalty(sign * furthest, samples.planned[j])
        return total


    def _one_held_missed_extremes(self, held: Prediction, held_path: np.ndarray, samples: Samples) -> float:
        total = 0.0
        for j, sign in enumerate(samples.turn_signs):
            w0, w1 = samples.window_times[j]
            i0, i1 = samples.window_samples[j]
            inside = (held.starts > w0) & (held.starts < w1)
            furthest = max(sign * held_path[i0], sign * held_path[i1], *(sign * held.positions[inside]))
            total += float(self._extreme_penalty(np.asarray(sign * furthest), samples.planned[j]))
        return total


    def choose(self, now: float, position: float, target: Callable[[np.ndarray], np.ndarray]) -> tuple[int, int]:
        """Best command (direction, level index) for the next tick; target(t) gives schedule degrees."""
        samples = self._samples(now, target)
        current = (self.motion.direction, self.motion.level_index)
        best, best_cost = current, np.inf
        dwelling = now - self.motion.since < self.level_dwell
        v_current = self._velocity(current)
        usable = [cand == STOP or bool(samples.usable[cand[1]]) for cand in self.candidates]
        for cand, cand_usable in zip(self.candidates, usable, strict=True):
            if (dwelling and cand[0] == current[0] != 0 and cand != current) or not cand_usable:
                continue
            held = self.predict_held(now, position, cand)
            held_path = held.at(samples.times)
            err = np.clip(held_path, 0.0, self.cal.pan_range) - samples.goal
            if self.turn_scoring == "extreme":
                err = caught_up(err, samples.times > held.coast_end, np.isfinite(held.coast_end),
                                np.sign(held.velocity))
            cost = float(np.sum(samples.weights * self._squared(err)))
            if len(samples.turn_signs):
                cost += self._one_held_missed_extremes(held, held_path, samples)
            cost = min(cost, float(np.min(self._one_plan_costs(now, held, held_path, samples)[:, usable])))
            cost += 0.0 if cand == current else self.switch_penalty
            # a Stop's coast is the least known motion: only for a turn. A reversal is sent as a Stop too (below),
            # so it pays alike: else "reverse, then the same direction again during the coast" is a Stop that
            # slows the axis down for free, and between two levels that bracket the sweep's speed it hunts
            if self._reverses(v_current, self._velocity(cand)):
                cost += self.stop_penalty
            if cost < best_cost:
                best, best_cost = cand, cost
        if now + self.cal.latency >= self.motion.coast_until and best != STOP and \
                self._reverses(v_current, self._velocity(best)):
            return STOP  # the new direction follows while the Stop's coast lasts (see the module docstring)
        return best



def random_calibration(rng: np.random.Generator) -> Calibration:
    levels = int(rng.integers(1, 9))
    speeds = list(np.cumsum(rng.uniform(0.8, 2.0, levels)))
    duration = float(rng.uniform(0.05, 1.2))
    decay = float(rng.choice([0.0, rng.uniform(1.0, 6.0)]))
    return Calibration("cam", float(rng.uniform(8.0, 25.0)), list(range(1, levels + 1)), speeds,
                       [v * duration * rng.uniform(0.2, 1.0) for v in speeds], float(rng.uniform(0.04, 0.25)),
                       coast_duration=[duration] * levels, coast_exponent=float(rng.uniform(0.0, 3.0)) * (decay == 0),
                       coast_decay=decay)


def random_state(tracker: PanTracker, rng: np.random.Generator, now: float) -> None:
    """A command sent a random while ago, perhaps after a Stop still coasting or one still in flight."""
    levels = len(tracker.cal.levels)
    m = tracker.motion
    m.direction, m.level_index = int(rng.integers(-1, 2)), int(rng.integers(0, levels))
    m.since = now - float(rng.uniform(0.0, 2.0))
    m.acting = [(m.since + tracker.cal.latency, tracker._velocity((m.direction, m.level_index)))]
    if rng.random() < 0.4:  # a coast from an earlier level, begun a little ago
        m.coast_level = int(rng.integers(0, levels))
        m.coast_sign = float(rng.choice([-1.0, 1.0]))
        m.coast_start = now - float(rng.uniform(0.0, tracker.cal.coast_time(m.coast_level)))
        m.coast_until = m.coast_start + tracker.cal.coast_time(m.coast_level)
        m.acting = [(m.coast_start - 1.0, m.coast_sign * tracker.cal.speeds[m.coast_level])] + m.acting


def random_sweep_target(rng):
    """A sweep's reference near one of its turns: now, and psi(t) turning at a random extreme and speed."""
    now = 1000.0 + float(rng.uniform(0.0, 10.0))
    speed, extreme, turn = float(rng.uniform(1.0, 9.0)), float(rng.uniform(60.0, 300.0)), rng.uniform(-1, 4)
    sign = float(rng.choice([-1.0, 1.0]))

    def target(t):
        return extreme - sign * speed * np.abs(np.asarray(t) - (now + turn))

    return now, target


@pytest.mark.parametrize("scoring", ["instant", "extreme", "both"])
def test_the_batched_choice_is_the_per_candidate_one(scoring):
    rng = np.random.default_rng({"instant": 1, "extreme": 2, "both": 3}[scoring])
    choices = set()
    for _ in range(60):
        cal = random_calibration(rng)
        now, target = random_sweep_target(rng)
        batched = PanTracker(cal, turn_scoring=scoring, stops_for_turns_only=False,
                             turn_plans=False)  # the reference has the two-command plans only
        reference = PerCandidateTracker(cal, turn_scoring=scoring, stops_for_turns_only=False)
        random_state(batched, rng, now)
        reference.motion = batched.motion
        position = float(target(now)) + float(rng.normal(0.0, 3.0))
        choice = batched.choose(now, position, target)
        assert choice == reference.choose(now, position, target)
        choices.add(choice)
        samples = batched._samples(now, target)
        predictions = [batched.predict_held(now, position, c) for c in batched.candidates]
        held = HeldPlans.of(predictions)
        held_path = held.at(np.broadcast_to(samples.times, (len(predictions), len(samples.times))))
        costs = batched._plan_costs(now, held, held_path, samples)
        for a, one in enumerate(predictions):
            one_path = one.at(samples.times)
            np.testing.assert_array_equal(held_path[a], one_path)
            expected = reference._one_plan_costs(now, one, one_path, samples)
            np.testing.assert_allclose(costs[a], expected, rtol=1e-12, atol=1e-9)
    assert len(choices) >= 5  # the states are varied enough to choose stops, both directions and several levels


class UnprunedTracker(PanTracker):
    """Every plan of every candidate the choice may take scored (two-command and turn plans), none pruned."""

    def _pruned_plan_costs(self, now, held, held_path, samples, open_, price, bound, v_b=None, first=(), b_open=None):
        self.scored += int(open_.sum()) * len(self._delays)
        costs = self._plan_costs(now, held, held_path, samples, v_b)
        if v_b is None:  # as in choose: a second command the choice may not take is no plan
            costs = np.where([c == STOP or bool(samples.usable[c[1]]) for c in self.candidates], costs, np.inf)
        return np.where(open_, costs.min(axis=(1, 2)), np.inf), bound


class CountingTracker(PanTracker):
    def _plan_costs(self, now, held, held_path, samples, v_b=None, delays=None):
        if delays is not None and delays.ndim == 2:
            self.scored += len(held.starts)
        return super()._plan_costs(now, held, held_path, samples, v_b, delays)


@pytest.mark.parametrize("scoring", ["instant", "extreme", "both"])
def test_pruning_the_plans_that_cannot_win_changes_no_choice(scoring):
    """The tracker as it runs (turn plans, no Stops between turns, the timed Stop): the pruned choice, its timed
    Stop and the chosen cost are the unpruned ones on random states, while most (A, delay) pairs are skipped."""
    rng = np.random.default_rng({"instant": 4, "extreme": 5, "both": 6}[scoring])
    kept, total, choices = 0, 0, set()
    for _ in range(60):
        cal = random_calibration(rng)
        now, target = random_sweep_target(rng)
        pruned, unpruned = CountingTracker(cal, turn_scoring=scoring), UnprunedTracker(cal, turn_scoring=scoring)
        random_state(pruned, rng, now)
        unpruned.motion = pruned.motion
        position = float(target(now)) + float(rng.normal(0.0, 1.0))
        pruned.scored = unpruned.scored = 0
        choice = pruned.choose(now, position, target, next_tick=0.05)
        assert (choice, pruned.stop_at) == (unpruned.choose(now, position, target, next_tick=0.05), unpruned.stop_at)
        kept, total = kept + pruned.scored, total + unpruned.scored
        choices.add(choice)
    assert len(choices) >= 4
    assert kept < 0.5 * total, f"{kept} of {total} (A, delay) pairs scored"
