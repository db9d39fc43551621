"""The paper's two-way search: Hybrid A* trees from both ends, joined by exact bridges, several candidates.

Tree 0 grows from the start, tree 1 from the goal with time-reversed motion; the core alternates between
them. Whenever a node is expanded, exact Reeds-Shepp / Dubins bridges are tried to the nearest recent nodes
of the other tree (within ``bridge_radius``) and, on the analytic-expansion schedule, to the other tree's
root. Every collision-free bridge is a candidate. The search does not stop at the first one: it goes on
until ``max_candidates`` distinct candidates are found, the expansions reach
``candidate_expansion_factor`` times those of the first solution (an expansion budget rather than a clock,
so that the same input always gives the same output; by default 1.5 at a locally compressed goal, where
later candidates often beat the first by 5-20 %, and 1.01 at an open one, where they are near copies of it),
or the shortest candidate comes within ``candidate_gap_tolerance`` of the start's heuristic, an estimate of
the shortest possible path (no later candidate could be much shorter). Candidates are scored by
:func:`drlplan.planning.metrics.quality_score` and certified from the best score down until one passes,
which is returned; all are kept.
"""

from __future__ import annotations

from drlplan.planning.hybrid_astar import HybridAStar


class TwoWayHybridAStar(HybridAStar):
    """Two-way Hybrid A* with candidate collection and selection (see the module docstring)."""

    name = "two-way"
    two_way = True
