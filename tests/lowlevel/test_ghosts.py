"""Ghosts handed back to the background: the kept share of training, the ring contrast, the
absorption, and the monitor end to end on constructed scenes (extension of §5.4/§5.5)."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.detection.background import train_background
from hmtt.detection.config import DetectionConfig
from hmtt.detection.detector import Detector
from hmtt.geometry import Mask
from hmtt.lowlevel.config import LowLevelConfig
from hmtt.lowlevel.ghosts import GhostMonitor
from hmtt.lowlevel.tracker import LowLevelTracker

H, W = 60, 80
GREY = (120, 120, 120)
RED = (220, 30, 30)


def _flat(colour=GREY) -> np.ndarray:
    f = np.empty((H, W, 3), np.uint8)
    f[:] = colour
    return f


def _square_mask(x0=30, y0=20, w=10, h=20) -> Mask:
    bits = np.zeros((H, W), bool)
    bits[y0:y0 + h, x0:x0 + w] = True
    return Mask.from_full(bits)


def test_training_records_the_share_of_kept_samples():
    # 20 frames; pixel (5, 5) is covered by a red object in 4 of them: the motion filter
    # drops those 4 (far from the median), so 16/20 = 0.8 are kept; elsewhere all 20.
    rng = np.random.default_rng(0)
    frames = []
    for t in range(20):
        f = np.clip(120 + rng.normal(0, 1.0, (H, W, 3)), 0, 255).astype(np.uint8)
        if t in (3, 7, 11, 15):
            f[5, 5] = RED
        frames.append(f)
    cfg = DetectionConfig(training_frames=20, motion_kappa=5.0)
    m = train_background(frames, cfg)
    assert m.kept[5, 5] == pytest.approx(0.8)
    assert m.kept[30, 40] == pytest.approx(1.0)
    assert m.with_thresholds(m.thresholds).kept[5, 5] == pytest.approx(0.8)  # carried along


def _fitted(model_frame: np.ndarray) -> Detector:
    cfg = DetectionConfig(training_frames=10, threshold_frames=3, min_blob_area=20)
    rng = np.random.default_rng(1)
    frames = [np.clip(model_frame + rng.normal(0, 1.0, model_frame.shape), 0, 255)
              .astype(np.uint8) for _ in range(13)]
    det = Detector(cfg)
    det.fit(frames)
    return det


def test_ring_contrast_is_1_for_an_object_and_0_for_a_ghost():
    with_square = _flat()
    with_square[20:40, 30:40] = RED
    mask = _square_mask()
    # a red square on a flat grey model: it differs from its ring in the frame (Bhattacharyya
    # distance 1: disjoint histograms) and not in the model (distance 0) -> share 1
    det = _fitted(_flat())
    assert det.ring_contrast(mask, with_square) == pytest.approx(1.0)
    # the model learnt the square, the frame shows flat grey: the ghost's share is 0
    det = _fitted(with_square)
    assert det.ring_contrast(mask, _flat()) == pytest.approx(0.0)
    # both identical: no contrast either way -> 0.5
    assert det.ring_contrast(mask, with_square) == pytest.approx(0.5)


def test_absorb_hands_a_region_back_to_the_background():
    with_square = _flat()
    with_square[20:40, 30:40] = RED
    det = _fitted(with_square)
    frame = _flat()
    res = det.update(frame)
    assert len(res.observations) == 1  # the ghost of the learnt square
    before = det.model
    changed = det.absorb(_square_mask(), frame, res.foreground)
    assert changed == 200
    m = det.model
    assert m is not before
    np.testing.assert_allclose(m.mean[25, 35], GREY)  # the frame's colour
    outside = np.ones((H, W), bool)
    outside[20:40, 30:40] = False
    np.testing.assert_allclose(m.std[25, 35], np.median(before.std[outside], axis=0))
    assert m.a[25, 35] == pytest.approx(float(np.median(before.a[outside])))
    assert m.kept[25, 35] == 0.0  # learnt from one frame: a later ghost there passes the cue
    assert m.kept[0, 0] == before.kept[0, 0]
    np.testing.assert_array_equal(m.mean[outside], before.mean[outside])  # nothing else moved
    assert det.update(frame).observations == ()


def _ghost_scene(n: int, sway_frames: int, seed: int = 0):
    """A red square swaying ±2 px around x = 30 during the first ``sway_frames`` frames (so
    the model learns it, with some samples of the floor), then gone; textured floor."""
    rng = np.random.default_rng(seed)
    floor = rng.uniform(90, 150, (H, W, 3))
    frames = []
    for t in range(n):
        f = floor + rng.normal(0, 1.5, (H, W, 3))
        if t < sway_frames:
            x = 30 + (2, 1, 0, -1, -2, -1, 0, 1)[t % 8]
            f[20:40, x:x + 10] = RED
        frames.append(np.clip(f, 0, 255).astype(np.uint8))
    return frames


def _run(frames, det_cfg, ll_cfg, train):
    det = Detector(det_cfg)
    det.fit(frames[:train])
    bank = LowLevelTracker(ll_cfg)
    mon = GhostMonitor(ll_cfg)
    per_frame = []
    for k, f in enumerate(frames):
        d = det.update(f)
        tr = bank.update(d.observations, frame=k)
        mon.step(det, f, d, tr, bank)
        per_frame.append((d, tr))
    return mon, per_frame


def test_a_ghost_is_handed_back_after_ghost_frames_and_disappears():
    det_cfg = DetectionConfig(training_frames=40, threshold_frames=5, min_blob_area=30,
                              update_window=0)
    ll = LowLevelConfig(ghost_frames=6)
    frames = _ghost_scene(90, sway_frames=45)
    mon, per_frame = _run(frames, det_cfg, ll, train=45)
    assert len(mon.handed_back) == 1
    frame, llt = mon.handed_back[0]
    d, tr = per_frame[frame]
    # after the training, while the ghost is the only confirmed LLT; then no more blob
    assert frame > 45 and [t.track_id for t in tr.tracks if t.confirmed] == [llt]
    assert all(not d2.observations for d2, _ in per_frame[frame + 1:])
    assert all(llt not in {t.track_id for t in tr2.tracks} for _, tr2 in per_frame[frame + 1:])
    # disabled: the ghost stays for good
    mon0, per0 = _run(frames, det_cfg, LowLevelConfig(ghost_frames=0), train=45)
    assert mon0.handed_back == [] and len(per0[-1][0].observations) == 1


def test_a_ghost_is_handed_back_with_background_updating_on():
    # the square sways over the whole 70-frame training window; the tracker replays it
    # from frame 0 and the updater's first window (frames 0-49) re-estimates the square's
    # pixels from the square's own samples: their mean does not move, so the training's
    # motion cue (kept) stays and the ghost left at frame 70 is still handed back
    det_cfg = DetectionConfig(training_frames=50, threshold_frames=20, min_blob_area=30,
                              update_window=50)
    frames = _ghost_scene(130, sway_frames=70)
    mon, per_frame = _run(frames, det_cfg, LowLevelConfig(), train=70)
    assert [f for f, _ in mon.handed_back] == [79]  # 70 + confirmation + 8 frames
    assert per_frame[-1][0].observations == ()


@pytest.mark.parametrize("override", [{"ghost_kept": 0.5}, {"ghost_contrast": 0.01},
                                      {"ghost_frames": 200}])
def test_every_ghost_cue_is_required(override):
    # the ghost of the swaying square fails each cue in turn: its kept share (about 0.9)
    # is not below 0.5, its contrast (about 0.3) is not below 0.01, and it is not seen for
    # 200 frames (the speed cue: test_the_ghost_count_needs_consecutive_frames)
    det_cfg = DetectionConfig(training_frames=40, threshold_frames=5, min_blob_area=30,
                              update_window=0)
    frames = _ghost_scene(90, sway_frames=45)
    cfg = LowLevelConfig(**{"ghost_frames": 6, **override})
    mon, per_frame = _run(frames, det_cfg, cfg, train=45)
    assert mon.handed_back == []
    assert len(per_frame[-1][0].observations) == 1


class _FakeDetector:
    """Scripted ring contrasts; a kept share of 0.5 everywhere; records absorptions."""

    def __init__(self, contrasts):
        from types import SimpleNamespace

        self.contrasts = list(contrasts)
        self.model = SimpleNamespace(kept=np.full((H, W), 0.5, np.float32))
        self.absorbed = []

    def ring_contrast(self, mask, image):
        return self.contrasts.pop(0)

    def absorb(self, mask, image, foreground=None):
        self.absorbed.append(mask)
        return mask.area


def _fake_step(mon, det, speed=0.0, frame=0):
    from types import SimpleNamespace

    track = SimpleNamespace(track_id=7, confirmed=True, observation=0,
                            blob=SimpleNamespace(mask=_square_mask()),
                            state=np.array([0.0, speed, 0.0, 0.0, 0, 0, 0, 0, 0]))
    tracks = SimpleNamespace(frame=frame, tracks=[track])
    dropped = []
    bank = SimpleNamespace(drop=lambda ids: dropped.extend(ids))
    out = mon.step(det, None, SimpleNamespace(ready=True, foreground=None), tracks, bank)
    return out, dropped


def test_the_ghost_count_needs_consecutive_frames():
    # ghost_frames = 3: low contrast twice, one high-contrast frame, then three low ones:
    # handed back at the third of those, not at the fourth low frame overall
    mon = GhostMonitor(LowLevelConfig(ghost_frames=3))
    det = _FakeDetector([0.2, 0.2, 0.9, 0.2, 0.2, 0.2])
    got = [_fake_step(mon, det, frame=k) for k in range(6)]
    assert [out for out, _ in got] == [(), (), (), (), (), (7,)]
    assert got[5][1] == [7] and len(det.absorbed) == 1 and mon.handed_back == [(5, 7)]
    # a moving LLT is not counted (and its contrast is not even computed)
    mon = GhostMonitor(LowLevelConfig(ghost_frames=1))
    det = _FakeDetector([])
    assert _fake_step(mon, det, speed=2.0) == ((), [])


def test_hand_back_leaves_the_spared_pixels_of_a_ghost_blob_in_the_foreground():
    # find, then hand_back with a spared region (the high level's person standing on the
    # ghost): the absorbed mask is the blob without it, and the foreground grown around
    # the blob by the absorption loses it too
    from types import SimpleNamespace

    mon = GhostMonitor(LowLevelConfig(ghost_frames=1))
    det = _FakeDetector([0.2])
    track = SimpleNamespace(track_id=7, confirmed=True, observation=0,
                            blob=SimpleNamespace(mask=_square_mask()),
                            state=np.zeros(9))
    fg = np.zeros((H, W), bool)
    fg[18:42, 28:42] = True  # the blob (30..39 x 20..39) and a 2 px rim
    d = SimpleNamespace(ready=True, foreground=fg)
    found = mon.find(det, None, d, SimpleNamespace(frame=5, tracks=[track]))
    assert [t.track_id for t in found] == [7] and det.absorbed == []
    dropped = []
    spare = _square_mask(x0=35, w=5)  # the blob's right half
    got = []
    det.absorb = lambda mask, image, foreground=None: got.append((mask, foreground))
    out = mon.hand_back(det, None, d, found, SimpleNamespace(drop=dropped.extend), {7: spare})
    assert out == (7,) and dropped == [7] and mon.handed_back == [(5, 7)]
    (mask, foreground), = got
    assert mask == _square_mask(w=5)  # the left half only
    assert not foreground[20:40, 35:40].any() and foreground[20:40, 30:35].all()
    assert fg[20:40, 35:40].all()  # the detection's own map is left alone
    # without a spare region the whole blob goes, as step does
    got.clear()
    mon.hand_back(det, None, d, found, SimpleNamespace(drop=dropped.extend))
    assert got[0][0] == _square_mask() and got[0][1] is fg


def test_mean_under_and_ring_contrast_of_masks_cut_by_the_image_border():
    from hmtt.lowlevel.ghosts import _mean_under

    values = np.zeros((H, W), np.float32)
    values[:, :5] = 1.0
    # a 10x10 mask at (-5, -5): its 5x5 inside the image all have value 1
    bits = np.ones((10, 10), bool)
    assert _mean_under(values, Mask(-5, -5, bits)) == 1.0
    assert _mean_under(values, Mask(W + 3, 0, bits)) == 1.0  # wholly outside: no pixel
    assert _mean_under(values, Mask(-10, -10, np.ones((H + 20, W + 20), bool))) == pytest.approx(5 / W)
    # a red square cut by the left border, on a grey model: still an object (share 1)
    det = _fitted(_flat())
    frame = _flat()
    frame[20:40, 0:6] = RED
    cut = Mask(-4, 20, np.ones((20, 10), bool))
    assert det.ring_contrast(cut, frame) == pytest.approx(1.0)
    assert det.ring_contrast(Mask(-40, 0, np.ones((5, 5), bool)), frame) == 0.5
    big = Mask(-5, -5, np.ones((H + 10, W + 10), bool))  # no ring left in the image
    assert det.ring_contrast(big, frame) == 0.5


def test_a_person_standing_still_is_not_a_ghost():
    # the square enters after training and stands still over pixels the model learnt with
    # motion (the swaying square of the training): slow and over low kept shares, but it
    # stands out from its surroundings in the frame, not in the model -> never handed back
    det_cfg = DetectionConfig(training_frames=40, threshold_frames=5, min_blob_area=30,
                              update_window=0)
    frames = _ghost_scene(90, sway_frames=45)
    frames = [f.copy() for f in frames]
    for t in range(45, 90):
        frames[t][20:40, 30:40] = (30, 30, 220)  # a blue person standing where the ghost was
    mon, per_frame = _run(frames, det_cfg, LowLevelConfig(ghost_frames=6), train=45)
    assert mon.handed_back == []
    assert len(per_frame[-1][0].observations) == 1


@pytest.mark.parametrize("field, value", [("ghost_frames", -1), ("ghost_speed", 0.0),
                                          ("ghost_contrast", 1.0), ("ghost_kept", 0.0)])
def test_ghost_parameters_are_checked(field, value):
    with pytest.raises(ValueError, match=field):
        LowLevelConfig(**{field: value})


def test_the_models_mean_image_is_the_rounded_mean_and_follows_absorption():
    with_square = _flat()
    with_square[20:40, 30:40] = RED
    det = _fitted(with_square)
    img = det.model.mean_image
    assert img.dtype == np.uint8 and not img.flags.writeable
    np.testing.assert_array_equal(img, np.clip(det.model.mean + 0.5, 0, 255).astype(np.uint8))
    det.absorb(_square_mask(), _flat())
    np.testing.assert_array_equal(det.model.mean_image[25, 35], GREY)
