"""The closed loop: scan -> costmap -> planners -> tracker -> safety gate -> one simulator step.

The parts are small classes in the spirit of Nav2's servers, each with its parameters and defaults:

* a :class:`~drlplan.nav.route.RouteServer` (global planner): the policy's route, the two-way search or the
  grid route on the whole costmap (:mod:`drlplan.nav.route`), falling back in that order.
* :class:`WindowPlanner` (local planner): the two-way search (or one-way Hybrid A*) on a square window of the
  costmap around the car, toward the goal if it lies inside, else toward the route's pose ``lookahead``
  metres ahead of the car (or the nearest free one before it); certified paths with gear directions.
* a tracker (:mod:`drlplan.nav.pure_pursuit`, :mod:`drlplan.nav.stanley`, its distances scaled with the car),
  the :class:`~drlplan.nav.safety.SafetyGate`, and the goal and progress checkers.

:func:`navigate` runs one robot of :class:`~drlplan.sim.simulator.NavSim` (car, lidar, exact swept collision)
at its ``dt``. The local path is replanned from the car at once when the tracker or the gate stops it, when
it strays more than ``off_path_tolerance`` from the path, when new lethal cells touch the rest of the path,
or when the path ends short of the goal. Every ``replan_period`` (Nav2's 1 Hz) and when less than
``replan_remaining`` is left, it is replanned *stitched*: the car keeps the next ``stitch_time`` of its path
and the new plan starts where that ends; a stitched plan replaces the old one only when it is shorter by
``switch_gain`` (cusps counted as a car length), so the car does not dither between manoeuvres. The global
route is replanned when it is blocked in the costmap or a local plan fails. When the progress checker fires
(or ``local_failures`` plans fail in a row) the recoveries run in Nav2's order: back up (straight, away from
the last gear, if the gate allows), double the window (with four times the search's expansions), replan
the global route; progress afterwards starts them over. A run ends in ``success``, ``collision``,
``timeout`` or ``stuck`` (no progress, or no plan, after every recovery).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from drlplan.errors import InputError
from drlplan.nav.appearing import AppearingObstacles
from drlplan.nav.costmap import (Costmap, CostmapGrid, CostmapParams, distance_window_nb, hidden_obstacles,
                                 lidar_geometry)
from drlplan.nav.footprint import SweptFootprint
from drlplan.nav.pure_pursuit import RegulatedPurePursuit
from drlplan.nav.route import GridRoute, PolicyRoute, RouteServer, SearchRoute, past
from drlplan.nav.safety import GATED, GoalChecker, ProgressChecker, SafetyGate
from drlplan.nav.stanley import Stanley
from drlplan.nav.tracker import BLOCKED, Command, Tracker
from drlplan.planning import PlannerParams, make_planner
from drlplan.sim.config import SimConfig
from drlplan.sim.simulator import NavSim, throttle_for
from drlplan.vehicle import Vehicle
from drlplan.world.collision import exact_collides_cells, exact_hits, exact_inputs
from drlplan.world.distance_field import DistanceField
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import Scenario
from drlplan.world.sweep import path_sweep_hits

TRACKERS = {"pure-pursuit": RegulatedPurePursuit, "stanley": Stanley}
GLOBAL_PLANNERS = ("policy", "search")
LOCAL_PLANNERS = ("two-way", "hybrid-astar")
RECOVERIES = 3  # back up, wider window, global replan
ESCALATION = 4  # expansions of a standing car's plan to the goal after failed ones, over the one before
SUCCESS, COLLISION, TIMEOUT, STUCK = "success", "collision", "timeout", "stuck"


class WindowPlanner:
    """Local planner: a search in a square window of the costmap around the car (see the module docstring).

    :param vehicle: the car.
    :param planner: ``two-way`` (the paper's) or ``hybrid-astar`` (the ablation).
    :param window: side of the square window (m).
    :param lookahead: how far along the route (m) the window's target lies.
    :param max_iterations: expansions per local plan, all its tries together (a count, not a time, so that a
        run does not depend on how busy the machine is). The default keeps a plan within Nav2's 20 Hz budget
        (50 ms) on one core. Few window plans of the two-way search need more (2 % in mazes without a map,
        where some aim at targets they cannot reach in the window); when one runs out, the runner falls
        back: the route's next source (for the goal, when the car stands after two failed plans, one with
        four times the expansions), the recoveries (whose wider window gets four times as many).
    :param max_planning_time: a wall-clock cap above that (seconds).
    :param bare: the car without the planning margin ``vehicle`` may carry: plans start with it when the
        car stands closer than the margin to something.
    """

    def __init__(self, vehicle: Vehicle, planner: str = "two-way", window: float = 8.0, lookahead: float = 3.0,
                 max_iterations: int = 3_000, max_planning_time: float = 20.0, bare: Vehicle | None = None):
        self.vehicle = vehicle
        self.bare = vehicle if bare is None else bare
        self.planner = planner
        self.window = float(window)
        self.lookahead = float(lookahead)
        self.params = PlannerParams(max_iterations=max_iterations, max_planning_time=max_planning_time)
        #: Expansions of the last :meth:`plan_any`, all its searches together.
        self.expansions = 0

    def crop(self, costmap: Costmap, centre, scale: float = 1.0) -> CostmapGrid:
        """The window (its side times ``scale``) of the costmap around ``centre`` as a grid with its own
        distance field (the window's edge is its border, so no plan leaves it)."""
        res = costmap.frame.resolution
        h, w = costmap.lethal.shape
        half = int(math.ceil(scale * self.window / 2 / res))
        col, row = costmap.world.world_to_cell(centre[0], centre[1])
        c0, c1 = max(int(col) - half, 0), min(int(col) + half, w)
        r0, r1 = max(int(row) - half, 0), min(int(row) + half, h)
        lethal = np.ascontiguousarray(costmap.lethal[r0:r1, c0:c1])
        dist = np.empty(lethal.shape)
        grow = 0 if math.isinf(costmap.cap) else int(math.ceil(costmap.cap / res))
        distance_window_nb(lethal, dist, 0, lethal.shape[0] - 1, 0, lethal.shape[1] - 1, grow, res, costmap.cap)
        dist.setflags(write=False)
        origin = (costmap.frame.origin_x + c0 * res, costmap.frame.origin_y + r0 * res, 0.0)
        data = np.where(lethal, 100, 0).astype(np.int8)
        return CostmapGrid(data, res, origin, "local window", DistanceField(dist, res, origin[:2]))

    def target(self, grid: CostmapGrid, route: np.ndarray, pose, goal, scale: float = 1.0) -> np.ndarray | None:
        """The pose the window plan aims at: the goal if the rest of the route lies inside the window (a goal
        beyond a wall may lie in it, its way there not), else the route's pose ``lookahead`` (times
        ``scale``) ahead of the car's nearest route pose, moved back toward the car until it is free and
        inside the window."""
        near = int(np.argmin(np.hypot(route[:, 0] - pose[0], route[:, 1] - pose[1])))
        x0, x1, y0, y1 = grid.extent
        rest = route[near:]
        if ((rest[:, 0] >= x0) & (rest[:, 0] < x1) & (rest[:, 1] >= y0) & (rest[:, 1] < y1)).all():
            return np.asarray(goal[:3], dtype=float)  # the rest of the route lies in the window
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route[:, :2], axis=0).T))])
        ahead = int(np.searchsorted(s, s[near] + scale * self.lookahead))
        arrays, scalars = exact_inputs(grid, self.vehicle)
        for k in range(min(ahead, len(route) - 1), near, -1):
            if grid.contains(route[k, 0], route[k, 1]) and not exact_hits(arrays, scalars, route[k:k + 1, :3])[0]:
                return route[k, :3].copy()
        return None

    def plan(self, grid: CostmapGrid, pose, target, patience: float = 1.0) -> np.ndarray | None:
        """A path ``(N, 4)`` on the window ``grid`` from ``pose`` to ``target`` within ``patience`` times the
        expansions, or None."""
        return self.plan_any(grid, pose, [target], patience)[0]

    def plan_any(self, grid: CostmapGrid, pose, targets, patience: float = 1.0) \
            -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(path (N, 4), target)`` to the first of ``targets`` that a search on the window ``grid`` from
        ``pose`` reaches, the searches sharing ``patience`` times the expansions; ``(None, None)`` if none
        does."""
        budget = int(patience * self.params.max_iterations)
        self.expansions = 0
        for target in targets:
            if budget <= 0:
                break
            params = self.params.with_overrides(max_iterations=budget)
            for car in (self.vehicle, self.bare):
                try:
                    result = make_planner(self.planner, grid, car, params).plan(tuple(pose[:3]), tuple(target))
                except InputError:  # the car or the target is blocked in what the robot believes now ...
                    continue  # ... perhaps only by the planning margin: the car stopped that close
                self.expansions += result.stats.expansions
                if result.success:
                    return result.path, np.asarray(target, dtype=float)
                budget -= result.stats.expansions
                break
        return None, None



def follow_path_curvature(path: np.ndarray, pose, speed: float, car: Vehicle) -> Command | None:
    """The command at ``speed`` whose arc has the curvature of ``path`` where the car (rear-axle ``pose``) is
    nearest it, clipped to the car's steering limit (a full-lock arc of the path reads a hair above it between
    two samples); None where the path is a single pose or the nearest pose's gear differs from ``speed``'s
    sign."""
    if path is None or len(path) < 2:
        return None
    k = int(np.argmin(np.hypot(path[:, 0] - pose[0], path[:, 1] - pose[1])))
    k = min(k, len(path) - 2)
    if np.sign(path[k, 3]) != np.sign(speed):
        return None
    step = math.hypot(path[k + 1, 0] - path[k, 0], path[k + 1, 1] - path[k, 1])
    if step <= 1e-9:
        return None
    turn = math.remainder(path[k + 1, 2] - path[k, 2], 2 * math.pi)
    # theta' = v tan(delta) / L, so along the path tan(delta) = L * sign(v) * dtheta / ds
    steer = math.atan(car.wheelbase * math.copysign(1.0, speed) * turn / step)
    return Command(float(speed), float(np.clip(steer, -car.max_steer, car.max_steer)), "creeping")


@dataclass(frozen=True)
class NavConfig:
    """Settings of a run (metres, seconds, radians)."""

    knowledge: str = "full"  # full or none
    hidden_obstacles: int = 0  # obstacles left out of a full map
    appearing_obstacles: int = 0  # obstacles that appear on the car's path ahead during the run
    global_planner: str = "search"  # policy (needs a policy passed to navigate) or search
    tracker: str = "pure-pursuit"  # pure-pursuit or stanley
    local_planner: str = "two-way"  # two-way or hybrid-astar
    goal_radius: float = 0.3
    goal_yaw_tolerance: float | None = None
    time_limit: float = 100.0  # s of simulated time
    seed: int = 0
    beams: int = 360
    lidar_range: float = 10.0
    replan_period: float | None = 1.0  # s between local replans regardless of events (Nav2's tree: 1 Hz)
    replan_remaining: float = 1.0  # m: a path that stops short of the goal is extended when less is left
    stitch_time: float = 0.5  # s of the current path ahead of the car kept when a replan is stitched on
    switch_gain: float = 0.5  # m a stitched replan must save over the path it replaces (no dithering)
    off_path_tolerance: float = 0.3  # m
    window: float = 8.0
    lookahead: float = 3.0
    route_retry: float = 1.0  # s before a failed global route is tried again
    route_iterations: int = 150_000  # expansions of the two-way search over the whole costmap per route
    local_iterations: int = 3_000  # expansions per local replan (see WindowPlanner)
    local_failures: int = 3  # local plans failing in a row that start a recovery at once
    planning_margin: float = 0.01  # m the planners' footprint is grown by, so that tracking errors stay clear
    tracker_collision_check: bool = False  # the tracker's own check (see navigate); the gate always checks
    costmap: CostmapParams = field(default_factory=CostmapParams)

    def as_dict(self) -> dict:
        """The settings as a JSON-ready dict."""
        return dataclasses.asdict(self)

    def __post_init__(self) -> None:
        if self.tracker not in TRACKERS:
            raise InputError(f"unknown tracker '{self.tracker}'; choose one of {', '.join(TRACKERS)}")
        if self.global_planner not in GLOBAL_PLANNERS:
            raise InputError(f"unknown global planner '{self.global_planner}'; choose one of "
                             f"{', '.join(GLOBAL_PLANNERS)}")
        if self.local_planner not in LOCAL_PLANNERS:
            raise InputError(f"unknown local planner '{self.local_planner}'; choose one of {', '.join(LOCAL_PLANNERS)}")
        if not (isinstance(self.time_limit, (int, float)) and math.isfinite(self.time_limit) and self.time_limit > 0):
            raise InputError(f"time limit must be a positive number of seconds, got {self.time_limit!r}")
        for name in ("hidden_obstacles", "appearing_obstacles"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise InputError(f"{name.replace('_', ' ')}: must be a non-negative integer, got {value!r}")


def check_task(scenario: Scenario) -> None:
    """Refuse a start or goal that is not finite, lies outside the map or puts the car in an obstacle."""
    grid, car = scenario.grid, scenario.vehicle
    for label, pose in (("start", scenario.start), ("goal", scenario.goal)):
        values = np.asarray(pose, dtype=float)
        if values.shape != (3,) or not np.isfinite(values).all():
            raise InputError(f"{label} must be three finite numbers X Y THETA, got {list(pose)}")
        if not grid.contains(values[0], values[1]):
            raise InputError(f"{label} ({values[0]:g}, {values[1]:g}) lies outside the map {grid.source}")
        if exact_collides_cells(grid, car, [tuple(values)])[0]:
            raise InputError(f"{label} ({values[0]:g}, {values[1]:g}, {values[2]:g}): the car's footprint there "
                             f"touches an obstacle of the map")


def _percentiles(values: list[float], scale: float = 1e3) -> dict:
    if not values:
        return {"p50": None, "p95": None, "p99": None, "max": None, "count": 0}
    a = np.asarray(values) * scale
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max()), "count": int(a.size)}


def check_policy(policy, vehicle: Vehicle, beams: int, lidar_range: float) -> None:
    """Refuse a policy trained for another car, or for a lidar that is not a coarser view of the run's."""
    cfg = SimConfig.resolve(policy.sim_config)
    if cfg.vehicle != vehicle.name:
        raise InputError(f"policy: trained for vehicle '{cfg.vehicle}', but the run drives '{vehicle.name}'")
    if beams % cfg.beams or cfg.lidar_range > lidar_range:
        raise InputError(f"policy: its lidar ({cfg.beams} beams, {cfg.lidar_range} m) is not a coarser view of "
                         f"the run's ({beams} beams, {lidar_range} m)")


def _path_cost(path: np.ndarray, cusp_cost: float) -> float:
    """Length plus ``cusp_cost`` per gear change: what a replacement path must beat."""
    length = float(np.hypot(*np.diff(path[:, :2], axis=0).T).sum())
    flags = np.where(path[1:, 3] < 0, -1, 1)
    return length + cusp_cost * int(np.count_nonzero(np.diff(flags)))


def _straight(pose, direction: int, length: float) -> np.ndarray:
    """A straight ``(n, 4)`` path of ``length`` metres from ``pose`` in gear ``direction``."""
    d = np.linspace(0.0, direction * length, 11)
    return np.column_stack([pose[0] + d * math.cos(pose[2]), pose[1] + d * math.sin(pose[2]),
                            np.full(d.size, pose[2]), np.full(d.size, float(direction))])


class Frame(NamedTuple):
    """What the stack saw and meant at one control cycle (for pictures of a run)."""

    t: float
    pose: np.ndarray  # rear axle x, y, theta
    ranges: np.ndarray  # the scan
    lethal: np.ndarray  # the costmap's lethal cells
    world: OccupancyGrid  # the true world
    route: np.ndarray | None  # global route (M, 3)
    path: np.ndarray | None  # local path (N, 4)


class NavLoop:
    """One run's stack (simulator, costmap, route sources, local planner, tracker, gate) and state;
    :func:`navigate` drives it cycle by cycle, and the profiler times its parts."""

    def __init__(self, scenario: Scenario, config: NavConfig, policy):
        self.config = config
        car = self.car = scenario.vehicle
        self.sim_config = SimConfig(vehicle=car.name, beams=config.beams, lidar_range=config.lidar_range,
                                    max_steps=int(math.ceil(config.time_limit / SimConfig().dt)) + 1,
                                    goal_radius=config.goal_radius)
        self.sim = NavSim(1, self.sim_config, scenarios=[scenario])
        self.sim.seed([config.seed])
        self.sim.place([0], np.asarray(scenario.start)[None], np.asarray(scenario.goal)[None], [0])
        rng = np.random.default_rng(config.seed)
        hidden = hidden_obstacles(scenario.grid, config.hidden_obstacles, rng) if config.hidden_obstacles else None
        self.world = scenario.grid  # the true world, which appearing obstacles change
        self.appearing = AppearingObstacles(car, config.appearing_obstacles, rng)
        lidar = lidar_geometry(config.beams, config.lidar_range, self.sim_config.sensor_offset, config.costmap)
        self.costmap = Costmap(scenario.grid, config.knowledge, lidar=lidar, hidden=hidden, params=config.costmap)
        self.footprint = SweptFootprint(self.costmap, car)
        # The tracker's own collision-ahead check tests the arc to its carrot, which on a certified path that
        # passes an obstacle by millimetres cuts into it and stops the car for good; the gate guards instead.
        self.tracker: Tracker = TRACKERS[config.tracker](
            car, TRACKERS[config.tracker].params_type.for_vehicle(car),
            footprint=self.footprint if config.tracker_collision_check else None)
        self.gate = SafetyGate(self.footprint)
        self.goal_checker = GoalChecker(config.goal_radius, config.goal_yaw_tolerance)
        self.progress = ProgressChecker()
        m = config.planning_margin
        planning_car = car.with_overrides(length=car.length + 2 * m, width=car.width + 2 * m,
                                          rear_overhang=car.rear_overhang + m)
        sources = [SearchRoute(planning_car, max_iterations=config.route_iterations), GridRoute(planning_car)]
        if config.global_planner == "policy":
            if policy is None:
                raise InputError("the policy global planner needs a policy")
            check_policy(policy, car, config.beams, config.lidar_range)
            sources.insert(0, PolicyRoute(policy))
        self.routes = RouteServer(sources, car.width / 2, car.length)
        self.local = WindowPlanner(planning_car, config.local_planner, config.window, config.lookahead,
                                   max_iterations=config.local_iterations, bare=car)
        self.goal = np.asarray(scenario.goal, dtype=float)
        # run state
        self.route: np.ndarray | None = None
        self.route_source = -1  # index of the source that served the route
        self.route_level = 0  # the first source tried: a route the local planner could not follow demotes it
        self.route_version = -1  # the costmap the route was last checked on
        self.route_planned = -1  # ... and planned on
        self.next_route_t = 0.0
        self.path: np.ndarray | None = None
        self.path_at_goal = False
        self.path_version = -1
        self.last_plan_t = -math.inf
        self.failures = 0  # local plans failed in a row
        self.recovery = 0  # recoveries used since the last progress
        self.recovered_at = 0.0
        self.scale = 1.0  # window scale (2 after the wide-window recovery)
        self.backing_up = False
        self.replans = 0
        self.plan_s: list[float] = []  # wall clock of each local replan ...
        self.plan_cpu_s: list[float] = []  # ... and this thread's CPU time
        self.plan_expansions: list[int] = []  # ... and the searches' expansions
        self.gear = 1

    # ----------------------------------------------------------------- global route
    def route_due(self, pose) -> bool:
        if self.route is None:
            return True
        if self.costmap.version == self.route_version:
            return False
        self.route_version = self.costmap.version
        near = int(np.argmin(np.hypot(self.route[:, 0] - pose[0], self.route[:, 1] - pose[1])))
        ahead = self.route[near:]
        rest = ahead[past(ahead, self.car.length):]
        return bool(self.costmap.near_lethal(rest, self.routes.clearance).any())

    def replan_route(self, pose, t: float) -> None:
        if t < self.next_route_t:
            return
        self.route, self.route_source = self.routes.plan(self.costmap.grid(), tuple(pose), tuple(self.goal),
                                                         self.route_level)
        self.route_version = self.route_planned = self.costmap.version
        if self.route is None:
            self.next_route_t = t + self.config.route_retry

    # ----------------------------------------------------------------- local path
    def stitch(self, speed: float) -> np.ndarray | None:
        """The current path's rows from the car to ``stitch_time`` ahead (the car keeps driving them while
        the rest is replanned), or None when the current gear segment ends before that."""
        tr, seg = self.tracker, self.tracker.segment
        if seg is None or tr.last is None:
            return None
        reach = max(abs(speed) * self.config.stitch_time, 2 * self.costmap.frame.resolution)
        if seg.length - tr.last.s < reach + self.config.replan_remaining / 2:
            return None
        i0, i1 = tr.last.index, int(np.searchsorted(seg.s, tr.last.s + reach))
        rows = seg.poses[i0:i1 + 1]
        return np.column_stack([rows, np.full(len(rows), float(seg.direction))])

    def replan_local(self, pose, speed: float, t: float, stitched: bool) -> bool:
        """Plan the window path (stitched onto the current one ahead of the car, or from the car); returns
        whether a new path was taken."""
        prefix = self.stitch(speed) if stitched else None
        if stitched and prefix is None:
            return False
        origin = pose if prefix is None else prefix[-1, :3]
        p0, k0 = time.perf_counter(), time.thread_time()
        window = self.local.crop(self.costmap, origin, self.scale)
        target = self.local.target(window, self.route, origin, self.goal, self.scale)
        if stitched and target is not None and self.path is not None and \
                np.hypot(*(target[:2] - self.path[-1, :2])) < 0.05:
            return False  # the target has not moved on: keep the path
        targets = [] if target is None else [target]
        to_goal = target is not None and np.hypot(*(target[:2] - self.goal[:2])) < 1e-9
        if target is not None and not to_goal:
            # A route pose need not be reached facing along the route: in a corridor too narrow to turn in,
            # the car gets there backwards.
            targets.append(np.array([target[0], target[1], target[2] + math.pi]))
        # A plan in recovery (a wider window) gets more expansions: the car stands still meanwhile. So does a
        # plan to the goal for a car standing after two failed ones (a route pose that cannot be reached has
        # the next route source as its fallback, the goal none; a one-way search into a pocket needs ~10 000).
        tries = 0
        if to_goal and speed == 0.0 and not stitched:
            tries = min(max(self.failures - 1, 0), self.config.local_failures - 1)
        patience = self.scale ** 2 * ESCALATION ** tries
        new, target = self.local.plan_any(window, origin, targets, patience)
        if new is None and prefix is None:
            new, target = self.route_path(pose), self.goal
        self.plan_s.append(time.perf_counter() - p0)
        self.plan_cpu_s.append(time.thread_time() - k0)
        self.plan_expansions.append(self.local.expansions if targets else 0)
        self.replans += 1
        self.last_plan_t = t
        if new is None:
            if not stitched:
                self.failures += 1
                # The route may be stale, or one this car cannot follow: get one from the next source.
                self.route, self.route_level = None, self.route_source + 1
            return False
        at_goal = bool(np.hypot(*(target[:2] - self.goal[:2])) < 1e-9)
        if prefix is not None:
            new = np.vstack([prefix, new[1:]])
            old = self.remaining_path()
            if old is not None and (self.path_at_goal or not at_goal) and \
                    _path_cost(new, self.car.length) > _path_cost(old, self.car.length) - self.config.switch_gain:
                return False  # not enough better than the path it would replace: no dithering
        self.failures = 0
        self.path, self.path_version, self.path_at_goal = new, self.costmap.version, at_goal
        self.tracker.set_path(new)
        return True

    def route_path(self, pose) -> np.ndarray | None:
        """The search's certified path behind the route, when the car stands at its start and the costmap
        has not changed since (a local plan that fails can drive it instead: the search had more time)."""
        source = self.routes.sources[self.route_source] if self.route is not None else None
        path = getattr(source, "last_path", None)
        if path is None or self.route_planned != self.costmap.version or \
                math.hypot(path[0, 0] - pose[0], path[0, 1] - pose[1]) > 1e-6:
            return None
        return path

    def remaining_path(self) -> np.ndarray | None:
        """The rows of the tracked path still ahead of the car."""
        tr = self.tracker
        if tr.segment is None or tr.last is None:
            return None
        rows = [np.column_stack([seg.poses, np.full(len(seg.poses), float(seg.direction))])
                for seg in tr.segments[tr.index:]]
        rows[0] = rows[0][tr.last.index:]
        out = np.vstack(rows)
        return out if len(out) >= 2 else None

    # ----------------------------------------------------------------- recovery
    def recover(self, pose, t: float) -> bool:
        """The next recovery (back up, wider window, global replan); False when none is left."""
        self.progress.reset(pose, t)
        self.recovered_at = t
        self.failures = 0
        self.recovery += 1
        if self.recovery == 1:
            length = min(self.car.length, self.progress.radius + 0.1)
            for direction in (-self.gear, self.gear):
                top = self.car.max_speed if direction > 0 else self.car.max_reverse_speed
                if not self.footprint.arc_hits(pose, direction * top, 0.0, length / top):
                    self.path, self.path_at_goal, self.backing_up = _straight(pose, direction, length), False, True
                    self.tracker.set_path(self.path)
                    return True
            self.recovery += 1  # no room to back up: go on with the next recovery
        if self.recovery == 2:
            self.scale = 2.0
            self.path = None
            return True
        if self.recovery == 3:
            self.route, self.next_route_t, self.path = None, t, None
            return True
        return False


def navigate(scenario: Scenario, config: NavConfig = NavConfig(), policy=None, record: bool = False) -> dict:
    """Drive from the scenario's start to its goal in closed loop; returns the run record (a JSON-ready dict
    with ``status``, ``reason``, ``time_s``, ``distance_m``, ``min_clearance_m`` (a lower bound on the
    footprint's distance to the true obstacles over the run), ``replans``, ``global_sources`` (how many
    routes each source served) and ``route_fallbacks``, ``recoveries``, ``trajectory`` rows ``[t, x, y,
    theta, v, steer]``, ``final_position_error_m`` and ``final_yaw_error_rad`` (the last pose's distance
    and heading difference to the goal), ``cross_track_rms_m`` / ``cross_track_max_m`` and ``compute``:
    ``cycle_ms`` (scan -> costmap -> tracker -> gate, wall clock), ``cycle_cpu_ms`` (the same in this
    thread's CPU time, which a busy machine does not inflate), ``local_plan_ms`` (``local_plan_cpu_ms`` in
    CPU time, ``local_plan_expansions`` the searches' expansions) and ``route_ms`` per source as p50 / p95
    / p99 / max, and ``cpu_s``), and ``appeared`` (``[t, x, y]`` of each obstacle that appeared).
    ``policy`` serves the ``policy`` global planner (a loaded policy file). ``record`` adds ``frames``, what
    a picture of the run shows at every control cycle (:class:`Frame`)."""
    check_task(scenario)
    loop = NavLoop(scenario, config, policy)
    sim, car, costmap, tracker, cfg = loop.sim, loop.car, loop.costmap, loop.tracker, config
    dt = loop.sim_config.dt
    cpu0 = time.process_time()
    cycle_s, cycle_cpu_s, trajectory, errors, frames = [], [], [], [], []
    distance, speed, steer = 0.0, 0.0, 0.0
    status, reason, t, stopped = TIMEOUT, "", 0.0, False
    loop.progress.reset(sim.pose[0], 0.0)
    for step in range(int(round(cfg.time_limit / dt))):
        t = step * dt
        pose = sim.pose[0].copy()
        trajectory.append([t, *pose.tolist(), speed, steer])
        if loop.appearing.due(t):
            changed = loop.appearing.place(loop.world, loop.remaining_path(), pose, loop.goal, t)
            if changed is not None:
                loop.world = changed
                sim.change_world(0, changed)  # seen from the next scan on
        c0, k0 = time.perf_counter(), time.thread_time()
        costmap.update(pose, sim.ranges[0])
        if loop.goal_checker.reached(pose, loop.goal):
            status = SUCCESS
            break
        cycle, cycle_cpu = time.perf_counter() - c0, time.thread_time() - k0
        # --- replanning
        path = loop.path
        blocked = path is not None and costmap.version != loop.path_version and _rest_blocked(loop.footprint, tracker)
        if loop.backing_up:
            if not (blocked or stopped or tracker.done):
                blocked = False
            else:  # backed up: progress counts from here, toward the goal again
                loop.backing_up, path, loop.path = False, None, None
                loop.progress.reset(pose, t)
                loop.recovered_at = t
        if not loop.backing_up:
            stray = path is not None and tracker.last is not None and tracker.last.distance > cfg.off_path_tolerance
            if loop.route_due(pose) or blocked:
                loop.replan_route(pose, t)
            if loop.route is not None:
                if path is None or blocked or stray or stopped or tracker.done:
                    loop.replan_local(pose, speed, t, stitched=False)
                elif not loop.path_at_goal and tracker.remaining() < cfg.replan_remaining:
                    if not loop.replan_local(pose, speed, t, stitched=True):
                        loop.replan_local(pose, speed, t, stitched=False)
                elif cfg.replan_period is not None and t - loop.last_plan_t >= cfg.replan_period:
                    loop.replan_local(pose, speed, t, stitched=True)
            if loop.failures >= cfg.local_failures and loop.recovery < RECOVERIES:
                loop.recover(pose, t)  # with every recovery used, the progress checker decides
        c1, k1 = time.perf_counter(), time.thread_time()
        command = tracker.compute(pose, speed) if loop.path is not None else None
        if command is None:
            speed, steer = 0.0, 0.0
        else:
            gated = loop.gate.filter(pose, command)
            if gated.status == GATED and command.speed != 0.0:
                # Close to an obstacle the tracker's arc may cut a corner its certified path does not: creep
                # along the path's own curvature, which sweeps the certified footprint, if the gate allows it.
                creep = follow_path_curvature(loop.path, pose, command.speed, car)
                if creep is not None and loop.gate.allows(pose, creep):
                    gated = creep
            command = gated
            speed, steer = command.speed, command.steer
            if tracker.last is not None and not loop.backing_up:
                errors.append(tracker.last.distance)
        if record:
            frames.append(Frame(t, pose, sim.ranges[0].copy(), costmap.lethal.copy(), loop.world, loop.route,
                                loop.path))
        cycle_s.append(cycle + time.perf_counter() - c1)
        cycle_cpu_s.append(cycle_cpu + time.thread_time() - k1)
        stopped = command is not None and command.status in (BLOCKED, GATED)
        if speed != 0.0:
            loop.gear = 1 if speed > 0 else -1
        sim.step(np.array([[float(throttle_for(loop.sim_config, speed)), steer / car.max_steer]]))
        distance += abs(speed) * dt
        if sim.collided[0]:
            status, t = COLLISION, t + dt
            break
        if not loop.progress.check(sim.pose[0], t + dt):
            if not loop.recover(sim.pose[0], t + dt):
                status, reason, t = STUCK, "no progress after every recovery", t + dt
                break
        elif loop.recovery and loop.progress.since > loop.recovered_at and not loop.backing_up:
            loop.recovery, loop.scale, loop.route_level = 0, 1.0, 0  # progress again: start over
    else:
        t = cfg.time_limit
    traj = np.asarray(trajectory)
    final = traj[-1, 1:4]
    return {
        "status": status,
        "reason": reason,
        "time_s": float(t),
        "distance_m": float(distance),
        "min_clearance_m": _min_clearance(loop.world, car, traj[:, 1:4]),
        "replans": loop.replans,
        "global_sources": dict(loop.routes.served),
        "route_fallbacks": loop.routes.fallbacks,
        "recoveries": loop.recovery,
        "gate_refusals": loop.gate.refused,
        "trajectory": trajectory,
        "final_position_error_m": float(math.hypot(final[0] - loop.goal[0], final[1] - loop.goal[1])),
        "final_yaw_error_rad": abs(math.remainder(float(final[2] - loop.goal[2]), 2 * math.pi)),
        "cross_track_rms_m": float(np.sqrt(np.mean(np.square(errors)))) if errors else None,
        "cross_track_max_m": float(np.max(errors)) if errors else None,
        "compute": {"cycle_ms": _percentiles(cycle_s), "cycle_cpu_ms": _percentiles(cycle_cpu_s),
                    "local_plan_ms": _percentiles(loop.plan_s),
                    "local_plan_cpu_ms": _percentiles(loop.plan_cpu_s),
                    "local_plan_expansions": _percentiles(loop.plan_expansions, 1.0),
                    "route_ms": {k: _percentiles(v, 1.0) for k, v in loop.routes.times_ms.items()},
                    "cpu_s": time.process_time() - cpu0},
        "appeared": loop.appearing.placed,
        **({"frames": frames} if record else {}),
    }


def _min_clearance(world, vehicle: Vehicle, poses: np.ndarray) -> float:
    """The footprint's least distance to the obstacles of ``world`` over ``poses`` (to within half a cell):
    the distance field read at points every half cell along the footprint's outline."""
    res = world.resolution
    rear, front, half = -vehicle.rear_overhang, vehicle.front, vehicle.width / 2
    n_long, n_side = (max(2, int(math.ceil(d / (res / 2))) + 1) for d in (front - rear, 2 * half))
    xs, ys = np.linspace(rear, front, n_long), np.linspace(-half, half, n_side)
    outline = np.vstack([np.column_stack([xs, np.full(n_long, -half)]), np.column_stack([xs, np.full(n_long, half)]),
                         np.column_stack([np.full(n_side, rear), ys]), np.column_stack([np.full(n_side, front), ys])])
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0][:, None] + c * outline[:, 0] - s * outline[:, 1]
    y = poses[:, 1][:, None] + s * outline[:, 0] + c * outline[:, 1]
    d = world.distance_field.at(x.ravel(), y.ravel()) - res / 2  # centre-to-centre: the obstacle's face
    return float(max(d.min(), 0.0))


def _rest_blocked(footprint: SweptFootprint, tracker: Tracker) -> bool:
    """Whether the footprint swept along the rest of the tracked path touches a lethal cell now."""
    if tracker.segment is None:
        return False
    arrays, scalars = footprint.inputs
    for k, seg in enumerate(tracker.segments[tracker.index:]):
        start = tracker.last.index if (k == 0 and tracker.last is not None) else 0
        poses = seg.poses[start:]
        if len(poses) >= 2 and path_sweep_hits(arrays, scalars, poses).any():
            return True
    return False
