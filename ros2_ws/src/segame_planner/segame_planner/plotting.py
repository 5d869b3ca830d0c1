"""Figures of the paper's case study: strategies on the map, convergence trace, log-sum-exp boundary."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon, Wedge  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from segame_common.pan_schedule import pan_angle  # noqa: E402

from .model import boundary_residual  # noqa: E402
from .records import GameSolution, summary_text  # noqa: E402
from .site import Site  # noqa: E402


def draw_strategies(ax, site: Site, path: np.ndarray, positions: np.ndarray, title: str, t: float = 0.0,
                    extra_path: np.ndarray | None = None) -> None:
    """Buildings, sensor mounts with FOV wedges at time t [s], attacker path."""
    for b in site.buildings:
        ax.add_patch(Polygon(b.vertices, closed=True, facecolor="0.8", edgecolor="0.3"))
    for j, s in enumerate(site.sensors):
        x, y = positions[j]
        if s.directional:
            psi = float(pan_angle(t, s.psi0, s.half_sweep, s.period))
            lo, hi = s.psi0 - abs(s.half_sweep) - s.fov / 2, s.psi0 + abs(s.half_sweep) + s.fov / 2
            ax.add_patch(Wedge((x, y), s.range, math.degrees(lo), math.degrees(hi), color="tab:blue", alpha=0.07))
            ax.add_patch(Wedge((x, y), s.range, math.degrees(psi - s.fov / 2), math.degrees(psi + s.fov / 2),
                               color="tab:blue", alpha=0.3))
            ax.plot(x, y, "^", color="tab:blue")
        else:
            ax.add_patch(plt.Circle((x, y), s.range, color="tab:orange", alpha=0.08))
            ax.plot(x, y, "o", color="tab:orange")
    if extra_path is not None:
        ax.plot(extra_path[:, 0], extra_path[:, 1], "--", color="tab:green", lw=1, label="global attacker")
    ax.plot(path[:, 0], path[:, 1], "-", color="tab:red", lw=1.5, label="attacker")
    for m in site.missions:  # every start (or entry) and goal (or region) the intruder may choose
        if m.entry is None:
            ax.plot(*m.start, "ks")
        else:
            ax.plot(m.entry[:, 0], m.entry[:, 1], "k-", lw=4, solid_capstyle="butt")
        if m.goal_region is None:
            ax.plot(*m.goal, "k*", ms=10)
        else:
            ax.add_patch(plt.Polygon(m.goal_region.vertices, closed=True, fill=False, hatch="//", color="k"))
    x0, x1, y0, y1 = site.bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_convergence(ax_j, ax_r, sol: GameSolution) -> None:
    rounds = np.arange(1, len(sol.history) + 1)
    ax_j.plot(rounds, [r.attacker_value for r in sol.history], "o-", label="J_A = J(a^k, d^{k-1})")
    ax_j.plot(rounds, [r.defender_value for r in sol.history], "s-", label="J_D = J(a^k, d^k)")
    ax_j.set_ylabel("J [-]")
    ax_j.legend(fontsize=7)
    ax_j.set_title("convergence")
    res = [r.relative_residual for r in sol.history]
    ax_r.semilogy(rounds, res, "o-", label="max residual / J")
    ax_r.axhline(sol.options.tolerance, color="k", ls=":", label="tolerance")
    ax_r.set_xlabel("round")
    for ax in (ax_j, ax_r):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_r.set_ylabel("relative residual [1/m]")
    ax_r.legend(fontsize=7)


def draw_boundary_epsilons(ax, site: Site, epsilons: tuple[float, ...] = (2.0, 0.5, 0.1)) -> None:
    """R(x) = 0 for the first building at three smoothing values (paper Fig. 4)."""
    b = site.buildings[0]
    lo = b.vertices.min(axis=0) - 3
    hi = b.vertices.max(axis=0) + 3
    X, Y = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 300))
    ax.add_patch(Polygon(b.vertices, closed=True, fill=False, edgecolor="k", lw=2))
    for eps, color in zip(epsilons, ("tab:red", "tab:green", "tab:blue"), strict=False):
        ax.contour(X, Y, boundary_residual(X, Y, b, eps), levels=[0.0], colors=[color])
        ax.plot([], [], color=color, label=f"eps = {eps} m")
    ax.set_aspect("equal")
    ax.legend(fontsize=7)
    ax.set_title(f"log-sum-exp boundary, building {b.id}")


SUMMARY_WIDTH = 100  # characters per summary line: half the strip at 9 pt monospace


def plot_solution(sol: GameSolution, out: str | Path) -> None:
    """The two strategy maps large (they are what an operator reads), the traces and the boundary beside
    them, and the summary in a strip underneath, wrapped so that it stays on the page."""
    fig = plt.figure(figsize=(17, 8.8))
    grid = fig.add_gridspec(4, 3, width_ratios=[1.0, 1.0, 0.62], height_ratios=[1.0, 1.0, 1.0, 0.55],
                            hspace=0.45, wspace=0.18)
    initial, lne = fig.add_subplot(grid[0:3, 0]), fig.add_subplot(grid[0:3, 1])
    draw_strategies(initial, sol.site, sol.initial_path, sol.initial_positions, "initial (a^0, d^0)")
    title = f"LNE (a*, d*), P_d = {sol.detection_probability:.3f}"
    draw_strategies(lne, sol.site, sol.path, sol.positions, title, extra_path=sol.global_path)
    lne.legend(fontsize=8, loc="lower right")
    draw_convergence(fig.add_subplot(grid[0, 2]), fig.add_subplot(grid[1, 2]), sol)
    draw_boundary_epsilons(fig.add_subplot(grid[2, 2]), sol.site)
    text = fig.add_subplot(grid[3, :])
    text.axis("off")
    lines = [w for line in summary_text(sol).splitlines()
             for w in textwrap.wrap(line, SUMMARY_WIDTH, subsequent_indent=" " * 18)]
    half = (len(lines) + 1) // 2
    for column, chunk in enumerate((lines[:half], lines[half:])):
        text.text(0.5 * column, 1.0, "\n".join(chunk), va="top", family="monospace", fontsize=9,
                  transform=text.transAxes)
    fig.subplots_adjust(left=0.04, right=0.99, top=0.96, bottom=0.02)
    fig.savefig(out, dpi=110)
    plt.close(fig)
