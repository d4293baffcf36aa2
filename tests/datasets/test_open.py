"""``open_sequence``: every kind of spec, and the errors for the rest."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from hmtt.annotations import Annotation, SequenceInfo, TargetRecord
from hmtt.datasets import open_sequence
from hmtt.datasets.open import parse_synth_spec
from hmtt.datasets.sequences import (CorruptFrameWarning, ImageFolderSequence, MOTSequence,
                                     VideoSequence)
from hmtt.errors import FrameReadError, SequenceError
from hmtt.geometry import Box

CAVIAR = "caviar_EnterExitCrossingPaths1front"


def _images(d: Path, numbers, pattern="{:06d}.jpg", size=(16, 12)) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    for i in numbers:
        cv2.imwrite(str(d / pattern.format(i)), np.full((size[1], size[0], 3), 10 * i, np.uint8))
    return d


@pytest.mark.parametrize("spec, expected", [
    ("synth:groups", ("groups", 0, None, None)),
    ("synth:pf-crossing:7", ("pf-crossing", 7, None, None)),
    ("synth:groups:3:768x576", ("groups", 3, (768, 576), None)),
    ("synth:groups:3:768x576:40", ("groups", 3, (768, 576), 40)),
    ("synth:groups::384x288", ("groups", 0, (384, 288), None)),
])
def test_parse_synth_spec(spec, expected):
    assert parse_synth_spec(spec) == expected


@pytest.mark.parametrize("spec, message", [
    ("synth:", "expected synth:SCENARIO"),
    ("synth:groups:x", "seed 'x'"),
    ("synth:groups:-2", "seed must be >= 0"),
    ("synth:groups:1:384", "WIDTHxHEIGHT"),
    ("synth:groups:1:0x288", "WIDTHxHEIGHT"),
    ("synth:groups:1:384x288:0", "frame count must be > 0"),
    ("synth:groups:1:384x288:5:6", "too many fields"),
])
def test_parse_synth_spec_errors(spec, message):
    with pytest.raises(SequenceError, match=message):
        parse_synth_spec(spec)


def test_unknown_spec_lists_what_was_tried(tmp_path):
    with pytest.raises(SequenceError, match="Tried: synth:") as err:
        open_sequence(tmp_path / "absent")
    assert "video" in str(err.value)
    (tmp_path / "empty").mkdir()
    with pytest.raises(SequenceError, match="synth folder.*MOTChallenge.*image folder"):
        open_sequence(tmp_path / "empty")
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(SequenceError, match="Tried: a video file"):
        open_sequence(tmp_path / "notes.txt")


def test_single_image_rejected(tmp_path):
    d = _images(tmp_path / "f", [1, 2])
    with pytest.raises(SequenceError, match="single image"):
        open_sequence(d / "000001.jpg")


def test_image_folder_and_parent_folder(tmp_path):
    d = _images(tmp_path / "walk" / "frames", [0, 1, 2], pattern="walk{:04d}.png")
    for spec in (d, str(d), tmp_path / "walk"):
        seq = open_sequence(spec)
        assert isinstance(seq, ImageFolderSequence)
        assert (seq.name, seq.n_frames, seq.first_frame) == ("walk", 3, 0)
        assert seq.ground_truth() is None


def test_mot_folder_by_img1(tmp_path):
    root = tmp_path / "MOT17-02"
    _images(root / "img1", [1, 2, 3])
    seq = open_sequence(root)
    assert isinstance(seq, MOTSequence) and (seq.n_frames, seq.first_frame) == (3, 1)


def test_mot_folder_by_frames_and_marks(tmp_path):
    root = tmp_path / "TUD-like"
    _images(root / "frames", [1, 2])
    (root / "det").mkdir()
    (root / "det" / "det.txt").write_text("1,-1,1,2,3,4,0.9\n")
    seq = open_sequence(root)
    assert isinstance(seq, MOTSequence) and len(seq.detections()) == 1


def test_video_and_passthrough(tmp_path):
    path = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 5.0, (32, 24))
    for i in range(6):
        w.write(np.full((24, 32, 3), 30 * i, np.uint8))
    w.release()
    seq = open_sequence(path)
    assert isinstance(seq, VideoSequence) and (seq.n_frames, seq.fps) == (6, 5.0)
    assert open_sequence(seq) is seq


def test_skip_corrupt_is_passed_on(tmp_path):
    d = _images(tmp_path / "g", [1, 2, 4])
    with pytest.raises(FrameReadError, match="000003.jpg"):
        open_sequence(d)
    with pytest.warns(CorruptFrameWarning, match="000003.jpg"):
        seq = open_sequence(d, skip_corrupt=True)
    assert seq.n_frames == 4 and seq.frame(3).number == 3


def test_real_sequences(shared_data):
    tud = open_sequence(shared_data / "tud_campus")
    assert isinstance(tud, MOTSequence)
    assert (tud.n_frames, tud.width, tud.height, tud.first_frame) == (71, 640, 480, 1)
    caviar = open_sequence(shared_data / CAVIAR)
    assert isinstance(caviar, ImageFolderSequence)
    assert (caviar.n_frames, caviar.first_frame, caviar.name) == (383, 0, CAVIAR)
    video = open_sequence(shared_data / CAVIAR / "EnterExitCrossingPaths1front.mpg")
    assert isinstance(video, VideoSequence) and video.n_frames == 383


# ---------------------------------------------------------------------- ground truth backed
def _formats():
    from hmtt.datasets import formats

    return formats


def test_synth_style_folder_loads_gt(tmp_path):
    formats = _formats()
    root = tmp_path / "scene"
    _images(root / "frames", [0, 1, 2], pattern="{:06d}.png", size=(20, 10))
    records = [TargetRecord(frame=f, target_id=1, box=Box(1.0 + f, 2.0, 5.0, 6.0))
               for f in range(3)]
    ann = Annotation(sequence=SequenceInfo(name="scene", width=20, height=10, fps=12.5,
                                           first_frame=0, n_frames=3), records=records)
    formats.save_annotation(ann, root / "gt.xml", "hmtt")
    seq = open_sequence(root)
    assert (seq.name, seq.n_frames, seq.fps, seq.first_frame) == ("scene", 3, 12.5, 0)
    gt = seq.ground_truth()
    assert [r.box.x for r in gt.records] == [1.0, 2.0, 3.0]


def test_synth_folder_first_frame_mismatch(tmp_path):
    formats = _formats()
    root = tmp_path / "scene"
    _images(root / "frames", [0, 1], pattern="{:06d}.png")
    ann = Annotation(sequence=SequenceInfo(name="scene", width=16, height=12, fps=25.0,
                                           first_frame=1, n_frames=2))
    formats.save_annotation(ann, root / "gt.xml", "hmtt")
    with pytest.raises(SequenceError, match="first_frame 1"):
        open_sequence(root)


def test_tud_campus_gt_via_open(shared_data):
    _formats()
    gt = open_sequence(shared_data / "tud_campus").ground_truth()
    stats = gt.stats()
    assert (stats["objects"], stats["targets"], stats["first_frame"]) == (359, 8, 1)


def test_synth_spec():
    seq = open_sequence("synth:groups:1::5")
    assert seq.n_frames == 5 and (seq.width, seq.height) == (384, 288)
    again = open_sequence("synth:groups:1::5")
    np.testing.assert_array_equal(seq[4].image, again[4].image)
    assert seq.ground_truth() is not None
    with pytest.raises(SequenceError, match="unknown scenario 'nope'.*groups"):
        open_sequence("synth:nope")
