"""Mean-shift ABT (§5.5.6): convergence on a synthetic blob, bin weights, fusion."""

import numpy as np
import pytest

from hmtt.geometry import Ellipse
from hmtt.highlevel.appearance import epanechnikov_weights, histograms
from hmtt.highlevel.meanshift import (MeanShiftConfig, MeanShiftResult, basin, bin_weights,
                                      combine_bin_weights, fuse_positions, mean_shift,
                                      weighted_model)


def blob_scene(cx=60.0, cy=40.0, size=(120, 80)):
    """Bins image: background bin 0, an elliptical target of bins 5 (top) and 9 (bottom)."""
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w]
    e = Ellipse(cx, cy, 30, 16, np.pi / 2)
    bins = np.zeros((h, w), np.uint8)
    inside = e.contains(xs, ys)
    bins[inside & (ys < cy)] = 5
    bins[inside & (ys >= cy)] = 9
    model = histograms(bins.reshape(1, -1), epanechnikov_weights(e, xs, ys), 16)[0]
    return bins, model, e


def test_mean_shift_converges_on_blob():
    bins, model, e = blob_scene()
    start = Ellipse(e.cx + 5, e.cy - 4, e.major, e.minor, e.angle)
    r = mean_shift(bins, model, start, n_bins=16, cfg=MeanShiftConfig(epsilon=0.05))
    assert r.converged
    assert (r.cx, r.cy) == pytest.approx((e.cx, e.cy), abs=0.6)
    assert r.rho > 0.99


def test_mean_shift_in_a_window_with_origin_and_pixel_weights():
    bins, model, e = blob_scene()
    x0, y0, x1, y1 = basin(Ellipse(e.cx + 4, e.cy + 3, e.major, e.minor, e.angle), 120, 80, 0.1)
    # bbox x: 64 ± 8, y: 43 ± 15, margin 0.1·30 = 3
    assert (x0, y0) == (53, 25) and x1 <= 120 and y1 <= 80
    window = bins[y0:y1, x0:x1]
    pw = np.ones(window.shape)
    r = mean_shift(window, model, Ellipse(e.cx + 4, e.cy + 3, e.major, e.minor, e.angle),
                   pixel_weights=pw, origin=(x0, y0), n_bins=16,
                   cfg=MeanShiftConfig(epsilon=0.05))
    assert (r.cx, r.cy) == pytest.approx((e.cx, e.cy), abs=0.8)


def test_bin_weights_hand_computed():
    q = np.array([0.5, 0.25, 0.25, 0.0])
    # w = min(q*/q, 1) with q* = 0.25: (0.5, 1, 1, 1); equalised with η = 0.4: (0.6, 1, 1, 1)
    np.testing.assert_allclose(bin_weights(q, 0.4), [0.6, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(bin_weights(np.zeros(3), 0.4), 1.0)
    np.testing.assert_allclose(bin_weights(np.full(4, 0.25), 0.4), 1.0)  # nothing stands out
    w = combine_bin_weights(np.array([0.6, 1, 1, 1]), [np.array([1, 0.5, 1, 1.0])])
    np.testing.assert_allclose(w, [0.6, 0.5, 1, 1])
    model = np.array([0.25, 0.25, 0.25, 0.25])
    np.testing.assert_allclose(weighted_model(model, w), np.array([0.6, 0.5, 1, 1]) / 3.1)


def test_fusion_gates_and_outliers():
    cfg = MeanShiftConfig(appearance_gate=2.0, outlier_sigma=2.0)
    rs = [MeanShiftResult(10.0, 10.0, True, 3, 0.99), MeanShiftResult(10.5, 10.2, True, 3, 0.98),
          MeanShiftResult(9.8, 9.9, True, 4, 0.99), MeanShiftResult(40.0, 10.0, True, 2, 0.99),
          MeanShiftResult(11.0, 11.0, False, 20, 0.99), MeanShiftResult(10.0, 10.0, True, 3, 0.2)]
    gates = [(0.1, 0.03)] * 6  # gate: d < 0.16
    pos, keep = fuse_positions(rs, gates, cfg)
    # 4: not converged; 5: distance sqrt(0.8) beyond the gate; 3: position outlier
    assert keep == [0, 1, 2]
    assert pos == pytest.approx(((10 + 10.5 + 9.8) / 3, (10 + 10.2 + 9.9) / 3))
    assert fuse_positions([rs[4]], [gates[0]], cfg) == (None, [])


def test_fusion_leaves_out_features_too_young_to_gate():
    # pf-crossing seed 4 with shadow coherence (docs/tracking.md, "Young features"): two
    # features just selected into the pool, σ from one or two distances, pass where the
    # established ones fail; their estimate must not be taken (and learnt into every model)
    cfg = MeanShiftConfig(appearance_gate=3.0, min_gate_sigma=0.02, min_gate_samples=3)
    rs = [MeanShiftResult(10.0, 10.0, True, 3, 0.95), MeanShiftResult(10.4, 10.2, True, 3, 0.95),
          MeanShiftResult(30.0, 12.0, True, 3, 0.6), MeanShiftResult(31.0, 12.0, True, 3, 0.6)]
    # d = sqrt(1 - rho): 0.224 for the first two, 0.632 for the young two
    gates = [(0.2, 0.03), (0.2, 0.03), (0.45, 0.116), (0.40, 0.082)]  # < 0.29, 0.29, 0.80, 0.65
    pos, keep = fuse_positions(rs, gates, cfg, samples=[40, 25, 2, 2])
    assert keep == [0, 1] and pos == pytest.approx((10.2, 10.1))
    # established ones failing: no estimate, rather than the young features' one
    far = [MeanShiftResult(10.0, 10.0, True, 3, 0.5)] * 2 + rs[2:]
    assert fuse_positions(far, gates, cfg, samples=[40, 25, 2, 2]) == (None, [])
    # a new tracker's pool is all young: every feature gates, as without samples
    assert fuse_positions(rs, gates, cfg, samples=[1, 1, 2, 2])[1] == \
        fuse_positions(rs, gates, cfg)[1]
    # 0: every feature gates, a just-selected one (no sample yet) too
    off = MeanShiftConfig(appearance_gate=3.0, min_gate_sigma=0.02, min_gate_samples=0)
    assert fuse_positions(rs, gates, off, samples=[40, 25, 0, 0])[1] == fuse_positions(rs, gates, off)[1]
    with pytest.raises(ValueError, match="min_gate_samples"):
        MeanShiftConfig(min_gate_samples=-1)
