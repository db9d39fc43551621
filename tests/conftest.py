"""Shared fixtures: the copied test data, and the optional full data set beside the project."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

DATA = Path(__file__).parent / "data"
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture
def data_dir() -> Path:
    """Small real maps and cases copied into the repository."""
    return DATA


@pytest.fixture
def shared_data() -> Path:
    """The full public data set (maps and TPCAP cases), when it sits beside the project."""
    if not SHARED.is_dir():
        pytest.skip("the full data set (../shared/data) is not present")
    return SHARED


@pytest.fixture(scope="session")
def ob():
    """OMPL's base module (the reference for the curve tests); skips where ompl is not installed."""
    pytest.importorskip("ompl")
    from ompl import base

    return base
