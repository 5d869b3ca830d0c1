"""J and its closed-form derivatives (hazard_jets.py) as CasADi functions, for IPOPT's objective.

Each NLP sees J through `HazardTerms.objective(x, p)`, a callback whose Jacobian is another
callback, so CasADi builds IPOPT's gradient from the closed form; `HazardTerms.hessian_blocks`
gives the 2x2 blocks of its Hessian for the NLP's own hess_lag. The variables are laid out as the
NLPs lay them out: all x coordinates, then all y coordinates.
  attacker: x = interior waypoints z_1..z_{N-1}, p = sensor positions x_1..x_M
  defender: x = sensor positions,               p = the whole path z_0..z_N (z_N carries no hazard)
One evaluation serves the objective, the gradient and the Hessian at the same point (IPOPT asks
for them in turn), so the last one is kept.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .hazard_jets import POINTS, HazardJets, hazard_jets
from .kernels import Faces
from .model import headings, sensor_constants
from .site import Site

_DENSE: dict[tuple[int, int], ca.Sparsity] = {}  # one dense sparsity per shape a callback returns


def _column(values: np.ndarray, row: bool = False) -> ca.DM:
    """A dense column (or row) DM of the values (CasADi's fastest way in from numpy: a sparsity and the nonzeros).
    Each conversion costs a tenth of a millisecond or more, many times the sums it carries on a small site, so each
    callback returns one array (hessian_blocks and the gradient split it in the graph) and the sparsity is kept."""
    values = np.ascontiguousarray(values, dtype=float).ravel()
    shape = (1, len(values)) if row else (len(values), 1)
    if shape not in _DENSE:
        _DENSE[shape] = ca.Sparsity.dense(*shape)
    return ca.DM(_DENSE[shape], values)


def _values(arg: ca.DM) -> np.ndarray:
    """The nonzeros of a dense DM as a flat array (faster than np.array(DM), which goes through DM.full())."""
    return np.array(arg.nonzeros(), dtype=float)


class HazardTerms:
    """The evaluations of one NLP (`role` POINTS for the attacker, SENSORS for the defender)."""

    def __init__(self, site: Site, role: str) -> None:
        self.site, self.role = site, role
        self.consts = sensor_constants(site)
        self.faces = Faces.of(site.buildings, site.model)
        m = site.mission
        self.N, self.M = m.steps, len(site.sensors)
        self.cos_h, self.sin_h = headings(self.consts, m.step_times[:-1])
        self._last: tuple[bytes, HazardJets] | None = None
        self.n_x = 2 * (self.N - 1) if role == POINTS else 2 * self.M
        self.n_p = 2 * self.M if role == POINTS else 2 * (self.N + 1)
        self._value = _Callback(f"{role}_hazard", self, "value", [(1, 1)])
        self._blocks = _Callback(f"{role}_hazard_hessian", self, "blocks", [(3 * self.block_count, 1)])

    @property
    def block_count(self) -> int:
        return self.N - 1 if self.role == POINTS else self.M

    def points_and_positions(self, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The path's steps 0..N-1 (N, 2) and the positions (M, 2) from the NLP's x and p."""
        if self.role == POINTS:
            inner = x.reshape(2, self.N - 1).T
            return np.vstack([self.site.mission.start, inner]), p.reshape(2, self.M).T
        return p.reshape(2, self.N + 1).T[:-1], x.reshape(2, self.M).T

    def jets(self, x: np.ndarray, p: np.ndarray) -> HazardJets:
        key = x.tobytes() + p.tobytes()
        if self._last is None or self._last[0] != key:
            points, positions = self.points_and_positions(x, p)
            self._last = (key, hazard_jets(points, self.cos_h, self.sin_h, positions, self.consts, self.site,
                                           self.faces, self.role))
        return self._last[1]

    def evaluate(self, kind: str, x: np.ndarray, p: np.ndarray) -> list:
        jets = self.jets(x, p)
        if kind == "value":
            return [float(np.sum(jets.value))]
        if kind == "blocks":
            rows = jets.rows[1:] if self.role == POINTS else jets.rows  # the attacker's z_0 is fixed
            return [_column(rows.T)]  # all xx, then all xy, then all yy
        # the gradient as one row, in x then in p
        if self.role == POINTS:
            in_x, in_p = jets.grad_points[1:], jets.grad_sensors
        else:
            in_x, in_p = jets.grad_sensors, np.vstack([jets.grad_points, np.zeros((1, 2))])
        return [_column(np.concatenate([in_x.T.ravel(), in_p.T.ravel()]), row=True)]

    def objective(self, x: ca.MX, p: ca.MX) -> ca.MX:
        """J(x, p) as an expression whose gradient CasADi takes from the closed form."""
        return self._value(x, p)

    def hessian_blocks(self, x: ca.MX, p: ca.MX) -> ca.MX:
        """The Hessian of J in x: diagonal blocks [[xx, xy], [xy, yy]] over the coordinate-major layout."""
        n = self.block_count
        uu, uv, vv = ca.vertsplit(self._blocks(x, p), [0, n, 2 * n, 3 * n])
        return ca.blockcat([[ca.diag(uu), ca.diag(uv)], [ca.diag(uv), ca.diag(vv)]])


class _Callback(ca.Callback):
    """One output set of HazardTerms at (x, p); the value's Jacobian is the gradient callback."""

    def __init__(self, name: str, terms: HazardTerms, kind: str, outputs: list[tuple[int, int]]) -> None:
        ca.Callback.__init__(self)
        self.terms, self.kind, self.outputs = terms, kind, outputs
        self._gradient: _Callback | None = None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return len(self.outputs)

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.terms.n_x if i == 0 else self.terms.n_p, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(*self.outputs[i])

    def eval(self, arg: list) -> list:
        return self.terms.evaluate(self.kind, _values(arg[0]), _values(arg[1]))

    def has_jacobian(self) -> bool:
        return self.kind == "value"

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        t = self.terms
        self._gradient = _Callback(f"{name}_closed_form", t, "gradient", [(1, t.n_x + t.n_p)])
        x, p, _ = ca.MX.sym("x", t.n_x), ca.MX.sym("p", t.n_p), ca.MX.sym("out", 1)
        in_x, in_p = ca.horzsplit(self._gradient(x, p), [0, t.n_x, t.n_x + t.n_p])
        return ca.Function(name, [x, p, _], [in_x, in_p], inames, onames, opts)
