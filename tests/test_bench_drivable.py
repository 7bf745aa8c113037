"""The drivable benchmark's own checker measures what it says (closed-form peak curvature
against finite differences, cusp counting, clearances, C1 and cusp checks), and its section
runs through the dispatcher on two random-heading worlds."""

from __future__ import annotations

import csv
import math
import subprocess
import sys

import numpy as np
import pytest
from factory import ROOT

sys.path.insert(0, str(ROOT / "scripts" / "bench"))
import drivable  # noqa: E402
import measured  # noqa: E402


def _fd_peak(P: np.ndarray, n: int = 20001) -> float:
    """Peak curvature by central finite differences of densely evaluated points."""
    t = np.linspace(0.0, 1.0, n)
    h = t[1] - t[0]
    best = 0.0
    for p0, p1, p2 in P:
        B = (1 - t)[:, None] ** 2 * p0 + 2 * ((1 - t) * t)[:, None] * p1 + (t**2)[:, None] * p2
        d1 = (B[2:] - B[:-2]) / (2 * h)
        d2 = (B[2:] - 2 * B[1:-1] + B[:-2]) / h**2
        k = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
        best = max(best, float(k.max()))
    return best


def test_peak_curvature_matches_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(30):
        P = rng.uniform(-2, 2, size=(3, 3, 2))
        exact = drivable.peak_curvature(P)
        fd = _fd_peak(P)
        assert exact >= fd * (1 - 1e-6)  # the exact peak is never below a sampled one
        assert exact == pytest.approx(fd, rel=2e-3)  # and the samples come close to it


def test_peak_curvature_of_a_straight_and_a_circle_like_segment():
    line = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]])
    assert drivable.peak_curvature(line) == 0.0
    # symmetric quadratic: peak at t = 1/2, curvature |a x b| / (2 |(a + b) / 2|^3)
    P = np.array([[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]])
    assert drivable.peak_curvature(P) == pytest.approx(2.0 / (2 * 1.0**3))


def test_count_cusps_forward_reverse_forward():
    x = np.concatenate(
        [np.linspace(0, 1, 11), np.linspace(1, 0.5, 6)[1:], np.linspace(0.5, 2, 16)[1:]]
    )
    poses = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])  # heading +x throughout
    assert drivable.count_cusps(poses) == 2
    assert drivable.count_cusps(poses[:11]) == 0


def test_clearances_inside_outside_and_bounds():
    class W:
        bounds = (0.0, 0.0, 10.0, 10.0)
        obstacles = [np.array([[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]])]

    region = drivable.obstacles_region(W)
    d = drivable.clearances(W, region, np.array([[5.0, 5.0], [5.0, 3.0], [0.5, 5.0], [11, 5]]))
    assert d[0] < 0 and d[3] < 0
    assert d[1] == pytest.approx(1.0) and d[2] == pytest.approx(0.5)


def test_check_pwb_flags_a_kink_and_accepts_a_cusp():
    class Pose:
        def __init__(self, yaw):
            self.yaw = yaw

    class Robot:
        kappa_max = 2.0

    class W:
        bounds = (-10.0, -10.0, 10.0, 10.0)
        obstacles = []
        clearance = 0.1
        start, goal = Pose(0.0), Pose(0.0)
        robot = Robot()

    # forward along +x to (2, 0), then reverse back along -x to (0, 0): a cusp, heading +x
    P = np.array([[[0, 0], [1, 0], [2, 0]], [[2, 0], [1, 0], [0, 0]]], dtype=float)
    out = drivable.check_pwb(W, None, P, np.array([1, -1]))
    assert out["smooth_ok"] and out["kappa_ok"] and out["cusp_cos"] == pytest.approx(-1.0)
    # the same two segments in one gear: a reversal inside a gear is not C1
    out = drivable.check_pwb(W, None, P, np.array([1, 1]))
    assert not out["smooth_ok"]
    assert out["heading_err"] == pytest.approx(math.pi)


def test_measured_tables_format():
    base = {"status": "ok", "reason": "", "margin": 0.2, "n_cusps": 0}
    vals = dict(path_length=10.0, execution_time=11.0, max_deviation=0.1, mean_deviation=0.01)
    vals |= dict(max_curvature=float("inf"), min_clearance=0.2, min_footprint_clearance=0.15)
    rs = [
        {"world": "w", "method": m, "tracker": t, **base, **vals}
        for m in ("pwl", "pwb")
        for t in measured.TRACKERS
    ]
    lines = measured.tables(rs)
    assert any(
        ln.startswith("| w | PWL | 10.00 | 11.0 / 11.0 |") and "corners" in ln for ln in lines
    )
    assert "| w | 0.100 | 0.100 | 0.150 | 0.150 |" in lines


def test_drivable_section_runs_on_two_worlds(tmp_path):
    out = tmp_path / "d"
    argv = ["--only", "drivable", "--drivable-worlds", "2", "--drivable-first", "4", "--out", out]
    p = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "bench"), *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "failed" not in p.stdout, p.stdout
    with open(out / "drivable.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["seed"]) for r in rows] == [4, 5]
    for r in rows:
        assert r["ompl_ok"] in ("True", "False")
        if r["status"] == "ok":  # what ok promises, by the bench's own checks
            assert r["kappa_ok"] == "True" and r["clear_ok"] == "True" and r["smooth_ok"] == "True"
            assert r["drive_touch"] == "False"
    assert "ok where OMPL found a route" in p.stdout
