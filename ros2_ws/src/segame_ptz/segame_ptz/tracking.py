"""Closed-loop tracking of a pan schedule with only continuous moves (there is no absolute pan).

Every control tick the tracker predicts, from the calibration, where the axis will be over the
next `horizon` seconds under two-command plans: a command A sent now (stop, or left / right at a
calibrated level), then optionally a command B sent `tau` seconds later. A command acts after the
latency; a stop or a reversal while moving first coasts for the level's overshoot. It sends the A
of the plan whose predicted path stays closest to the schedule (mean squared error at `samples`
instants). The second command is what lets it hold the sweep to its end: a single held command
cannot express "keep going, then reverse at the right instant", so it would turn early and cut
every sweep short. With B the reversal (and the level the next leg needs) is planned ahead, timed
so that latency and coast end at the schedule's turning point; re-planning each tick is the
feedback. A reversal is sent as a Stop and then, while the Stop's coast lasts, the new direction:
cameras differ in whether a reversal coasts, not in whether a Stop does (which calibration measures),
and a command that arrives during a coast takes effect when it ends either way.
Angles here are camera degrees (clockwise from the camera's home, as the camera counts).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .calibration import Calibration

STOP = (0, 0)
TURN_RESOLUTION = 0.01  # [s] a turning point of the schedule is located to this
TIMED_STOP_STEPS = 10  # a Stop between two ticks is timed to a tenth of the tick
COAST_PIECES = 5  # a coast is predicted as this many constant-speed pieces (exact at their ends)
PRUNE_MARGIN = 1e-9  # [deg^2] a plan is pruned only if its lower bound exceeds the best cost by more (rounding)


@dataclass
class Motion:
    """What the tracker believes the axis does: direction and level index, since when."""

    direction: int = 0
    level_index: int = 0
    since: float = -1e9  # when the command was sent [s]
    coast_until: float = -1e9  # end of a coast in progress [s]
    coast_start: float = -1e9  # [s] when it began
    coast_level: int = 0  # the level index it coasts from
    coast_sign: float = 0.0  # its direction
    after_coast: tuple[int, int] = STOP
    # (when it acts [s], velocity [deg/s]) of the latest commands: several can be in flight within a latency
    acting: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class Prediction:
    """The axis under one command sent now and held: piecewise-constant velocity from `starts`."""

    starts: np.ndarray  # [s] segment start times
    velocities: np.ndarray  # [deg/s] per segment
    positions: np.ndarray  # [deg] at each segment start
    coast_end: float  # [s] end of the last coast in the plan (-inf if none)
    velocity: float  # [deg/s] once the command is in force
    coast: float  # [s] a later stop or reversal coasts this long
    coast_distance: float = 0.0  # [deg] and this far

    def at(self, times: np.ndarray) -> np.ndarray:
        j = np.clip(np.searchsorted(self.starts, times, side="right") - 1, 0, None)
        return self.positions[j] + self.velocities[j] * (times - self.starts[j])


@dataclass
class HeldPlans:
    """Every candidate command's Prediction as rows of one array (padded to one number of segments by repeating
    each row's last segment, which changes none of its values), so that all plans are scored at once."""

    starts: np.ndarray  # (candidates x segments) [s]
    velocities: np.ndarray  # [deg/s]
    positions: np.ndarray  # [deg]
    coast_end: np.ndarray  # (candidates,) [s]
    velocity: np.ndarray  # [deg/s]
    coast: np.ndarray  # [s]
    coast_distance: np.ndarray  # [deg]

    @classmethod
    def of(cls, predictions: list[Prediction]) -> HeldPlans:
        width = max(len(p.starts) for p in predictions)

        def padded(name: str) -> np.ndarray:
            rows = np.empty((len(predictions), width))
            for k, p in enumerate(predictions):
                values = getattr(p, name)
                rows[k, :len(values)], rows[k, len(values):] = values, values[-1]
            return rows

        def column(name: str) -> np.ndarray:
            return np.array([getattr(p, name) for p in predictions], dtype=float)

        return cls(padded("starts"), padded("velocities"), padded("positions"), column("coast_end"),
                   column("velocity"), column("coast"), column("coast_distance"))

    def at(self, times: np.ndarray) -> np.ndarray:
        """Each row's position at `times` (candidates x ...), as Prediction.at row by row: the segment is the last
        whose start is not after the time (the starts are sorted)."""
        shape = (len(self.starts),) + (1,) * (times.ndim - 1) + (self.starts.shape[1],)
        starts = self.starts.reshape(shape)
        j = np.maximum(np.sum(starts <= times[..., None], axis=-1) - 1, 0)
        return np.take_along_axis(self.positions.reshape(shape), j[..., None], axis=-1)[..., 0] + \
            np.take_along_axis(self.velocities.reshape(shape), j[..., None], axis=-1)[..., 0] * \
            (times - np.take_along_axis(starts, j[..., None], axis=-1)[..., 0])


def caught_up(err: np.ndarray, after_turn: np.ndarray, turned: np.ndarray | bool,
              direction: np.ndarray | float) -> np.ndarray:
    """The error of a plan that turns, once the axis has caught up with the schedule after the turn: none. A plan
    has no third command to take the sweep's speed up again; without this every turn would be scored as if the
    level it reverses at were held to the horizon's end, and only levels near the sweep's would turn. Caught up:
    the axis, moving in `direction` (the sign of the velocity it turns to) from behind the schedule, reaches it. A
    path ahead of the schedule that falls behind it has not caught up (a level far below the sweep's after a
    turn's coast, else forgiven from the instant it drops behind: on the 9 c/deg camera at 8 deg/s the level 1.3
    deg/s between two bursts at 15.6 deg/s, 1.3 deg behind, docs/ptz.md)."""
    first = np.argmax(after_turn, axis=-1)[..., None]  # the first instant after the turn (0 if none)
    side = np.sign(np.take_along_axis(err, first, axis=-1))
    crossed = np.maximum.accumulate(after_turn & (err * side <= 0.0), axis=-1)
    return np.where(crossed & turned & (side * direction < 0.0), 0.0, err)


@dataclass
class Samples:
    """Where the plans are scored: instants with their weights (summing to 1) and planned angles, and the
    schedule's turning points inside the horizon, each judged over a window of instants around it."""

    times: np.ndarray  # [s]
    weights: np.ndarray  # of each instant's squared error; 0 for the windows' ends
    goal: np.ndarray  # [deg] the schedule at `times`
    turn_signs: np.ndarray  # +1 where the schedule turns at a maximum, -1 at a minimum
    planned: np.ndarray  # [deg] the planned extremes
    window_times: np.ndarray  # [s] (turns x 2) each turn's window
    window_samples: np.ndarray  # (turns x 2) the indices of its ends in `times`
    steady: float = 0.0  # the schedule's direction (+1, -1) if it does not turn inside the horizon and a level is
    # no faster than it, else 0
    paced: bool = False  # a level is no faster than the schedule now: levels can hold its speed
    turns_ahead: bool = False  # the schedule turns inside the horizon
    speed: float = 0.0  # [deg/s] the schedule's speed now
    usable: np.ndarray | None = None  # per calibrated level: whether the plans may use it (usable_levels)


# on cameras whose turns are not scored by their extreme alone, levels up to the first this many times the sweep's
# speed: on the 12.5 c/deg 0.45 s fast-stopping coast at 8 deg/s the levels calibrated beyond it (to 16 deg/s) took
# the worst extreme from 0.76 to 1.08 deg (bench_ptz.py --matrix --rows 4 --speeds 8 --minutes 0.75, docs/ptz.md)
FAST_LEVEL_RATIO = 1.25
LONG_COAST = 0.8  # [s] a coast at least this long, in a gradual shape, makes turn scoring "both"
GRADUAL_EXPONENTS = (0.5, 1.5)  # coast_exponent k of a gradual coast: about linear, neither a halt nor a brake


def turn_scoring_for(calibration: Calibration) -> tuple[str, float]:
    """(turn scoring, turn weight) for the camera calibration describes. A long coast that slows gradually (about
    linearly) lands its extreme far from where a turn weighted at the planned instant puts it: there the planned
    instant gets a quarter of the weight and the predicted extreme is scored too ("both"). A long coast that stops
    quickly (a brake that creeps, or an exponent above the gradual range) is nearly still for most of its duration,
    so the axis cannot be at the extreme at the planned instant and on the sweep around it too: only the predicted
    extreme is scored ("extreme"). Every other camera "instant" at 20 (bench_ptz.py --matrix, docs/ptz.md)."""
    coast = max(calibration.coast_time(i) for i in range(len(calibration.levels)))
    gradual = calibration.coast_decay == 0.0 and GRADUAL_EXPONENTS[0] <= calibration.coast_exponent <= \
        GRADUAL_EXPONENTS[1]
    quick = calibration.coast_decay > 0.0 or calibration.coast_exponent > GRADUAL_EXPONENTS[1]
    if coast >= LONG_COAST and gradual:
        return "both", 5.0
    return ("extreme", 20.0) if coast >= LONG_COAST and quick else ("instant", 20.0)


class PanTracker:
    def __init__(self, calibration: Calibration, horizon: float = 3.0, samples: int = 24,
                 switch_step: float = 0.1, switch_penalty: float = 0.02, turn_weight: float | None = None,
                 turn_scoring: str = "auto", extreme_weight: float = 10.0, extreme_tolerance: float = 0.8,
                 level_dwell: float = 0.15, stop_penalty: float = 0.1, turn_plans: bool = True,
                 stops_for_turns_only: bool = True, error_cap: float = 1.5, error_cap_weight: float = 20.0) -> None:
        self.cal = calibration
        if turn_scoring == "auto":  # from the calibration, and its weight unless one is given
            turn_scoring, auto_weight = turn_scoring_for(calibration)
            turn_weight = auto_weight if turn_weight is None else turn_weight
        turn_weight = 20.0 if turn_weight is None else turn_weight
        self.horizon = horizon  # [s] predicted ahead of the latency
        self.samples = samples
        self.switch_penalty = switch_penalty  # [deg^2] discourages chattering between equal candidates
        # How a turning point of the schedule inside the horizon is scored. "instant": the position at the planned
        # instant, `turn_weight` times one even sample. "extreme" (on the 9 counts/deg 0.9 s exponential-coast
        # camera it raised the max error, docs/ptz.md): the predicted extreme, and a plan that turns is not charged
        # once it has caught up with the sweep (it has no third command to resume its speed). "both": the planned
        # instant as "instant" and the predicted extreme as "extreme", without the catching up. "auto":
        # turn_scoring_for(calibration)
        if turn_scoring not in ("instant", "extreme", "both"):
            raise ValueError(f"turn_scoring: 'instant', 'extreme' or 'both', not {turn_scoring!r}")
        self.turn_scoring = turn_scoring
        self.turn_weight = turn_weight
        # [1/deg^2 x deg^2] a sweep must reach its planned extremes: each turning point of the schedule inside the
        # horizon scores the plan's predicted extreme near it against the planned one, beyond `extreme_tolerance`
        # [deg] (0.8: on bench_ptz's matrix 0.9 let an extreme miss by 1 deg, 0.7 left the 9 c/deg RMS floor
        # missed, docs/ptz.md). Not the position at the planned instant: after a coast the axis cannot be at the
        # extreme at that instant and on the sweep around it too, and holding it there costs more error than the turn
        # saves
        self.extreme_weight = extreme_weight
        self.extreme_tolerance = extreme_tolerance
        # [s] least time between two speed changes in one direction: between two levels that bracket the
        # sweep's speed the best command alternates; this keeps it to a few requests a second
        self.level_dwell = level_dwell
        # [deg^2] a Stop while panning must buy more than this: between two levels that bracket the sweep's
        # speed, Stop-then-the-same-direction during the coast looks as good as a level change, and hunts
        self.stop_penalty = stop_penalty
        # no Stop or reversal while the axis pans the way the schedule does and the schedule does not turn
        # inside the horizon, and no Stop taken back during its coast (off: the per-candidate reference of
        # test_tracking_batched)
        self.stops_for_turns_only = stops_for_turns_only
        # three-command turn plans (_turn_plan_cost, a burst at the fastest level before the Stop). On
        # bench_ptz's matrix at 8 deg/s they bring the long linear coasts' extremes in (8 c/deg 0.95 -> 0.39 deg, 9
        # c/deg 0.86 -> 0.76); on the long fast-stopping coasts, calibrated to twice the sweep's speed (ptz_calibrate's
        # default), they are what meets the floors: the coast from a level far above the sweep's covers the turn (25
        # c/deg 0.54 / 2.22 deg RMS / max without, 0.37 / 1.77 with), docs/ptz.md
        self.turn_plans = turn_plans
        # [deg] an error beyond this costs `error_cap_weight` times its excess squared more (0: off). The mean squared
        # error alone trades a peak at a turn for a little less error around it: on the 25 c/deg 1.0 s fast-stopping
        # coast at 8 deg/s, a burst at 13.2 deg/s and the axis still 2.3 deg behind the return leg at the coast's end
        # (the max floor is 2 deg); with the cap 0.34 / 1.57 deg RMS / max (bench_ptz.py --matrix, docs/ptz.md)
        self.error_cap, self.error_cap_weight = error_cap, error_cap_weight
        self.motion = Motion()
        self.stop_at: float | None = None  # [s] choose(next_tick=...): when to send the turn's Stop, or None
        self._work = (np.empty(0), np.empty(0))  # _buffers' two flat work arrays, grown as needed
        self.candidates = [STOP] + [(d, i) for i in range(len(calibration.levels)) for d in (-1, 1)]
        self._velocities = np.array([self._velocity(c) for c in self.candidates])
        self._delays = np.arange(switch_step, horizon, switch_step)  # [s] when B may be sent, after now
        self._coast_shapes = [self._coast_shape(i) for i in range(len(calibration.levels))]
        # [s] a turn of the axis lies this near the schedule's: the longest coast and a latency either way
        self._turn_window = max(calibration.coast_time(i) for i in range(len(calibration.levels))) + \
            calibration.latency + 0.5

    def reset(self) -> None:
        """Forget the assumed motion (after a reconnect the camera may be doing anything)."""
        self.motion = Motion()

    def _velocity(self, command: tuple[int, int]) -> float:
        d, i = command
        return 0.0 if d == 0 else d * self.cal.speeds[i]

    def _reverses(self, v_from: float, v_to: float) -> bool:
        return v_from != 0.0 and (v_to == 0.0 or np.sign(v_to) != np.sign(v_from))

    def _coast_pieces(self, start: float, level_index: int, sign: float) -> list[tuple[float, float]]:
        """A coast beginning at `start` from level `level_index` in direction `sign`, as (start [s], speed
        [deg/s]) pieces: the calibrated distance over the calibrated duration, in the calibrated shape."""
        offsets, speeds = self._coast_shapes[level_index]
        return [(start + float(a), sign * float(v)) for a, v in zip(offsets, speeds, strict=True)]

    def _coast_shape(self, level_index: int) -> tuple[np.ndarray, np.ndarray]:
        """(start offsets [s], unsigned speeds [deg/s]) of the pieces of a coast from this level."""
        duration = self.cal.coast_time(level_index)
        if duration <= 0.0:
            return np.zeros(0), np.zeros(0)
        s = np.linspace(0.0, 1.0, COAST_PIECES + 1)
        travelled = self.cal.overshoot[level_index] * self.cal.coast_fraction(s)
        return duration * s[:-1], np.diff(travelled) / (duration / COAST_PIECES)

    def predict_held(self, now: float, position: float, command: tuple[int, int]) -> Prediction:
        """The axis if `command` is sent at `now` from `position` and held."""
        m = self.motion
        current = (m.direction, m.level_index)  # the last command sent: in force once any coast ends
        v_current = self._velocity(current)
        v_cmd = self._velocity(command)
        t_eff = now + self.cal.latency
        coast_end = -np.inf
        if now < m.coast_until:
            pieces = self._coast_pieces(m.coast_start, m.coast_level, m.coast_sign)
            ahead = [(max(t, now), v) for k, (t, v) in enumerate(pieces) if k + 1 == len(pieces) or
                     pieces[k + 1][0] > now]
            segments: list[tuple[float, float]] = ahead or [(now, 0.0)]
            if segments[0][0] > now:  # the Stop is still in flight: the axis runs on until it acts
                segments.insert(0, (now, self.velocity_at(now)))
            coast_end = m.coast_until
            segments.append((m.coast_until, v_current))
        elif now < m.since + self.cal.latency:  # the last command is still in flight
            segments = [(now, self.velocity_at(now)), (m.since + self.cal.latency, v_current)]
        else:
            segments = [(now, v_current)]
        if t_eff < m.coast_until:  # acts while the coast goes on: it replaces what follows the coast
            segments[-1] = (m.coast_until, v_cmd)
        elif command != current:
            if self._reverses(v_current, v_cmd):
                coast_end = t_eff + self.cal.coast_time(m.level_index)
                segments += self._coast_pieces(t_eff, m.level_index, float(np.sign(v_current)))
                segments.append((coast_end, v_cmd))
            else:
                segments.append((t_eff, v_cmd))
        starts = np.array([s for s, _ in segments])
        velocities = np.array([v for _, v in segments])
        positions = position + np.concatenate(([0.0], np.cumsum(velocities[:-1] * np.diff(starts))))
        coast = self.cal.coast_time(command[1]) if command[0] else 0.0
        distance = self.cal.overshoot[command[1]] if command[0] else 0.0
        return Prediction(starts, velocities, positions, coast_end, v_cmd, coast, distance)

    def _plan_costs(self, now: float, held: HeldPlans, held_path: np.ndarray, samples: Samples,
                    v_b: np.ndarray | None = None, delays: np.ndarray | None = None) -> np.ndarray:
        """Cost [deg^2] of every plan 'command A (a row of `held`, whose held path at the sample times is that row
        of `held_path`), then candidate B after each delay' (A x delays x B): weighted mean squared error and
        missed extremes; B is every candidate, or the velocities `v_b`. A plan leaves A's path where B acts, or
        where A's own coast ends if B acts during it; from there on it is one of two paths per A and delay (B coasts
        first, because it stops or reverses A, or it does not) plus B's velocity times the time since B is in force,
        so only that sum is formed per B. `delays` [s]: when B is sent, after now (`_delays` by default), the same
        for every row of `held`, or (rows x 1) one per row (the plans choose keeps after pruning: A x delays is then
        rows x 1)."""
        t = samples.times[None, None, :]
        delays = self._delays if delays is None else delays
        # when B acts [s] (1 x delays, or rows x 1)
        effect = now + delays + self.cal.latency if delays.ndim == 2 else (now + delays + self.cal.latency)[None, :]
        v_a = held.velocity[:, None]
        velocities = self._velocities if v_b is None else v_b
        reverses = (v_a != 0.0) & ((velocities == 0.0) | (np.sign(velocities) != np.sign(v_a)))
        follows = effect < held.coast_end[:, None]  # B acts during A's own coast: it follows that coast (A x delays)
        coasts = reverses[:, None, :] & ~follows[..., None]  # B stops or reverses A: A's coast first, then B
        leaves = np.where(follows, held.coast_end[:, None], effect)  # where the path leaves A's held path
        p0 = held.at(leaves)
        coasting_from = effect + held.coast[:, None]  # where B is in force after A's coast (A x delays)
        start_b = np.where(coasts, coasting_from[..., None], leaves[..., None])
        fraction = self.cal.coast_fraction((t - effect[..., None]) / np.maximum(held.coast, 1e-9)[:, None, None])
        coasted = p0[..., None] + np.where(~follows[..., None], (np.sign(held.velocity) * held.coast_distance)[
            :, None, None] * fraction, 0.0)  # (A x delays x times) the path of a B that coasts, less B's own motion
        # B first, so that each array operation runs over whole (A x delays x times) blocks, and in place: a fresh
        # array of this size costs more in page faults than the arithmetic
        v_b = velocities[:, None, None, None]
        path, scratch = self._buffers((len(v_b), *leaves.shape, t.shape[-1]))
        np.multiply(v_b, np.maximum(t - leaves[..., None], 0.0), out=path)
        path += p0[..., None]
        np.multiply(v_b, np.maximum(t - coasting_from[..., None], 0.0), out=scratch)
        scratch += coasted
        np.copyto(path, scratch, where=np.moveaxis(coasts, 2, 0)[..., None])
        np.copyto(path, held_path[:, None, :], where=t <= leaves[..., None])
        np.maximum(path, 0.0, out=path)
        np.minimum(path, self.cal.pan_range, out=path)
        err = np.subtract(path, samples.goal, out=scratch)
        if self.turn_scoring == "extreme":
            err = caught_up(err, t > np.moveaxis(start_b, 2, 0)[..., None], np.moveaxis(coasts, 2, 0)[..., None],
                            np.sign(v_b))
        cost = np.moveaxis(self._error_cost(err, samples.weights), 0, 2)
        path = np.moveaxis(path, 0, 2)
        if len(samples.turn_signs):
            # where B's coast ends the path turns (or halts); before `leaves` it is A's, whose corners are its own
            peaks = p0[..., None] + np.where(coasts, (np.sign(held.velocity) * held.coast_distance)[:, None, None],
                                             0.0)
            cost += self._missed_extremes(held, path, leaves, start_b, p0, peaks, samples)
        return cost

    def _pruned_plan_costs(self, now: float, held: HeldPlans, held_path: np.ndarray, samples: Samples,
                           open_: np.ndarray, price: np.ndarray, bound: float, v_b: np.ndarray | None = None,
                           first: tuple[int, ...] = (), b_open: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """(each row A's least plan cost 'A, then B after a delay' (`_plan_costs`), inf where none can win; the bound
        after them), scoring only the (A, delay) pairs that can still win. `bound` is a final cost some candidate
        already has; `price` (per row) what choose adds to the row's cost (inf: barred), `open_` the rows it may take,
        `b_open` the second commands it may take (all if None).
        Until B acts (or A's own coast ends) a plan's path is A's held path, and its error there is A's (caught_up
        forgives only after B's coast): that share of the error cost is a lower bound on the plan's cost. A pair whose
        priced lower bound exceeds `bound` cannot bring a final cost to or below it, so every final cost at or below
        the bound, and with it the choice, is the one scoring every plan gives. The rows in `first` (the likeliest
        winners) are scored first, whole, to lower the bound for the rest."""
        raw = np.clip(held_path, 0.0, self.cal.pan_range) - samples.goal
        effect = now + self._delays + self.cal.latency
        leaves = np.maximum(effect[None, :], held.coast_end[:, None])  # as _plan_costs: B acts, or A's coast ends
        terms = raw * raw
        if self.error_cap:
            excess = np.maximum(np.abs(raw) - self.error_cap, 0.0)
            terms += self.error_cap_weight * excess * excess
        lower = np.einsum("adt,t,at->ad", samples.times[None, None, :] <= leaves[..., None], samples.weights, terms)
        least = np.full(len(held.starts), np.inf)
        likeliest = np.isin(np.arange(len(least)), first) & open_
        for stage in (likeliest, open_ & ~likeliest):
            rows, cols = np.nonzero(stage[:, None] & (lower + price[:, None] <= bound + PRUNE_MARGIN))
            if len(rows):
                pairs = HeldPlans(*(getattr(held, name)[rows] for name in HeldPlans.__dataclass_fields__))
                costs = self._plan_costs(now, pairs, held_path[rows], samples, v_b, self._delays[cols][:, None])
                if b_open is not None:
                    costs = np.where(b_open, costs, np.inf)
                np.minimum.at(least, rows, costs[:, 0, :].min(axis=-1))
                bound = min(bound, float((least + price).min()))
        return least, bound

    def _timed_stop(self, now: float, held: HeldPlans, held_path: np.ndarray, samples: Samples, next_tick: float,
                    best_cost: float) -> float | None:
        """The instant before the next tick to send the turn's Stop (then the reversal), or None. A tick places
        the Stop, and so the extreme of a long coast, in steps of the speed times the tick (0.4 deg at 8 deg/s and
        20 Hz): the plans "hold, Stop or reverse after d" are scored at d on a grid over two ticks, and the best
        is taken only if it lies before the next tick and, with the Stop's penalty, beats the command the tick
        itself would send (`best_cost`: holding, or the Stop now); one after it is left to the next tick, which
        sees it again."""
        k = self.candidates.index((self.motion.direction, self.motion.level_index))
        row = HeldPlans(*(getattr(held, name)[k:k + 1] for name in HeldPlans.__dataclass_fields__))
        delays = next_tick * np.arange(1, 2 * TIMED_STOP_STEPS) / TIMED_STOP_STEPS
        delays = delays[delays < self.horizon]
        reversals = np.array([0.0] + [-self.motion.direction * v for v in np.asarray(self.cal.speeds)[samples.usable]])
        costs = self._plan_costs(now, row, held_path[k:k + 1], samples, reversals, delays)[0].min(axis=-1)
        j = int(np.argmin(costs))
        return now + float(delays[j]) if delays[j] < next_tick and costs[j] + self.stop_penalty < best_cost else None

    def _turn_plans_costs(self, now: float, position: float, samples: Samples, price: np.ndarray,
                          bound: float) -> dict[int, float]:
        """{candidate index: least cost of its turn plans} for the current command and the two levels either side
        of the schedule's speed (the level a sweep is held at alternates between them: holding the faster one until
        the burst runs ahead of the sweep for a second or more, 0.7 deg at 8 deg/s, before the burst's own lead).
        Empty when no turn lies ahead or the axis is not panning towards it. `price` and `bound` as in
        `_pruned_plan_costs` (per candidate; a final cost some candidate has): plans that cannot win are not scored
        (inf)."""
        m, fastest = self.motion, int(np.flatnonzero(samples.usable)[-1])
        if not len(samples.turn_signs) or m.direction != samples.turn_signs[0] or now < m.coast_until:
            return {}
        speeds = np.asarray(self.cal.speeds)
        levels = {m.level_index}
        if (speeds <= samples.speed).any():
            levels.add(int(np.flatnonzero(speeds <= samples.speed)[-1]))
        if (speeds >= samples.speed).any():
            levels.add(int(np.flatnonzero(speeds >= samples.speed)[0]))
        costs = {}
        for i in sorted(levels - {fastest}):
            k = self.candidates.index((m.direction, i))
            costs[k], bound = self._turn_plan_cost(now, position, samples, (m.direction, i), float(price[k]), bound)
        return costs

    def _turn_plan_cost(self, now: float, position: float, samples: Samples, first: tuple[int, int], price: float,
                        bound: float) -> tuple[float, float]:
        """Least cost of the turn plans 'the command `first` now (in the current direction), the fastest level
        after a delay, then a Stop and the reversal after another' (a third command, which the two-command plans
        lack): a coast that stops quickly reaches the extreme only from a burst just before the Stop (its distance
        grows with the speed it starts from), and the two-command plans run ahead for the last second or more of the
        sweep instead. Every burst delay (`_delays`) is one row of one batched choice (bursts at every faster level gave
        the same figures on the matrix's two fast coasts at 8 deg/s, docs/ptz.md). With the bound after them
        (`_pruned_plan_costs`, `price` what choose adds to `first`'s cost)."""
        m, fastest = self.motion, int(np.flatnonzero(samples.usable)[-1])
        held = self.predict_held(now, position, first)
        v_burst = self._velocity((m.direction, fastest))
        plans = []
        for delay in self._delays:
            at = now + delay + self.cal.latency
            if at <= held.starts[-1]:
                continue
            starts, velocities = np.append(held.starts, at), np.append(held.velocities, v_burst)
            positions = np.append(held.positions, held.positions[-1] + held.velocities[-1] * (at - held.starts[-1]))
            plans.append(Prediction(starts, velocities, positions, held.coast_end, v_burst,
                                    self.cal.coast_time(fastest), self.cal.overshoot[fastest]))
        if not plans:
            return np.inf, bound
        bursts = HeldPlans.of(plans)
        path = bursts.at(np.broadcast_to(samples.times, (len(plans), len(samples.times))))
        reversals = np.array([0.0] + [-m.direction * v for v in np.asarray(self.cal.speeds)[samples.usable]])
        least, bound = self._pruned_plan_costs(now, bursts, path, samples, np.ones(len(plans), bool),
                                               np.full(len(plans), price), bound, reversals)
        return float(least.min()), bound

    def _error_cost(self, err: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Weighted sum over the last axis of the squared error, and of the squared excess beyond `error_cap` times
        its weight (`err` is overwritten)."""
        if not self.error_cap:
            return np.multiply(err, err, out=err) @ weights
        np.abs(err, out=err)
        excess = np.maximum(err - self.error_cap, 0.0)
        np.multiply(excess, excess, out=excess)
        return np.multiply(err, err, out=err) @ weights + self.error_cap_weight * (excess @ weights)

    def _buffers(self, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Two work arrays of this shape, views of two flat arrays kept between ticks (the shape changes from tick
        to tick with the turns inside the horizon and the plans left after pruning, so they grow to the largest)."""
        size = int(np.prod(shape))
        if self._work[0].size < size:
            self._work = (np.empty(size), np.empty(size))
        return self._work[0][:size].reshape(shape), self._work[1][:size].reshape(shape)

    def _missed_extremes(self, held: HeldPlans, path: np.ndarray, leaves: np.ndarray, start_b: np.ndarray,
                         p0: np.ndarray, peaks: np.ndarray, samples: Samples) -> np.ndarray:
        """Extreme penalty of each plan (A x delays x B; `leaves` and `p0` A x delays). A plan's path is monotone
        between its corners: A's segment starts before it leaves A, where it leaves, where B's coast ends, and the
        window's two ends; its extreme over a turn's window is the furthest of these."""
        total = np.zeros(start_b.shape)
        starts = held.starts[:, None, :]
        for j, sign in enumerate(samples.turn_signs):
            w0, w1 = samples.window_times[j]
            i0, i1 = samples.window_samples[j]
            inside = (starts > w0) & (starts < w1) & (starts < leaves[..., None])
            a_corners = np.where(inside, sign * held.positions[:, None, :], -np.inf).max(axis=-1)
            furthest = np.maximum(np.maximum(sign * path[..., i0], sign * path[..., i1]), a_corners[..., None])
            at_leaving = np.where((leaves >= w0) & (leaves <= w1), sign * p0, -np.inf)
            furthest = np.maximum(furthest, at_leaving[..., None])
            furthest = np.maximum(furthest, np.where((start_b >= w0) & (start_b <= w1), sign * peaks, -np.inf))
            total += self._extreme_penalty(sign * furthest, samples.planned[j])
        return total

    def _held_missed_extremes(self, held: HeldPlans, held_path: np.ndarray, samples: Samples) -> np.ndarray:
        """Extreme penalty of each command held (A,)."""
        total = np.zeros(len(held.starts))
        for j, sign in enumerate(samples.turn_signs):
            w0, w1 = samples.window_times[j]
            i0, i1 = samples.window_samples[j]
            inside = (held.starts > w0) & (held.starts < w1)
            corners = np.where(inside, sign * held.positions, -np.inf).max(axis=-1)
            furthest = np.maximum(np.maximum(sign * held_path[:, i0], sign * held_path[:, i1]), corners)
            total += self._extreme_penalty(sign * furthest, samples.planned[j])
        return total

    def _extreme_penalty(self, extreme: np.ndarray, planned: float) -> np.ndarray:
        missed = np.abs(np.clip(extreme, 0.0, self.cal.pan_range) - planned) - self.extreme_tolerance
        return self.extreme_weight * np.square(np.maximum(missed, 0.0))

    def usable_levels(self, sweep_speed: float) -> np.ndarray:
        """Per calibrated level, whether the plans may use it at this sweep speed [deg/s]: all of them where turns are
        scored by their extreme alone (a coast that stops quickly covers a turn only from a level well above the
        sweep's), else those up to the first at least FAST_LEVEL_RATIO times the sweep's speed."""
        speeds = np.asarray(self.cal.speeds)
        fast = speeds >= FAST_LEVEL_RATIO * sweep_speed
        if self.turn_scoring == "extreme" or not fast.any():
            return np.ones(len(speeds), bool)
        return speeds <= speeds[fast].min()

    def _samples(self, now: float, target: Callable[[np.ndarray], np.ndarray], every_level: bool = False) -> Samples:
        """Instants the plans are scored at, evenly spread over the horizon, and the schedule's turning points
        inside it: at the planned instant ("instant"), or as the extremes of windows (`_turn_window` either way)
        that end inside it ("extreme"). A sweep must reach its planned extremes, which a plain mean over the
        horizon would trade for a little less lag elsewhere. `every_level`: the plans may use every calibrated
        level (see choose)."""
        start = now + self.cal.latency
        even = start + np.linspace(0.0, self.horizon, self.samples)
        fine = start + np.arange(0.0, self.horizon, TURN_RESOLUTION)
        slope = np.sign(np.diff(target(fine)))
        at_turn = (slope[1:] != slope[:-1]) & (slope[1:] != 0) & (slope[:-1] != 0)
        turns, signs = fine[1:-1][at_turn], slope[:-1][at_turn]
        # a camera whose slowest level is faster than the sweep pans and stops in turn (ONVIF's one speed): steady 0
        rate = abs(float(target(fine[1]) - target(fine[0]))) / TURN_RESOLUTION
        usable = np.ones(len(self.cal.speeds), bool) if every_level else self.usable_levels(rate)
        paced = rate >= min(self.cal.speeds)
        steady = float(slope[0]) if paced and not len(turns) else 0.0
        if self.turn_scoring == "instant":
            times = np.concatenate((even, turns))
            weights = np.concatenate((np.ones(len(even)), np.full(len(turns), self.turn_weight)))
            return Samples(times, weights / weights.sum(), target(times), np.zeros(0), np.zeros(0),
                           np.zeros((0, 2)), np.zeros((0, 2), int), steady, paced, bool(at_turn.any()), rate, usable)
        at = turns if self.turn_scoring == "both" else np.zeros(0)  # "both": the planned instants too
        keep = turns + self._turn_window <= start + self.horizon
        turns, signs = turns[keep], signs[keep]
        # a turn inside the horizon whose window does not fit in it yet is not scored: until it is, no Stop either
        # (else a plan that turns early is charged only until it crosses the sweep's incoming leg, which caught_up
        # forgives, and the axis Stops seconds early and takes it back: 2 Stops at one turn at 2 deg/s, docs/ptz.md)
        steady = float(slope[0]) if paced and not len(turns) else 0.0
        windows = np.stack((np.maximum(turns - self._turn_window, now), turns + self._turn_window), axis=1) \
            if len(turns) else np.zeros((0, 2))
        even = np.concatenate((even, at))
        scored = np.concatenate((np.ones(len(even) - len(at)), np.full(len(at), self.turn_weight)))
        times = np.concatenate((even, windows.ravel()))
        weights = np.concatenate((scored / scored.sum(), np.zeros(windows.size)))
        first = len(even) + 2 * np.arange(len(turns))
        return Samples(times, weights, target(times), signs, target(turns) if len(turns) else np.zeros(0),
                       windows, np.stack((first, first + 1), axis=1) if len(turns) else np.zeros((0, 2), int),
                       steady, paced, bool(at_turn.any()), rate, usable)

    def choose(self, now: float, position: float, target: Callable[[np.ndarray], np.ndarray],
               next_tick: float | None = None, cue: bool = False) -> tuple[int, int]:
        """Best command (direction, level index) for the next tick; target(t) gives schedule degrees. With
        `next_tick` [s] (the time to the next tick), `stop_at` is the instant before it at which the turn's Stop
        is best sent while the command now is held, or None (see _timed_stop). `cue`: the target is a cue's drone,
        not a sweep, so the sweep's two rules are off (docs/tracker.md, Cue-to-track): every calibrated level may be
        used whatever the target's speed (usable_levels keeps a sweep's turns off the fast levels; on a drone's slow
        bearing that left the axis one level, 1.5 deg/s on the RLC-823A, to close an offset of several degrees), and
        a Stop is not barred while the axis pans the target's way (ahead of a drone no faster than the slowest
        level, a Stop is the only way to let it catch up)."""
        self.stop_at = None
        samples = self._samples(now, target, cue)
        current = (self.motion.direction, self.motion.level_index)
        v_current = self._velocity(current)
        held = HeldPlans.of([self.predict_held(now, position, cand) for cand in self.candidates])
        held_path = held.at(np.broadcast_to(samples.times, (len(self.candidates), len(samples.times))))
        err = np.clip(held_path, 0.0, self.cal.pan_range) - samples.goal
        if self.turn_scoring == "extreme":
            err = caught_up(err, samples.times > held.coast_end[:, None], np.isfinite(held.coast_end)[:, None],
                            np.sign(held.velocity)[:, None])
        base = self._error_cost(np.array(err), samples.weights)
        if len(samples.turn_signs):
            base = base + self._held_missed_extremes(held, held_path, samples)
        usable = np.array([cand == STOP or bool(samples.usable[cand[1]]) for cand in self.candidates])
        base = np.where(usable, base, np.inf)
        changes = np.array([cand != current for cand in self.candidates])
        # a Stop's coast is the least known motion: only for a turn. A reversal is sent as a Stop too (below), so it
        # pays alike: else "reverse, then the same direction again during the coast" is a Stop that slows the axis
        # down for free, and between two levels that bracket the sweep's speed it hunts
        stops = np.array([self._reverses(v_current, v) for v in self._velocities])
        no_stops = self.stops_for_turns_only and not cue and v_current != 0.0 and np.sign(v_current) == samples.steady
        barred = np.zeros(len(self.candidates), bool)
        if no_stops:
            # panning the schedule's way with no turn ahead: a Stop would only slow the axis for the coast and
            # let it go on (a short coast makes that cheap: 3 Stops a turn on a 0.1 s coast); levels do that
            barred |= stops
        m = self.motion
        if self.stops_for_turns_only and samples.paced and current == STOP and now < m.coast_until:
            # a Stop is not taken back while it coasts (the same way again is that Stop as a slow-down, hunting)
            barred |= [cand[0] == m.coast_sign for cand in self.candidates]
        if now - self.motion.since < self.level_dwell:  # no level change in one direction within the dwell
            barred |= [cand[0] == current[0] != 0 and cand != current for cand in self.candidates]

        def priced(c: np.ndarray) -> np.ndarray:
            c = c + np.where(changes, self.switch_penalty, 0.0)
            return np.where(barred, np.inf, c + np.where(stops, self.stop_penalty, 0.0))

        price = priced(np.zeros(len(self.candidates)))
        likeliest = (self.candidates.index(current) if current in self.candidates else 0, int(np.argmin(priced(base))))
        plans, bound = self._pruned_plan_costs(now, held, held_path, samples, usable & ~barred, price,
                                               float(priced(base).min()), first=likeliest, b_open=usable)
        base = np.minimum(base, plans)
        if self.turn_plans:
            for k, turn_cost in self._turn_plans_costs(now, position, samples, price, bound).items():
                base[k] = min(base[k], turn_cost)
        cost = priced(base)
        best = self.candidates[int(np.argmin(cost))] if np.isfinite(cost).any() else current
        turning = best == current or self._reverses(v_current, self._velocity(best))  # holds, or stops now
        if next_tick is not None and turning and v_current != 0.0 and samples.turns_ahead and not no_stops and \
                now >= self.motion.coast_until:
            self.stop_at = self._timed_stop(now, held, held_path, samples, next_tick,
                                            float(cost[self.candidates.index(best)]))
            best = current if self.stop_at is not None else best
        if now + self.cal.latency >= self.motion.coast_until and best != STOP and \
                self._reverses(v_current, self._velocity(best)):
            return STOP  # the new direction follows while the Stop's coast lasts (see the module docstring)
        return best

    def sent(self, now: float, command: tuple[int, int]) -> None:
        """Record that `command` was sent at `now` (updates the motion model, coasts included)."""
        m = self.motion
        current = (m.direction, m.level_index)
        if command == current:
            return
        t_eff = now + self.cal.latency
        if t_eff < m.coast_until:  # arrives during a coast: the axis takes it up when the coast ends
            m.after_coast = command
        elif self._reverses(self._velocity(current), self._velocity(command)):
            m.coast_start, m.coast_level = t_eff, m.level_index
            m.coast_sign = float(np.sign(self._velocity(current)))
            m.coast_until = t_eff + self.cal.coast_time(m.level_index)
            m.after_coast = command
        m.acting = (m.acting + [(t_eff, self._velocity(command))])[-8:]
        m.direction, m.level_index, m.since = command[0], command[1], now

    def travel(self, t0: float, t1: float, steps: int = 10) -> float:
        """How far [deg] the model has the axis move from `t0` to `t1` (midpoint rule over `steps`)."""
        if t1 <= t0:
            return 0.0
        dt = (t1 - t0) / steps
        return sum(self.velocity_at(t0 + (k + 0.5) * dt) for k in range(steps)) * dt

    def velocity_at(self, t: float) -> float:
        """The axis' velocity [deg/s] at `t` (not before the last command was sent) as the model has it."""
        m = self.motion
        if m.coast_start <= t < m.coast_until:
            duration = self.cal.coast_time(m.coast_level)
            s = (t - m.coast_start) / duration
            return m.coast_sign * self.cal.overshoot[m.coast_level] * float(self.cal.coast_speed(s)) / duration
        acted = [v for at, v in m.acting if at <= t]
        return acted[-1] if acted else 0.0
