"""World, decomposition and result figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = [
    "plot_world",
    "plot_decomposition",
    "plot_result",
    "new_axes",
    "save",
    "fill_polygon",
    "plot_margin_zone",
    "plot_gears",
    "plot_footprints",
    "plot_gap",
    "plot_grid",
]


def new_axes(world, title: str = ""):
    """A figure and equal-aspect axes framing ``world``'s bounds."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    xmin, ymin, xmax, ymax = world.bounds
    w = 10.0
    h = max(3.0, min(12.0, w * (ymax - ymin) / (xmax - xmin)))
    fig, ax = plt.subplots(figsize=(w, h + 0.6))
    ax.set_aspect("equal")
    ax.set_xlim(xmin - 0.2, xmax + 0.2)
    ax.set_ylim(ymin - 0.2, ymax + 0.2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return fig, ax


def save(fig, path: Path) -> None:
    """Save ``fig`` atomically to ``path`` (PNG) and close it."""
    import os

    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix or '.png'}")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def fill_polygon(ax, poly, **kw) -> None:
    """Fill a shapely polygon *with its holes* on ``ax`` (``ax.fill`` would fill the holes)."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MPath

    verts, codes = [], []
    for ring in [poly.exterior, *poly.interiors]:
        c = np.asarray(ring.coords)
        verts.append(c)
        codes += [MPath.MOVETO] + [MPath.LINETO] * (len(c) - 2) + [MPath.CLOSEPOLY]
    ax.add_patch(PathPatch(MPath(np.concatenate(verts), codes), **kw))


def plot_margin_zone(ax, world, width: float | None = None, **kw) -> None:
    """Shade the band of ``width`` [m] (default safety_margin + robot size: where no path point
    may be) along the bounds and around the obstacles."""
    from shapely.geometry import box

    from ..geometry import polygons_of

    r = world.clearance if width is None else float(width)
    inner = box(*world.bounds).buffer(-r, join_style="mitre")
    zone = box(*world.bounds).difference(inner).union(world.obstacle_region.buffer(r))
    style = {"color": "0.8", "alpha": 0.6, "lw": 0, "zorder": 2} | kw
    for p in polygons_of(zone):
        fill_polygon(ax, p, **style)


def plot_world(ax, world) -> None:
    """Draw bounds, obstacles, start and goal on ``ax``."""
    xmin, ymin, xmax, ymax = world.bounds
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], "k-", lw=1.5)
    alpha = 0.45 if getattr(world, "grid", None) is not None else 1.0  # the map shows through
    for o in world.obstacles:
        ax.fill(o[:, 0], o[:, 1], color="0.35", zorder=3, lw=0, alpha=alpha)
    for pose, c, lab in ((world.start, "tab:green", "start"), (world.goal, "tab:red", "goal")):
        ax.plot(pose.x, pose.y, "o", color=c, ms=8, zorder=6, label=lab)
        if pose.yaw is not None:
            ax.arrow(
                pose.x,
                pose.y,
                0.5 * np.cos(pose.yaw),
                0.5 * np.sin(pose.yaw),
                color=c,
                width=0.03,
                zorder=6,
            )


def plot_grid(ax, world) -> None:
    """Draw a map world's occupancy grid under everything else: blocked pixels dark, unknown
    pixels light grey (nothing for a polygon world)."""
    grid = getattr(world, "grid", None)
    if grid is None:
        return
    img = np.ones(grid.blocked.shape)
    if grid.unknown is not None:
        img[grid.unknown] = 0.75
    img[grid.blocked & ~(grid.unknown if grid.unknown is not None else False)] = 0.1
    xmin, ymin, xmax, ymax = grid.extent
    ax.imshow(
        img,
        cmap="gray",
        vmin=0,
        vmax=1,
        extent=(xmin, xmax, ymin, ymax),
        origin="upper",
        interpolation="nearest",
        zorder=0,
    )


def _cells(ax, cells, **kw) -> None:
    for c in cells:
        v = np.vstack([c.vertices, c.vertices[:1]])
        ax.plot(v[:, 0], v[:, 1], **kw)


def plot_decomposition(world, dec, path: Path) -> None:
    """Obstacles, cells, adjacency graph (centroids joined through shared-edge midpoints) and
    the paper's safe polytopes (margin shifted on every edge) of each cell."""
    fig, ax = new_axes(
        world,
        f"{world.name}: {len(dec.cells)} {dec.kind} cells"
        + (f" of the free space eroded by {dec.clearance:.2f} m" if dec.clearance else ""),
    )
    plot_grid(ax, world)
    plot_world(ax, world)
    _cells(ax, dec.cells, color="tab:blue", lw=0.6)
    r = world.clearance if not dec.clearance else 0.0
    n_empty = 0
    for c in dec.cells:
        if r > 0:
            # the paper's polytope with every shared edge released (the union of the safe_in /
            # safe_out variants a route can use): the margin stays on obstacle/boundary edges
            b = c.b - r
            b[np.array(c.neighbors) >= 0] = c.b[np.array(c.neighbors) >= 0]
            from ..cells.polytopes import SafePolytope, polytope_vertices

            sp = SafePolytope(c.H, b, polytope_vertices(c, b))
            if sp.is_empty:
                n_empty += 1
                ax.fill(c.vertices[:, 0], c.vertices[:, 1], color="tab:red", alpha=0.15, lw=0)
            else:
                ax.fill(sp.vertices[:, 0], sp.vertices[:, 1], color="tab:green", alpha=0.25, lw=0)
    for i, j in dec.adjacency:
        m = dec.shared_edge(i, j).mean(axis=0)
        a, b = dec.cells[i].centroid, dec.cells[j].centroid
        ax.plot([a[0], m[0], b[0]], [a[1], m[1], b[1]], color="tab:orange", lw=0.5, alpha=0.8)
    if r > 0:
        ax.plot(
            [],
            [],
            color="tab:green",
            lw=6,
            alpha=0.3,
            label=f"safe polytopes, shared edges released (margin + robot {r:.2f} m)",
        )
        if n_empty:
            ax.plot(
                [],
                [],
                color="tab:red",
                lw=6,
                alpha=0.2,
                label=f"{n_empty} cells with empty safe polytope",
            )
    ax.plot([], [], color="tab:orange", lw=1, label="adjacency graph")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    save(fig, path)


def plot_result(world, result, path: Path) -> None:
    """Obstacles, cells of the sequence, safe regions, route, control polygon and curve; with
    tracking, the driven path and the speed/curvature profiles below."""
    fig, ax = new_axes(world, f"{world.name}: {result.method} - {result.status}")
    plot_grid(ax, world)
    plot_world(ax, world)
    m = result.metrics
    body = m.get("corridor") == "footprint gear regions"  # the body keeps the margin
    zone = world.safety_margin if body else world.clearance
    if zone > 0:
        plot_margin_zone(ax, world, zone)
        what = "margin zone of the body" if body else "margin zone"
        ax.plot([], [], color="0.8", lw=6, label=f"{what} ({zone:.2f} m)")
    for k, c in enumerate(result.cell_polygons):
        v = np.vstack([c, c[:1]])
        ax.fill(v[:, 0], v[:, 1], color="tab:cyan", alpha=0.18, lw=0, zorder=1)
        ax.plot(
            v[:, 0],
            v[:, 1],
            color="tab:blue",
            lw=0.5,
            zorder=1,
            label="cell sequence" if k == 0 else None,
        )
    for k, v in enumerate(result.metrics.get("regions", []) or []):
        v = np.asarray(v)
        if len(v) >= 3:
            v = np.vstack([v, v[:1]])
            ax.plot(
                v[:, 0],
                v[:, 1],
                color="tab:green",
                lw=0.8,
                alpha=0.7,
                label="safe convex regions" if k == 0 else None,
            )
    if result.route is not None and len(result.route):
        r = np.asarray(result.route)
        ax.plot(r[:, 0], r[:, 1], "--", color="tab:purple", lw=1, label="coarse route")
    curve = result.curve
    if curve is not None:
        if hasattr(curve, "control_points"):
            P = curve.control_points
            poly = np.vstack([P[:, 0], P[-1:, -1]]) if len(P) else P
            cp = np.concatenate([P[:, :-1].reshape(-1, 2), P[-1:, -1]])
            ax.plot(cp[:, 0], cp[:, 1], ":", color="tab:orange", lw=0.8, label="control polygon")
            ax.plot(poly[:, 0], poly[:, 1], ".", color="tab:orange", ms=4)
        plot_gears(ax, curve, result.method)
        plot_footprints(ax, curve, world.robot)
    elif result.status != "ok":
        plot_gap(ax, world, result)
    if result.tracking is not None:
        tr = result.tracking
        ax.plot(tr.x, tr.y, color="k", lw=1, zorder=5, label="driven (pure pursuit)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    m = result.metrics
    txt = []
    if "path_length" in m:
        txt.append(f"length {m['path_length']:.2f} m")
    if m.get("max_curvature") is not None:
        txt.append(
            f"peak curvature {m['max_curvature']:.2f} 1/m (limit {world.robot.kappa_max:.2f})"
        )
    if m.get("min_footprint_clearance_planned") is not None:
        txt.append(f"min body clearance {m['min_footprint_clearance_planned']:.3f} m")
    elif m.get("min_clearance") is not None:
        txt.append(f"min clearance {m['min_clearance']:.3f} m")
    if m.get("max_deviation") is not None:
        txt.append(f"max deviation {m['max_deviation']:.3f} m")
    if txt:
        ax.text(
            0.99,
            0.01,
            ", ".join(txt),
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=8,
            bbox={"fc": "white", "alpha": 0.8, "lw": 0},
            zorder=10,
        )
    save(fig, path)


def plot_gears(ax, curve, label: str = "path") -> None:
    """Draw ``curve`` by gear segment: forward solid red, reverse dashed magenta, cusps as
    black-edged yellow crosses."""
    from ..curves import gear_runs

    seen = set()
    for a, b, d in gear_runs(curve.directions):
        pts = curve(np.linspace(float(a), float(b), 40 * (b - a) + 1))
        fwd = d > 0
        key = "fwd" if fwd else "rev"
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            color="tab:red" if fwd else "m",
            ls="-" if fwd else "--",
            lw=2,
            zorder=5,
            label=(f"{label} path" if fwd else f"{label} path, reverse")
            if key not in seen
            else None,
        )
        seen.add(key)
    cusps = [float(a) for a, _, _ in gear_runs(curve.directions)[1:]]
    if cusps:
        c = curve(np.array(cusps))
        ax.plot(
            c[:, 0],
            c[:, 1],
            "X",
            color="gold",
            mec="k",
            ms=10,
            zorder=7,
            label=f"cusp ({len(cusps)}): stop, change gear",
        )


def plot_footprints(ax, curve, robot, spacing: float = 1.0, max_count: int = 40) -> None:
    """Draw the robot's outline (footprint polygon, or disc; a heading tick for a point robot)
    at poses every ``spacing`` metres [m] along ``curve`` (at most ``max_count``), heading =
    tangent times the segment's direction."""
    from ..tracking.pure_pursuit import body_heading

    n = int(min(max_count, max(2, np.ceil(curve.length / spacing) + 1)))
    s = np.linspace(0.0, curve.s_max, 40 * curve.n_segments + 1)
    pts = curve(s)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    s_at = np.interp(np.linspace(0.0, arc[-1], n), arc, s)
    size = max(robot.circumradius, 0.15)
    for k, sk in enumerate(s_at):
        x, y = curve(float(sk))
        yaw = body_heading(curve, float(sk))
        c, si = np.cos(yaw), np.sin(yaw)
        lab = "robot outline along the path" if k == 0 else None
        if robot.footprint is not None:
            fp = robot.footprint @ np.array([[c, si], [-si, c]]) + [x, y]
            fp = np.vstack([fp, fp[:1]])
            ax.plot(fp[:, 0], fp[:, 1], color="tab:olive", lw=0.6, zorder=4, label=lab)
            lab = None
        elif robot.radius > 0:
            t = np.linspace(0.0, 2 * np.pi, 33)
            ax.plot(
                x + robot.radius * np.cos(t),
                y + robot.radius * np.sin(t),
                color="tab:olive",
                lw=0.6,
                zorder=4,
                label=lab,
            )
            lab = None
        ax.plot(
            [x, x + size * c], [y, y + size * si], color="tab:olive", lw=1.0, zorder=4, label=lab
        )


def plot_gap(ax, world, result) -> None:
    """Mark the narrowest gap that an ``infeasible`` result's message names: a circle of the
    gap's width around its point, labelled with the width and the width a path needs. Uses
    ``metrics["blocking_point"]`` / ``["blocking_width"]`` when the result carries them, else
    recomputes the gap (:func:`hybridplan.cells.diagnose.blocking_gap`) and draws it only if
    the message names it."""
    m = result.metrics or {}
    point, width = m.get("blocking_point"), m.get("blocking_width")
    required = 2 * world.clearance
    if point is None:
        if result.status != "infeasible":
            return
        from ..cells.diagnose import blocking_gap

        gap = blocking_gap(world)
        if gap.point is None or gap.text not in (result.message or ""):
            return
        point, width, required = gap.point, gap.width, gap.required
    x, y = float(point[0]), float(point[1])
    r = 0.5 * max(float(width or 0.0), 0.05)
    t = np.linspace(0.0, 2 * np.pi, 65)
    ax.plot(x + r * np.cos(t), y + r * np.sin(t), color="tab:red", lw=2, zorder=8)
    ax.plot(
        x,
        y,
        "x",
        color="tab:red",
        ms=12,
        mew=2.5,
        zorder=8,
        label=f"blocking gap: {width or 0.0:.2f} m wide ({required:.2f} m needed)",
    )
