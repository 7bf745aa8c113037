"""Post-smooth a plan made with OMPL's own API (your planner, your validity checker).

Run: ``python scripts/smooth_ompl_plan.py worlds/sparse.yaml [--out out_smooth]``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import shapely

import hybridplan as hp


def disc_checker(ob, si, world: hp.World):
    """A user's own validity checker (an ``ob.StateValidityChecker`` subclass, shapely-based):
    the reference point keeps ``safety_margin + robot size`` from obstacles and bounds."""

    class DiscChecker(ob.StateValidityChecker):
        def __init__(self):
            super().__init__(si)
            self.region = world.obstacle_region
            self.world = world
            self.r = world.clearance

        def isValid(self, state) -> bool:  # noqa: N802 (OMPL's name)
            return _valid(self, state)

    return DiscChecker()


def _valid(chk, state) -> bool:
    x, y = state.getX(), state.getY()
    xmin, ymin, xmax, ymax = chk.world.bounds
    if not (xmin + chk.r <= x <= xmax - chk.r and ymin + chk.r <= y <= ymax - chk.r):
        return False
    return chk.world.obstacles == () or bool(
        shapely.distance(shapely.Point(x, y), chk.region) >= chk.r
    )


def plan_with_ompl(world: hp.World, seconds: float = 1.0, seed: int = 1):
    """Plan with OMPL directly (RRTConnect on SE2) and return its PathGeometric states."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    ou.RNG.setSeed(seed)
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0, world.bounds[0])
    b.setLow(1, world.bounds[1])
    b.setHigh(0, world.bounds[2])
    b.setHigh(1, world.bounds[3])
    space.setBounds(b)
    ss = og.SimpleSetup(space)
    checker = disc_checker(ob, ss.getSpaceInformation(), world)
    ss.setStateValidityChecker(checker)
    start, goal = space.allocState(), space.allocState()
    for st, pose in ((start, world.start), (goal, world.goal)):
        st.setX(pose.x)
        st.setY(pose.y)
        st.setYaw(math.remainder(pose.yaw or 0.0, 2 * math.pi))
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    ss.solve(seconds)
    if not ss.haveExactSolutionPath():
        raise SystemExit("OMPL found no path")
    ss.simplifySolution(0.5)
    path = ss.getSolutionPath()
    path.interpolate(50)
    return hp.smooth(path, world)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("world")
    ap.add_argument("--out", default="out_smooth")
    args = ap.parse_args()
    world = hp.load_world(args.world)
    res = plan_with_ompl(world)
    print(res.summary())
    written, companion = hp.write_result(res, Path(args.out) / "result.json")
    print(f"wrote {written}" + (f" and {companion}" if companion else ""))


if __name__ == "__main__":
    main()
