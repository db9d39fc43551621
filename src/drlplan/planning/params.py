"""Parameters of the Hybrid A* planners, named (and, where the meaning matches, scaled) as in Nav2's Smac
Hybrid-A* planner, plus the two-way search and the candidate quality score.

Load them from a YAML file: either a flat mapping of these names, or a Nav2 params file, whose
``planner_server: ros__parameters: GridBased:`` block is read (keys we do not model are listed in
:data:`NAV2_IGNORED` and skipped; anything else unknown is an error).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from drlplan.errors import InputError
from drlplan.io.files import read_yaml
from drlplan.validation import RULE, check_names, choice, flag, integer, number, validate

MOTION_MODELS = ("REEDS_SHEPP", "DUBIN")
#: ``max_iterations`` of a parameter file that asks for no limit (Nav2: a value <= 0).
UNLIMITED_ITERATIONS = 2**62

#: Nav2 GridBased keys that configure things outside our model (costmaps, plugins, ROS); read and skipped.
NAV2_IGNORED = frozenset({
    "plugin", "downsample_costmap", "downsampling_factor", "cost_travel_multiplier",
    "lookup_table_size", "cache_obstacle_heuristic", "debug_visualizations", "smoother",
    "use_quadratic_cost_penalty", "allow_primitive_interpolation",
    "coarse_search_resolution", "goal_heading_mode", "terminal_checking_interval", "max_on_approach_iterations",
    "retrospective_penalty", "analytic_expansion_max_cost", "analytic_expansion_max_cost_override",
    "use_final_approach_orientation", "angle_quantization_bins_for_heuristic",
})


_WHERE = "planner parameter "


@dataclass(frozen=True)
class PlannerParams:
    """Every knob of the search, with its unit and default.

    Costs: a motion primitive of arc length ``s`` costs ``s``, times ``non_straight_penalty`` when it turns
    (``non_straight_penalty + change_penalty`` when it also turns the other way than the previous one),
    times ``reverse_penalty`` when it drives backwards, times ``1 + cost_penalty * (1 - clearance /
    clearance_scale)`` near obstacles; a gear change adds ``cusp_penalty`` metres.
    """

    # --- search space (Nav2 names) ---
    motion_model_for_search: str = choice("REEDS_SHEPP", options=MOTION_MODELS,
                                          doc="REEDS_SHEPP (forward + reverse) or DUBIN (forward only)")
    minimum_turning_radius: float | None = number(None, above=0, optional=True, unit="m",
                                                  doc="None: the vehicle's own (it may not be smaller)")
    angle_quantization_bins: int = integer(72, at_least=4, doc="heading cells per turn")
    xy_resolution: float | None = number(None, above=0, optional=True, unit="m", doc=(
        "search cell size; None: derived from the car (planning.lattice): R / 32 but at least the map's cell (at most "
        "0.3 R), and "
        "0.3 R for routes longer than 20 R (then R / 32 again if that finds no path); collision stays exact at "
        "the map's resolution either way, and a result's stats.lattice says which lattice it came from"))
    route_heuristic_weight: float = number(1.05, at_least=1, doc=(
        "the long-route lattice orders its open lists by cost + weight * heuristic: a path within this factor of "
        "that lattice's cheapest, found with 5-8x fewer expansions on the 100by100 maps (turn penalties make "
        "plain A* expand a band metres wide along a long route); 1: A*"))
    steering_bins: int = integer(1, at_least=1, doc="curvatures per side: 1 gives hard left / straight / hard right")
    primitive_length: float | None = number(None, above=0, optional=True, unit="m", doc=(
        "None: Nav2's choice on the lattice's cell (chord >= sqrt(2) cells, whole heading bins); setting it (or "
        "xy_resolution) keeps one lattice for every route"))
    allow_unknown: bool = flag(False, doc="drive through unknown cells (-1); Nav2's default is true, ours keeps "
                               "them blocked")
    # --- costs (Nav2 names, Nav2 defaults) ---
    reverse_penalty: float = number(2.0, at_least=1, doc="multiplier on reversing")
    change_penalty: float = number(0.0, at_least=0, doc="added to the turn multiplier when steering flips side")
    non_straight_penalty: float = number(1.2, at_least=1, doc="multiplier on turning primitives")
    cost_penalty: float = number(0.0, at_least=0, doc="clearance cost weight (0: off)")
    cusp_penalty: float | None = number(None, at_least=0, optional=True, unit="m",
                                        doc="added per gear change; None: the turning radius")
    clearance_scale: float = number(1.0, above=0, unit="m", doc="clearance beyond this costs nothing")
    # --- analytic expansion (Nav2 names) ---
    analytic_expansion_ratio: float = number(3.5, at_least=0,
                                             doc="try a shot every max(1, h_cells / ratio) expansions")
    analytic_expansion_max_length: float = number(float("inf"), above=0, finite=False, unit="m",
                                                  doc="longer shots are not tried")
    # --- limits and goal (Nav2 names) ---
    max_planning_time: float = number(5.0, above=0, unit="s",
                                      doc="wall-clock limit (a stop on it depends on the machine's speed)")
    max_iterations: int = integer(200_000, at_least=1, doc=(
        "expansions, both trees together; low enough to bind well before max_planning_time on a slow machine "
        "(a plan it stops is the same on every run)"))
    tolerance: float = number(0.0, at_least=0, unit="m",
                              doc="a node this close (and within yaw_tolerance) counts as the goal")
    yaw_tolerance: float = number(math.radians(1.0), at_least=0, unit="rad", doc="used with tolerance")
    terminal_partial: bool = flag(False, doc="on a limit, return the node closest to the goal (status stays)")
    downsample_obstacle_heuristic: bool = flag(True, doc="run the 2D wavefront on a grid twice as coarse (Nav2)")
    smooth_path: bool = flag(True, doc="shortcut the path with exact curves (re-certified; the raw path "
                             "otherwise)")
    trapped_refinement: int = integer(10, at_least=1, doc=(
        "when a tree runs out of nodes before any path is found (its end is boxed in on this lattice, as a car in "
        "a slot barely longer than itself is), search again on a lattice this many times finer in position, "
        "twice that in heading, with at least 3 steering bins a side; 1: never"))
    # --- two-way search ---
    max_candidates: int = integer(5, at_least=1, doc="stop after this many distinct joined paths")
    candidate_expansion_factor: float | None = number(None, at_least=1, optional=True, doc=(
        "... or after this many times the first solution's expansions; None: decided per problem like the goal "
        "tree's share (later candidates pay off at compressed goals, while at open ones they are near copies)"))
    compressed_goal_candidate_factor: float = number(1.5, at_least=1,
                                                     doc="the automatic factor at a compressed goal ...")
    open_goal_candidate_factor: float = number(1.01, at_least=1, doc="... and elsewhere")
    candidate_gap_tolerance: float = number(0.1, at_least=0, doc=(
        "... or once the shortest candidate is within this fraction of the start's heuristic (an estimate of the "
        "shortest possible path: later candidates could hardly be shorter)"))
    bridge_radius: float | None = number(None, above=0, optional=True, unit="m",
                                         doc="other-tree nodes this close are bridge partners; None: 4 radii")
    bridge_tries: int = integer(3, at_least=1, doc="nearest partners tried per expansion")
    bridge_retry_interval: int = integer(8, at_least=0, doc=(
        "expansions before a partner is tried again (a shot from a parent's child to the same partner mostly "
        "fails as the parent's did)"))
    goal_tree_share: float | None = number(None, at_least=0, at_most=1, optional=True, doc=(
        "fraction of expansions given to the goal tree after a short probe; None: decided per problem, high when "
        "the goal is locally compressed (most car-length moves out of it collide), low otherwise"))
    compressed_goal_share: float = number(0.5, at_least=0, at_most=1,
                                          doc="the automatic share at a compressed goal ...")
    open_goal_share: float = number(0.01, at_least=0, at_most=1, doc="... and elsewhere")
    # --- candidate quality score: length + w_rev*reverse + w_cusp*cusps + w_curv*mean|k|*R ... ---
    score_reverse_weight: float = number(1.0, at_least=0, doc="per metre driven backwards (on top of its length)")
    score_cusp_weight: float | None = number(None, at_least=0, optional=True, doc="per cusp; None: the turning radius")
    score_curvature_weight: float = number(0.5, at_least=0, doc="per metre, times mean |curvature| * turning radius")
    score_clearance_weight: float = number(1.0, at_least=0,
                                           doc="per metre that min clearance falls short of clearance_scale")

    def __post_init__(self) -> None:
        validate(self, _WHERE)

    @property
    def allow_reverse(self) -> bool:
        """Whether reverse primitives are used."""
        return self.motion_model_for_search == "REEDS_SHEPP"

    def with_overrides(self, **changes) -> "PlannerParams":
        """A copy with some fields changed (unknown names raise :class:`InputError`)."""
        check_names(PlannerParams, changes, "", what="planner parameter")
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain mapping of every field."""
        return asdict(self)


def params_from_mapping(doc: dict, where: str) -> PlannerParams:
    """Build parameters from a flat mapping, or from a Nav2 params file's ``GridBased`` block."""
    block = _nav2_block(doc)
    if block is not None:
        doc = {k: v for k, v in block.items() if k not in NAV2_IGNORED}
    check_names(PlannerParams, doc, f"{where}: ", what="planner parameter")
    values = dict(doc)
    for f in fields(PlannerParams):  # YAML may write a count as 72.0
        if f.metadata[RULE].kind == "integer" and isinstance(values.get(f.name), float) and values[f.name].is_integer():
            values[f.name] = int(values[f.name])
    if isinstance(values.get("max_iterations"), int) and values["max_iterations"] <= 0:
        values["max_iterations"] = UNLIMITED_ITERATIONS  # Nav2 reads max_iterations <= 0 as no limit
    try:
        return PlannerParams(**values)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def _nav2_block(doc: dict) -> dict | None:
    """The ``GridBased`` mapping of a Nav2 params file (any nesting under planner_server), or None."""
    if "planner_server" in doc:
        doc = doc["planner_server"] or {}
        doc = doc.get("ros__parameters", doc) if isinstance(doc, dict) else {}
    if isinstance(doc, dict) and isinstance(doc.get("GridBased"), dict):
        return doc["GridBased"]
    return None


def load_params(path: str | Path) -> PlannerParams:
    """Read planner parameters from YAML (flat, or a Nav2 params file with a ``GridBased`` block)."""
    path = Path(path)
    doc = read_yaml(path, "parameter file")
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise InputError(f"{path}: planner parameters must be a mapping")
    return params_from_mapping(doc, str(path))
