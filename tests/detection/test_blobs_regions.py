"""Blobs (§5.3.3), scene regions (§5.3.4) and the Detector end to end on small scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmtt.detection.background import (_bcm_distortion_scales, _build_pixel_models,
                                       distortions)
from hmtt.detection.blobs import blob_from_mask, clean_mask, extract_blobs
from hmtt.detection.config import DetectionConfig
from hmtt.detection.detector import Detector
from hmtt.detection.regions import SceneRegions, load_regions, save_regions
from hmtt.errors import FormatError, SequenceError
from hmtt.geometry import Mask, Polygon, ellipse_from_mask


# --------------------------------------------------------------------------- blobs

def test_rectangle_blob_has_hand_computed_ellipse_and_box():
    m = np.zeros((40, 30), bool)
    m[5:25, 10:16] = True  # 6 wide, 20 tall
    [b] = extract_blobs(m, min_area=1)
    assert b.label == 1 and b.area == 120
    assert b.box.xywh == (10.0, 5.0, 6.0, 20.0)
    # variance of a uniform run of n pixels (unit squares) = n²/12; full axis = 4 sqrt(var)
    assert b.ellipse.cx == pytest.approx(12.5) and b.ellipse.cy == pytest.approx(14.5)
    assert b.ellipse.major == pytest.approx(4 * math.sqrt(400 / 12))
    assert b.ellipse.minor == pytest.approx(4 * math.sqrt(36 / 12))
    assert b.ellipse.angle == pytest.approx(math.pi / 2)
    assert b.z.tolist() == pytest.approx([12.5, 14.5, b.ellipse.major, b.ellipse.minor, math.pi / 2])
    # the contour runs along the rectangle's border pixels
    xs, ys = b.contour[:, 0], b.contour[:, 1]
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (10, 15, 5, 24)
    # agrees with the shared moment-preserving ellipse of hmtt.geometry
    ref = ellipse_from_mask(m)
    assert b.ellipse.major == pytest.approx(ref.major) and b.ellipse.angle == pytest.approx(ref.angle)


def test_rotated_blob_angle():
    yy, xx = np.mgrid[0:60, 0:60]
    # a thin bar along the diagonal y = x (45° from +x towards +y)
    m = (np.abs(xx - yy) <= 1) & (xx > 5) & (xx < 55)
    [b] = extract_blobs(m, 1)
    assert b.ellipse.angle == pytest.approx(math.pi / 4, abs=0.02)


@pytest.mark.parametrize("bits", [
    np.ones((1, 1), bool),  # one pixel: a contour of 1 point
    np.ones((1, 7), bool),  # a horizontal line
    np.ones((7, 1), bool),  # a vertical line
    np.eye(2, dtype=bool),  # two diagonal pixels
])
def test_degenerate_blobs_never_crash(bits):
    b = blob_from_mask(Mask(3, 4, bits))
    assert b is not None and b.area == bits.sum()
    assert all(math.isfinite(v) for v in b.z) and b.ellipse.minor > 0
    assert len(b.contour) >= 1


def test_empty_masks_give_no_blob():
    assert blob_from_mask(Mask.empty()) is None
    assert blob_from_mask(np.zeros((5, 5), bool)) is None
    assert extract_blobs(np.zeros((5, 5), bool)) == []


def test_minimum_area_and_labels():
    m = np.zeros((20, 20), bool)
    m[1:3, 1:3] = True  # 4 px
    m[10:15, 10:15] = True  # 25 px
    blobs = extract_blobs(m, min_area=5)
    assert [b.area for b in blobs] == [25] and blobs[0].label == 1
    assert len(extract_blobs(m, min_area=1)) == 2


def test_clean_mask_majority_closing_opening_and_ignore():
    m = np.zeros((30, 30), bool)
    m[5:20, 5:15] = True
    m[12, 10] = False  # a hole: closed
    m[25, 25] = True  # salt noise: removed by the majority filter
    out = clean_mask(m, majority_size=3, closing_size=5, opening_size=3)
    assert out[12, 10] and not out[25, 25]
    ign = np.zeros_like(m)
    ign[:, :10] = True
    out = clean_mask(m, ignore=ign)
    assert not out[:, :10].any() and out[10, 12]
    assert np.array_equal(clean_mask(m, majority_size=1, closing_size=1, opening_size=1), m)


# --------------------------------------------------------------------------- regions

def _write(tmp_path, text):
    p = tmp_path / "regions.toml"
    p.write_text(text)
    return p


def test_regions_file_round_trip_and_observation_filter(tmp_path):
    p = _write(tmp_path, "roi = [[10, 10], [50, 10], [50, 50], [10, 50]]\n"
                         "security_border = 5\n"
                         "ignore = [[[0, 0], [8, 0], [8, 8], [0, 8]]]\n")
    reg = load_regions(p)
    assert reg.security_border == 5 and len(reg.ignore) == 1
    save_regions(reg, tmp_path / "copy.toml")
    assert load_regions(tmp_path / "copy.toml") == reg
    masks = reg.masks(60, 60)
    assert masks.roi[30, 30] and not masks.roi[5, 30]
    assert masks.border[7, 30] and not masks.border[2, 30]
    assert masks.ignore[3, 3] and not masks.ignore[20, 20]

    def blob(y0, y1, x0, x1):
        m = np.zeros((60, 60), bool)
        m[y0:y1, x0:x1] = True
        return blob_from_mask(m)

    assert masks.accepts(blob(20, 30, 20, 30))  # inside
    assert masks.accepts(blob(2, 12, 20, 30))  # partly inside the ROI
    assert masks.accepts(blob(4, 8, 20, 24))  # outside, centroid within the border
    assert not masks.accepts(blob(0, 3, 20, 24))  # outside the border
    assert SceneRegions().masks(4, 3).roi.all()


@pytest.mark.parametrize("text, match", [
    ("roi = [[0, 0], [10, 0]]\n", "at least 3"),
    ("roi = [[0, 0], [10, 0], [10, 'a']]\n", "vertex 2"),
    ("roi = [[0, 0], [10, 0], [20, 0]]\n", "zero area"),
    ("security_border = -1\n", "security_border"),
    ("security_border = 2.5\n", "security_border"),
    ("roi = [[0, 0], [10, 0], [10, 10]]\nborder = 3\n", "unknown key"),
    ("roi = [[0, 0], [10, 0]\n", "not valid TOML"),
    ("ignore = [[0, 0], [1, 1], [2, 0]]\n", "ignore\\[0\\]"),
])
def test_malformed_regions_files(tmp_path, text, match):
    p = _write(tmp_path, text)
    with pytest.raises(FormatError, match=match) as exc:
        load_regions(p)
    assert str(p) in str(exc.value)


def test_regions_outside_the_image(tmp_path):
    reg = load_regions(_write(tmp_path, "roi = [[0, 0], [400, 0], [400, 100], [0, 100]]\n"))
    with pytest.raises(FormatError, match=r"roi vertex 1 \(400, 0\) is outside the 384x288 image"):
        reg.masks(384, 288)
    with pytest.raises(FormatError, match="no such regions file"):
        load_regions(tmp_path / "missing.toml")
    reg.masks(400, 100)  # fits a bigger image (vertices on the edge are allowed)


# --------------------------------------------------------------------------- updater maths

def test_closed_form_distortion_scales_match_the_samples():
    rng = np.random.default_rng(7)
    x = rng.multivariate_normal([120, 90, 60], [[9, 4, 2], [4, 6, 1], [2, 1, 4]], size=4000)
    mu, sd = x.mean(0), x.std(0)
    alpha, beta = distortions(x, mu, sd)
    a_ref = np.sqrt(np.mean((alpha.astype(float) - 1) ** 2))
    b_ref = np.sqrt(np.mean(beta.astype(float) ** 2))
    a, b = _bcm_distortion_scales(np.cov(x.T, bias=True), mu, sd)
    assert a == pytest.approx(a_ref, rel=1e-3) and b == pytest.approx(b_ref, rel=1e-3)
    # and the training computes the same from the samples
    pm = _build_pixel_models(x[:, None, :], DetectionConfig(training_frames=3, motion_kappa=50,
                                                           brightness_floor=1e-6, chroma_floor=1e-6))
    assert pm.a[0] == pytest.approx(a_ref, rel=1e-3) and pm.b[0] == pytest.approx(b_ref, rel=1e-3)


# --------------------------------------------------------------------------- detector

def _scene(n, h=60, w=80, seed=0):
    """A textured static background with a red square crossing it (1 px per frame)."""
    rng = np.random.default_rng(seed)
    base = rng.uniform(60, 180, (h, w, 3))
    out = []
    for t in range(n):
        f = base + rng.normal(0, 2.0, (h, w, 3))
        x = 5 + t % (w - 20)
        f[20:40, x:x + 10] = (220, 30, 30)
        out.append(np.clip(f, 0, 255).astype(np.uint8))
    return out


def test_detector_fit_then_update_finds_the_moving_square():
    cfg = DetectionConfig(training_frames=20, threshold_frames=5, min_blob_area=20)
    frames = _scene(40)
    det = Detector(cfg)
    det.fit(frames)
    res = det.update(frames[30])
    assert res.ready and len(res.observations) == 1
    b = res.observations[0]
    assert b.box.xywh == pytest.approx((5 + 30, 20, 10, 20), abs=1)
    assert res.z.shape == (1, 5)
    assert res.class_map.shape == (60, 80) and res.foreground.sum() == pytest.approx(200, abs=20)


def test_detector_streaming_training_and_regions():
    cfg = DetectionConfig(training_frames=20, threshold_frames=5, min_blob_area=20)
    frames = _scene(40)
    reg = SceneRegions(roi=Polygon(((50, 0), (80, 0), (80, 60), (50, 60))))
    det = Detector(cfg, reg)
    results = [det.update(f) for f in frames]
    assert not any(r.ready for r in results[:24]) and all(r.ready for r in results[25:])
    assert results[0].observations == () and results[0].class_map is None
    assert len(results[30].blobs) == 1 and results[30].observations == ()  # left of the ROI
    assert len(results[39].observations) == 1  # x = 44..53 overlaps the ROI


def test_detector_bad_input():
    cfg = DetectionConfig(training_frames=20, threshold_frames=5)
    frames = _scene(30)
    with pytest.raises(SequenceError, match="only 10 frames to train on.*25 frames"):
        Detector(cfg).fit(frames[:10])
    det = Detector(cfg)
    det.fit(frames)
    with pytest.raises(SequenceError, match="differs from the background model"):
        det.update(np.zeros((61, 80, 3), np.uint8))
    with pytest.raises(SequenceError, match="grey"):
        det.update(np.zeros((60, 80), np.uint8))
    with pytest.raises(FormatError, match="outside"):
        Detector(cfg, SceneRegions(roi=Polygon(((0, 0), (100, 0), (100, 10))))).fit(frames)
