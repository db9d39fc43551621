"""OMPL's sampling planners in a Reeds-Shepp space, with the same footprint check, for comparison runs.

Needs the ``ompl`` package (a test and benchmark dependency). The validity checker is our exact footprint
test, called from OMPL through Python, as a Python user of OMPL would have it.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drlplan.io.bag import directions_from_motion
from drlplan.planning.metrics import path_metrics
from drlplan.world.collision import FootprintChecker

OMPL_PLANNERS = ("AORRTC", "RRTstar", "BITstar")


def ompl_available() -> bool:
    """True when the ``ompl`` Python package can be imported."""
    try:
        import ompl.base  # noqa: F401
    except ImportError:
        return False
    return True


def plan_with_ompl(name: str, grid, vehicle, start, goal, time_limit: float, seed: int = 0) -> dict:
    """Plan with OMPL planner ``name`` for ``time_limit`` seconds; returns status, time, length, cusps."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    radius = vehicle.min_turning_radius
    space = ob.ReedsSheppStateSpace(radius)
    xmin, xmax, ymin, ymax = grid.extent
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, xmin)
    bounds.setHigh(0, xmax)
    bounds.setLow(1, ymin)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    checker = FootprintChecker(grid, vehicle)

    def valid(state) -> bool:
        return not checker.collides(np.array([[state.getX(), state.getY(), state.getYaw()]]))[0]

    setup.setStateValidityChecker(valid)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(min(0.5 * grid.resolution, 0.1) / max(space.getMaximumExtent(), 1e-9))
    s, g = space.allocState(), space.allocState()
    for state, pose in ((s, start), (g, goal)):
        state.setX(pose[0])
        state.setY(pose[1])
        state.setYaw(pose[2])
    setup.setStartAndGoalStates(s, g, 1e-3)
    setup.setPlanner(getattr(og, name)(info))
    t0 = time.perf_counter()
    solved = setup.solve(time_limit)
    elapsed = time.perf_counter() - t0
    if not solved or not setup.haveExactSolutionPath():
        return {"planner": f"ompl-{name}", "status": "no_path", "time_s": elapsed}
    path = setup.getSolutionPath()
    path.interpolate(max(2, int(math.ceil(path.length() / 0.05))))
    poses = np.array([[path.getState(i).getX(), path.getState(i).getY(), path.getState(i).getYaw()]
                      for i in range(path.getStateCount())])
    metrics = path_metrics(np.column_stack([poses, directions_from_motion(poses)]))
    return {"planner": f"ompl-{name}", "status": "success", "time_s": elapsed, "length": path.length(),
            "cusps": metrics["cusps"]}
