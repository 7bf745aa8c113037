"""Plausible ranges of the world's numbers, conflicts between them, array-likes, headings
given in degrees and unknown keys (issues 17 and 20)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from factory import base, square

from hybridplan.errors import WorldError
from hybridplan.world.model import world_from_dict
from hybridplan.world.ranges import RANGES, Range, check_range

#: Where each world key of the table lives in a description, and a value inside its range
#: that the 10 m x 6 m box of ``factory.base`` accepts.
WORLD_KEYS = {
    "safety_margin": (("safety_margin",), 0.3),
    "robot.radius": (("robot", "radius"), 0.1),
    "robot.wheelbase": (("robot", "wheelbase"), 1.0),
    "robot.max_speed": (("robot", "max_speed"), 2.0),
    "robot.max_steering_deg": (("robot", "max_steering_deg"), 30.0),
    "robot.max_accel": (("robot", "max_accel"), 1.0),
    "robot.max_lat_accel": (("robot", "max_lat_accel"), 1.0),
    "robot.max_steering_rate_deg": (("robot", "max_steering_rate_deg"), 90.0),
    "smoother.lambda": (("smoother", "lambda"), 5.0),
}


def _with(keys, value, **over):
    d = base(**over)
    m = d
    for k in keys[:-1]:
        m = m.setdefault(k, {})
    m[keys[-1]] = value
    return d


def _outside(r: Range) -> list[float]:
    """Values just outside ``r`` (on each finite side)."""
    out = []
    for bound, sign, is_open in ((r.low, -1, r.low_open), (r.high, 1, r.high_open)):
        step = max(abs(bound) * 1e-6, 1e-9)
        out.append(bound if is_open else bound + sign * step)
    return out


@pytest.mark.parametrize("key", sorted(WORLD_KEYS))
def test_every_world_key_is_refused_outside_its_range(key):
    keys, good = WORLD_KEYS[key]
    world_from_dict(_with(keys, good))  # inside: accepted
    rng = RANGES[key]
    for bad in _outside(rng):
        with pytest.raises(WorldError) as e:
            world_from_dict(_with(keys, bad), source="w.yaml")
        msg = str(e.value)
        assert msg.startswith("w.yaml: ") and f"'{key}'" in msg, msg
        # the value is named, and the range (or, at a bound, the rule "must be > 0")
        assert f"{bad:g}" in msg or repr(bad) in msg, msg


def test_the_message_names_the_range_and_whether_it_is_a_judgement():
    with pytest.raises(
        WorldError,
        match=r"'robot.wheelbase': 25 is outside the plausible "
        r"range \[0.01, 20\] m",
    ):
        world_from_dict(_with(("robot", "wheelbase"), 25.0))
    with pytest.raises(WorldError, match=r"outside the range \(0, 90\) deg"):
        check_range("w", "robot.max_steering_deg", 90.0)


def test_coordinates_and_world_size_have_ranges():
    with pytest.raises(WorldError, match=r"'bounds\[2\]': 1000000 is outside"):
        world_from_dict(base(bounds=[0.0, 0.0, 1e6, 6.0]))
    with pytest.raises(WorldError, match=r"'bounds \(height\)': 0.005 is outside"):
        world_from_dict(base(bounds=[0.0, 0.0, 10.0, 0.005], start=[1, 0.002], goal=[9, 0.002]))
    with pytest.raises(WorldError, match=r"'obstacles\[0\]\[1\]\[0\]': 200000 is outside"):
        world_from_dict(base(obstacles=[[[4, 2], [2e5, 2], [4, 4]]]))


def test_a_margin_wider_than_the_world_is_named_as_such():
    with pytest.raises(WorldError, match="leaves no free space in a 10 m x 6 m world"):
        world_from_dict(base(safety_margin=3.0))
    with pytest.raises(WorldError, match="robot size = 3.1 m"):
        world_from_dict(base(safety_margin=0.1, robot={"radius": 3.0}))


def test_a_turning_radius_larger_than_the_world_is_named_as_such():
    # 10 m x 6 m: diagonal 11.66 m. Wheelbase 10 m at 35 degrees turns on a 14.3 m radius.
    with pytest.raises(WorldError) as e:
        world_from_dict(_with(("robot", "wheelbase"), 10.0))
    msg = str(e.value)
    assert "turning radius is 14.28 m" in msg and "diagonal of 11.66 m" in msg, msg
    assert "cannot turn within the world" in msg
    # a tiny steering limit does the same
    with pytest.raises(WorldError, match="turning radius"):
        world_from_dict(_with(("robot", "max_steering_deg"), 0.5))
    # and a radius that fits is accepted: 1 m wheelbase, R = 1.43 m
    assert world_from_dict(_with(("robot", "wheelbase"), 1.0)).robot.wheelbase == 1.0


def test_numpy_arrays_and_scalars_are_accepted_as_numbers_and_lists():
    plain = base(
        obstacles=[square(4.0, 2.0, 2.0)],
        robot={"footprint": [[0.3, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.3, -0.1]]},
    )
    arrays = dict(plain)
    arrays["bounds"] = np.array(plain["bounds"])
    arrays["start"] = np.array(plain["start"], dtype=np.float32)
    arrays["goal"] = tuple(plain["goal"])
    arrays["obstacles"] = np.array(plain["obstacles"])  # (1, 4, 2)
    arrays["robot"] = {
        "footprint": np.array(plain["robot"]["footprint"]),
        "max_speed": np.float64(1.5),
        "wheelbase": np.int64(1),
    }
    arrays["safety_margin"] = np.float32(0.25)
    a, b = world_from_dict(plain), world_from_dict(arrays)
    assert a.bounds == b.bounds and a.start == b.start and a.goal == b.goal
    assert all(np.array_equal(p, q) for p, q in zip(a.obstacles, b.obstacles, strict=True))
    assert np.array_equal(a.robot.footprint, b.robot.footprint)
    assert b.robot.max_speed == 1.5 and b.robot.wheelbase == 1.0
    assert b.safety_margin == pytest.approx(0.25)


@pytest.mark.parametrize("bad", [np.bool_(True), np.array(1.0), np.array(["a", "b"]), "1.0"])
def test_what_is_not_a_number_is_still_refused(bad):
    with pytest.raises(WorldError, match="'robot.max_speed'"):
        world_from_dict(_with(("robot", "max_speed"), bad))


@pytest.mark.parametrize("key", ["start", "goal"])
def test_a_yaw_in_degrees_is_refused_naming_key_and_unit(key):
    x = 1.0 if key == "start" else 9.0
    with pytest.raises(WorldError) as e:
        world_from_dict(base(**{key: [x, 3.0, 90.0]}), source="w.yaml")
    msg = str(e.value)
    assert f"key '{key}[2]'" in msg and "90" in msg and "rad" in msg and "degrees" in msg, msg
    # within [-2 pi, 2 pi]: accepted, wrapped to (-pi, pi]
    w = world_from_dict(base(**{key: [x, 3.0, 1.5 * math.pi]}))
    assert getattr(w, key).yaw == pytest.approx(-0.5 * math.pi)


def test_all_unknown_keys_are_reported_at_once_with_the_closest_valid_key():
    d = base(safety_margn=0.2, robot={"wheel_base": 0.35, "max_sped": 1.0, "colour": "red"})
    d["smoother"] = {"lamda": 3}
    with pytest.raises(WorldError) as e:
        world_from_dict(d, source="w.yaml")
    msg = str(e.value)
    for bad, near in (
        ("safety_margn", "safety_margin"),
        ("robot.wheel_base", "wheelbase"),
        ("robot.max_sped", "max_speed"),
        ("smoother.lamda", "lambda"),
    ):
        assert f"'{bad}' (did you mean {near}?)" in msg, msg
    assert "'robot.colour'" in msg and "colour' (did you mean" not in msg
    assert msg.startswith("w.yaml: unknown keys ")


def test_the_ranges_table_is_well_formed():
    for key, r in RANGES.items():
        assert r.low < r.high, key
        assert r.contains((r.low + r.high) / 2), key
