"""Compiling the stack's kernels before runs whose compute counts (Nav2's configure step)."""

from __future__ import annotations

import functools

import numpy as np

from drlplan.nav.runner import LOCAL_PLANNERS, TRACKERS, NavConfig, navigate
from drlplan.planning import warm_up as warm_up_planners
from drlplan.vehicle import get_vehicle
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import Scenario


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel of a control cycle and of the local planners,
    by driving a few seconds of a tiny run with each tracker and local planner; the first cycles of a run
    afterwards cost what later ones do (without this, loading the cycle's kernels put some 20 ms into the
    first cycles of a process's first run: a short run's p99).

    Call it once per process before runs whose compute is measured (``drlplan navigate`` and ``bench nav``
    do); later calls return at once.
    """
    warm_up_planners()
    car = get_vehicle("default")
    data = np.zeros((80, 80), dtype=np.int8)
    data[30:50, 46:50] = 100
    grid = OccupancyGrid(data, 0.05, source="<warm-up>")
    toy = Scenario("warm-up", grid, (0.6, 2.0, 0.0), (3.4, 2.0, 0.0), car, 0, None)
    for tracker in TRACKERS:
        for local in LOCAL_PLANNERS:
            navigate(toy, NavConfig(knowledge="none", tracker=tracker, local_planner=local, time_limit=2.0))
