"""Command-line interface: ``hybridplan validate | decompose | solve | sweep``.

A thin layer over the library. Exit statuses (:data:`EXIT_CODES`):

* 0: success (a verified path was found; ``validate``: the world is valid);
* 1: internal error (a bug: please report it), or a stage failed (status ``error``);
* 2: invalid input (world file, suite file or option), or an output that cannot be written;
* 3: infeasible: no path keeps the margin (the message names where);
* 4: no route: the route planner found none in its time limit (status ``no_route``);
* 5: timeout: the solve's deadline (``--deadline``) ran out (status ``timeout``);
* 130: interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_NO_ROUTE = 0, 1, 2, 3, 4
EXIT_TIMEOUT, EXIT_INTERRUPTED = 5, 130

#: Exit status -> what it means (the ``--help`` epilog and ``docs/results.md``).
EXIT_CODES = {
    EXIT_OK: "ok: a verified path was found (validate, decompose: the input is valid)",
    EXIT_INTERNAL: "internal error (a bug), or a stage failed (status error)",
    EXIT_INPUT: "invalid input (world, suite or option), or an output cannot be written",
    EXIT_INFEASIBLE: "infeasible: no path keeps the safety margin (stderr names where)",
    EXIT_NO_ROUTE: "no route: the route planner found none (status no_route)",
    EXIT_TIMEOUT: "timeout: the solve's --deadline ran out (status timeout)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C)",
}
#: Exit status of each ``solve`` status.
STATUS_EXIT = {
    "ok": EXIT_OK,
    "infeasible": EXIT_INFEASIBLE,
    "no_route": EXIT_NO_ROUTE,
    "timeout": EXIT_TIMEOUT,
    "error": EXIT_INTERNAL,
}

__all__ = ["main", "build_parser"]


def _world_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("world", help="world file (YAML)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hybridplan`` command."""
    ap = argparse.ArgumentParser(
        prog="hybridplan",
        description="Smooth, provably safe piece-wise Bezier paths for mobile robots.",
        epilog="exit status:\n"
        + "\n".join(f"  {code:<4} {what}" for code, what in EXIT_CODES.items())
        + "\n\nsolve writes DIR/result.json and, with a trajectory, DIR/result.npz (the samples"
        "\nof the trajectory and of the drive): see docs/results.md.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--version", action="version", version="hybridplan 0.1.0")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    p = sub.add_parser(
        "validate",
        help="load and check a world file",
        description="Load and "
        "check a world file; print a one-line summary. Exit 0 if valid, 2 if not.",
    )
    _world_arg(p)
    _decompose_parser(sub)
    _solve_parser(sub)
    _sweep_parser(sub)
    return ap


def _decompose_parser(sub) -> None:
    p = sub.add_parser(
        "decompose",
        help="convex cell decomposition of free space",
        description="Decompose free space into convex cells with adjacency.",
    )
    _world_arg(p)
    p.add_argument(
        "--kind",
        choices=["triangular", "merged"],
        default="triangular",
        help="triangular (constrained Delaunay, the paper's) or merged "
        "(Hertel-Mehlhorn, fewer fatter cells); default: %(default)s",
    )
    p.add_argument(
        "--eroded",
        action="store_true",
        help="decompose the free space eroded by safety_margin + robot size "
        "(what the smoother uses) instead of the exact free space",
    )
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="draw obstacles, cells, adjacency graph and safe polytopes",
    )
    p.add_argument("--json", action="store_true", help="print cells and adjacency as JSON")


def _solve_parser(sub) -> None:
    """Options of ``solve``: names and values are checked by :class:`hybridplan.Options`
    (case-insensitive), so that the CLI, the API and suites accept the same ones."""
    from .options import KINDS, METHODS, PLANNERS, POLYTOPES, ROUTES, SPACES

    p = sub.add_parser(
        "solve",
        help="plan, smooth, time and drive a path",
        description="Plan a coarse route, smooth it inside safe cells, "
        "time-parameterise it and drive it with pure pursuit.",
    )
    _world_arg(p)
    names = lambda v: "|".join(v)  # noqa: E731
    p.add_argument(
        "--method",
        default="pwb",
        metavar=names(METHODS),
        help="pwb: the paper's piece-wise Bezier QP (default); pwl: piece-wise linear "
        "QP baseline; pwb-nl / pwl-nl: nonlinear baselines",
    )
    p.add_argument(
        "--route",
        default="ompl",
        metavar=names(ROUTES),
        help="coarse route: OMPL sampling planner (default) or graph search over cells",
    )
    p.add_argument("--planner", default="rrtconnect", metavar=names(PLANNERS), help="OMPL planner")
    p.add_argument("--space", default="se2", metavar=names(SPACES), help="OMPL state space")
    p.add_argument(
        "--time-limit", type=float, default=1.0, metavar="S", help="OMPL time limit [s] (1.0)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the planner (default: 0)")
    p.add_argument("--kind", default="merged", metavar=names(KINDS), help="cell decomposition")
    p.add_argument(
        "--lambda",
        dest="lam",
        type=float,
        default=None,
        help="weight lambda of the PWB objective (default: the world's)",
    )
    p.add_argument(
        "--no-curvature-limit",
        action="store_true",
        help="skip the curvature restriction (the plain paper QP only)",
    )
    p.add_argument(
        "--polytopes",
        default="eroded",
        metavar=names(POLYTOPES),
        help="safe cells: of the eroded free space (default) or the paper's literal safe "
        "polytopes (no clearance guarantee: the independent check reports it)",
    )
    p.add_argument(
        "--lookahead",
        default="adaptive",
        metavar="adaptive|tight|paper",
        help="pure-pursuit look-ahead rule: regulated by curvature and speed (default; a drive "
        "that touches is repeated with tight), tight (shorter look-ahead, slower) or the "
        "paper's 15 samples",
    )
    p.add_argument(
        "--lookahead-distance",
        type=float,
        default=None,
        metavar="M",
        help="a fixed pure-pursuit look-ahead [m] (overrides --lookahead)",
    )
    p.add_argument(
        "--no-track", action="store_true", help="skip time-parameterisation and tracking"
    )
    p.add_argument(
        "--degree",
        type=int,
        default=2,
        metavar="2|3",
        help="degree of the PWB segments: 2, the paper's quadratic (default); 3, cubic "
        "segments joined C2 (curvature continuous)",
    )
    p.add_argument(
        "--deadline",
        type=float,
        default=30.0,
        metavar="S",
        help="total time budget of the solve [s] (default: 30); status timeout when it runs out",
    )
    _output_args(p)


def _output_args(p) -> None:
    p.add_argument(
        "--out",
        metavar="DIR",
        default="out",
        help="output folder for result.json, result.npz (the samples of the trajectory and "
        "the drive) and plot.png (default: ./out)",
    )
    p.add_argument(
        "--plot", metavar="FILE.png", help="where to save the plot (default: DIR/plot.png)"
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw the plot")
    p.add_argument("--json", action="store_true", help="print result.json to stdout")
    p.add_argument("--verbose", action="store_true", help="print the attempts and show OMPL's log")
    p.add_argument(
        "--export",
        metavar="FILE",
        action="append",
        default=[],
        help="also write the timed trajectory: .csv (t, x, y, yaw, v, kappa, direction) or "
        ".yaml / .json (a nav_msgs/Path message); repeatable",
    )


def _sweep_parser(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run an evaluation suite",
        description="Run a YAML suite of worlds x methods x parameters; rows are "
        "written as they finish and a rerun skips rows already done.",
    )
    p.add_argument("suite", help="suite file (YAML)")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: number of cores)",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run the cases on an existing Dask distributed scheduler",
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _err(msg: str) -> None:
    print(f"hybridplan: error: {msg}", file=sys.stderr)


def _cmd_validate(args) -> int:
    from .world.model import load_world

    w = load_world(args.world)
    yaw = lambda p: "" if p.yaw is None else f", yaw {p.yaw:.2f}"  # noqa: E731
    robot = f"robot {w.robot.circumradius:g} m"
    if w.robot.footprint is not None:
        xs, ys = zip(*(map(float, v) for v in w.robot.footprint), strict=True)
        robot += f" (footprint {max(xs) - min(xs):g} x {max(ys) - min(ys):g} m)"
    print(
        f"{args.world}: ok: '{w.name}', bounds {list(w.bounds)}, {len(w.obstacles)} convex "
        f"obstacle pieces, start ({w.start.x:g}, {w.start.y:g}{yaw(w.start)}), goal "
        f"({w.goal.x:g}, {w.goal.y:g}{yaw(w.goal)}), margin {w.safety_margin:g} m + {robot}"
    )
    return EXIT_OK


def _cmd_decompose(args) -> int:
    from .cells.decomposition import decompose
    from .world.model import load_world

    w = load_world(args.world)
    dec = decompose(w, args.kind, w.clearance if args.eroded else 0.0)
    if args.plot:
        from .plotting.world import plot_decomposition

        plot_decomposition(w, dec, Path(args.plot))
    if args.json:
        print(json.dumps(dec.to_dict()))
    else:
        print(
            f"{args.world}: {len(dec.cells)} {dec.kind} cells, {len(dec.adjacency)} adjacent "
            f"pairs" + (f"; plot: {args.plot}" if args.plot else "")
        )
    return EXIT_OK


def _solve_options(args):
    """The :class:`hybridplan.Options` of a ``solve`` command line (OptionsError if invalid)."""
    from .options import Options

    return Options(
        method=args.method,
        route=args.route,
        planner=args.planner,
        space=args.space,
        time_limit=args.time_limit,
        seed=args.seed,
        kind=args.kind,
        lam=args.lam,
        curvature_limit=not args.no_curvature_limit,
        track=not args.no_track,
        verbose=args.verbose,
        lookahead_distance=args.lookahead_distance,
        lookahead=args.lookahead,
        polytopes=args.polytopes,
        deadline=args.deadline,
        degree=args.degree,
    )


def _writable(path: Path, what: str, folder: bool) -> str | None:
    """Why ``path`` cannot be written (as a folder or a file), or None."""
    if path.exists():
        if folder and not path.is_dir():
            return f"{what} {path} exists and is not a folder"
        if not folder and path.is_dir():
            return f"{what} {path} is a folder"
        return None if os.access(path, os.W_OK) else f"{what} {path} is not writable"
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"{what} {path}: {parent} is not a folder"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{what} {path}: {parent} is not writable"
    return None


def _check_outputs(args) -> str | None:
    """Why the outputs of ``solve`` cannot be written, checked before any work."""
    out = Path(args.out)
    why = _writable(out, "--out", folder=True)
    if why is None and args.plot and not args.no_plot:
        why = _writable(Path(args.plot), "--plot", folder=False)
    if why is None:
        why = _bad_exports(args.export) or None
    for f in args.export if why is None else []:
        why = _writable(Path(f), "--export", folder=False)
        if why:
            break
    return why


def _print_attempts(res) -> None:
    for a in res.attempts:
        why = f": {a['reason']}" if a["reason"] else ""
        ms = 1e3 * a["seconds"]
        print(f"  attempt [{a['stage']}] {a['what']}: {a['outcome']}{why} ({ms:.1f} ms)")


def _write_outputs(args, w, res, content: dict):
    """result.json and its companion file, then the plots; returns what was written besides
    result.json (for the summary line)."""
    from .resultfile import write_result

    out = Path(args.out)
    _, companion = write_result(res, out / "result.json", content)
    plots = _write_plots(args, w, res)
    return " and ".join(str(p) for p in (companion, plots) if p) or None


def _write_plots(args, w, res) -> str | None:
    """The plot and the profiles (unless --no-plot); returns what was written."""
    out = Path(args.out)
    if args.no_plot:
        return None
    from .plotting.world import plot_result

    plot_path = Path(args.plot) if args.plot else out / "plot.png"
    plot_result(w, res, plot_path)
    if res.trajectory is not None:  # speed and curvature against the robot's limits
        from .plotting.profiles import plot_profiles

        prof = plot_path.with_name(plot_path.stem + "_profiles.png")
        plot_profiles(res.trajectory, w.robot, prof, title=f"{w.name}: {res.method}")
        return f"{plot_path} and {prof}"
    return str(plot_path)


def _cmd_solve(args) -> int:
    from .world.model import load_world

    opts = _solve_options(args)  # every option checked before any work
    why = _check_outputs(args)
    if why:
        _err(why)
        return EXIT_INPUT
    w = load_world(args.world)
    from .pipeline import solve

    res = solve(w, opts)
    content = res.content()
    try:
        plot_path = _write_outputs(args, w, res, content)
    except OSError as e:
        _err(f"cannot write to {args.out}: {e.strerror or e}")
        return EXIT_INPUT
    if not _write_exports(res, args.export):
        return EXIT_INPUT
    out = Path(args.out)
    if args.json:
        from .resultfile import dumps

        print(dumps(content), end="")
    else:
        print(res.summary())
        if args.verbose:
            _print_attempts(res)
        print(f"wrote {out / 'result.json'}" + (f" and {plot_path}" if plot_path else ""))
    if res.status != "ok":  # the reason on stderr too, where scripts and logs look for it
        _err(f"{res.status}: {res.message}")
    return STATUS_EXIT.get(res.status, EXIT_INTERNAL)


def _bad_exports(files: list[str]) -> str:
    """A message for the first ``--export`` file of an unknown format ('' if all are fine)."""
    if not files:
        return ""
    from .interop.exports import EXPORT_FORMATS

    for f in files:
        if Path(f).suffix.lower() not in EXPORT_FORMATS:
            return f"--export {f}: unknown format; valid suffixes: {', '.join(EXPORT_FORMATS)}"
    return ""


def _write_exports(res, files: list[str]) -> bool:
    """Write the ``--export`` files of a solve (after result.json); False when one cannot be
    written. A result without trajectory (not ok, or --no-track) exports nothing."""
    if not files or res.trajectory is None:
        if files:
            print(
                f"no trajectory to export ({res.status}); skipped: {', '.join(files)}",
                file=sys.stderr,
            )
        return True
    from .interop.exports import write_export

    for f in files:
        try:
            write_export(res, f)
        except OSError as e:
            _err(f"cannot write {f}: {e.strerror or e}")
            return False
        print(f"wrote {f}", file=sys.stderr)
    return True


def _cmd_sweep(args) -> int:
    from .sweeps.sweep import run_sweep

    return run_sweep(
        args.suite,
        args.out,
        workers=args.workers,
        dask_address=args.dask,
        progress=not args.no_progress,
    )


def _quiet(cmd, args) -> int:
    """Run ``cmd(args)`` with every Python warning (NumPy, shapely, the solvers) caught: none
    reaches the terminal; with ``HYBRIDPLAN_DEBUG=1`` they are listed on stderr at the end."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return cmd(args)
        finally:
            if os.environ.get("HYBRIDPLAN_DEBUG"):
                for w in caught:
                    msg = f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})"
                    print(f"hybridplan: warning: {msg}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hybridplan`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    from .errors import DecompositionError, HybridPlanError, WorldError
    from .options import OptionsError

    cmd = {
        "validate": _cmd_validate,
        "decompose": _cmd_decompose,
        "solve": _cmd_solve,
        "sweep": _cmd_sweep,
    }[args.command]
    try:
        return _quiet(cmd, args)
    except (WorldError, OptionsError) as e:
        _err(str(e))
        return EXIT_INPUT
    except DecompositionError as e:
        _err(str(e))
        return EXIT_INFEASIBLE
    except BrokenPipeError:
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        except OSError:
            pass
        return EXIT_OK
    except HybridPlanError as e:
        _err(str(e))
        return EXIT_INPUT if "suite" in type(e).__name__.lower() else EXIT_INTERNAL
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED
    except Exception as e:  # a bug: one line, no traceback unless asked for
        if os.environ.get("HYBRIDPLAN_DEBUG"):
            raise
        _err(f"internal error: {type(e).__name__}: {e} (set HYBRIDPLAN_DEBUG=1 for a traceback)")
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
