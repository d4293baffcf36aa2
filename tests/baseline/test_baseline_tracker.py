"""Background subtraction + blobs + SORT on constructed frames and on real sequences."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.annotations import Annotation, SequenceInfo, Source
from hmtt.baseline import BaselineConfig, BaselineTracker, BlobDetector, run_tracker
from hmtt.config import config_from_dict, config_to_dict
from hmtt.datasets.sequence import Sequence
from hmtt.errors import ConfigError
from hmtt.frame import Frame
from hmtt.geometry import iou_box, Box


class Frames(Sequence):
    def __init__(self, frames):
        self._f = frames
        self.name, self.n_frames = "constructed", len(frames)
        self.height, self.width = frames[0].shape[:2]
        self.fps, self.first_frame = 25.0, 0

    def _read(self, index):
        return Frame(index, index, self._f[index])


def scene(n=125, start=100, seed=0):
    """Static noisy background; from frame ``start`` a bright 20x40 box moves right 3 px/frame.

    The long warm-up matters: OpenCV's automatic learning rate is 1/frames-seen at first, so
    early on a slow uniform object is absorbed into the background within a few frames."""
    rng = np.random.default_rng(seed)
    frames, boxes = [], []
    for t in range(n):
        img = np.full((120, 160, 3), 90.0) + rng.normal(0, 3, (120, 160, 3))
        if t >= start:
            x = 20 + 3 * (t - start)
            img[30:70, x:x + 20] = (230, 200, 60)
            boxes.append(Box(x, 30, 20, 40))
        else:
            boxes.append(None)
        frames.append(np.clip(img, 0, 255).astype(np.uint8))
    return Frames(frames), boxes


def test_detector_finds_the_moving_box():
    seq, boxes = scene()
    det = BlobDetector(BaselineConfig())
    found = [det.detect(f.image) for f in seq]
    assert all(len(d) == 0 for d in found[2:100])  # background learnt, noise removed
    for t in range(101, 125):
        assert len(found[t]) == 1
        assert iou_box(Box(*found[t][0]), boxes[t]) > 0.85


def test_ignore_boxes_mask_the_foreground():
    seq, boxes = scene()
    det = BlobDetector(BaselineConfig(ignore_boxes=((0.0, 0.0, 160.0, 120.0),)))
    assert all(len(det.detect(f.image)) == 0 for f in seq)


def test_run_tracker_one_identity_after_min_hits():
    seq, boxes = scene()
    ann = run_tracker(seq, BaselineConfig(), quiet=True)
    assert ann.target_ids() == [1]
    # detected from frame 100; confirmed at its third consecutive detection (frame 102)
    assert ann.frames()[0] == 102 and ann.frames()[-1] == 124
    for r in ann.records:
        assert r.source == Source.TRACKER and r.box is not None
        assert iou_box(r.box, boxes[r.frame]) > 0.7
    with pytest.raises(ConfigError, match="init must be None"):
        run_tracker(seq, BaselineConfig(), init=Annotation(SequenceInfo()), quiet=True)


def test_snapshot_lists_detections_and_tracks():
    seq, boxes = scene(n=105)
    tr = BaselineTracker(BaselineConfig(subtractor="knn"))
    snaps = [tr.update(f) for f in seq]
    assert snaps[-1].detections.shape == (1, 4)
    (rep,) = snaps[-1].reported
    assert rep.confirmed and rep.hits >= 3 and iou_box(Box(*rep.box_xywh), boxes[104]) > 0.7


def test_config_validation_and_round_trip():
    for bad in ({"subtractor": "gmg"}, {"min_hits": 0}, {"max_age": -1}, {"iou_threshold": 0.0},
                {"learning_rate": 2.0}, {"ignore_boxes": ((0, 0, -1, 3),)}, {"close_size": -2}):
        with pytest.raises(ValueError, match="Got"):
            BaselineConfig(**bad)
    cfg = BaselineConfig(ignore_boxes=((0, 0, 110, 22),), subtractor="knn")
    assert config_from_dict(BaselineConfig, config_to_dict(cfg)) == cfg


def test_real_sequence_tud_campus(shared_data):
    """Regression band on TUD-Campus (71 frames): the baseline must keep tracking people."""
    from _shared import require
    from hmtt.datasets import open_sequence
    from hmtt.datasets.formats import load_annotation
    from hmtt.evaluate import score

    folder = require(shared_data / "tud_campus")
    seq = open_sequence(folder)
    gt = load_annotation(require(folder / "gt" / "gt.txt"))
    pred = run_tracker(seq, BaselineConfig(), quiet=True)
    s = score(gt, pred).summary()
    # measured 2026-12-13: MOTA -0.150, IDF1 0.278, HOTA 0.190 (bench/bench_baseline.py)
    assert 0.20 <= s["IDF1"] <= 0.36
    assert 0.14 <= s["HOTA"] <= 0.26
    assert -0.30 <= s["MOTA"] <= 0.0
