"""Shared fixtures: the read-only real data in ../shared/data (skipped when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` beside the checkout; tests using it skip when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real sequences not available: {SHARED_DATA} is absent "
                    "(it is beside the project checkout on developer machines and CI)")
    return SHARED_DATA


def require(path: Path) -> Path:
    """Skip the calling test when ``path`` (inside the shared data) does not exist."""
    if not path.exists():
        pytest.skip(f"shared data file missing: {path}")
    return path
