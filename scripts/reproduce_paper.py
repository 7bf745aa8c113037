"""Reproduce the paper's Results: Tables I and II and the comparison figure (Fig. 3).

Runs the four trajectory types (PWL QP, PWL gradient, PWB QP, PWB gradient; coarse route by
graph search over the cells, as in the paper) on ``worlds/sparse.yaml`` and
``worlds/narrow_passage.yaml`` and prints, for each world, the rows of the paper's table with
the measured value first and the paper's in brackets. The paper's four columns use the plain
PWB QP (``curvature_limit=False``); an extra column shows the library's default PWB, the QP
followed by the sequential convex curvature restriction. All columns use the paper's
objective (``objective: paper``: no smoothness term).

* computing time [s]: the smooth stage (QP assembly and solve, plus the NLP for the gradient
  methods), median of ``--repeat`` runs after one warm-up run (imports, caches);
* path length [m], number of decision variables, number of constraints;
* narrow passage also: execution time [s], maximum trajectory deviation [m] and maximum
  curvature [1/m] of the pure-pursuit (Ackermann) drive, and the planned path's peak curvature.

Usage::

    python scripts/reproduce_paper.py [--out out/paper_fig.png] [--repeat 5] [--no-extra]
        [--world sparse|narrow_passage] [--nl-solver ipopt|slsqp]

The gradient methods use IPOPT (through CasADi) by default, SLSQP with ``--nl-solver slsqp``.
Exit status 0 when the tables were produced (a method without a verified path is a row with
its status and the reason below the table), 2 for invalid arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import hybridplan as hp

ROOT = Path(__file__).resolve().parents[1]
#: The paper's robot: constant speed 1 m/s, no acceleration limit (the library's default
#: robot accelerates at most at DEFAULT_MAX_ACCEL).
PAPER_ROBOT = {"max_speed": 1.0, "max_accel": None, "max_lat_accel": None}
METHODS = ("pwl", "pwl-nl", "pwb", "pwb-nl")
HEADER = ("PWL QP", "PWL gradient", "PWB QP", "PWB gradient")
#: The extra column: the library's default PWB, the paper's QP followed by the sequential
#: convex curvature restriction (the paper's columns use the plain QP).
EXTRA, EXTRA_HEADER = "pwb+kappa", "PWB QP + kappa limit"
STYLE = {
    "pwl": ("tab:blue", "--"),
    "pwl-nl": ("tab:cyan", ":"),
    "pwb": ("tab:red", "-"),
    "pwb-nl": ("tab:orange", "-."),
    EXTRA: ("tab:purple", (0, (5, 1))),
}

#: The paper's numbers, per row, in the order of METHODS (Tables I and II).
PAPER = {
    "sparse": {
        "Computing time [s]": (0.001, 0.029, 0.075, 0.077),
        "Path length [m]": (12.71, 11.79, 13.60, 13.48),
        "Nr. of decision variables": (11, 11, 144, 72),
        "Nr. of constraints": (22, 22, 336, 192),
    },
    "narrow_passage": {
        "Computing time [s]": (8.52e-4, 0.019, 0.037, 0.1086),
        "Path length [m]": (19.77, 19.63, 21.62, 21.50),
        "Execution time [s]": (19.92, 19.77, 21.61, 21.46),
        "Max. trajectory deviation [m]": (0.232, 0.343, 0.073, 0.034),
        "Max. curvature, driven [1/m]": (2.0, 2.0, 2.0, 2.0),
    },
}
#: Row label -> (metric key, format).
ROWS = {
    "Computing time [s]": ("time_smooth", "{:.4f}"),
    "Path length [m]": ("path_length", "{:.2f}"),
    "Nr. of decision variables": ("n_variables", "{:d}"),
    "Nr. of constraints": ("n_constraints", "{:d}"),
    "Execution time [s]": ("execution_time", "{:.2f}"),
    "Max. trajectory deviation [m]": ("max_deviation", "{:.3f}"),
    "Max. curvature, driven [1/m]": ("max_driven_curvature", "{:.2f}"),
    "Peak curvature of the path [1/m]": ("max_curvature", "{:.3g}"),
    "Min. driven clearance [m]": ("min_footprint_clearance", "{:.3f}"),
}
TABLE_ROWS = {
    "sparse": [
        "Computing time [s]",
        "Path length [m]",
        "Nr. of decision variables",
        "Nr. of constraints",
    ],
    "narrow_passage": [
        "Computing time [s]",
        "Path length [m]",
        "Nr. of decision variables",
        "Nr. of constraints",
        "Execution time [s]",
        "Max. trajectory deviation [m]",
        "Max. curvature, driven [1/m]",
        "Peak curvature of the path [1/m]",
        "Min. driven clearance [m]",
    ],
}
TITLE = {"sparse": "Table I: sparse environment", "narrow_passage": "Table II: narrow passage"}
#: What differs from the paper, printed under each table.
NOTES = {
    "sparse": (
        "Differences: the cells (merged convex cells of the free space, not the paper's) and "
        "hence the route, the segment counts and the problem sizes differ; our PWB QP has only "
        "the middle control points as variables (C0/C1 by construction; the metrics "
        "paper_n_variables/paper_n_constraints count the paper's formulation). Times are "
        "Python (ProxSuite, IPOPT through CasADi, SLSQP) on "
        "this machine, the paper's MATLAB."
    ),
    "narrow_passage": (
        "Differences: as for Table I (cells, route, sizes, Python against MATLAB). The "
        "driving rows use the paper's tracker (pure pursuit, 15 reference samples of look-"
        "ahead, 1.5 m at 1 m/s): on our paths, which turn in the cells of the passage, its "
        "long look-ahead cuts the corners, so the deviation is larger than the paper's and a "
        "PWL path can be driven into an obstacle (status infeasible: the path is verified, "
        "the drive is not). The library's own tracker (lookahead: adaptive) is not used here."
    ),
}


def _solve(world, m: str, run: dict, track: bool):
    """Solve; with ``track``, drive the path with the paper's 15-sample look-ahead."""
    method, limit = ("pwb", True) if m == EXTRA else (m, False)
    return hp.solve(
        world,
        method=method,
        track=track,
        curvature_limit=limit,
        lookahead="paper",
        **run,
    )


def run_world(world, run: dict, repeat: int, extra: bool) -> dict[str, dict]:
    """The methods on ``world`` (``run``: route, seed, nl_solver):
    {method: {"result": Result, "time_smooth": median [s]}}."""
    methods = METHODS + ((EXTRA,) if extra else ())
    for m in methods:  # warm-up: imports and first-call costs are not the solver's
        _solve(world, m, run, False)
    out = {}
    for m in methods:
        res = _solve(world, m, run, True)
        times = [res.metrics.get("timings", {}).get("smooth", float("nan"))]
        for _ in range(repeat - 1):
            r = _solve(world, m, run, False)
            times.append(r.metrics.get("timings", {}).get("smooth", float("nan")))
        out[m] = {"result": res, "time_smooth": statistics.median(times)}
    return out


def _cell(value, fmt: str) -> str:
    if value is None:
        return "-"
    try:
        return fmt.format(int(value) if fmt == "{:d}" else float(value))
    except (TypeError, ValueError):
        return str(value)


def table(name: str, runs: dict[str, dict]) -> str:
    """The paper's table for ``name``: "measured (paper)" per method."""
    paper = PAPER[name]
    methods = [m for m in (*METHODS, EXTRA) if m in runs]
    head = [*HEADER, EXTRA_HEADER][: len(methods)]
    lines = [[TITLE[name] + ": measured (paper)", *head]]
    for label in TABLE_ROWS[name]:
        key, fmt = ROWS[label]
        cells = [label]
        for i, m in enumerate(methods):
            res = runs[m]["result"]
            v = runs[m]["time_smooth"] if key == "time_smooth" else res.metrics.get(key)
            mine = _cell(v, fmt) if res.ok else res.status
            ref = paper.get(label) if m in METHODS else None
            cells.append(mine + (f" ({_cell(ref[i], '{:g}')})" if ref else ""))
        lines.append(cells)
    w = [max(len(r[i]) for r in lines) for i in range(len(lines[0]))]
    text = [
        " | ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(r))
        for r in lines
    ]
    notes = []
    for m in methods:
        res = runs[m]["result"]
        mm = res.metrics
        extra = ""
        if "curvature_limited" in mm:
            extra = f"; curvature restriction {'reached' if mm['curvature_limited'] else 'FAILED'}"
        if "nl_status" in mm:
            extra = (
                f"; NLP ({mm.get('nl_solver')}): {mm['nl_status']}, "
                f"{mm.get('nl_iterations')} iterations, objective {mm.get('nl_objective'):.6g}"
                + ("" if mm.get("nl_accepted", True) else ", rejected: QP warm start kept")
                + (f" ({mm['nl_note']})" if mm.get("nl_note") else "")
            )
        notes.append(
            f"  {m}: {res.status}: {res.message}"
            + (f"; min clearance {mm['min_clearance']:.3f} m" if res.ok else "")
            + extra
        )
    if "pwb" in runs and "pwb-nl" in runs:
        ratio = runs["pwb-nl"]["time_smooth"] / runs["pwb"]["time_smooth"]
        notes.append(f"  computing time PWB gradient / PWB QP: {ratio:.1f}")
    note = textwrap.fill(NOTES[name], width=max(len(text[0]), 60))
    return "\n".join([text[0], "-" * len(text[0]), *text[1:], *notes, note])


def figure(worlds: dict[str, object], runs: dict[str, dict[str, dict]], path: Path) -> None:
    """The four paths over each world, side by side, like the paper's Fig. 3."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from hybridplan.plotting.world import plot_margin_zone, plot_world, save

    widths = [w.bounds[2] - w.bounds[0] for w in worlds.values()]
    fig, axes = plt.subplots(1, len(worlds), figsize=(16, 6.4), width_ratios=widths, squeeze=False)
    axes = axes[0]
    for ax, (name, world), tag in zip(axes, worlds.items(), "abcdef", strict=False):
        xmin, ymin, xmax, ymax = world.bounds
        ax.set_aspect("equal")
        ax.set_xlim(xmin - 0.2, xmax + 0.2)
        ax.set_ylim(ymin - 0.2, ymax + 0.2)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        plot_world(ax, world)
        plot_margin_zone(ax, world)
        ax.plot([], [], color="0.8", lw=6, label=f"margin {world.clearance:g} m")
        for m, label in zip((*METHODS, EXTRA), (*HEADER, EXTRA_HEADER), strict=True):
            if m not in runs[name]:
                continue
            res = runs[name][m]["result"]
            if res.curve is None:
                continue
            pts = res.curve.sample(40)
            c, ls = STYLE[m]
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                color=c,
                ls=ls,
                lw=1.8,
                zorder=5,
                label=f"{label} ({res.metrics['path_length']:.2f} m)",
            )
        ax.set_title(f"({tag}) {name}")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8)
    fig.suptitle("Optimized trajectories for different environment scenarios (graph route)")
    fig.tight_layout()
    save(fig, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("out/paper_fig.png"),
        help="comparison figure (PNG; default: %(default)s)",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=5,
        help="runs per method for the computing time (median; default: 5)",
    )
    ap.add_argument(
        "--route",
        choices=["graph", "ompl"],
        default="graph",
        help="coarse route (default: graph, as in the paper)",
    )
    ap.add_argument("--seed", type=int, default=0, help="OMPL seed with --route ompl")
    ap.add_argument(
        "--no-extra",
        action="store_true",
        help="skip the extra column (PWB QP with the curvature restriction)",
    )
    ap.add_argument(
        "--world",
        choices=list(PAPER),
        action="append",
        help="only this world (repeatable; default: both)",
    )
    ap.add_argument(
        "--nl-solver",
        choices=["ipopt", "slsqp"],
        default="ipopt",
        help="solver of the gradient methods (default: %(default)s)",
    )
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat must be >= 1 (got {args.repeat})")
    # the paper's robot (constant speed) and objective (no smoothness term), whatever the
    # world files say
    worlds = {
        n: dataclasses.replace(
            paper_robot(hp.load_world(ROOT / "worlds" / f"{n}.yaml")), objective="paper"
        )
        for n in (args.world or PAPER)
    }
    run = {"route": args.route, "seed": args.seed, "nl_solver": args.nl_solver}
    runs = {n: run_world(w, run, args.repeat, not args.no_extra) for n, w in worlds.items()}
    for n in worlds:
        print(table(n, runs[n]))
        print()
    figure(worlds, runs, args.out)
    print(f"wrote {args.out}")
    return 0  # the tables were produced; each method's status is in its row


def paper_robot(world: hp.World) -> hp.World:
    """``world`` with the paper's constant-speed robot (:data:`PAPER_ROBOT`)."""
    return replace(world, robot=replace(world.robot, **PAPER_ROBOT))


if __name__ == "__main__":
    sys.exit(main())
