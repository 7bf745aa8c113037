"""result.json and its companion file: what each holds, round trips through
:func:`hybridplan.read_result` (curve, arrays, the exporters and OMPL on a loaded result),
clear errors for bad files, and the exit status of every ``solve`` outcome."""

from __future__ import annotations

import json

import numpy as np
import pytest
from factory import DATA_DIR, WORLDS_DIR

import hybridplan as hp
from hybridplan.cli import EXIT_CODES, EXIT_TIMEOUT, build_parser, main
from hybridplan.curves import BezierCurve, Polyline
from hybridplan.interop.exports import read_export, write_export
from hybridplan.result import FORMAT_VERSION, ResultError
from hybridplan.resultfile import companion_path, dumps, read_arrays, read_result, write_result
from hybridplan.timing import Trajectory
from hybridplan.tracking.pure_pursuit import Tracking

SPARSE = WORLDS_DIR / "sparse.yaml"


@pytest.fixture(scope="module")
def solved():
    """A real solve of a bundled world with timing and tracking (the graph route)."""
    res = hp.solve(hp.load_world(WORLDS_DIR / "office.yaml"), route="graph")
    assert res.ok and res.trajectory is not None and res.tracking is not None
    return res


@pytest.fixture
def written(solved, tmp_path):
    path, companion = write_result(solved, tmp_path / "result.json")
    return solved, path, companion


def test_result_json_keeps_summaries_and_the_companion_the_samples(written):
    res, path, companion = written
    assert companion == tmp_path_npz(path) and companion.is_file()
    d = json.loads(path.read_text())
    assert d["format_version"] == FORMAT_VERSION and d["version"] == hp.__version__
    tr, tk = d["trajectory"], d["tracking"]
    assert tr["samples"] == len(res.trajectory.t) and tk["samples"] == len(res.tracking.t)
    assert tr["duration"] == pytest.approx(res.trajectory.duration, rel=1e-11)
    assert tr["peak_speed"] == pytest.approx(np.abs(res.trajectory.v).max(), rel=1e-11)
    assert tk["peak_steering"] == pytest.approx(np.abs(res.tracking.steer).max(), rel=1e-11)
    assert tk["reached_goal"] is bool(res.tracking.reached_goal)
    # no list of samples is left in result.json
    assert not [k for k, v in {**tr, **tk}.items() if isinstance(v, list) and len(v) > 10]
    a = read_arrays(companion)
    for part, obj in (("trajectory", res.trajectory), ("tracking", res.tracking)):
        for k, v in obj.arrays().items():
            assert np.array_equal(a[f"{part}_{k}"], v), (part, k)
            assert a[f"{part}_{k}"].dtype == np.float64


def tmp_path_npz(path):
    return path.with_suffix(".npz")


def test_read_result_gives_back_what_was_written(written):
    res, path, _ = written
    back = read_result(path)
    assert back.to_dict() == json.loads(path.read_text())
    assert isinstance(back.curve, BezierCurve)
    file_curve = np.array(json.loads(path.read_text())["curve"]["control_points"])
    assert np.array_equal(back.curve.control_points, file_curve)
    assert np.allclose(back.curve.control_points, res.curve.control_points, rtol=1e-11, atol=1e-12)
    assert np.array_equal(back.curve.directions, res.curve.directions)
    assert isinstance(back.trajectory, Trajectory) and isinstance(back.tracking, Tracking)
    for k, v in res.trajectory.arrays().items():
        assert np.array_equal(getattr(back.trajectory, k), v), k
    for k, v in res.tracking.arrays().items():
        assert np.array_equal(getattr(back.tracking, k), v), k
    assert back.trajectory.duration == res.trajectory.duration
    assert back.tracking.reached_goal == res.tracking.reached_goal
    assert back.trajectory.cusp_times == res.trajectory.cusp_times
    assert len(back.cell_polygons) == len(res.cell_polygons) > 0 and back.cells == res.cells
    # the geometry comes back from the companion file exactly, not rounded
    assert all(
        np.array_equal(a, b) for a, b in zip(back.cell_polygons, res.cell_polygons, strict=True)
    )
    assert np.array_equal(back.route, res.route)
    assert len(back.regions) == len(res.regions) > 0
    assert all(np.array_equal(a, b) for a, b in zip(back.regions, res.regions, strict=True))
    content = json.loads(path.read_text())
    assert not {"cells", "route"} & set(content) and "regions" not in content["metrics"]
    assert content["geometry"] == {
        "cells": len(res.cell_polygons),
        "route_points": len(res.route),
        "regions": len(res.regions),
    }
    assert back.summary().splitlines()[:3] == res.summary().splitlines()[:3]
    # writing the loaded result again gives the same files
    again, companion = write_result(back, path.with_name("again.json"))
    assert again.read_text() == path.read_text()
    assert companion.read_bytes() == path.with_suffix(".npz").read_bytes()


def test_exporters_work_on_a_loaded_result(written, tmp_path):
    res, path, _ = written
    back = read_result(path)
    write_export(res, tmp_path / "a.csv")
    write_export(back, tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()
    assert np.array_equal(read_export(tmp_path / "b.csv")["x"], res.trajectory.x)


def test_to_ompl_works_on_a_loaded_result(written):
    from ompl import base as ob

    res, path, _ = written
    space = ob.RealVectorStateSpace(2)
    b = ob.RealVectorBounds(2)
    b.setLow(-100.0)
    b.setHigh(100.0)
    space.setBounds(b)
    si = ob.SpaceInformation(space)
    si.setup()
    a, c = res.to_ompl(si), read_result(path).to_ompl(si)
    assert a.getStateCount() == c.getStateCount() > 2
    pa = [(s[0], s[1]) for s in a.getStates()]
    pc = [(s[0], s[1]) for s in c.getStates()]
    assert np.allclose(pa, pc, atol=1e-9)


def test_without_the_companion_file_the_summaries_stay(written):
    _, path, companion = written
    content = json.loads(path.read_text())
    back = read_result(path, arrays=False)
    assert back.trajectory is None and back.tracking is None
    assert back.summaries["trajectory"]["samples"] == content["trajectory"]["samples"]
    assert back.cell_polygons == [] and back.route is None and back.regions == []
    assert back.summaries["geometry"] == content["geometry"]
    assert back.to_dict() == content
    companion.unlink()
    assert read_result(path).to_dict() == content
    with pytest.raises(hp.HybridPlanError, match="holds only|no trajectory"):
        write_export(read_result(path), path.with_name("t.csv"))


def test_a_polyline_result_without_tracking_has_a_companion_of_its_geometry(tmp_path):
    res = hp.solve(hp.load_world(SPARSE), method="pwl", route="graph", track=False)
    path = tmp_path / "r.json"
    companion_path(path).write_bytes(b"stale")  # from an earlier run
    assert write_result(res, path) == (path, companion_path(path))
    arrays = read_arrays(path)
    assert not any(k.startswith(("trajectory_", "tracking_")) for k in arrays)
    assert {"route", "cells_xy", "cells_offsets"} <= set(arrays)
    back = read_result(path)
    assert isinstance(back.curve, Polyline) and np.array_equal(
        back.curve.points, np.array(json.loads(path.read_text())["curve"]["points"])
    )
    assert back.to_dict() == json.loads(path.read_text())
    assert np.array_equal(back.route, res.route) and len(back.cell_polygons) == len(res.cells)


def test_a_result_without_arrays_has_no_companion(tmp_path):
    res = hp.Result("infeasible", "no cells", "pwb")
    path = tmp_path / "r.json"
    companion_path(path).write_bytes(b"stale")  # from an earlier run
    assert write_result(res, path) == (path, None)
    assert not companion_path(path).exists()
    assert read_result(path).to_dict() == json.loads(path.read_text()) == res.to_dict()


def test_a_failed_result_round_trips(tmp_path):
    res = hp.solve(hp.load_world(DATA_DIR / "infeasible_gap.yaml"), route="graph")
    assert res.status == "infeasible" and res.curve is None
    path, companion = write_result(res, tmp_path / "result.json")
    back = read_result(path)
    assert back.status == "infeasible" and back.curve is None and companion is None
    assert back.message == res.message and back.to_dict() == json.loads(path.read_text())


def test_infinities_come_back_as_floats():
    res = hp.Result("ok", "m", "pwb", metrics={"max_curvature": np.inf, "gap": [-np.inf, 1.0]})
    d = res.to_dict()
    assert d["metrics"] == {"max_curvature": "inf", "gap": ["-inf", 1.0]}
    back = hp.Result.from_dict(json.loads(dumps(d)))
    assert back.metrics["max_curvature"] == np.inf and back.metrics["gap"][0] == -np.inf
    assert back.to_dict() == d


def test_the_text_of_any_content_parses_to_its_rounded_values():
    from hybridplan.result import _jsonable

    content = {
        "floats": np.array([[2.0, -0.0, np.inf], [np.nan, -np.inf, 1e-300]]),
        "ragged": [np.zeros((3, 2)), np.ones((4, 2)) / 3.0],
        "ints": np.arange(3),
        "bools": [True, False],
        "mixed": [1, 2.5, None, "inf"],
        "empty": [[], np.zeros((0, 2)), {}],
        "scalars": {"a": np.float64(1 / 3), "b": np.int64(7), "c": np.bool_(True), "d": 1e22},
        "rows": [{"x": 0.1 + 0.2, "y": [np.float32(0.5)]}],
    }
    text = dumps(content)
    assert json.loads(text) == _jsonable(content)
    assert '"floats": [[2.0,-0.0,"inf"],[null,"-inf",1e-300]]' in text


def test_the_text_is_json_and_keys_one_a_line(written):
    res, path, _ = written
    text = path.read_text()
    assert json.loads(text) == res.to_dict() and text.endswith("}\n")
    lines = text.splitlines()
    assert lines[1] == f' "format_version": {FORMAT_VERSION},'
    assert any(line.startswith('  "control_points": [[[') for line in lines)


def test_the_companion_of_another_run_is_refused(written, tmp_path):
    res, path, companion = written
    other = hp.solve(hp.load_world(SPARSE), route="graph")
    _, other_companion = write_result(other, tmp_path / "other.json")
    companion.write_bytes(other_companion.read_bytes())
    with pytest.raises(ResultError, match="does not belong to"):
        read_result(path)


@pytest.mark.parametrize(
    "content, needle",
    [
        ("{not json", "not JSON"),
        ('{"status": "ok", "message": "", "method": "pwb"}', "format_version"),
        ('{"format_version": 1, "status": "ok", "message": "", "method": "pwb"}', "1"),
        ('{"format_version": 3, "status": "fine", "message": "", "method": "pwb"}', "'fine'"),
        ('{"format_version": 3, "message": "", "method": "pwb"}', "'status'"),
        (
            '{"format_version": 3, "status": "ok", "message": "", "method": "pwb", '
            '"curve": {"type": "spline"}}',
            "'spline'",
        ),
        (
            '{"format_version": 3, "status": "ok", "message": "", "method": "pwb", '
            '"curve": {"type": "pwb", "control_points": [[1, 2]]}}',
            "control_points",
        ),
        ("[]", "object"),
    ],
)
def test_a_bad_result_file_names_file_and_key(tmp_path, content, needle):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ResultError, match=needle) as e:
        read_result(path)
    assert str(path) in str(e.value)


def test_missing_files_are_named(tmp_path):
    with pytest.raises(ResultError, match="no such result file"):
        read_result(tmp_path / "none.json")
    with pytest.raises(ResultError, match="no such companion file"):
        read_arrays(tmp_path / "none.json")
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    with pytest.raises(ResultError, match="not a result companion file"):
        read_arrays(tmp_path / "x.npz")


def test_the_cli_writes_the_pair_that_read_result_reads(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["solve", str(SPARSE), "--route", "graph", "--no-plot", "--out", str(out), "--json"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert printed == (out / "result.json").read_text()
    back = read_result(out / "result.json")
    assert back.to_dict() == json.loads(printed) and back.trajectory is not None


# ------------------------------------------------------------------------- exit statuses


def test_a_deadline_that_runs_out_exits_5(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["solve", str(SPARSE), "--deadline", "1e-9", "--no-plot", "--out", str(out)])
    assert code == EXIT_TIMEOUT == 5
    err = capsys.readouterr().err
    assert "timeout" in err and "deadline" in err and "Traceback" not in err
    assert read_result(out / "result.json").status == "timeout"


def test_help_lists_every_exit_status():
    text = build_parser().format_help()
    for code, what in EXIT_CODES.items():
        assert f"  {code:<4} {what}" in text
    assert len(set(EXIT_CODES)) == len(EXIT_CODES) == 7
