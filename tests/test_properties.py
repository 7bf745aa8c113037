"""Property tests over random worlds: whenever ``solve`` says ok, the guarantee holds
(clearance by shapely on dense samples, C0/C1, end points, headings); whenever it says
infeasible, the message names a place.

Default profile: a handful of worlds for CI. Long run by hand:
``HYPOTHESIS_PROFILE=long pytest tests/test_properties.py``.
"""

from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridplan import solve, world_from_dict
from hybridplan.world.generators import random_world

settings.register_profile(
    "ci", max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "long", max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@given(
    seed=st.integers(0, 10_000),
    n=st.integers(0, 16),
    margin=st.sampled_from([0.0, 0.1, 0.2, 0.35]),
    radius=st.sampled_from([0.0, 0.1, 0.25]),
    lam=st.sampled_from([0.5, 10.0, 100.0]),
    method=st.sampled_from(["pwb", "pwl"]),
)
def test_ok_means_safe_and_continuous(seed, n, margin, radius, lam, method):
    import shapely
    from shapely.geometry import box

    w = world_from_dict(
        random_world(seed, n_obstacles=n, margin=margin, robot_radius=radius, lam=lam)
    )
    res = solve(w, method=method, route="graph", track=True)
    if res.status != "ok":
        assert res.status == "infeasible" and ("near (" in res.message or "cell" in res.message)
        return
    pts = res.curve.sample(300)
    d = shapely.distance(shapely.points(pts), box(*w.bounds).exterior)
    if w.obstacles:
        d = np.minimum(d, shapely.distance(shapely.points(pts), w.obstacle_region))
    assert d.min() >= w.clearance - 1e-6
    assert np.all(shapely.contains_xy(box(*w.bounds), pts))
    assert np.allclose(pts[0], w.start.xy) and np.allclose(pts[-1], w.goal.xy, atol=1e-7)
    if method == "pwb":
        c0, c1 = res.curve.continuity_residuals()
        assert c0 < 1e-7 and c1 < 1e-6
        # headings: the first/last leg leaves/reaches the pose along its yaw (limit tangent)
        P = res.curve.control_points
        for pose, a, b in (
            (w.start, P[0, 1] - P[0, 0], P[0, 2] - P[0, 1]),
            (w.goal, P[-1, 2] - P[-1, 1], P[-1, 1] - P[-1, 0]),
        ):
            if pose.yaw is None:
                continue
            t = a if np.linalg.norm(a) > 1e-9 else b
            err = np.remainder(np.arctan2(t[1], t[0]) - pose.yaw + np.pi, 2 * np.pi) - np.pi
            assert abs(err) < 1e-4
    v = np.asarray(res.trajectory.v)
    assert v.max() <= w.robot.max_speed * (1 + 1e-4)
