"""The search planner shared by one-way Hybrid A* and the two-way search, as Nav2's Smac Hybrid-A* planner
runs its A*: a driver around the compiled core in :mod:`drlplan.planning.search`.

:class:`SearchPlanner` validates the request, builds the motion table, the heuristics and the collision
checker, runs the core in chunks while it watches the clock, and turns what the core found into certified
paths. Its variants are types: :class:`~drlplan.planning.hybrid_astar.HybridAStar` grows the start tree alone
and keeps the first candidate; :class:`~drlplan.planning.bidirectional.TwoWayHybridAStar` grows both trees and
collects candidates with a per-goal budget.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from drlplan.errors import InputError
from drlplan.geometry.curve_path import check_pose
from drlplan.planning import search as core
from drlplan.planning.certify import certify
from drlplan.planning.cost import cost_model
from drlplan.planning.heuristics import HEURISTIC_CACHE, HeuristicGrid
from drlplan.planning.lattice import LONG_ROUTE_RADII, ROUTE_ITERATION_SHARE, has_route_lattice, lattice_for
from drlplan.planning.metrics import path_metrics, quality_score
from drlplan.planning.motion import build_motion_table
from drlplan.planning.params import PlannerParams
from drlplan.planning.path import extract_path_nb, sample_spacing
from drlplan.planning.smoothing import smooth_path
from drlplan.planning.result import (MAX_ITERATIONS, NO_PATH, SUCCESS, TIMEOUT, Candidate, PlanResult, Refinement,
                                     RouteSearch)
from drlplan.planning.search_state import SearchState
from drlplan.world.collision import FootprintChecker, exact_collides_cells, exact_collides_polygons
from drlplan.world.grid import OccupancyGrid

CHUNK = 256  # expansions per call into the compiled core between clock checks
MAX_BUCKETS = 1 << 16  # cells of the table of bridge partners, per tree, at most (about)
MAX_ROUNDS = 20  # times the search resumes after all its candidates failed certification


def remember(cache: dict, key, make):
    """``cache[key]``, made by ``make()`` when missing; the oldest of :data:`HEURISTIC_CACHE` entries goes."""
    if key not in cache:
        if len(cache) >= HEURISTIC_CACHE:
            cache.pop(next(iter(cache)))
        cache[key] = make()
    return cache[key]


class SearchPlanner:
    """The Hybrid A* driver; a variant says which trees grow (:attr:`grown_trees`), how it adjusts the
    parameters (:meth:`_variant_params`) and its per-goal candidate budget (:meth:`_goal_budget`).

    A planner keeps its search arrays and per-goal caches between plans, so it serves one request at a
    time: give each thread its own. Constructing one compiles nothing: the first plan in a process compiles
    (or loads from numba's cache) the kernels, inside its ``max_planning_time``, unless
    :func:`drlplan.planning.warm_up` ran first.
    """

    name: str
    #: The trees the search expands: (0,) the start tree alone, (0, 1) the goal tree too.
    grown_trees: tuple[int, ...]

    def __init__(self, grid: OccupancyGrid, vehicle, params: PlannerParams | None = None, *,
                 route: bool = False, heuristic_grid: HeuristicGrid | None = None, **overrides):
        """``route``: search the long-route lattice (see :mod:`drlplan.planning.lattice`); a planner of the
        same map and car may lend its ``heuristic_grid``."""
        params = params or PlannerParams()
        if overrides:
            params = params.with_overrides(**overrides)
        params = self._variant_params(params)
        if params.allow_unknown and grid.unknown_is_obstacle:
            grid = dataclasses.replace(grid, unknown_is_obstacle=False)
        radius = params.minimum_turning_radius or vehicle.min_turning_radius
        if radius < vehicle.min_turning_radius * (1 - 1e-9):
            raise InputError(f"planner parameter 'minimum_turning_radius' ({radius}) is below the vehicle's "
                             f"minimum turning radius ({vehicle.min_turning_radius:.4f} m)")
        self.grid, self.vehicle, self.params, self.radius = grid, vehicle, params, float(radius)
        self.lattice = lattice_for(params, self.radius, grid.resolution, route)
        self.cell = self.lattice.xy_resolution
        self.spacing = sample_spacing(grid.resolution)
        # The search checks poses half a cell apart; returned paths are certified at the finer spacing.
        self.check_step = max(0.5 * self.cell, self.spacing)
        self.motion = build_motion_table(self.radius, self.cell, params.angle_quantization_bins,
                                         params.steering_bins, params.allow_reverse, self.lattice.primitive_length,
                                         check_step=self.check_step)
        self.checker = FootprintChecker(grid, vehicle)
        # The 2D heuristic follows the footprint's centre (see heuristics.HeuristicGrid).
        self.centre_offset = 0.5 * (vehicle.front - vehicle.rear_overhang)
        self.heuristic_grid = heuristic_grid or HeuristicGrid(grid, vehicle, params.downsample_obstacle_heuristic)
        self.res2d = self.heuristic_grid.resolution
        # The planner of the long-route lattice, made on the first long route (None: not made yet or, when
        # the user set the lattice, never).
        self._route_planner: SearchPlanner | None = None
        self._is_route = route
        # The node and heap arrays (4096 slots per tree to start with, grown as a search needs) are kept for
        # the next plan: every slot is written before it is read, and fresh arrays would cost page faults
        # and cold caches on every replan. So a planner plans one request at a time (one per thread).
        self._arrays = (np.empty((2, 4096), dtype=core.NODE), np.empty((2, 4096), dtype=np.bool_),
                        np.empty((2, 4096)), np.empty((2, 4096), dtype=np.int64))

    # ------------------------------------------------------------------ the variant's part
    def _variant_params(self, params: PlannerParams) -> PlannerParams:
        """The parameters as this variant uses them (as given, unless it says otherwise)."""
        return params

    def _goal_budget(self, goal) -> tuple[float, float]:
        """The goal tree's share of the expansions and the candidate expansion factor for this goal."""
        raise NotImplementedError

    # ------------------------------------------------------------------ public API
    def plan(self, start, goal) -> PlanResult:
        """Plan from ``start`` to ``goal`` (x, y, theta; metres, radians)."""
        start = self._check_endpoint("start", start)
        goal = self._check_endpoint("goal", goal)
        t0 = time.perf_counter()
        route = self._route_planner_for(start, goal)
        if route is None:
            return self._search(start, goal, t0)
        first = route._search(start, goal, t0)
        if first.success or first.stats.limit == "max_planning_time":
            return first
        # Coarse to fine: the route lattice found no way within its share of the iterations (a passage too
        # tight for its cells); the fine lattice searches within what is left of the limits.
        result = self._search(start, goal, t0, spent=first.stats.expansions)
        result.stats.include_coarse(first.stats)
        result.stats.route = RouteSearch(first.stats.expansions, **route.lattice.to_dict())
        return result

    def _route_planner_for(self, start, goal) -> SearchPlanner | None:
        """The planner of the long-route lattice when this problem is a long route (see
        :mod:`drlplan.planning.lattice`), else None."""
        if self._is_route or not has_route_lattice(self.params):
            return None
        hg = self.heuristic_grid
        start_cell, goal_cell = hg.cell(*self._centre(start)), hg.cell(*self._centre(goal))
        if not hg.regions.joined(self._centre(start), self._centre(goal)) or \
                hg.search(goal_cell, start_cell).distance(*start_cell) <= LONG_ROUTE_RADII * self.radius:
            return None
        if self._route_planner is None:
            share = math.ceil(ROUTE_ITERATION_SHARE * self.params.max_iterations)
            self._route_planner = type(self)(self.grid, self.vehicle,
                                             self.params.with_overrides(trapped_refinement=1, max_iterations=share),
                                             route=True, heuristic_grid=hg)
        return self._route_planner

    def _search(self, start, goal, t0: float, spent: int = 0) -> PlanResult:
        """Search this lattice; ``spent``: expansions an earlier search of this request used."""
        state = self._new_search(start, goal, self.params.max_iterations - spent)
        if not math.isfinite(state.settings.start_distance):
            # No 2D path joins the footprint centres of the start and the goal: no footprint path does.
            state.status = core.EXHAUSTED
            return self._result(state, None, t0)
        trapped = False
        rounds = 0
        while True:
            while state.status == core.RUNNING:
                self._ensure_capacity(state)
                state.status = core.run_search(*self._kernel_args(state))
                if state.status == core.RUNNING and time.perf_counter() - t0 > self.params.max_planning_time:
                    state.timed_out = True
                    break
                if self.params.trapped_refinement > 1 and not state.found and state.status != core.ITERATION_LIMIT \
                        and self._trapped(state):
                    trapped = True
                    break
            state.found.extend(self._collect(state))
            best = self._certify_best(state, start, goal)
            rounds += 1
            # Candidates that failed certification do not end the search while limits remain.
            if best is not None or state.status != core.DONE or state.timed_out or rounds >= MAX_ROUNDS:
                break
            state.search_counts["candidates"] = 0
            state.status = core.RUNNING
        if trapped and best is None:
            return self._refined_search(state, start, goal, t0, spent)
        return self._result(state, best, t0)

    def _trapped(self, state: SearchState) -> bool:
        """Whether an end is boxed in on this lattice: with no candidate in this round, its tree (the start
        tree, or the goal tree once it grew) ran out of nodes without leaving a car length around its root,
        while the 2D heuristic still sees a way between the ends."""
        if state.search_counts["candidates"] > 0 or not math.isfinite(state.settings.start_distance):
            return False
        for t in self.grown_trees:
            tree = state.tree_counts(t)
            if tree["heap"] == 0 and tree["expanded"] > 0:
                poses = state.tree_poses(t)
                if np.hypot(*(poses[:, :2] - poses[0, :2]).T).max() < self.vehicle.length:
                    return True
        return False

    def _refined_search(self, state: SearchState, start, goal, t0: float, spent: int) -> PlanResult:
        """Search again on the finer lattice of ``trapped_refinement``, within what is left of the limits
        (``spent``: expansions of earlier searches of this request, before this lattice's)."""
        p, f = self.params, self.params.trapped_refinement
        coarse = state.stats(0.0)
        fine = p.with_overrides(xy_resolution=self.cell / f, angle_quantization_bins=2 * f * p.angle_quantization_bins,
                                steering_bins=max(p.steering_bins, 3), primitive_length=None,
                                minimum_turning_radius=self.radius, trapped_refinement=1)
        # same map and car: the 2D tables carry over
        planner = type(self)(self.grid, self.vehicle, fine, heuristic_grid=self.heuristic_grid)
        result = planner._search(start, goal, t0, spent + coarse.expansions)
        result.stats.include_coarse(coarse)
        result.stats.refined = Refinement(coarse.expansions, fine.xy_resolution, fine.angle_quantization_bins,
                                          fine.steering_bins)
        return result

    # ------------------------------------------------------------------ validation
    def _check_endpoint(self, name: str, pose) -> tuple[float, float, float]:
        pose = check_pose(name, pose)
        x, y, th = pose
        if not bool(self.grid.contains(x, y)):
            xmin, xmax, ymin, ymax = self.grid.extent
            raise InputError(f"{name} ({x:.3f}, {y:.3f}) is outside the map "
                             f"[{xmin:.3f}, {xmax:.3f}] x [{ymin:.3f}, {ymax:.3f}]")
        if self.grid.polygons is not None:
            hit = bool(exact_collides_polygons(self.grid.polygons, self.vehicle, [pose])[0])
        else:
            hit = bool(exact_collides_cells(self.grid, self.vehicle, [pose])[0])
        if hit:
            raise InputError(f"{name} ({x:.3f}, {y:.3f}, {th:.3f}) is in collision: the vehicle's footprint "
                             f"overlaps an obstacle or leaves the map")
        return (x, y, math.remainder(th, 2 * math.pi))

    # ------------------------------------------------------------------ state
    def _centre(self, pose) -> tuple[float, float]:
        return (pose[0] + self.centre_offset * math.cos(pose[2]), pose[1] + self.centre_offset * math.sin(pose[2]))

    def _new_search(self, start, goal, max_iterations: int | None = None) -> SearchState:
        """A search of this request (``max_iterations``: what is left of the limit; None: all of it)."""
        p, g = self.params, self.grid
        nodes, closed, heap_keys, heap_nodes = self._arrays
        closed[:, 0] = False  # the roots
        hg = self.heuristic_grid
        start_cell, goal_cell = hg.cell(*self._centre(start)), hg.cell(*self._centre(goal))
        joined = hg.regions.joined(self._centre(start), self._centre(goal))
        wavefront = hg.search(goal_cell, start_cell)
        bridge = p.bridge_radius or 4.0 * self.radius
        xmin, xmax, ymin, ymax = g.extent
        # Bridge partners are looked up in the 3 x 3 buckets around a node, so a bucket is at least the bridge
        # radius wide, and wider on big maps with a small radius to keep the table small.
        bucket = max(bridge, math.sqrt((xmax - xmin) * (ymax - ymin) / MAX_BUCKETS))
        bw, bh = max(1, math.ceil((xmax - xmin) / bucket)), max(1, math.ceil((ymax - ymin) / bucket))
        start_cells, goal_cells = core.new_cell_tables()
        trees = core.Trees(nodes, closed, heap_keys, heap_nodes, np.zeros(2, dtype=core.TREE_COUNTS),
                           np.full((2, bw * bh, core.BUCKET_SLOTS), -1, dtype=np.int64),
                           np.zeros((2, bw * bh), dtype=np.int64))
        gw, gh = math.ceil((xmax - xmin) / self.cell), math.ceil((ymax - ymin) / self.cell)
        grid = core.SearchGrid(float(g.origin[0]), float(g.origin[1]), self.cell, gw, gh,
                               int(p.angle_quantization_bins), float(bucket), bw, bh)
        share, factor = self._goal_budget(goal)
        settings = core.SearchSettings(
            cost=cost_model(p, self.radius), start=core.Pose(*map(float, start)), goal=core.Pose(*map(float, goal)),
            turning_radius=self.radius, allow_reverse=p.allow_reverse, goal_tree_grows=1 in self.grown_trees,
            analytic_expansion_ratio=float(p.analytic_expansion_ratio),
            max_shot_length=float(p.analytic_expansion_max_length), check_step=self.check_step,
            goal_tolerance=float(p.tolerance), yaw_tolerance=float(p.yaw_tolerance), bridge_radius=float(bridge),
            bridge_tries=min(p.bridge_tries, core.BUCKET_SLOTS), bridge_retry_interval=p.bridge_retry_interval,
            max_iterations=p.max_iterations if max_iterations is None else max(1, max_iterations),
            candidate_expansion_factor=float(factor),
            candidate_gap_tolerance=float(p.candidate_gap_tolerance), goal_tree_share=float(share),
            goal_tree_probe=0.0, centre_offset=self.centre_offset, start_distance=0.0,
            heuristic_weight=float(p.route_heuristic_weight) if self._is_route else 1.0)
        for t, pose in ((0, start), (1, goal)):
            key = core.cell_key(pose[0], pose[1], pose[2], grid)
            h = math.inf
            if joined:  # (else the 2D search would settle the whole region of one end, to learn it is inf)
                h = core.heuristic(t, pose[0], pose[1], pose[2], wavefront.state, grid, settings)
            if t == 0:
                settings = settings._replace(start_distance=wavefront.distance(*start_cell) if joined else math.inf)
            nodes[t, 0] = (pose[0], pose[1], pose[2], 0.0, h, -1, -1, key, 0.0, 0)
            trees.counts[t]["nodes"] = 1
            core.add_cell((start_cells, goal_cells)[t], key, 0)
            if t in self.grown_trees:
                core.push_root(trees, t, settings.heuristic_weight * h)
            if t == 0:
                # The goal tree starts growing once the start tree has had two analytic shots, so that
                # easy problems cost what one-way Hybrid A* costs.
                shots = h / self.cell / max(p.analytic_expansion_ratio, 1e-9) if math.isfinite(h) else 0.0
                settings = settings._replace(goal_tree_probe=float(2 * max(1.0, math.floor(shots))))
        return SearchState(trees, start_cells, goal_cells, np.zeros(1, dtype=core.SEARCH_COUNTS),
                           core.new_candidates(p.max_candidates), wavefront, grid, settings)

    def _ensure_capacity(self, state: SearchState) -> None:
        """Grow the node and heap arrays when the next chunk of expansions might not fit."""
        need = CHUNK * self.motion.count + 1
        trees = state.trees
        nodes, closed, heap_keys, heap_nodes = trees.nodes, trees.closed, trees.heap_keys, trees.heap_nodes
        if int(trees.counts["nodes"].max()) + need > nodes.shape[1]:
            extra = max(nodes.shape[1], need)
            nodes = np.concatenate([nodes, np.zeros((2, extra), dtype=core.NODE)], axis=1)
            closed = np.concatenate([closed, np.zeros((2, extra), dtype=np.bool_)], axis=1)
        if int(trees.counts["heap"].max()) + need > heap_keys.shape[1]:
            extra = max(heap_keys.shape[1], need)
            heap_keys = np.concatenate([heap_keys, np.zeros((2, extra))], axis=1)
            heap_nodes = np.concatenate([heap_nodes, np.zeros((2, extra), dtype=np.int64)], axis=1)
        state.trees = trees._replace(nodes=nodes, closed=closed, heap_keys=heap_keys, heap_nodes=heap_nodes)
        self._arrays = (nodes, closed, heap_keys, heap_nodes)

    def _kernel_args(self, state: SearchState) -> tuple:
        """The arguments of :func:`~drlplan.planning.search.run_search` for the next chunk."""
        return (state.trees, state.start_cells, state.goal_cells, state.counts, state.candidates,
                state.wavefront.state, self.checker.arrays, self.checker.scalars, self.motion, state.grid,
                state.settings, CHUNK)

    # ------------------------------------------------------------------ results
    def _collect(self, state: SearchState) -> list[Candidate]:
        """The candidates of this round, scored but not yet certified."""
        out = []
        candidates = state.candidates
        for k in range(int(state.search_counts["candidates"])):
            c = candidates.found[k]
            path = extract_path_nb(state.trees.nodes, self.motion, int(c["node0"]), int(c["node1"]), self.radius,
                                   candidates.segment_types[k], candidates.segment_lengths[k], int(c["segments"]),
                                   self.spacing)
            metrics = path_metrics(path, self.checker.clearance(path))
            out.append(Candidate(path, float(c["cost"]), quality_score(metrics, self.params, self.radius), metrics,
                                 None, found_at_expansion=int(c["found_at"])))
        return out

    def _certify_best(self, state: SearchState, start, goal) -> Candidate | None:
        """Certify unchecked candidates from the best score down until one passes; that one (or None).

        With ``smooth_path`` a candidate's shortcut path is tried first and replaces the raw one when it
        scores better and certifies; otherwise the raw path is certified. Candidates scoring worse than a
        certified one stay unchecked: the search could only return them if the checker rejected every
        better one.
        """
        for cand in sorted(state.found, key=lambda c: c.score):
            if cand.certified is None:
                if self.params.smooth_path and self._smooth(cand, state.settings, start, goal):
                    cand.certified = True
                else:
                    cert = self._certify(cand.path, start, goal)
                    cand.certified, cand.failures = cert.ok, cert.failures
            if cand.certified:
                return cand
        return None

    def _smooth(self, cand: Candidate, settings: core.SearchSettings, start, goal) -> bool:
        """Shortcut ``cand`` in place when the smoothed path scores better and certifies; whether it did."""
        smoothed = smooth_path(cand.path, settings, self.checker.arrays, self.checker.scalars, 0.5 * self.radius,
                               self.spacing)
        if smoothed is cand.path:
            return False
        metrics = path_metrics(smoothed, self.checker.clearance(smoothed))
        score = quality_score(metrics, self.params, self.radius)
        if score < cand.score and self._certify(smoothed, start, goal).ok:
            cand.path, cand.metrics, cand.score, cand.smoothed = smoothed, metrics, score, True
            return True
        return False

    def _certify(self, path: np.ndarray, start, goal):
        tol = self.params.tolerance
        return certify(path, self.grid, self.vehicle, start, goal, max_curvature=1.0 / self.radius,
                       spacing=self.spacing, position_tolerance=max(tol, 1e-6),
                       yaw_tolerance=self.params.yaw_tolerance if tol > 0 else 1e-6)

    def _result(self, state: SearchState, best: Candidate | None, t0: float) -> PlanResult:
        if best is not None:
            outcome = SUCCESS
        elif state.timed_out:
            outcome = TIMEOUT
        elif state.status == core.ITERATION_LIMIT:
            outcome = MAX_ITERATIONS
        else:
            outcome = NO_PATH
        stats = state.stats(time.perf_counter() - t0)
        stats.lattice = self.lattice.to_dict()
        partial = None
        if best is None and self.params.terminal_partial:
            partial = extract_path_nb(state.trees.nodes, self.motion, int(state.tree_counts(0)["closest"]), 0,
                                      self.radius, np.zeros(core.MAX_SEGMENTS, dtype=np.int8),
                                      np.zeros(core.MAX_SEGMENTS), 0, self.spacing)
            partial = partial if partial.shape[0] > 1 else None
        ranked = sorted(state.found, key=lambda c: (not c.certified, c.score))
        return PlanResult(outcome, self.name, None if best is None else best.path,
                          {} if best is None else best.metrics, stats, ranked,
                          (state.tree_poses(0), state.tree_poses(1)), partial)
