"""Background model (§5.3.1), thresholds (§5.3.1.1), segmentation rules (eq. 5.13)."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.detection.background import (BackgroundModel, BackgroundUpdater, ModelKind,
                                       Thresholds, distortions, estimate_thresholds,
                                       motion_filter, train_background)
from hmtt.detection.classes import PixelClass
from hmtt.detection.config import DetectionConfig
from hmtt.detection.segmentation import (CLASS_COLOURS, Segmentation, _segment, colourise,
                                         segment)
from hmtt.errors import ConfigError, SequenceError


# --------------------------------------------------------------------------- distortions

def test_distortions_hand_computed():
    mu = np.array([100.0, 50.0, 20.0])
    sd = np.array([2.0, 1.0, 4.0])
    img = np.array([90.0, 60.0, 10.0])
    # α = Σ I μ/σ² / Σ (μ/σ)² = (90*100/4 + 60*50/1 + 10*20/16) / (2500 + 2500 + 25)
    alpha_ref = (2250.0 + 3000.0 + 12.5) / 5025.0
    beta_ref = np.sqrt(((90 - alpha_ref * 100) / 2) ** 2 + ((60 - alpha_ref * 50) / 1) ** 2
                       + ((10 - alpha_ref * 20) / 4) ** 2)
    alpha, beta = distortions(img, mu, sd)
    assert alpha == pytest.approx(alpha_ref, rel=1e-6)
    assert beta == pytest.approx(beta_ref, rel=1e-5)
    # a pure brightness change has α = k and β = 0
    alpha, beta = distortions(0.7 * mu, mu, sd)
    assert alpha == pytest.approx(0.7, rel=1e-6) and beta == pytest.approx(0.0, abs=1e-4)


# --------------------------------------------------------------------------- motion filter

def test_motion_filter_removes_a_walking_person():
    rng = np.random.default_rng(0)
    t = 50
    bg = 100.0 + rng.normal(0.0, 1.0, (t, 1, 3))
    person = np.array([200.0, 30.0, 60.0])
    samples = bg.copy()
    samples[10:30, 0] = person  # a person covers the pixel 40 % of the window
    keep = motion_filter(samples, kappa=2.5, epsilon=6.0)
    assert keep.shape == (t, 1)
    assert not keep[10:30, 0].any()
    assert keep[:10, 0].all() and keep[30:, 0].all()


def test_motion_filter_iterates_to_the_background_mode():
    # 60 % background, 40 % a moderately different foreground: a single pass with the
    # inflated σ would keep both; iterating removes the foreground.
    rng = np.random.default_rng(1)
    samples = np.concatenate([100 + rng.normal(0, 1.0, (30, 1, 3)),
                              125 + rng.normal(0, 1.0, (20, 1, 3))])
    keep = motion_filter(samples, kappa=2.5, epsilon=3.0)
    assert keep[:30, 0].mean() > 0.9 and not keep[30:, 0].any()


def test_training_builds_bcm_bim_and_unmodelled():
    rng = np.random.default_rng(2)
    t, h, w = 50, 4, 6
    frames = np.clip(np.full((t, h, w, 3), 120.0) + rng.normal(0, 1.5, (t, h, w, 3)), 0, 255)
    frames[:, 0, 0] = 250.0  # saturated: BIM
    frames[10:30, 0, 1] = (10.0, 200.0, 30.0)  # covered 40 % of the time: too few kept samples
    frames[5:10, 2, 2] = (10.0, 200.0, 30.0)  # a person passing: still BCM of the background
    cfg = DetectionConfig(training_frames=t, min_valid_fraction=0.8)
    model = train_background(frames.astype(np.uint8), cfg)
    assert model.kind[0, 0] == ModelKind.BIM
    assert model.kind[0, 1] == ModelKind.NONE
    assert model.kind[2, 2] == ModelKind.BCM
    assert np.allclose(model.mean[2, 2], 120.0, atol=1.5)
    assert model.intensity_mean[0, 0] == pytest.approx(250.0)
    assert (model.std >= cfg.sigma_floor).all()
    assert model.summary()["unmodelled_pixels"] == 1


# --------------------------------------------------------------------------- constructed model

TH = Thresholds(alpha_low=-5.0, alpha_high=5.0, beta=4.0, dark=-10.0, light=10.0)


def _model():
    """A 1×9 model; pixels: 0-3 BCM grey 100, 4 BCM grey 20, 5 BCM grey 230, 6 BIM, 7 none."""
    cfg = DetectionConfig(kappa_intensity=3.0, intensity_epsilon=10.0, frame_diff_threshold=20.0)
    n = 9
    kind = np.full((1, n), ModelKind.BCM, np.uint8)
    kind[0, 6] = ModelKind.BIM
    kind[0, 7] = ModelKind.NONE
    mean = np.full((1, n, 3), 100.0, np.float32)
    mean[0, 4] = 20.0
    mean[0, 5] = 230.0
    std = np.full((1, n, 3), 2.0, np.float32)
    a = np.full((1, n), 0.02, np.float32)
    a[0, 4] = 0.05
    a[0, 5] = 0.005
    b = np.ones((1, n), np.float32)
    imean = np.full((1, n), 250.0, np.float32)
    istd = np.full((1, n), 2.0, np.float32)
    return BackgroundModel(kind, mean, std, a, b, imean, istd, cfg, TH)


@pytest.mark.parametrize("pixel, model_px, expected", [
    ((100, 100, 100), 0, PixelClass.BGC),  # α = 1, β = 0
    ((80, 80, 80), 0, PixelClass.S),  # α̂ = (0.8 − 1)/0.02 = −10 < −5
    ((120, 120, 120), 0, PixelClass.H),  # α̂ = +10 > 5
    ((100, 130, 70), 0, PixelClass.FGC),  # α = 1, β̂ = sqrt(15² + 15²) = 21.2 > 4
    ((60, 90, 40), 0, PixelClass.FGC),  # darker and other chromaticity: foreground wins
    ((25, 25, 25), 0, PixelClass.FGC),  # α = 0.25 < shadow_min_brightness 0.3: too dark for a shadow
    ((14, 14, 14), 4, PixelClass.BB),  # dark, α̂ = (0.7 − 1)/0.05 = −6 ≥ τ_D = −10
    ((2, 2, 2), 4, PixelClass.DF),  # dark, α̂ = −18 < −10
    ((241, 241, 241), 5, PixelClass.BB),  # light, α̂ = (241/230 − 1)/0.005 = 9.6 ≤ 10
    ((250, 250, 250), 5, PixelClass.LF),  # light, α̂ = 17.4 > 10
    ((248, 248, 248), 6, PixelClass.BGI),  # |248 − 250| ≤ max(3·2, 10)
    ((200, 200, 200), 6, PixelClass.FGI),  # |200 − 250| > 10
])
def test_segmentation_rule_per_class(pixel, model_px, expected):
    model = _model()
    img = np.zeros((1, 9, 3), np.uint8)
    img[0, :] = (100, 100, 100)
    img[0, model_px] = pixel
    seg = segment(img, model)
    assert PixelClass(seg.class_map[0, model_px]) == expected
    fg_classes = {PixelClass.FGC, PixelClass.DF, PixelClass.LF, PixelClass.FGI}
    assert bool(seg.foreground[0, model_px]) == (expected in fg_classes)


def test_shadow_lower_bound_can_be_turned_off():
    from dataclasses import replace

    m = _model()
    m0 = BackgroundModel(m.kind, m.mean, m.std, m.a, m.b, m.intensity_mean, m.intensity_std,
                         replace(m.cfg, shadow_min_brightness=0.0), TH)
    img = np.full((1, 9, 3), 100, np.uint8)
    img[0, 0] = 25
    assert segment(img, m0).class_map[0, 0] == PixelClass.S  # eq. 5.13 as printed
    assert segment(img, m).class_map[0, 0] == PixelClass.FGC


def test_shadow_coherence_turns_dark_clothes_into_foreground():
    # a 12×12 grey-100 model (σ 2, a 0.02, b 1); background β̂ mean 1, SD 0.5; z = 3 over
    # 3×3 windows. Every test pixel has mean 80: α = 0.8, α̂ = −10 < τ_α1, so eq. 5.13 says S.
    from dataclasses import replace

    n = 12
    cfg = DetectionConfig(shadow_coherence_z=3.0, shadow_coherence_window=3)
    th = replace(TH, beta_mean=1.0, beta_std=0.5)
    kind = np.full((n, n), ModelKind.BCM, np.uint8)
    model = BackgroundModel(kind, np.full((n, n, 3), 100.0, np.float32),
                            np.full((n, n, 3), 2.0, np.float32), np.full((n, n), 0.02, np.float32),
                            np.ones((n, n), np.float32), np.full((n, n), 250.0, np.float32),
                            np.full((n, n), 2.0, np.float32), cfg, th)
    img = np.full((n, n, 3), 100, np.uint8)
    img[1:4, 1:4] = (80, 83, 77)  # β = sqrt(1.5² + 1.5²) = 2.12 < τ_β = 4: a dark-clothes patch
    img[8, 2] = (80, 83, 77)  # the same, alone
    img[1:4, 7:10] = (80, 81, 79)  # β = sqrt(0.5² + 0.5²) = 0.71: a cast shadow's noise
    img[7:10, 7:10] = (80, 80, 80)  # β = 0
    cm = segment(img, model).class_map
    # the patch: the centre's window holds n = 9 S pixels, mean 2.12 > 1 + 3·0.5/√9 = 1.5;
    # a corner's holds 4, 2.12 > 1 + 3·0.5/√4 = 1.75: all foreground
    assert (cm[1:4, 1:4] == PixelClass.FGC).all()
    # alone (n = 1): 2.12 < 1 + 3·0.5 = 2.5, the per-pixel rule's verdict stands
    assert cm[8, 2] == PixelClass.S
    assert (cm[1:4, 7:10] == PixelClass.S).all() and (cm[7:10, 7:10] == PixelClass.S).all()
    assert (cm[0, :] == PixelClass.BGC).all() and (cm[4, 0:5] == PixelClass.BGC).all()  # the ring
    off = BackgroundModel(model.kind, model.mean, model.std, model.a, model.b,
                          model.intensity_mean, model.intensity_std,
                          replace(cfg, shadow_coherence_z=0.0), th)
    assert (segment(img, off).class_map[1:4, 1:4] == PixelClass.S).all()  # eq. 5.13 as printed
    with pytest.raises(ValueError, match="shadow_coherence_window"):
        DetectionConfig(shadow_coherence_window=4)


def test_shadow_coherence_matches_a_brute_force_window_count():
    # random dark pixels (all S by eq. 5.13) on grey, against the rule computed pixel by
    # pixel: windows count only the S pixels inside the image (none beyond the border)
    from dataclasses import replace

    rng = np.random.default_rng(7)
    n, k, z = 14, 5, 2.0
    cfg = DetectionConfig(shadow_coherence_z=z, shadow_coherence_window=k)
    th = replace(TH, beta_mean=1.0, beta_std=0.5)
    model = BackgroundModel(np.full((n, n), ModelKind.BCM, np.uint8),
                            np.full((n, n, 3), 100.0, np.float32),
                            np.full((n, n, 3), 2.0, np.float32), np.full((n, n), 0.02, np.float32),
                            np.ones((n, n), np.float32), np.full((n, n), 250.0, np.float32),
                            np.full((n, n), 2.0, np.float32), cfg, th)
    img = np.full((n, n, 3), 100, np.uint8)
    dark = rng.random((n, n)) < 0.45
    g = rng.integers(-3, 4, (n, n))
    img[dark] = np.stack([np.full(dark.sum(), 80), 80 + g[dark], 80 - g[dark]], axis=1)
    base = segment(img, BackgroundModel(model.kind, model.mean, model.std, model.a, model.b,
                                        model.intensity_mean, model.intensity_std,
                                        replace(cfg, shadow_coherence_z=0.0), th)).class_map
    S = base == PixelClass.S
    assert (S == dark).all()
    bh = model.normalised_distortions(img)[1]
    want = base.copy()
    r = k // 2
    for y, x in zip(*np.nonzero(S)):
        win = (slice(max(y - r, 0), y + r + 1), slice(max(x - r, 0), x + r + 1))
        cnt, tot = S[win].sum(), bh[win][S[win]].sum()
        if tot > cnt * th.beta_mean + z * th.beta_std * np.sqrt(cnt):
            want[y, x] = PixelClass.FGC
    got = segment(img, model).class_map
    assert 10 < (want == PixelClass.FGC).sum() < S.sum()  # some flip, not all
    assert (got == want).all()


def test_shadow_coherence_refuses_thresholds_without_statistics():
    from hmtt.errors import SequenceError

    m = _model()
    on = BackgroundModel(m.kind, m.mean, m.std, m.a, m.b, m.intensity_mean, m.intensity_std,
                         DetectionConfig(shadow_coherence_z=3.0), TH)  # TH: β̂ statistics 0
    img = np.full((1, 9, 3), 100, np.uint8)
    img[0, 0] = 80
    with pytest.raises(SequenceError, match="shadow_coherence_z"):
        segment(img, on)
    with pytest.raises(ValueError, match="finite"):
        DetectionConfig(shadow_coherence_z=float("inf"))
    with pytest.raises(ValueError, match="both"):
        Thresholds(alpha_low=-5.0, alpha_high=5.0, beta=4.0, dark=-10.0, light=10.0,
                   beta_std=0.5)


def test_unmodelled_pixels_use_frame_differencing():
    model = _model()
    prev = np.full((1, 9, 3), 50, np.uint8)
    cur = prev.copy()
    assert segment(cur, model, prev).class_map[0, 7] == PixelClass.UNMODELLED
    assert segment(cur, model).class_map[0, 7] == PixelClass.UNMODELLED
    cur[0, 7] = (100, 100, 100)  # intensity change 50 > 20
    seg = segment(cur, model, prev)
    assert seg.class_map[0, 7] == PixelClass.UNMODELLED_MOVING and seg.foreground[0, 7]
    cur[0, 7] = (60, 60, 60)  # change 10 < 20
    assert segment(cur, model, prev).class_map[0, 7] == PixelClass.UNMODELLED


def test_shadows_and_highlights_are_not_foreground_unless_asked():
    model = _model()
    img = np.full((1, 9, 3), 100, np.uint8)
    img[0, 0] = 80
    img[0, 1] = 120
    seg = segment(img, model)
    assert seg.class_map[0, 0] == PixelClass.S and seg.class_map[0, 1] == PixelClass.H
    assert not seg.foreground[0, :2].any()
    assert segment(img, model, shadows_are_foreground=True).foreground[0, :2].all()
    # pixel 5 (μ = 230 seen at 100) is a shadow too
    assert seg.counts()["S"] == 2 and seg.mask(PixelClass.S, PixelClass.H)[0, :2].all()


def test_class_map_and_foreground_are_read_only_and_colourised():
    seg = segment(np.full((1, 9, 3), 100, np.uint8), _model())
    with pytest.raises(ValueError):
        seg.class_map[0, 0] = 3
    rgb = colourise(np.array([[PixelClass.FGC, PixelClass.S, PixelClass.H]], np.uint8))
    assert rgb.tolist() == [[list(CLASS_COLOURS[PixelClass.FGC]), list(CLASS_COLOURS[PixelClass.S]),
                             list(CLASS_COLOURS[PixelClass.H])]]
    assert CLASS_COLOURS[PixelClass.FGC] == (255, 0, 255)  # Fig. 5.15a: magenta


# --------------------------------------------------------------------------- thresholds

def test_thresholds_match_the_detection_rate_on_fresh_background():
    rng = np.random.default_rng(3)
    h, w = 40, 50
    base = rng.uniform(40, 200, (h, w, 3))

    def frame():
        return np.clip(base + rng.normal(0, 2.0, (h, w, 3)), 0, 255).round().astype(np.uint8)

    cfg = DetectionConfig(threshold_min=0.0, detection_rate=0.99)
    model = train_background([frame() for _ in range(50)], cfg)
    window = [frame() for _ in range(20)]
    th = estimate_thresholds(model, window)
    assert th.dark == pytest.approx(cfg.kappa_dark * th.alpha_low)  # eq. 5.11
    assert th.light == pytest.approx(cfg.kappa_light * th.alpha_high)
    # β̂'s mean and SD over the window's samples inside eq. 5.2's band (the ones kept as
    # background; noise beyond 2.5 σ is left out like a person would be)
    band = np.maximum(cfg.motion_kappa * model.std, cfg.motion_epsilon)
    bh = np.concatenate([model.normalised_distortions(f)[1][
        (np.abs(f.astype(np.float32) - model.mean) < band).all(axis=2)] for f in window])
    assert th.beta_mean == pytest.approx(bh.mean(), rel=1e-4)
    assert th.beta_std == pytest.approx(bh.std(), rel=1e-4)
    # white noise leaves β 2 degrees of freedom (3 channels less the brightness axis), so
    # β/b, b = RMS β, is about Rayleigh: mean sqrt(π)/2 = 0.886, SD sqrt(1 − π/4) = 0.463
    # (measured 0.931 and 0.47: b comes from the training frames' own mean)
    assert th.beta_mean == pytest.approx(np.sqrt(np.pi) / 2, abs=0.06)
    assert th.beta_std == pytest.approx(np.sqrt(1 - np.pi / 4), abs=0.04)
    model = model.with_thresholds(th)
    bg = np.mean([segment(frame(), model).class_map == PixelClass.BGC for _ in range(10)])
    # α̂ outside [τ_α1, τ_α2] (1 %) or β̂ > τ_β (1 %): between 97 % and 99.5 % stay BgC
    assert 0.97 < bg < 0.995


def test_thresholds_ignore_people_walking_during_the_window():
    rng = np.random.default_rng(4)
    h, w = 30, 30
    base = rng.uniform(60, 180, (h, w, 3))
    frames = [np.clip(base + rng.normal(0, 2.0, (h, w, 3)), 0, 255).astype(np.uint8)
              for _ in range(70)]
    cfg = DetectionConfig(threshold_min=0.0)
    model = train_background(frames[:50], cfg)
    clean = estimate_thresholds(model, frames[50:70])
    walked = []
    for i, f in enumerate(frames[50:70]):
        f = f.copy()
        f[5:25, i:i + 6] = (250, 10, 10)  # a red person crossing
        walked.append(f)
    with_person = estimate_thresholds(model, walked)
    assert with_person.beta == pytest.approx(clean.beta, rel=0.15)


# --------------------------------------------------------------------------- bad input

def test_bad_frames_raise_clear_errors():
    model = _model()
    with pytest.raises(SequenceError, match="grey"):
        segment(np.zeros((1, 9), np.uint8), model)
    with pytest.raises(SequenceError, match="differs from the background model"):
        segment(np.zeros((2, 9, 3), np.uint8), model)
    with pytest.raises(SequenceError, match="uint8"):
        segment(np.zeros((1, 9, 3), np.float32), model)
    with pytest.raises(SequenceError, match="training_frames=50"):
        train_background([np.zeros((4, 4, 3), np.uint8)] * 10, DetectionConfig())
    with pytest.raises(SequenceError, match="frame 1"):
        train_background([np.zeros((4, 4, 3), np.uint8), np.zeros((5, 4, 3), np.uint8)])
    with pytest.raises(SequenceError, match="threshold_frames=20"):
        estimate_thresholds(model, [np.zeros((1, 9, 3), np.uint8)] * 3)
    with pytest.raises(SequenceError, match="no thresholds"):
        segment(np.zeros((1, 9, 3), np.uint8),
                BackgroundModel(model.kind, model.mean, model.std, model.a, model.b,
                                model.intensity_mean, model.intensity_std, model.cfg))


def test_config_rejects_bad_values(tmp_path):
    with pytest.raises(ValueError, match="training_frames must be >= 3. Got 1"):
        DetectionConfig(training_frames=1)
    with pytest.raises(ValueError, match="closing_size must be an odd"):
        DetectionConfig(closing_size=4)
    with pytest.raises(ValueError, match="sensor_low < sensor_high"):
        DetectionConfig(sensor_low=200, sensor_high=100)
    from hmtt.config import load_config, save_config
    cfg = DetectionConfig(training_frames=30, detection_rate=0.99)
    save_config(cfg, tmp_path / "d.toml")
    assert load_config(DetectionConfig, tmp_path / "d.toml") == cfg
    (tmp_path / "bad.toml").write_text("training_frames = 2\n")
    with pytest.raises(ConfigError, match="training_frames"):
        load_config(DetectionConfig, tmp_path / "bad.toml")


# --------------------------------------------------------------------------- updating

def test_updater_absorbs_background_and_not_people():
    rng = np.random.default_rng(5)
    h, w = 10, 10
    cfg = DetectionConfig(update_window=10, update_min_fraction=0.8)
    frames = [np.clip(100 + rng.normal(0, 1.0, (h, w, 3)), 0, 255).astype(np.uint8)
              for _ in range(50)]
    model = train_background(frames, cfg).with_thresholds(TH)
    upd = BackgroundUpdater(model)
    new = None
    for i in range(10):
        img = np.full((h, w, 3), 104, np.uint8)  # slow illumination change
        bgc = np.zeros((h, w), bool)
        bgc[:, :5] = True  # left half background, right half "under a person"
        new = upd.accumulate(img.transpose(2, 0, 1).astype(np.float32), bgc,
                             np.zeros((h, w), bool), np.zeros((h, w), bool))
        if i < 9:
            assert new is None
    assert new is not None
    assert np.allclose(new.mean[:, :5], 104.0, atol=1e-3)
    assert np.allclose(new.mean[:, 5:], model.mean[:, 5:])
    assert new.thresholds == TH


def test_updating_keeps_the_training_motion_cue_unless_the_mean_moves():
    # kept = 0.8 everywhere; a 10-frame window re-estimates every pixel: columns 0-4 from
    # samples at their old mean (an object learnt in training, still there: the cue
    # stays), columns 5-9 from samples 20 grey levels away (> 3 σ: the model learnt
    # something new there, kept = 1)
    h, w = 4, 10
    cfg = DetectionConfig(update_window=10, update_min_fraction=0.8)
    model = BackgroundModel(np.full((h, w), ModelKind.BCM, np.uint8),
                            np.full((h, w, 3), 100.0, np.float32),
                            np.full((h, w, 3), 2.0, np.float32), np.full((h, w), 0.02, np.float32),
                            np.ones((h, w), np.float32), np.zeros((h, w), np.float32),
                            np.zeros((h, w), np.float32), cfg, TH,
                            kept=np.full((h, w), 0.8, np.float32))
    upd = BackgroundUpdater(model)
    img = np.full((h, w, 3), 100, np.uint8)
    img[:, 5:] = 120
    everywhere = np.ones((h, w), bool)
    for _ in range(10):
        new = upd.accumulate(img.transpose(2, 0, 1).astype(np.float32), everywhere,
                             np.zeros((h, w), bool), np.zeros((h, w), bool))
    np.testing.assert_allclose(new.mean[:, 5:], 120.0, atol=1e-3)
    np.testing.assert_array_equal(new.kept[:, :5], np.float32(0.8))
    np.testing.assert_array_equal(new.kept[:, 5:], 1.0)
    with pytest.raises(ValueError, match="kept must be"):
        BackgroundModel(model.kind, model.mean, model.std, model.a, model.b,
                        model.intensity_mean, model.intensity_std, cfg, TH,
                        kept=np.ones((1, 1), np.float32))


def _reference_bcm(samples: np.ndarray, cfg: DetectionConfig):
    """μ, σ, a, b of (K, 3) samples the straightforward way (eqs. 5.5–5.8, float64)."""
    x = samples.astype(np.float64)
    mu = x.mean(axis=0)
    sd = np.maximum(x.std(axis=0), cfg.sigma_floor)
    alpha = (x * mu / sd ** 2).sum(axis=1) / ((mu / sd) ** 2).sum()
    beta = np.sqrt((((x - alpha[:, None] * mu) / sd) ** 2).sum(axis=1))
    a = max(np.sqrt(np.mean((alpha - 1.0) ** 2)), cfg.brightness_floor)
    b = max(np.sqrt(np.mean(beta ** 2)), cfg.chroma_floor)
    return mu, sd, a, b


def test_updater_matches_the_straightforward_computation():
    # §5.3.4 on a constructed window: BCM pixels re-estimated from their BgC samples (or
    # their S/H samples, sampled every update_stride-th frame), BIM pixels from their BgI
    # samples, the rest untouched; compared with μ, σ, a, b, μ^I, σ^I computed directly
    # from the selected samples.
    rng = np.random.default_rng(11)
    h, w, n = 6, 8, 12
    cfg = DetectionConfig(update_window=n, update_min_fraction=0.75, update_stride=3,
                          chroma_floor=0.05)  # low floor: b is the computed value
    kind = np.full((h, w), ModelKind.BCM, np.uint8)
    kind[:, 7] = ModelKind.BIM
    mean0 = rng.uniform(60, 180, (h, w, 3)).astype(np.float32)
    model = BackgroundModel(kind, mean0, np.full((h, w, 3), 2.0, np.float32),
                            np.full((h, w), 0.02, np.float32), np.full((h, w), 1.0, np.float32),
                            mean0.mean(axis=2), np.full((h, w), 3.0, np.float32), cfg, TH)
    gain = rng.uniform(0.85, 1.15, n)  # brightness changes: a is well above its floor
    imgs = np.clip(mean0[None] * gain[:, None, None, None] + rng.normal(0, 4.0, (n, h, w, 3)),
                   0, 255).astype(np.uint8)
    bgc = rng.random((n, h, w)) < 0.9  # most pixels background in most frames
    bgc[:, 0, :] = rng.random((n, w)) < 0.5  # row 0: too rarely background
    sh = ~bgc
    sh[:, 1, :] = True  # row 1: shadow all the time
    bgc[:, 1, :] = False
    bgi = bgc & (kind == ModelKind.BIM)
    bgc &= kind == ModelKind.BCM
    sh &= kind == ModelKind.BCM
    upd = BackgroundUpdater(model)
    new = None
    for t in range(n):
        new = upd.accumulate(imgs[t].transpose(2, 0, 1).astype(np.float32), bgc[t], sh[t],
                             bgi[t])
    assert new is not None
    sh_frames = np.arange(n) % cfg.update_stride == 0
    updated = 0
    for y in range(h):
        for x in range(w):
            if kind[y, x] == ModelKind.BIM:
                sel = bgi[:, y, x]
                if sel.sum() >= cfg.update_min_fraction * n:
                    inten = imgs[sel, y, x].astype(np.float64).mean(axis=1)
                    assert new.intensity_mean[y, x] == pytest.approx(inten.mean(), abs=1e-4)
                    assert new.intensity_std[y, x] == pytest.approx(inten.std(), abs=1e-4)
                    updated += 1
                continue
            if bgc[:, y, x].sum() >= cfg.update_min_fraction * n:
                sel = bgc[:, y, x]
            elif sh[sh_frames, y, x].sum() >= cfg.update_min_fraction * sh_frames.sum():
                sel = sh[:, y, x] & sh_frames
            else:  # neither: the old model stays
                np.testing.assert_array_equal(new.mean[y, x], model.mean[y, x])
                assert new.a[y, x] == model.a[y, x] and new.b[y, x] == model.b[y, x]
                continue
            mu, sd, a, b = _reference_bcm(imgs[sel, y, x], cfg)
            np.testing.assert_allclose(new.mean[y, x], mu, rtol=0, atol=1e-4)
            np.testing.assert_allclose(new.std[y, x], sd, rtol=0, atol=1e-4)
            assert new.a[y, x] == pytest.approx(a, abs=1e-4)
            assert new.b[y, x] == pytest.approx(b, abs=1e-4)
            assert a > 2 * cfg.brightness_floor and b > cfg.chroma_floor  # not the floors
            updated += 1
    assert updated >= 30  # most pixels were re-estimated, rows 0 (mostly) and others not
    np.testing.assert_array_equal(new.kind, kind)
