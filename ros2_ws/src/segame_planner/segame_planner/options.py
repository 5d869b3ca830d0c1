"""Solver options (Alg. 1's K_max, R_max, delta and what the paper leaves open) and their validation.

The dataclass is the schema: each field's type carries its bounds, and `parse_options` validates a
mapping (a YAML file, `--option` pairs, ROS parameters, a service request) against it with pydantic,
strictly (no "3" for 3, no "no" for false) and refusing unknown keys with a did-you-mean.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, with_config
from segame_common.validation import validate

from .site import SiteError

Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False, strict=True)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False, strict=True)]
Flag = Annotated[bool, Field(strict=True)]


OCCLUDED_ROUND_BUDGET = 6  # SolverOptions.round_budget with occlusion on (docs/model.md)


def Count(low: int, high: int):  # noqa: N802 - reads as a type in the field list
    return Annotated[int, Field(ge=low, le=high, strict=True)]


@with_config(ConfigDict(extra="forbid"))
@dataclass(frozen=True)
class SolverOptions:
    initializer: Literal["grid", "stp_rrt", "straight"] = "grid"  # attacker start: grid, stp_rrt (paper), straight
    tolerance: Positive = 2e-4  # delta on both first-order residuals (2-norms) relative to J [1/m]
    max_rounds: Count(1, 100_000) = 40  # K_max per (re)initialisation
    max_reinitializations: Count(0, 1000) = 8  # R_max: restarts after a start fails (docs/model.md)
    ipopt_tolerance: Positive = 1e-9
    ipopt_max_iterations: Count(1, 100_000) = 500
    # IPOPT's first barrier parameter mu_init in the attacker NLP: its starts are feasible paths near the
    # answer (the lattice path, the last round's), which IPOPT's own 0.1 pushes off the speed limits first
    attacker_barrier_start: Annotated[float, Field(gt=0.0, le=1e3, allow_inf_nan=False, strict=True)] = 1e-5
    scan_points: Count(16, 100_000) = 1000  # per building perimeter, defender scan
    grid_cell: NonNegative = 0.0  # global attacker's lattice [m]; 0 = from the site (grid_search.default_cell)
    cycle_tolerance: Positive = 1e-3  # placements closer than this are the same [m]
    stall_rounds: Count(2, 1000) = 4  # no new best residual for this many rounds = oscillation (limit cycle)
    proximal_start: NonNegative = 1e-5  # first proximal damping weight on oscillation [1/m^2]
    proximal_max: NonNegative = 1e-3  # beyond this an oscillating start counts as a limit cycle [1/m^2]
    seed: Count(0, 2**63 - 1) = 0
    occlusion: Flag | None = None  # None = as the site says
    exploitability: Flag = True  # also solve the global attacker best response at the end
    rrt_iterations: Count(1, 1_000_000) = 1500
    descent_rounds: Count(0, 100_000) = 60  # > 0: after every start failed, one descent start of this many rounds
    robust_rounds: Count(0, 1000) = 0  # > 0: double-oracle robust placement after the LNE (robust.py)
    # no stationary pair: double-oracle rounds from the returned placement, whose placement is returned instead
    # when its security level is higher (robust.py); robust_rounds > 0 takes precedence
    unconverged_robust_rounds: Count(0, 1000) = 6
    # wall-clock seconds for the whole solve (0 = none): past it no new round or start begins, and the pair found
    # so far is returned as without a stationary pair (the robust rounds stop at it too)
    # rounds of the alternation over all its starts, the descent start's included (0 = none); past it no new round
    # or start begins and the pair found so far is returned as without a stationary pair, with the robust placement
    # (unconverged_robust_rounds). None = OCCLUDED_ROUND_BUDGET when buildings block sight, none without: there the
    # best mounts jump between the faces of their buildings from round to round and few sites settle (docs/model.md)
    round_budget: Count(0, 10_000_000) | None = None
    deadline: Annotated[float, Field(ge=0.0, le=1e7, allow_inf_nan=False, strict=True)] = 0.0


def parse_options(data: Any, base: SolverOptions | None = None) -> SolverOptions:
    """Options from a mapping over `base`; raises SiteError naming `options.<key>`."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SiteError("options", f"must be a mapping of option: value, got {type(data).__name__}")
    merged = {**asdict(base or SolverOptions()), **data}
    return validate(SolverOptions, merged, prefix="options", error=SiteError)
