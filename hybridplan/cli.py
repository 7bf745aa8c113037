"""Command-line interface: ``hybridplan validate | decompose | solve | sweep``.

A thin layer over the library. Exit statuses:

* 0: success (a verified path was found);
* 1: internal error (a bug: please report it);
* 2: invalid input (world file, suite file or option);
* 3: infeasible: no path keeps the margin (the message names where);
* 4: no route: the route planner found none in its time limit.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_NO_ROUTE = 0, 1, 2, 3, 4

__all__ = ["main", "build_parser"]


def _world_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("world", help="world file (YAML)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hybridplan`` command."""
    ap = argparse.ArgumentParser(
        prog="hybridplan",
        description="Smooth, provably safe piece-wise Bezier paths for mobile robots.",
        epilog="Exit status: 0 ok, 1 internal error, 2 invalid input, 3 infeasible, 4 no route.",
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

    p = sub.add_parser(
        "solve",
        help="plan, smooth, time and drive a path",
        description="Plan a coarse route, smooth it inside safe cells, "
        "time-parameterise it and drive it with pure pursuit.",
    )
    _world_arg(p)
    p.add_argument(
        "--method",
        default="pwb",
        choices=["pwb", "pwl", "pwb-nl", "pwl-nl"],
        help="pwb: the paper's piece-wise Bezier QP (default); pwl: piece-wise linear "
        "QP baseline; pwb-nl / pwl-nl: nonlinear baselines",
    )
    p.add_argument(
        "--route",
        default="ompl",
        choices=["ompl", "graph"],
        help="coarse route: OMPL sampling planner (default) or graph search over cells",
    )
    p.add_argument(
        "--planner",
        default="rrtconnect",
        help="OMPL planner: rrtconnect (default), rrtstar, bitstar, prmstar",
    )
    p.add_argument(
        "--space",
        default="se2",
        choices=["se2", "reedsshepp", "dubins"],
        help="OMPL state space (default: se2)",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=1.0,
        metavar="S",
        help="OMPL time limit [s] (default: 1.0)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the planner (default: 0)")
    p.add_argument(
        "--kind",
        choices=["triangular", "merged"],
        default="merged",
        help="cell decomposition (default: merged)",
    )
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
        choices=["eroded", "paper"],
        default="eroded",
        help="safe cells: of the eroded free space (default) or the paper's literal safe "
        "polytopes (no clearance guarantee: the independent check reports it)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default="out",
        help="output folder for result.json and plot.png (default: ./out)",
    )
    p.add_argument(
        "--plot", metavar="FILE.png", help="where to save the plot (default: DIR/plot.png)"
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw the plot")
    p.add_argument(
        "--lookahead-distance",
        type=float,
        default=None,
        metavar="M",
        help="pure-pursuit look-ahead [m] (default: the paper's 15 samples)",
    )
    p.add_argument(
        "--no-track", action="store_true", help="skip time-parameterisation and tracking"
    )
    p.add_argument("--json", action="store_true", help="print result.json to stdout")
    p.add_argument("--verbose", action="store_true", help="show OMPL's log")
    p.add_argument(
        "--export",
        metavar="FILE",
        action="append",
        default=[],
        help="also write the timed trajectory: .csv (t, x, y, yaw, v, kappa, direction) or "
        ".yaml / .json (a nav_msgs/Path message); repeatable",
    )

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
    return ap


def _err(msg: str) -> None:
    print(f"hybridplan: error: {msg}", file=sys.stderr)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and a rename (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _cmd_validate(args) -> int:
    from .world.model import load_world

    w = load_world(args.world)
    yaw = lambda p: "" if p.yaw is None else f", yaw {p.yaw:.2f}"  # noqa: E731
    print(
        f"{args.world}: ok: '{w.name}', bounds {list(w.bounds)}, {len(w.obstacles)} convex "
        f"obstacle pieces, start ({w.start.x:g}, {w.start.y:g}{yaw(w.start)}), goal "
        f"({w.goal.x:g}, {w.goal.y:g}{yaw(w.goal)}), margin {w.safety_margin:g} m + robot "
        f"{w.robot.circumradius:g} m"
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


def _cmd_solve(args) -> int:
    from .pipeline import solve
    from .world.model import load_world

    w = load_world(args.world)
    if args.lam is not None and not (args.lam >= 0 and args.lam < float("inf")):
        _err(f"--lambda must be a finite number >= 0 (got {args.lam})")
        return EXIT_INPUT
    if not (args.time_limit > 0 and args.time_limit < float("inf")):
        _err(f"--time-limit must be a finite number > 0 (got {args.time_limit})")
        return EXIT_INPUT
    if args.lookahead_distance is not None and not (0 < args.lookahead_distance < float("inf")):
        _err(f"--lookahead-distance must be a finite number > 0 (got {args.lookahead_distance})")
        return EXIT_INPUT
    bad = _bad_exports(args.export)
    if bad:
        _err(bad)
        return EXIT_INPUT
    res = solve(
        w,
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
        polytopes=args.polytopes,
    )
    out = Path(args.out)
    text = json.dumps(res.to_dict(), indent=1)
    try:
        write_atomic(out / "result.json", text)
    except OSError as e:
        _err(f"cannot write {out / 'result.json'}: {e.strerror or e}")
        return EXIT_INPUT
    if not _write_exports(res, args.export):
        return EXIT_INPUT
    plot_path = None
    if not args.no_plot:
        from .plotting.world import plot_result

        plot_path = Path(args.plot) if args.plot else out / "plot.png"
        plot_result(w, res, plot_path)
        if res.trajectory is not None:  # speed and curvature against the robot's limits
            from .plotting.profiles import plot_profiles

            prof = plot_path.with_name(plot_path.stem + "_profiles.png")
            plot_profiles(res.trajectory, w.robot, prof)
            plot_path = f"{plot_path} and {prof}"
    if args.json:
        print(text)
    else:
        print(res.summary())
        print(f"wrote {out / 'result.json'}" + (f" and {plot_path}" if plot_path else ""))
    return {"ok": EXIT_OK, "infeasible": EXIT_INFEASIBLE, "no_route": EXIT_NO_ROUTE}.get(
        res.status, EXIT_INTERNAL
    )


def _bad_exports(files: list[str]) -> str:
    """A message for the first ``--export`` file of an unknown format ('' if all are fine)."""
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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hybridplan`` command; returns the exit status."""
    args = build_parser().parse_args(argv)
    from .errors import DecompositionError, HybridPlanError, WorldError

    cmd = {
        "validate": _cmd_validate,
        "decompose": _cmd_decompose,
        "solve": _cmd_solve,
        "sweep": _cmd_sweep,
    }[args.command]
    try:
        return cmd(args)
    except WorldError as e:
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
        return 130
    except Exception as e:  # a bug: one line, no traceback unless asked for
        if os.environ.get("HYBRIDPLAN_DEBUG"):
            raise
        _err(f"internal error: {type(e).__name__}: {e} (set HYBRIDPLAN_DEBUG=1 for a traceback)")
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
