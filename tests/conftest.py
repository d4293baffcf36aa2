"""Shared fixtures: the read-only real data ($SHARED_DATA, else ../shared/data beside the
checkout; skipped when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from hmtt.datasets.shared_data import absent_reason

from _shared import ROOT, SHARED_DATA, require  # noqa: F401  (re-exported for old imports)

# Property tests draw the same examples on every run (a CI run must not go red by luck);
# HMTT_HYPOTHESIS=explore draws new ones, to hunt for bugs (an unclosed XML comment that
# hung format detection was found that way).
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HMTT_HYPOTHESIS", "deterministic"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The real sequences (:func:`hmtt.datasets.shared_data_dir`: ``$SHARED_DATA``, else
    ``../shared/data`` beside the checkout); tests using it skip when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real sequences not available: {absent_reason(SHARED_DATA, option=None)}")
    return SHARED_DATA
