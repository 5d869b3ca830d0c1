"""`segame` command line: solve a site, evaluate a solution, run the Monte Carlo study.

Exit codes: 0 success, 1 the solver produced no valid pair, 2 bad input (named field, no traceback).
Modules are imported by the command that needs them (numpy, pydantic, CasADi and numba take most of a
second): `segame --help` imports nothing beyond the standard library, and a refused input (a missing file,
an unknown option, an unwritable --out) is refused before the solver's stack (CasADi, numba, SciPy) loads.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# The solver runs on one core; OpenBLAS's threads, started before this is read, only fight over it (one
# attacker residual's least squares took 0.9 s with two threads against 0.03 s with one, on a loaded
# 2-core machine). Set before numpy loads, unless the user chose otherwise.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# pydantic looks for plugins of its own through every installed distribution's entry points when it builds its
# first validator (0.03 s of each start here, 262 distributions); segame uses none
os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

EXIT_OK, EXIT_SOLVER_FAILED, EXIT_BAD_INPUT = 0, 1, 2
FIGURE_TYPES = ("png", "pdf", "svg")
COMMANDS = "segame.commands"  # entry-point group of the subcommands other packages add


def resolve_site(name: str) -> Path:
    """A path, or the name of a bundled site (case_study, airfield)."""
    from .site import bundled_site

    p = Path(name)
    if p.exists() or p.suffix in (".yaml", ".yml") or "/" in name:
        return p
    try:
        return bundled_site(name)
    except FileNotFoundError:
        return p


MAX_OPTIONS_BYTES = 64 * 1024


def parse_option_pairs(pairs: list[str], options_file: str | None) -> dict:
    """Options from --options-file and --option key=value pairs (values in YAML: 3, true, stp_rrt)."""
    from segame_common.bounded_load import LoadError, load_yaml, read_bounded

    from .site import SiteError

    data: dict = {}
    try:
        if options_file:
            loaded = load_yaml(read_bounded(options_file, "--options-file", MAX_OPTIONS_BYTES), "--options-file",
                               MAX_OPTIONS_BYTES)
            if loaded is not None and not isinstance(loaded, dict):
                raise SiteError("--options-file", "must hold a mapping of option: value")
            data.update(loaded or {})
        for pair in pairs:
            if "=" not in pair:
                raise SiteError(f"--option {pair}", "must be key=value (e.g. --option initializer=stp_rrt)")
            key, value = pair.split("=", 1)
            data[key.strip()] = load_yaml(value, f"--option {key.strip()}", MAX_OPTIONS_BYTES)
    except LoadError as exc:
        raise SiteError(exc.field, exc.problem) from None
    return data


def check_output(path: str | None, flag: str, suffixes: tuple[str, ...] | None = None) -> None:
    """Refuse an output the solve could not write, before the solve runs."""
    from .site import SiteError

    if not path:
        return
    target = Path(path)
    if not target.parent.is_dir():
        raise SiteError(flag, f"directory {target.parent} does not exist; create it first")
    if not os.access(target.parent, os.W_OK):
        raise SiteError(flag, f"directory {target.parent} is not writable")
    if target.is_dir():
        raise SiteError(flag, f"{target} is a directory; give a file name")
    if suffixes is not None and target.suffix.lower().lstrip(".") not in suffixes:
        raise SiteError(flag, f"unknown figure type {target.suffix!r}; use one of {', '.join(suffixes)}")


def cmd_solve(args: argparse.Namespace) -> int:
    check_output(args.out, "--out")
    check_output(args.plot, "--plot", FIGURE_TYPES)
    from .options import parse_options
    from .site import load_site

    site = load_site(resolve_site(args.site))
    raw = parse_option_pairs(args.option, args.options_file)
    if args.seed is not None:
        raw["seed"] = args.seed
    options = parse_options(raw)
    # the solver's stack (CasADi, and numba and SciPy with occlusion) only once every input has been accepted
    from .entries import game_solver
    from .records import CONVERGED, SOLVER_FAILED

    out = sys.stderr if args.quiet else sys.stdout
    several = f", {len(site.missions)} missions" if len(site.missions) > 1 else ""
    print(f"segame: solving {site.name} ({len(site.sensors)} sensors, {len(site.buildings)} buildings{several}, "
          f"N = {site.mission.steps}, initializer {options.initializer})", file=out)
    solver = game_solver(site, options)
    print(f"  solvers built in {solver.build_seconds:.2f} s", file=out)
    print(f"  {'start':>5} {'round':>5} {'J_A':>9} {'J_D':>9} {'res_A':>9} {'res_D':>9} {'it_A':>5} {'it_D':>5}",
          file=out)

    def progress(r) -> None:
        print(f"  {r.restart:5d} {r.round:5d} {r.attacker_value:9.5f} {r.defender_value:9.5f} "
              f"{r.attacker_residual:9.2e} {r.defender_residual:9.2e} {r.attacker_iterations:5d} "
              f"{r.defender_iterations:5d}", file=out, flush=True)

    sol = solver.solve(progress)
    from .records import summary_text

    print(summary_text(sol), file=out)
    if args.out:
        from .solution_io import write_solution

        write_solution(sol, args.out)
        print(f"  wrote {args.out}", file=out)
    if args.plot:
        from .plotting import plot_solution

        plot_solution(sol, args.plot)
        print(f"  wrote {args.plot}", file=out)
    if sol.status == SOLVER_FAILED:
        return EXIT_SOLVER_FAILED
    return EXIT_OK if sol.status == CONVERGED or not args.strict else EXIT_SOLVER_FAILED


def cmd_evaluate(args: argparse.Namespace) -> int:
    from .options import SolverOptions
    from .site import load_site, parse_model
    from .solution_io import read_solution, solution_arrays

    site = load_site(resolve_site(args.site))
    doc = read_solution(args.solution)
    if doc.site.hash and site.site_hash and doc.site.hash != site.site_hash:
        print("segame: warning: the solution was solved for a different version of this site file", file=sys.stderr)
    path, positions = solution_arrays(doc, site)
    occlusion = parse_model(doc.model, where="solution.model").occlusion
    from .entries import game_solver

    solver = game_solver(site, SolverOptions(occlusion=occlusion))
    ev = solver.evaluate(path, positions, global_attacker=not args.no_global)
    g = ev.global_detection_probability
    print(f"P_d(a, d)          {ev.detection_probability:.6f}")
    print(f"J(a, d)            {ev.hazard:.6f}")
    print(f"attacker residual  {ev.attacker_residual:.3e} 1/m")
    print(f"defender residual  {ev.defender_residual:.3e} 1/m")
    print(f"path valid         {ev.path_valid}")
    if g is not None:
        print(f"P_d global vs d    {g:.6f}")
        print(f"exploitability     {ev.exploitability:.6f}")
    return EXIT_OK


OWN_COMMANDS = ("solve", "evaluate")


def build_parser(registered: bool = True) -> argparse.ArgumentParser:
    """The CLI's parser; with `registered`, also the subcommands other packages add (finding them reads every
    installed distribution's entry points and imports each parser's module: `segame solve` does without)."""
    parser = argparse.ArgumentParser(prog="segame", description="Surveillance-evasion game solver.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("solve", help="solve a site to a local Nash equilibrium")
    p.add_argument("site", help="site YAML file, or a bundled site name (case_study, airfield)")
    p.add_argument("--out", help="write the solution JSON here")
    p.add_argument("--plot", help="write the figure (PNG) here")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="solver option, repeatable (e.g. initializer=stp_rrt, occlusion=true)")
    p.add_argument("--options-file", help="YAML mapping of solver options")
    p.add_argument("--seed", type=int, help="random seed of the initial placements")
    p.add_argument("--strict", action="store_true", help="exit 1 unless the solve converged")
    p.add_argument("--quiet", action="store_true", help="progress to stderr")
    p.set_defaults(func=cmd_solve)
    e = sub.add_parser("evaluate", help="recompute P_d, J, residuals and exploitability of a solution")
    e.add_argument("site")
    e.add_argument("solution")
    e.add_argument("--no-global", action="store_true", help="skip the global attacker (exploitability)")
    e.set_defaults(func=cmd_evaluate)
    if registered:
        add_registered_commands(sub)
    return parser


def add_registered_commands(sub) -> None:
    """The subcommands other packages register in the COMMANDS entry-point group (`segame detect` from
    segame_detector, `segame montecarlo` from here), each a function that adds its parser. This CLI never
    imports those packages by name; each keeps its heavy imports out of the function that adds the parser."""
    from importlib.metadata import entry_points  # a tenth of a second: only for the commands that list them

    seen = set(OWN_COMMANDS)
    for entry in sorted(entry_points(group=COMMANDS), key=lambda e: e.name):
        if entry.name in seen:  # the same package found twice on the path, or a name already taken
            continue
        try:
            add_parser = entry.load()
        except ImportError:  # the package is installed but one of its optional dependencies is not
            continue
        add_parser(sub)
        seen.add(entry.name)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(registered=not argv or argv[0] not in OWN_COMMANDS)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        from .site import SiteError

        if not isinstance(exc, SiteError):
            return _internal_error(exc)
        print(f"segame: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("segame: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - one line, not a traceback, whatever went wrong
        return _internal_error(exc)


def _internal_error(exc: Exception) -> int:
    print(f"segame: internal error: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}",
          file=sys.stderr)
    return EXIT_SOLVER_FAILED


if __name__ == "__main__":
    sys.exit(main())
