"""Fuzz: mutated bundled worlds through ``hybridplan validate`` and ``hybridplan solve``.

A seeded mutator changes one to three things in a bundled world (a key dropped or misspelled,
a value swapped for a string, NaN, infinity, a huge, tiny, zero or negative number, a number
scaled by 0.5 to 1.5, a broken polygon, a pose moved) and runs the command line in-process on
it. Every case must end with exit status 0, 2, 3 or 4, without a traceback and without any
warning (``HYBRIDPLAN_DEBUG=1`` makes the CLI list every Python warning it caught, and lets an
internal error raise); a path reported ok must pass the independent oracle against the mutated
world as written.

``python tests/test_fuzz.py [N]`` runs N cases and prints the figures (outcomes by exit
status, slowest case).
"""

from __future__ import annotations

import copy
import json
import random
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from factory import WORLDS_DIR  # noqa: E402
from oracle import check  # noqa: E402

from hybridplan.cli import main  # noqa: E402

N_CASES = 250
CHUNK = 25
# polygon worlds (a map world names its map relative to its own folder, not the case's)
BASES = {
    p.stem: d
    for p in sorted(WORLDS_DIR.glob("*.yaml"))
    if "map" not in (d := yaml.safe_load(p.read_text()))
}
NUMBERS = [
    float("nan"),
    float("inf"),
    -float("inf"),
    1.0e308,
    -1.0e308,
    1.0e30,
    1.0e-300,
    0.0,
    -1.0,
    -0.5,
    1000.0,
    90.0,
    7,
    True,
    None,
    "abc",
    "1.0",
    [],
    [1.0, 2.0],
    {"a": 1},
]


def _leaves(d, path=()):
    """Paths to every scalar in ``d`` (dicts and lists walked)."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _leaves(v, (*path, i))
    else:
        yield path


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def _misspell(rng: random.Random, key: str) -> str:
    i = rng.randrange(len(key))
    op = rng.choice(["drop", "double", "swap", "upper"])
    if op == "drop" and len(key) > 1:
        return key[:i] + key[i + 1 :]
    if op == "swap" and i + 1 < len(key):
        return key[:i] + key[i + 1] + key[i] + key[i + 2 :]
    if op == "upper":
        return key.upper()
    return key[:i] + key[i] + key[i:]


def _section(rng: random.Random, d: dict) -> tuple[dict, str]:
    """A mapping of ``d`` (top level, robot or smoother) and one of its keys."""
    maps = [d] + [v for v in d.values() if isinstance(v, dict) and v]
    m = rng.choice(maps)
    return m, rng.choice(list(m))


def _break_polygon(rng: random.Random, poly: list) -> list:
    op = rng.choice(["two", "dup", "bowtie", "line", "empty", "3d", "string", "huge"])
    if op == "two":
        return poly[:2]
    if op == "dup":
        return [poly[0]] * len(poly)
    if op == "bowtie" and len(poly) >= 4:
        return [poly[0], poly[2], poly[1], poly[3], *poly[4:]]
    if op == "line":
        return [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]
    if op == "empty":
        return []
    if op == "3d":
        return [[*poly[0], 1.0], *poly[1:]]
    if op == "string":
        return [poly[0], "x", *poly[2:]]
    return [[x * 1e12, y * 1e12] for x, y in poly]


def mutate(seed: int) -> tuple[str, dict, list[str]]:
    """A mutated copy of a bundled world: (base name, description, what was changed)."""
    rng = random.Random(seed)
    name = rng.choice(sorted(BASES))
    d = copy.deepcopy(BASES[name])
    done = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        ops = ["number", "number", "number", "scale", "scale", "drop", "misspell", "polygon"]
        op = rng.choice([*ops, "pose"])
        if op == "scale":  # a plausible change: some number of the world times 0.5 to 1.5
            paths = [p for p in _leaves(d) if isinstance(_get(d, p), float)]
            path = rng.choice(paths)
            f = round(rng.uniform(0.5, 1.5), 3)
            _get(d, path[:-1])[path[-1]] *= f
            done.append(f"{'.'.join(map(str, path))}*={f}")
        elif op == "number":
            paths = [p for p in _leaves(d) if p[0] != "name"]
            path = rng.choice(paths)
            value = rng.choice(NUMBERS)
            _get(d, path[:-1])[path[-1]] = copy.deepcopy(value)
            done.append(f"{'.'.join(map(str, path))}={value!r}")
        elif op == "drop":
            m, k = _section(rng, d)
            del m[k]
            done.append(f"drop {k}")
        elif op == "misspell":
            m, k = _section(rng, d)
            m[_misspell(rng, k)] = m.pop(k)
            done.append(f"misspell {k}")
        elif op == "polygon" and d.get("obstacles"):
            i = rng.randrange(len(d["obstacles"]))
            d["obstacles"][i] = _break_polygon(rng, d["obstacles"][i])
            done.append(f"break obstacles[{i}]")
        elif op == "pose":
            key = rng.choice(["start", "goal"])
            xmin, ymin, xmax, ymax = BASES[name]["bounds"]
            pose = [rng.uniform(xmin - 1, xmax + 1), rng.uniform(ymin - 1, ymax + 1)]
            if rng.random() < 0.5:
                pose.append(rng.uniform(-7.0, 7.0))
            d[key] = pose
            done.append(f"{key}={[round(v, 2) for v in pose]}")
    return name, d, done


def _curve(result: dict):
    c = result["curve"]
    if c["type"] == "pwb":
        return SimpleNamespace(
            control_points=np.asarray(c["control_points"]), directions=c.get("directions")
        )
    return SimpleNamespace(points=np.asarray(c["points"]))


def run_case(seed: int, tmp: Path, capsys) -> dict:
    """Validate and solve one mutated world; returns what happened (problems listed)."""
    name, data, done = mutate(seed)
    path = tmp / f"case{seed}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp / f"out{seed}"
    rec = {"seed": seed, "world": name, "mutations": done, "problems": []}
    t0 = time.perf_counter()
    for cmd in (
        ["validate", str(path)],
        ["solve", str(path), "--route", "graph", "--no-track", "--no-plot", "--out", str(out)],
    ):
        code = main(cmd)
        err = capsys.readouterr().err
        rec[cmd[0]] = code
        if code not in (0, 2, 3, 4):
            rec["problems"].append(f"{cmd[0]} exit {code}: {err.strip()[:300]}")
        if "Traceback" in err or "warning" in err.lower():
            rec["problems"].append(f"{cmd[0]} stderr: {err.strip()[:300]}")
        if code == 2 and err.count("\n") != 1:
            rec["problems"].append(f"{cmd[0]}: {err.count(chr(10))} lines on stderr")
    rec["time"] = time.perf_counter() - t0
    if rec["validate"] == 2 and rec["solve"] != 2:
        rec["problems"].append("validate refused a world that solve accepted")
    if rec["solve"] == 0:
        result = json.loads((out / "result.json").read_text())
        rep = check(data, _curve(result))
        if not rep.ok:
            rec["problems"].append(f"oracle: {rep.problems}")
    elif rec["solve"] == 2 and out.exists() and any(out.iterdir()):
        rec["problems"].append("invalid input, yet something was written")
    return rec


@pytest.fixture
def debug_cli(monkeypatch):
    monkeypatch.setenv("HYBRIDPLAN_DEBUG", "1")  # list caught warnings, raise internal errors


@pytest.mark.parametrize("first", range(0, N_CASES, CHUNK))
def test_mutated_worlds_end_cleanly(first, tmp_path, capsys, debug_cli):
    recs = [run_case(s, tmp_path, capsys) for s in range(first, first + CHUNK)]
    bad = [r for r in recs if r["problems"]]
    assert not bad, json.dumps(bad, indent=1)[:4000]


def test_the_hanging_inputs_of_issue_20_are_refused_at_load(tmp_path, capsys):
    for world, keys, value in (
        ("sparse", ("robot", "wheelbase"), 1.0e308),
        ("parking", ("smoother", "lambda"), 1.0e30),
    ):
        d = copy.deepcopy(BASES[world])
        d[keys[0]][keys[1]] = value
        path = tmp_path / f"{world}.yaml"
        path.write_text(yaml.safe_dump(d))
        assert main(["validate", str(path)]) == 2
        err = capsys.readouterr().err
        assert f"'{keys[0]}.{keys[1]}'" in err and "plausible range" in err, err


class _Capture:
    """Stands in for pytest's capsys when run as a script: collects what goes to stderr."""

    def __init__(self) -> None:
        self.parts: list[str] = []

    def write(self, text: str) -> int:
        self.parts.append(text)
        return len(text)

    def flush(self) -> None:
        pass

    def readouterr(self) -> SimpleNamespace:
        text, self.parts = "".join(self.parts), []
        return SimpleNamespace(err=text)


def _figures(n: int) -> None:
    import os
    import tempfile
    from collections import Counter

    os.environ["HYBRIDPLAN_DEBUG"] = "1"
    cap, real = _Capture(), sys.stderr
    recs = []
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        sys.stderr = cap
        try:
            recs = [run_case(s, Path(d), cap) for s in range(n)]
        finally:
            sys.stderr = real
        wall = time.perf_counter() - t0
    slow = max(recs, key=lambda r: r["time"])
    print(f"{n} cases ({2 * n} runs) in {wall:.1f} s")
    print("validate exit:", dict(sorted(Counter(r["validate"] for r in recs).items())))
    print("solve exit:   ", dict(sorted(Counter(r["solve"] for r in recs).items())))
    print(
        f"slowest: seed {slow['seed']} ({slow['world']}: {slow['mutations']}) "
        f"{slow['time']:.2f} s, solve exit {slow['solve']}"
    )
    print("cases with problems:", [(r["seed"], r["problems"]) for r in recs if r["problems"]])


if __name__ == "__main__":
    _figures(int(sys.argv[1]) if len(sys.argv) > 1 else N_CASES)


#: Option values for the option fuzz: valid, in the wrong case, and invalid.
OPTION_VALUES = {
    "--method": ["pwb", "PWL", "pwb-nl", "foo", ""],
    "--route": ["graph", "OMPL", "nope"],
    "--planner": ["rrtconnect", "RRTstar", "foo"],
    "--space": ["se2", "reedsshepp", "dubins", "xyz"],
    "--time-limit": ["0.5", "0", "-1", "nan", "inf", "1e9", "abc"],
    "--seed": ["0", "7", "-5", "2147483647", "1.5", "abc"],
    "--kind": ["merged", "triangular", "square"],
    "--lambda": ["0", "10", "1e30", "-1", "nan"],
    "--lookahead": ["adaptive", "paper", "far"],
    "--lookahead-distance": ["0.5", "0", "-2", "inf"],
    "--polytopes": ["eroded", "paper", "round"],
    "--deadline": ["30", "0", "-1", "nan", "1e9"],
}


def test_option_sets_end_cleanly(tmp_path, capsys):
    """Random option sets on a bundled world (the OMPL planner kept short): exit 0, 2, 3 or
    4; an invalid option is one line and writes nothing; an ok result passes the oracle."""
    rng = random.Random(20)
    world = WORLDS_DIR / "sparse.yaml"
    for case in range(40):
        opts = rng.sample(sorted(OPTION_VALUES), rng.choice([1, 2, 3]))
        args = [a for o in opts for a in (o, rng.choice(OPTION_VALUES[o]))]
        if "--method" in opts and args[args.index("--method") + 1] == "pwb-nl":
            args += ["--no-track"]  # the nonlinear baseline is slow; its timing is not fuzzed
        out = tmp_path / f"o{case}"
        code = main(["solve", str(world), "--no-plot", "--time-limit", "0.2", *args, "--out",
                     str(out)])  # fmt: skip
        err = capsys.readouterr().err
        paper = "--polytopes" in opts and args[args.index("--polytopes") + 1] == "paper"
        if code == 1 and paper:  # the paper's polytopes keep no margin: the check says so
            assert "independent check failed" in err, (args, err)
            continue
        assert code in (0, 2, 3, 4), (args, code, err)
        assert "Traceback" not in err, (args, err)
        if code == 2:
            assert len(err.strip().splitlines()) == 1 and not out.exists(), (args, err)
        if code == 0:
            d = json.loads((out / "result.json").read_text())
            assert d["status"] == "ok"
            rep = check(world, SimpleNamespace(
                control_points=np.asarray(d["curve"]["control_points"]),
                directions=np.asarray(d["curve"]["directions"]),
            ) if d["curve"]["type"] == "pwb" else SimpleNamespace(
                points=np.asarray(d["curve"]["points"])))  # fmt: skip
            assert not rep.problems, (args, rep.problems)
