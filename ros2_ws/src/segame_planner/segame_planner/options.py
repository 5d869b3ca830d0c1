"""Solver options (Alg. 1's K_max, R_max, delta and what the paper leaves open) and their validation."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from .site import SiteError

INITIALIZERS = ("grid", "stp_rrt", "straight")


@dataclass(frozen=True)
class SolverOptions:
    initializer: str = "grid"  # attacker start each round: grid (default), stp_rrt (paper), straight
    tolerance: float = 1e-4  # delta on both first-order residuals (2-norms) relative to J [1/m]
    max_rounds: int = 40  # K_max per (re)initialisation
    max_reinitializations: int = 8  # R_max: restarts after a start fails (docs/model.md: what each restart settles)
    ipopt_tolerance: float = 1e-9
    ipopt_max_iterations: int = 500
    scan_points: int = 1000  # per building perimeter, defender scan
    grid_cell: float = 0.0  # [m]; 0 = automatic (half a step's reach)
    cycle_tolerance: float = 1e-3  # placements closer than this are the same [m]
    stall_rounds: int = 4  # no new best residual for this many rounds = oscillation (limit cycle)
    proximal_start: float = 1e-5  # first proximal damping weight on oscillation [1/m^2]
    proximal_max: float = 1e-3  # beyond this an oscillating start counts as a limit cycle [1/m^2]
    seed: int = 0
    occlusion: bool | None = None  # None = as the site says
    exploitability: bool = True  # also solve the global attacker best response at the end
    rrt_iterations: int = 1500
    descent_rounds: int = 60  # > 0: after every start failed, one descent start (phi descent) of this many rounds
    robust_rounds: int = 0  # > 0: double-oracle robust placement after the LNE (robust.py), this many rounds


def parse_options(data: dict[str, Any] | None, base: SolverOptions | None = None) -> SolverOptions:
    """Options from a mapping (YAML / ROS parameters); unknown keys and bad values raise SiteError."""
    base = base or SolverOptions()
    data = dict(data or {})
    known = {f.name: f for f in fields(SolverOptions)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        where = f"options.{key}"
        if key not in known:
            raise SiteError(where, f"is not a solver option; known: {', '.join(sorted(known))}")
        current = getattr(base, key)
        if key == "initializer":
            if value not in INITIALIZERS:
                raise SiteError(where, f"must be one of {', '.join(INITIALIZERS)}, got {value!r}")
        elif key == "occlusion":
            if value is not None and not isinstance(value, bool):
                raise SiteError(where, f"must be true, false or null, got {value!r}")
        elif isinstance(current, bool):
            if not isinstance(value, bool):
                raise SiteError(where, f"must be true or false, got {value!r}")
        elif isinstance(current, int):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise SiteError(where, f"must be a whole number >= 0, got {value!r}")
        elif isinstance(current, float):
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value < 0:
                raise SiteError(where, f"must be a finite number >= 0, got {value!r}")
            value = float(value)
        changes[key] = value
    opts = replace(base, **changes)
    for key in ("tolerance", "ipopt_tolerance", "cycle_tolerance"):
        if getattr(opts, key) <= 0:
            raise SiteError(f"options.{key}", "must be > 0")
    if opts.stall_rounds < 2:
        raise SiteError("options.stall_rounds", "must be >= 2")
    if opts.max_rounds < 1:
        raise SiteError("options.max_rounds", "must be >= 1")
    if opts.scan_points < 16:
        raise SiteError("options.scan_points", "must be >= 16")
    return opts
