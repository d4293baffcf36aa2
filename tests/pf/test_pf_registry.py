"""The tracker-registry entries of the two trackers share one calling convention."""

from __future__ import annotations

import inspect

import hmtt.baseline
import hmtt.pf


def test_entries_and_signatures():
    assert (hmtt.pf.TRACKER_NAME, hmtt.baseline.TRACKER_NAME) == ("pf", "baseline")
    assert hmtt.pf.TRACKER_CONFIG is hmtt.pf.PFConfig
    assert hmtt.baseline.TRACKER_CONFIG is hmtt.baseline.BaselineConfig
    for fn in (hmtt.pf.run_tracker, hmtt.baseline.run_tracker):
        params = inspect.signature(fn).parameters
        assert list(params) == ["sequence", "config", "init", "quiet"]
        assert params["init"].kind is inspect.Parameter.KEYWORD_ONLY
        assert params["quiet"].kind is inspect.Parameter.KEYWORD_ONLY
