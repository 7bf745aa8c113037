"""Exports of a plan: CSV and nav_msgs/Path files read back, OMPL paths in the caller's space."""

from __future__ import annotations

import csv
import json
import math

import factory
import numpy as np
import pytest
import yaml

import hybridplan as hp
from hybridplan.cli import main
from hybridplan.errors import HybridPlanError
from hybridplan.interop.exports import _directions, read_export, write_export
from hybridplan.resultfile import read_arrays


@pytest.fixture(scope="module")
def solved():
    world = factory.build(factory.one_square())
    res = hp.solve(world, route="graph")
    assert res.ok, res.message
    return world, res


def test_csv_round_trip(tmp_path, solved):
    _, res = solved
    p = write_export(res, tmp_path / "t.csv")
    with p.open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "x", "y", "yaw", "v", "kappa", "direction"]
    assert len(rows) - 1 == len(res.trajectory.t)
    back = read_export(p)
    for k in ("t", "x", "y", "yaw", "v", "kappa"):
        np.testing.assert_array_equal(back[k], getattr(res.trajectory, k))
    np.testing.assert_array_equal(back["direction"], 1.0)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_nav_path_round_trip(tmp_path, solved, suffix):
    _, res = solved
    p = write_export(res, tmp_path / f"path{suffix}")
    text = p.read_text()
    msg = json.loads(text) if suffix == ".json" else yaml.safe_load(text)
    assert msg["header"]["frame_id"] == "map"
    tr = res.trajectory
    assert len(msg["poses"]) == len(tr.t)
    for ps, x, y, yaw in list(zip(msg["poses"], tr.x, tr.y, tr.yaw, strict=True))[::25]:
        q = ps["pose"]["orientation"]
        assert q["x"] == 0 and q["y"] == 0
        assert q["z"] ** 2 + q["w"] ** 2 == pytest.approx(1.0, abs=1e-15)
        assert ps["pose"]["position"] == {"x": x, "y": y, "z": 0.0}
        # REP-103: yaw about +z, counter-clockwise from +x
        assert math.atan2(2 * q["w"] * q["z"], 1 - 2 * q["z"] ** 2) == pytest.approx(
            math.remainder(yaw, 2 * math.pi), abs=1e-12
        )
    back = read_export(p)
    np.testing.assert_array_equal(back["x"], tr.x)
    np.testing.assert_array_equal(back["y"], tr.y)
    d = np.remainder(back["yaw"] - tr.yaw + math.pi, 2 * math.pi) - math.pi
    assert np.abs(d).max() < 1e-12
    np.testing.assert_allclose(back["t"], tr.t, atol=1e-9)


def test_direction_is_the_sign_of_v_kept_through_stops():
    v = np.array([0.0, 0.5, 0.2, 0.0, -0.3, -0.1, 0.0, 0.0, 0.4])
    np.testing.assert_array_equal(_directions(v), [1, 1, 1, 1, -1, -1, -1, -1, 1])


def test_export_refuses_unknown_format_and_missing_trajectory(tmp_path, solved):
    _, res = solved
    with pytest.raises(HybridPlanError, match="unknown format"):
        write_export(res, tmp_path / "t.txt")
    no_track = hp.solve(solved[0], route="graph", track=False)
    with pytest.raises(HybridPlanError, match="no trajectory"):
        write_export(no_track, tmp_path / "t.csv")


def test_cli_writes_several_exports(tmp_path):
    w = factory.write(tmp_path / "w.yaml", factory.one_square())
    out = tmp_path / "out"
    files = [tmp_path / "a.csv", tmp_path / "b.yaml", tmp_path / "c.json"]
    args = ["solve", str(w), "--route", "graph", "--out", str(out), "--no-plot"]
    for f in files:
        args += ["--export", str(f)]
    assert main(args) == 0
    x = read_arrays(out / "result.npz")["trajectory_x"]
    for f in files:
        back = read_export(f)
        np.testing.assert_allclose(back["x"], x, rtol=0, atol=1e-9)


def test_cli_unknown_export_format_writes_nothing(tmp_path, capsys):
    w = factory.write(tmp_path / "w.yaml", factory.one_square())
    out = tmp_path / "out"
    assert main(["solve", str(w), "--out", str(out), "--export", str(tmp_path / "p.xml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "p.xml" in err[0]
    assert not out.exists()


# --------------------------------------------------------------------------- OMPL


def _space_information(kind, world, checker_cls):
    from ompl import base as ob

    space = ob.SE2StateSpace() if kind == "se2" else ob.RealVectorStateSpace(2)
    b = ob.RealVectorBounds(2)
    xmin, ymin, xmax, ymax = world.bounds
    b.setLow(0, xmin)
    b.setLow(1, ymin)
    b.setHigh(0, xmax)
    b.setHigh(1, ymax)
    space.setBounds(b)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(checker_cls(si, world, kind))
    si.setup()
    return si


def _checker_class():
    from ompl import base as ob

    class ClearanceChecker(ob.StateValidityChecker):
        """The caller's own check: the point keeps the world's clearance (shapely distances)."""

        def __init__(self, si, world, kind):
            super().__init__(si)
            self.world, self.kind = world, kind

        def isValid(self, state):  # noqa: N802 - OMPL's name
            if self.kind == "se2":
                p = (state.getX(), state.getY())
            else:
                p = (state[0], state[1])
            d = self.world.distance_to_obstacles(np.array([p]))[0]
            return bool(d >= self.world.clearance - 1e-6)

    return ClearanceChecker


@pytest.mark.parametrize("kind", ["se2", "real2"])
def test_to_ompl_path_is_valid_in_the_callers_space(solved, kind):
    world, res = solved

    def run():
        si = _space_information(kind, world, _checker_class())
        path = res.to_ompl(si, spacing=0.05)
        n = path.getStateCount()
        pts = []
        for i in range(n):
            s = path.getState(i)
            pts.append((s.getX(), s.getY(), s.getYaw()) if kind == "se2" else (s[0], s[1]))
        return path.check(), n, np.array(pts), path.length()

    ok, n, pts, length = run()
    assert ok
    assert n >= res.curve.length / 0.05
    steps = np.hypot(*np.diff(pts[:, :2], axis=0).T)
    assert steps.max() <= 0.05 * 1.01
    np.testing.assert_allclose(pts[0, :2], world.start.xy, atol=1e-12)
    np.testing.assert_allclose(pts[-1, :2], world.goal.xy, atol=1e-12)
    if kind == "se2":
        # headings along the curve: the start and goal yaw, and the chord directions between
        assert pts[0, 2] == pytest.approx(world.start.yaw, abs=1e-6)
        assert pts[-1, 2] == pytest.approx(world.goal.yaw, abs=1e-6)
        chord = np.arctan2(*np.diff(pts[:, 1::-1], axis=0).T)
        err = np.remainder(chord - pts[:-1, 2] + math.pi, 2 * math.pi) - math.pi
        assert np.abs(err).max() < 0.1
    else:
        assert length == pytest.approx(res.curve.length, rel=1e-3)


def test_to_ompl_refuses_other_spaces_and_bad_spacing(solved):
    from ompl import base as ob

    _, res = solved

    def run():
        si = ob.SpaceInformation(ob.RealVectorStateSpace(3))
        with pytest.raises(HybridPlanError, match="state space"):
            res.to_ompl(si)
        si2 = ob.SpaceInformation(ob.SE2StateSpace())
        with pytest.raises(HybridPlanError, match="spacing"):
            res.to_ompl(si2, spacing=0.0)

    run()
