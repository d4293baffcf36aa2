"""The tracker registry: names, errors, and every registered tracker running on a short scene."""

import pytest

from hmtt.annotations import Source
from hmtt.datasets import open_sequence
from hmtt.errors import ConfigError
from hmtt.pipeline import TRACKERS, get_tracker, tracker_names


def test_names_and_unknown_tracker():
    assert {"hmtt", "llt", "pf", "baseline"} <= set(tracker_names())
    with pytest.raises(ConfigError, match="valid trackers are"):
        get_tracker("nope")


@pytest.mark.parametrize("name", ["pf", "baseline"])
def test_annotation_trackers_through_the_registry(name):
    seq = open_sequence("synth:pf-crossing:0:384x288:40")
    out = TRACKERS[name](seq, quiet=True)
    assert out.summary["tracker"] == name and out.summary["frames"] == 40
    assert out.result.records and all(r.source == Source.TRACKER for r in out.result.records)
    assert out.parameters["tracker"] == name


def test_pf_needs_ground_truth(tmp_path):
    import numpy as np
    import cv2

    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i:04d}.png"), np.zeros((20, 30, 3), np.uint8))
    with pytest.raises(ConfigError, match="ground truth"):
        TRACKERS["pf"](open_sequence(str(tmp_path)), quiet=True)


def test_hierarchy_runs_the_thesis_llt_management_and_toml_keeps_pipeline_defaults(tmp_path):
    from hmtt.lowlevel.config import LowLevelConfig
    from hmtt.lowlevel.pipeline import MotionTrackingConfig
    from hmtt.pipeline import PipelineConfig, _load_pipeline_config

    assert PipelineConfig().lowlevel.split_coast_frames == 0
    assert PipelineConfig().lowlevel.keep_grown_blob is False
    # the motion-only tracker keeps the LLT extensions on
    assert MotionTrackingConfig().lowlevel == LowLevelConfig()
    assert LowLevelConfig().split_coast_frames > 0
    p = tmp_path / "c.toml"
    p.write_text("[lowlevel]\ngate_confidence = 0.95\n[highlevel]\nmotion_cues = false\n")
    cfg = _load_pipeline_config(p)
    assert cfg.lowlevel.gate_confidence == 0.95 and cfg.lowlevel.split_coast_frames == 0
    assert cfg.highlevel.motion_cues is False
    p.write_text("[lowlevel]\nsplit_coast_frames = 3\n")
    assert _load_pipeline_config(p).lowlevel.split_coast_frames == 3
    p.write_text("lowlevel = 3\n")
    with pytest.raises(ConfigError, match="must be a table"):
        _load_pipeline_config(p)
