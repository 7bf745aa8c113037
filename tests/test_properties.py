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
from oracle import assert_safe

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
    data = random_world(seed, n_obstacles=n, margin=margin, robot_radius=radius, lam=lam)
    w = world_from_dict(data)
    res = solve(w, method=method, route="graph", track=True)
    if res.status != "ok":
        assert res.status == "infeasible" and ("near (" in res.message or "cell" in res.message)
        return
    assert_safe(data, res.curve)
    v = np.asarray(res.trajectory.v)
    assert v.max() <= w.robot.max_speed * (1 + 1e-4)
