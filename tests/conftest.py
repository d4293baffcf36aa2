"""Shared fixtures: the read-only real data in ../shared/data (skipped when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

from _shared import ROOT, SHARED_DATA, require  # noqa: F401  (re-exported for old imports)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` beside the checkout; tests using it skip when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real sequences not available: {SHARED_DATA} is absent "
                    "(it is beside the project checkout on developer machines and CI)")
    return SHARED_DATA
