"""The pure-pursuit loop on Python floats drives exactly as the NumPy loop it replaced.

``drive_reference.py`` keeps the old loop; :func:`drive_reference.track_reference` runs
``track`` with it. Every drive here is compared float for float (``np.array_equal`` on the
times, poses, speeds and steering angles; the flags, the stops and the reference samples
equal): the bundled worlds, a 30-gate slalom, gear paths with cusps (saved solver paths and a
hand-built three-point turn), every look-ahead rule, a fixed look-ahead distance, a followed
TOPPRA speed profile, a steering-rate limit and time-outs. The scalar helpers are checked
against the NumPy expressions they stand for on random inputs, ties and edge cases included,
and the drive metrics' distance to the curve against its former code.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from drive_reference import ad_distance, ad_speed, ad_stop_lookahead, track_reference
from drive_reference import bezier_distance as bezier_distance_reference
from drive_reference import bicycle_step as bicycle_step_reference
from drive_reference import distance_left as distance_left_reference
from drive_reference import first_beyond as first_beyond_reference
from test_gears_drive import three_point_turn

import hybridplan as hp
from hybridplan.curves import BezierCurve
from hybridplan.evaluation.metrics import distance_to_curve
from hybridplan.timing import time_parameterize
from hybridplan.tracking.drive import GearReference
from hybridplan.tracking.lookahead import TIGHT, AdaptiveLookahead
from hybridplan.tracking.pure_pursuit import track
from hybridplan.tracking.scan import (
    ReferenceSearch,
    StopDistance,
    first_beyond,
    interp,
    nearest,
    window_max,
)
from hybridplan.tracking.vehicle import bicycle_step_xy
from hybridplan.world.generators import slalom_world
from hybridplan.world.model import Robot, load_world, world_from_dict

ROOT = Path(__file__).resolve().parents[1]
# worlds/maps/ holds a ROS map description (read through a world's ``map:`` key), not a world
WORLDS = sorted(
    p
    for p in {*ROOT.glob("worlds/*.yaml"), *ROOT.glob("worlds/**/*.yaml")}
    if p.parent.name != "maps"
)
GEAR_CASES = json.loads((Path(__file__).parent / "data" / "gear_drive_cases.json").read_text())
RULES = [
    dict(lookahead="adaptive"),
    dict(lookahead="tight"),
    dict(lookahead="paper"),
    dict(lookahead="paper", lookahead_distance=0.5),
    dict(lookahead="adaptive", lookahead_distance=0.8),
    dict(lookahead=AdaptiveLookahead(lookahead_time=0.6, min_distance=0.5, max_distance=2.0)),
]


def assert_same_drive(curve, robot, **kw):
    """``track`` and the reference loop give the same run, float for float."""
    new, old = track(curve, robot, **kw), track_reference(curve, robot, **kw)
    for k in ("t", "x", "y", "yaw", "v", "steer", "reference"):
        a, b = getattr(new, k), getattr(old, k)
        assert a.dtype == b.dtype and np.array_equal(a, b), k
    assert (new.reached_goal, new.timed_out) == (old.reached_goal, old.timed_out)
    assert new.stop_times == old.stop_times
    return new


def solved(world, **kw):
    res = hp.solve(world, route="graph", track=False, **kw)
    assert res.status == "ok", (world.name, res.status)
    return res.curve


@pytest.fixture(scope="module")
def slalom30():
    world = world_from_dict(slalom_world(30))
    return world, solved(world)


@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.stem)
def test_bundled_worlds_drive_identically(path):
    world = load_world(path)
    curve = solved(world)
    assert_same_drive(curve, world.robot)
    assert_same_drive(curve, world.robot, lookahead="paper")


@pytest.mark.parametrize("kw", RULES, ids=str)
def test_slalom_drives_identically_with_every_rule(slalom30, kw):
    world, curve = slalom30
    tk = assert_same_drive(curve, world.robot, **kw)
    assert len(tk.t) > 300  # a real drive, not a stop at the start


def test_slalom_followed_speed_profile_and_steering_rate(slalom30):
    world, curve = slalom30
    robot = replace(world.robot, max_steering_rate=math.radians(60.0))
    traj = time_parameterize(curve, robot)
    for kw in (dict(), dict(lookahead="paper"), dict(lookahead="tight")):
        assert_same_drive(curve, robot, trajectory=traj, follow_speed_profile=True, **kw)


@pytest.mark.parametrize("seed", sorted(GEAR_CASES["cases"])[:6])
def test_gear_paths_with_cusps_drive_identically(seed):
    c = GEAR_CASES["cases"][seed]
    world = world_from_dict(c["world"])
    curve = BezierCurve(np.array(c["control_points"]), c["directions"])
    assert curve.n_cusps >= 1
    traj = time_parameterize(curve, world.robot)
    for kw in (*RULES, dict(trajectory=traj, follow_speed_profile=True)):
        tk = assert_same_drive(curve, world.robot, **kw)
        assert len(tk.stop_times) >= 1 or not tk.reached_goal


def test_three_point_turn_with_rate_limit_profile_and_timeouts():
    curve = three_point_turn()
    for robot in (Robot(), Robot(max_steering_rate=math.radians(90.0)), Robot(max_accel=None)):
        traj = time_parameterize(curve, robot)
        for kw in (*RULES, dict(trajectory=traj, follow_speed_profile=True)):
            tk = assert_same_drive(curve, robot, **kw)
            assert len(tk.stop_times) == 2 or not tk.reached_goal
        for timeout in (0.35, 3.0):  # stopped in the first gear, and at a later one
            assert assert_same_drive(curve, robot, timeout=timeout).timed_out


# --- the scalar helpers against the NumPy expressions they replace ----------------------


def test_nearest_is_numpy_argmin_ties_included():
    rng = np.random.default_rng(0)
    for _ in range(300):
        ref = rng.normal(size=(40, 2)).round(rng.integers(0, 3))  # rounding makes ties
        p = rng.normal(size=2).round(1)
        lo = int(rng.integers(0, 30))
        hi = int(rng.integers(lo + 1, 41))
        want = lo + int(np.argmin(np.sum((ref[lo:hi] - p) ** 2, axis=1)))
        assert nearest(ref[:, 0].tolist(), ref[:, 1].tolist(), lo, hi, *p.tolist()) == want
    xs, ys = [0.0, 1.0, -1.0, 1.0], [0.0, 0.0, 0.0, 0.0]  # two samples at the same distance
    assert nearest(xs, ys, 1, 4, 0.0, 0.0) == 1


def test_first_beyond_matches_the_chunked_numpy_search():
    rng = np.random.default_rng(1)
    for _ in range(300):
        ref = np.cumsum(rng.normal(scale=0.1, size=(int(rng.integers(1, 150)), 2)), axis=0)
        p = ref[int(rng.integers(0, len(ref)))] + rng.normal(scale=0.05, size=2)
        idx = int(rng.integers(0, len(ref) + 2))
        # a distance that is exactly one of the sample distances, or a random one
        d = np.linalg.norm(ref - p, axis=1)
        dist = float(rng.choice(d)) if rng.random() < 0.5 else float(rng.uniform(0, 3))
        want = first_beyond_reference(ref, idx, p, dist)
        assert first_beyond(ref[:, 0].tolist(), ref[:, 1].tolist(), idx, *p.tolist(), dist) == want


def test_window_max_is_the_slice_max():
    rng = np.random.default_rng(2)
    for n in (1, 2, 5, 17, 100):
        v = rng.random(n).round(2)
        for w in (1, 2, 3, 8, 15, 16, 17, 40, 200):
            got = window_max(v, w)
            assert got == [float(v[i : i + w].max()) for i in range(n)]


def test_interp_is_numpy_interp():
    rng = np.random.default_rng(3)
    for _ in range(400):
        n = int(rng.integers(1, 12))
        xp = np.sort(rng.integers(0, 8, size=n) * 0.25 + rng.random() * 1e-3)  # duplicates
        fp = np.cumsum(rng.random(n))
        xs = np.concatenate([xp, rng.uniform(-1, 3, 10), [np.nan, -np.inf, np.inf]])
        for x in xs.tolist():
            want = float(np.interp(x, xp, fp))
            got = interp(x, xp.tolist(), fp.tolist())
            assert got == want or (math.isnan(got) and math.isnan(want)), (x, xp, fp)


def test_bicycle_step_is_the_numpy_sinc_step():
    rng = np.random.default_rng(4)
    for _ in range(3000):
        pose = rng.normal(scale=5.0, size=3)
        v = float(rng.choice([0.0, -0.5, 1.0, rng.uniform(-1, 1)]))
        steer = float(rng.choice([0.0, -0.6, 0.6, rng.uniform(-1.2, 1.2), 1e-12]))
        dt = float(rng.choice([0.1, 0.05, rng.uniform(0.01, 1)]))
        want = bicycle_step_reference(pose, v, steer, dt, 0.35)
        got = bicycle_step_xy(*pose.tolist(), v, steer, dt, 0.35)
        assert np.array_equal(np.array(got), want)


def test_stop_distance_is_the_numpy_distance_left():
    rng = np.random.default_rng(5)
    for _ in range(100):
        K = int(rng.integers(2, 60))
        ref = np.cumsum(rng.normal(scale=0.1, size=(K, 2)), axis=0)
        ref[int(rng.integers(0, K))] = ref[0]  # a repeated sample: a zero-length chord
        tangent = np.array([math.cos(th := rng.uniform(-3, 3)), math.sin(th)])
        g = GearReference(ref=ref, direction=1, v_limit=1.0, last=True, end_tangent=tangent)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
        left = StopDistance(ref, g.tangent())
        for _ in range(20):
            idx = int(rng.integers(0, K))
            pose = np.r_[ref[idx] + rng.normal(scale=0.1, size=2), 0.0]
            assert left(idx, *pose[:2].tolist()) == distance_left_reference(g, arc, idx, pose)


def test_reference_search_skips_only_samples_that_cannot_be_the_nearest():
    rng = np.random.default_rng(6)
    for trial in range(200):
        n = int(rng.integers(1, 80))
        steps = rng.normal(scale=0.1, size=(n, 2))
        if trial % 3 == 0:  # hairpins: the path comes back next to itself
            steps[n // 2 :] *= -1
        ref = np.cumsum(steps, axis=0).round(int(rng.integers(1, 4)))  # ties, repeated points
        width = int(rng.integers(1, 30))
        search = ReferenceSearch(ref, len(ref), width, head=int(rng.integers(1, 6)))
        for _ in range(20):
            idx = int(rng.integers(0, len(ref)))
            hi = min(len(ref), idx + int(rng.integers(1, width + 1)))
            p = ref[int(rng.integers(0, len(ref)))] + rng.normal(scale=rng.choice([0, 0.01, 1]))
            want = idx + int(np.argmin(np.sum((ref[idx:hi] - p) ** 2, axis=1)))
            assert search.nearest(idx, hi, *p.tolist()) == want


def test_distance_to_curve_is_the_former_computation(slalom30):
    world, curve = slalom30
    tk = track(curve, world.robot)
    rng = np.random.default_rng(7)
    P = curve.control_points
    for X in (
        np.c_[tk.x, tk.y],  # the driven positions
        rng.uniform(world.bounds[:2], world.bounds[2:], size=(3000, 2)),
        P.reshape(-1, 2),  # on the curve and on the control polygon
    ):
        assert np.array_equal(distance_to_curve(curve, X), bezier_distance_reference(P, X))


def test_adaptive_rule_formulas_are_the_former_ones():
    rng = np.random.default_rng(8)
    rules = (AdaptiveLookahead(), TIGHT, AdaptiveLookahead(lookahead_time=0.3, max_distance=5.0))
    for ad in rules:
        for robot in (Robot(), Robot(wheelbase=0.9, max_steering=math.radians(25.0))):
            for _ in range(500):
                v, r, left = rng.uniform(-1.5, 1.5), rng.exponential(2.0), rng.normal(0.5, 1.0)
                v_lim = float(rng.choice([0.5, 1.0]))
                assert ad.speed(v_lim, r, left, robot) == ad_speed(ad, v_lim, r, left, robot)
                assert ad.distance(v, robot) == ad_distance(ad, v, robot)
                got = ad.stop_lookahead(v, left, robot)
                assert got == ad_stop_lookahead(ad, v, left, robot)


def test_stop_distance_norms_without_vecdot(monkeypatch):
    """NumPy before 2.0 has no ``vecdot`` (the package allows 1.24): the row-by-row dot
    product gives the same chord norms."""
    from hybridplan.tracking.scan import StopDistance

    rng = np.random.default_rng(3)
    ref = np.cumsum(rng.normal(size=(200, 2)), axis=0)
    tangent = np.array([1.0, 0.0])
    with_vecdot = StopDistance(ref, tangent).norms
    monkeypatch.delattr(np, "vecdot", raising=False)
    assert not hasattr(np, "vecdot")
    assert StopDistance(ref, tangent).norms == with_vecdot
