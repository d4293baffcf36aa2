"""Helpers shared by test modules (importable as ``_shared``: pyproject puts tests/ on the
path). Fixtures live in conftest.py; plain functions and constants live here, because several
conftest.py files exist and ``from _shared import …`` would pick whichever loaded first."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


def require(path: Path) -> Path:
    """Skip the calling test when ``path`` (inside the shared data) does not exist."""
    if not path.exists():
        pytest.skip(f"shared data file missing: {path}")
    return path
