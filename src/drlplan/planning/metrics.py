"""Path metrics of the Bench-MR kind and the candidate quality score of the two-way search."""

from __future__ import annotations

import math

import numpy as np



def step_geometry(path: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pair of consecutive rows: chord length, absolute heading change and the curvature of the circular
    arc joining the two poses (0 at cusps / repeats).

    For poses sampled on an arc of radius R, ``2 sin(|dtheta| / 2) / chord`` is exactly 1/R.
    """
    d = np.diff(path[:, :3], axis=0)
    chord = np.hypot(d[:, 0], d[:, 1])
    dth = np.abs((d[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(chord > 1e-12, 2.0 * np.sin(dth / 2.0) / chord, 0.0)
    return chord, dth, kappa


def path_metrics(path: np.ndarray, clearance: np.ndarray | None = None) -> dict:
    """Length, reverse length, cusps, curvature (max, mean), angle over length and clearance (min, mean)."""
    ds, dth, kappa = step_geometry(path)
    length = float(ds.sum())
    reverse = float(ds[path[1:, 3] < 0].sum())
    cusps = int(np.count_nonzero(path[1:, 3] != path[:-1, 3]))
    turn = float(dth.sum())
    out = {
        "length": length,
        "reverse_length": reverse,
        "cusps": cusps,
        "max_curvature": float(kappa.max()) if kappa.size else 0.0,
        "mean_curvature": float((kappa * ds).sum() / length) if length > 0 else 0.0,
        "angle_over_length": turn / length if length > 0 else 0.0,
        "total_turning": turn,
        "poses": int(path.shape[0]),
    }
    if clearance is not None and clearance.size:
        out["min_clearance"] = float(clearance.min())
        out["mean_clearance"] = float(clearance.mean())
    return out


def quality_score(metrics: dict, params, turning_radius: float) -> float:
    """The two-way search's candidate score (lower is better), in metres::

        length + w_rev * reverse_length + w_cusp * cusps + w_curv * R * total_turning
               + w_clear * max(0, clearance_scale - min_clearance)
    """
    w_cusp = turning_radius if params.score_cusp_weight is None else params.score_cusp_weight
    score = (metrics["length"] + params.score_reverse_weight * metrics["reverse_length"]
             + w_cusp * metrics["cusps"]
             + params.score_curvature_weight * turning_radius * metrics["total_turning"])
    if "min_clearance" in metrics:
        score += params.score_clearance_weight * max(0.0, params.clearance_scale - metrics["min_clearance"])
    return float(score) if math.isfinite(score) else math.inf
