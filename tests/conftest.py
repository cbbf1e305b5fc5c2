"""Shared fixtures. Real data lives in ../shared/data beside the clone; tests skip cleanly without it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")

# fuzzing (tests/fuzz): "ci" by default; "deep" for a long run: pytest -m fuzz --hypothesis-profile deep
settings.register_profile("ci", max_examples=int(os.environ.get("HYBRIDTRACK_FUZZ_EXAMPLES", "1000")), deadline=None,
                          derandomize=True, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("deep", max_examples=100_000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile("ci")

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture
def shared_data() -> Path:
    if not SHARED.is_dir():
        pytest.skip(f"real data folder {SHARED} is absent (CI lays ../shared beside the clone)")
    return SHARED
