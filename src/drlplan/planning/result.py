"""What a planner returns: a value with the status, the chosen path, every candidate and the statistics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SUCCESS, NO_PATH, TIMEOUT = "success", "no_path", "timeout"


@dataclass
class Candidate:
    """One joined path of the search with its metrics, score and certification outcome (``certified`` is
    None when the candidate was not checked because a better-scoring one passed)."""

    path: np.ndarray  # (N, 4) x, y, theta, direction
    cost: float  # search cost (penalised length)
    score: float  # quality score (lower is better), see metrics.quality_score
    metrics: dict
    certified: bool | None
    failures: list[str] = field(default_factory=list)
    found_at_expansion: int = 0
    smoothed: bool = False  # the path was shortcut after the search

    def summary(self) -> dict:
        """JSON-ready description (without the poses)."""
        return {"score": self.score, "cost": self.cost, "certified": self.certified,
                "found_at_expansion": self.found_at_expansion, "smoothed": self.smoothed, **self.metrics,
                **({"failures": self.failures} if self.failures else {})}


@dataclass
class PlanResult:
    """Status (``success``, ``no_path`` or ``timeout``), the best certified path and the search record."""

    status: str
    planner: str
    path: np.ndarray | None
    metrics: dict
    stats: dict
    candidates: list[Candidate]
    trees: tuple[np.ndarray, np.ndarray] = (np.zeros((0, 3)), np.zeros((0, 3)))
    partial: np.ndarray | None = None  # best partial path when asked for (terminal_partial)

    @property
    def success(self) -> bool:
        """True when a certified path was found."""
        return self.status == SUCCESS
