"""The adaptive tracker's stops: gear paths that end with a short full-lock gear segment, a
cusp approached and left accurately, a missed goal that ends the run, and the closed-form
timing of a gear run too short for TOPPRA.

The saved cases (``data/gear_drive_cases.json``) are curves planned by ``hp.solve`` on
``random_heading_world(seed)`` with default options, with their worlds: before the stop-line
approach the tracker stopped 4 to 5 cm short of the last cusp with its heading 8 to 12 degrees
off, missed the goal of the 0.26 to 0.73 m last gear segment (at full lock) by 5 to 10 cm and
circled at full lock, into the world's bounds (127, 162, 182) or until the time-out (2, 28).
The checks use their own geometry (shapely, dense Bezier samples), not the library's.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from hybridplan.curves import BezierCurve, split_gears
from hybridplan.timing import time_parameterize
from hybridplan.tracking.lookahead import AdaptiveLookahead
from hybridplan.tracking.pure_pursuit import track
from hybridplan.world.model import Robot, world_from_dict

CASES = json.loads((Path(__file__).parent / "data" / "gear_drive_cases.json").read_text())["cases"]


def case(seed: str):
    c = CASES[seed]
    return world_from_dict(c["world"]), BezierCurve(np.array(c["control_points"]), c["directions"])


def dense(P: np.ndarray, n: int = 200) -> np.ndarray:
    """Points of quadratic Bezier segments ``P`` in order along the curve, ``n`` per segment."""
    t = np.linspace(0.0, 1.0, n)[:, None, None]
    S = (1 - t) ** 2 * P[:, 0] + 2 * (1 - t) * t * P[:, 1] + t**2 * P[:, 2]
    return S.transpose(1, 0, 2).reshape(-1, 2)


def footprint_clearance(world, x, y, step: float = 0.01) -> float:
    """Smallest distance [m] of the robot's disc, along the driven positions linearly
    interpolated every ``step`` metres, to the obstacles and the bounds (negative: touching)."""
    xy = np.c_[x, y]
    pts = [xy[:1]]
    for p, q in zip(xy[:-1], xy[1:], strict=True):
        k = max(1, math.ceil(float(np.hypot(*(q - p))) / step))
        pts.append(p + np.linspace(0, 1, k + 1)[1:, None] * (q - p))
    P = shapely.points(np.vstack(pts))
    bound = shapely.box(*world.bounds)
    d = np.where(shapely.within(P, bound), shapely.distance(P, bound.exterior), -1.0)
    if world.obstacles:
        obs = shapely.union_all([shapely.Polygon(o) for o in world.obstacles])
        d = np.minimum(d, np.where(shapely.intersects(P, obs), -1.0, shapely.distance(P, obs)))
    return float(d.min()) - world.robot.radius


@pytest.mark.parametrize("seed", ["2", "28", "127", "162", "182"])
def test_gear_paths_ending_in_a_short_full_lock_segment_are_driven(seed):
    world, curve = case(seed)
    pieces = split_gears(curve)
    assert 0.2 < pieces[-1].curve.length < 0.8  # the short last gear segment
    tk = track(curve, world.robot)
    assert tk.reached_goal and not tk.timed_out
    goal = np.array([world.goal.x, world.goal.y])
    assert np.allclose(curve.control_points[-1, 2], goal)
    assert math.hypot(tk.x[-1] - goal[0], tk.y[-1] - goal[1]) <= 0.05
    assert footprint_clearance(world, tk.x, tk.y) > 0.0
    dev = shapely.distance(
        shapely.points(np.c_[tk.x, tk.y]), shapely.LineString(dense(curve.control_points))
    )
    assert dev.max() < world.safety_margin
    # one stop per cusp, each within 3 cm of the cusp (it was 4 to 5 cm before)
    assert len(tk.stop_times) == len(pieces) - 1
    for t, pc in zip(tk.stop_times, pieces[1:], strict=True):
        i = int(np.argmin(np.abs(tk.t - t)))
        assert math.hypot(*(np.array([tk.x[i], tk.y[i]]) - pc.curve(0.0))) < 0.03
    # the last segment is driven in its gear: displacement along or against the heading
    i0 = int(np.argmin(np.abs(tk.t - tk.stop_times[-1])))
    step = np.c_[np.diff(tk.x[i0:]), np.diff(tk.y[i0:])]
    along = step[:, 0] * np.cos(tk.yaw[i0:-1]) + step[:, 1] * np.sin(tk.yaw[i0:-1])
    moving = np.linalg.norm(step, axis=1) > 1e-9
    assert np.all(np.sign(along[moving]) == pieces[-1].direction)
    # the robot's model: the driven curvature never exceeds the steering limit
    assert np.all(np.abs(tk.steer) <= world.robot.max_steering + 1e-12)


def test_cusp_and_goal_on_the_stop_line():
    """A straight forward run and a straight reverse run: the robot stops on the cusp and on
    the goal (to 1 mm), not at the 5 cm tolerance circle."""
    fwd = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]
    rev = [[2.0, 0.0], [1.5, 0.0], [1.0, 0.0]]
    c = BezierCurve(np.array([fwd, rev]), [1, -1])
    tk = track(c, Robot())
    assert tk.reached_goal and len(tk.stop_times) == 1
    i = int(np.argmin(np.abs(tk.t - tk.stop_times[0])))
    assert abs(tk.x[i] - 2.0) < 1.5e-3 and abs(tk.y[i]) < 1e-9
    assert abs(tk.x[-1] - 1.0) < 1.5e-3 and tk.x.max() < 2.0 + 1.5e-3


def test_missed_goal_ends_the_run_without_circling():
    """A last half circle tighter than the robot can turn (radius 0.3 m, turning radius 0.5 m): the
    robot cannot reach the goal; it stops on the goal's stop line, not reached and not timed
    out, instead of circling until the time-out."""
    r = 0.3
    segs = []
    for k in range(8):  # a half circle of radius r about (0, r), 8 segments
        a0, a1 = -math.pi / 2 + k * math.pi / 8, -math.pi / 2 + (k + 1) * math.pi / 8
        m = 0.5 * (a0 + a1)
        h = r / math.cos(0.5 * (a1 - a0))
        segs.append(
            [
                [r * math.cos(a0), r + r * math.sin(a0)],
                [h * math.cos(m), r + h * math.sin(m)],
                [r * math.cos(a1), r + r * math.sin(a1)],
            ]
        )
    lead = [[-1.0, 0.0], [-0.5, 0.0], [0.0, 0.0]]
    c = BezierCurve(np.array([lead, *segs]))
    robot = Robot()
    assert c.max_curvature > robot.kappa_max
    tk = track(c, robot)
    end = c(c.s_max)
    assert not tk.reached_goal and not tk.timed_out
    assert math.hypot(tk.x[-1] - end[0], tk.y[-1] - end[1]) > 0.05
    assert tk.execution_time < 30.0  # the default time-out is 3 x nominal + 10 s = 55.8 s
    # it ended on the stop line through the goal, normal to the end tangent (-x)
    assert abs(tk.x[-1] - end[0]) < 1.5e-3


def test_stop_lookahead_bounds():
    a, r = AdaptiveLookahead(), Robot()
    assert a.stop_lookahead(1.0, 10.0, r) == pytest.approx(a.distance(1.0, r))
    assert a.stop_lookahead(1.0, 0.2, r) == pytest.approx(0.2)
    assert a.stop_lookahead(1.0, 0.0, r) == pytest.approx(0.3 * 0.35 / math.tan(r.max_steering))
    with pytest.raises(Exception, match="stop_min_distance"):
        AdaptiveLookahead(stop_min_distance=2.0)


def _reverse_run_time_check(tr, length: float, robot: Robot, t_end: float) -> None:
    """Independent checks of a rest-to-rest timing of ``length`` [m] ending at ``t_end``."""
    m = tr.t <= t_end + 1e-12
    v = np.abs(tr.v[m])
    a = robot.max_accel
    # from rest to rest in 2 sqrt(length / a) (a triangle: the run is too short to cruise)
    assert t_end == pytest.approx(2.0 * math.sqrt(length / a), rel=1e-6)
    assert v[0] == 0.0 and v[-1] == pytest.approx(0.0, abs=1e-12)
    assert v.max() <= robot.reverse_speed_limit + 1e-12
    acc = np.abs(np.diff(v) / np.diff(tr.t[m]))
    assert acc.max() <= a * (1 + 1e-6)
    # positions: 0.5 a t^2 from the start while accelerating, the run's end at the end
    # (the run is nearly straight: chord and arc length agree far below the tolerance)
    xy = np.c_[tr.x[m], tr.y[m]]
    up = tr.t[m] <= 0.5 * t_end
    chord = np.linalg.norm(xy[up] - xy[0], axis=1)
    assert chord == pytest.approx(0.5 * a * tr.t[m][up] ** 2, rel=1e-3, abs=1e-9)
    assert float(np.linalg.norm(xy[-1] - xy[0])) == pytest.approx(length, rel=1e-3)


def test_a_gear_run_too_short_for_toppra_is_timed_in_closed_form():
    """Seed 58's gear path starts with a 3.5 mm reverse run (two 1.7 mm segments), where TOPPRA
    reported "not controllable" with the acceleration limit on."""
    world, curve = case("58")
    robot = world.robot
    assert robot.max_accel is not None
    pieces = split_gears(curve)
    first = pieces[0]
    P = first.curve.control_points
    length = float(np.linalg.norm(np.diff(dense(P, 2000), axis=0), axis=1).sum())
    assert first.reverse and length < 0.005
    tr = time_parameterize(curve, robot)
    assert len(tr.cusp_times) == len(pieces) - 1
    _reverse_run_time_check(tr, length, robot, tr.cusp_times[0])
    m = tr.t <= tr.cusp_times[0]
    assert np.all(tr.v[m] <= 0.0)  # reverse: signed speed negative
    # the samples lie on the run (dense samples of its own control points)
    d = shapely.distance(shapely.points(np.c_[tr.x[m], tr.y[m]]), shapely.LineString(dense(P)))
    assert d.max() < 1e-6
    assert all(r <= 1 + 1e-6 for r in tr.limit_ratios.values())
    tk = track(curve, robot)
    assert tk.reached_goal and len(tk.stop_times) == len(pieces) - 1


@pytest.mark.parametrize("length", [0.002, 0.02, 0.049])
def test_short_runs_with_every_limit(length):
    """Straight runs under 5 cm with every limit set: rest to rest, limits held."""
    robot = Robot(max_accel=0.5, max_lat_accel=0.8, max_steering_rate=math.radians(60))
    fwd = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]
    rev = [[2.0, 0.0], [2.0 - length / 2, 0.0], [2.0 - length, 0.0]]
    c = BezierCurve(np.array([fwd, rev]), [1, -1])
    tr = time_parameterize(c, robot)
    assert len(tr.cusp_times) == 1
    tail = tr.t >= tr.cusp_times[0] - 1e-12
    assert tr.duration - tr.cusp_times[0] == pytest.approx(2 * math.sqrt(length / 0.5), rel=1e-6)
    assert np.all(tr.v[tail][1:] <= 0.0) and tr.v[-1] == pytest.approx(0.0, abs=1e-12)
    assert tr.x[-1] == pytest.approx(2.0 - length, abs=1e-9)
    acc = np.abs(np.diff(tr.v[tail]) / np.diff(tr.t[tail]))
    assert acc.max() <= 0.5 * (1 + 1e-6)
