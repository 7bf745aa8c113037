"""A factory of small canonical worlds, shared by the tests.

Each function returns a fresh world description (a ``dict`` in the world-file format); pass it
to :func:`build` for a validated :class:`~hybridplan.world.model.World`, or to :func:`write` for a
YAML file. All worlds use margin 0.2 m and the default point robot unless stated.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from hybridplan.world.model import World, world_from_dict

ROOT = Path(__file__).resolve().parents[1]
WORLDS_DIR = ROOT / "worlds"
DATA_DIR = Path(__file__).resolve().parent / "data"

#: The bundled example worlds (worlds/*.yaml), for tests that mean every one of them.
BUNDLED = sorted(WORLDS_DIR.glob("*.yaml"))


def bundled(*names: str) -> list[Path]:
    """The bundled worlds of those names (e.g. ``bundled("sparse", "office")``), checked to
    exist: a test names the worlds it means instead of relying on their alphabetical order."""
    paths = [WORLDS_DIR / f"{n}.yaml" for n in names]
    missing = [str(p) for p in paths if not p.is_file()]
    assert not missing, f"no bundled world {missing}"
    return paths


def square(x0: float, y0: float, side: float) -> list[list[float]]:
    """Axis-aligned square with lower-left corner (x0, y0), CCW."""
    return rect(x0, y0, x0 + side, y0 + side)


def rect(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    """Axis-aligned rectangle, CCW."""
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def base(**over: Any) -> dict[str, Any]:
    """A 10 m x 6 m empty box, start (1, 3, 0), goal (9, 3, 0); keywords override keys."""
    d: dict[str, Any] = {
        "name": "box",
        "bounds": [0.0, 0.0, 10.0, 6.0],
        "obstacles": [],
        "start": [1.0, 3.0, 0.0],
        "goal": [9.0, 3.0, 0.0],
        "safety_margin": 0.2,
        "smoother": {"lambda": 10.0},
    }
    d.update(copy.deepcopy(over))
    return d


def empty_box() -> dict[str, Any]:
    """No obstacles at all."""
    return base(name="empty_box")


def one_square() -> dict[str, Any]:
    """One 2 m square in the middle, between start and goal."""
    return base(name="one_square", obstacles=[square(4.0, 2.0, 2.0)])


def two_squares_gap(gap: float = 1.0) -> dict[str, Any]:
    """Two 2 m squares one above the other with a vertical gap of ``gap`` [m] at y = 3."""
    lo, hi = 3.0 - gap / 2, 3.0 + gap / 2
    return base(
        name="two_squares_gap",
        obstacles=[rect(4.0, lo - 2.0, 6.0, lo), rect(4.0, hi, 6.0, hi + 2.0)],
        start=[1.0, 3.0, 0.0],
        goal=[9.0, 3.0, 0.0],
    )


def l_shape() -> dict[str, Any]:
    """Two overlapping rectangles whose union is an L (merged, then split into convex parts)."""
    return base(
        name="l_shape",
        obstacles=[rect(4.0, 1.0, 5.0, 4.5), rect(4.0, 1.0, 7.5, 2.0)],
    )


#: A U-shaped (non-convex) polygon, 8 vertices, CCW, opening upwards.
U_POLYGON = [
    [4.0, 1.0],
    [7.0, 1.0],
    [7.0, 4.0],
    [6.2, 4.0],
    [6.2, 1.8],
    [4.8, 1.8],
    [4.8, 4.0],
    [4.0, 4.0],
]


def non_convex() -> dict[str, Any]:
    """A single non-convex (U-shaped) obstacle."""
    return base(name="non_convex", obstacles=[U_POLYGON], goal=[9.0, 5.0, 0.0])


def past_bounds() -> dict[str, Any]:
    """An obstacle sticking out of the bottom bound, and one lying entirely outside."""
    return base(
        name="past_bounds",
        obstacles=[rect(4.0, -2.0, 6.0, 2.0), rect(20.0, 20.0, 21.0, 21.0)],
    )


def footprint_robot() -> dict[str, Any]:
    """The one-square world with a car-like rectangular footprint (circumradius 0.474 m)."""
    return base(
        name="footprint_robot",
        obstacles=[square(4.0, 2.0, 2.0)],
        robot={"footprint": [[-0.1, -0.15], [0.45, -0.15], [0.45, 0.15], [-0.1, 0.15]]},
    )


#: Every canonical world, by name.
ALL = {
    f.__name__: f
    for f in (
        empty_box,
        one_square,
        two_squares_gap,
        l_shape,
        non_convex,
        past_bounds,
        footprint_robot,
    )
}


def build(data: dict[str, Any], source: str = "<dict>") -> World:
    """Validate ``data`` into a World."""
    return world_from_dict(data, source=source)


def write(path: Path, data: Any) -> Path:
    """Write ``data`` as YAML to ``path`` and return the path."""
    path = Path(path)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
