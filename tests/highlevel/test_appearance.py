"""Appearance models (§5.5.3–5.5.5) on hand-computed cases."""

import math

import numpy as np
import pytest

from hmtt.geometry import Ellipse
from hmtt.highlevel.appearance import (FEATURE_WEIGHTS, N_FEATURES, AppearanceConfig, ModelPool,
                                       bhattacharyya, epanechnikov_weights, feature_bins,
                                       hellinger, histograms, ring_weights, variance_ratio)


def test_49_features_one_per_direction():
    assert N_FEATURES == 49 and FEATURE_WEIGHTS.shape == (49, 3)
    dirs = {tuple(w) for w in FEATURE_WEIGHTS}
    assert len(dirs) == 49
    for w in FEATURE_WEIGHTS:
        assert tuple(-w) not in dirs  # v and −v are the same feature
        assert np.all(np.abs(w) <= 2) and np.any(w != 0)
        if np.all(np.abs(w) % 2 == 0):
            pytest.fail(f"{w} is a multiple of another feature")
    for raw in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [1, -1, 0], [2, -1, -1]):
        assert tuple(raw) in dirs  # raw channels, intensity and chrominance approximations


def test_feature_ranges_map_to_all_bins():
    black, white = np.array([[0, 0, 0]], np.uint8), np.array([[255, 255, 255]], np.uint8)
    # R (1,0,0): black -> bin 0, white -> K-1
    r = int(np.flatnonzero((FEATURE_WEIGHTS == [1, 0, 0]).all(axis=1))[0])
    assert feature_bins(black)[r, 0] == 0 and feature_bins(white)[r, 0] == 63
    # R - G: range [-255, 255]; pure red is the maximum, pure green the minimum
    rg = int(np.flatnonzero((FEATURE_WEIGHTS == [1, -1, 0]).all(axis=1))[0])
    red, green = np.array([[255, 0, 0]], np.uint8), np.array([[0, 255, 0]], np.uint8)
    assert feature_bins(red)[rg, 0] == 63 and feature_bins(green)[rg, 0] == 0
    assert feature_bins(black)[rg, 0] == 31  # (0+255)*255//510 = 127 -> 127*64>>8 = 31
    rng = np.random.default_rng(1)
    b = feature_bins(rng.integers(0, 256, (50, 50, 3), dtype=np.uint8), n_bins=16)
    assert b.shape == (49, 50, 50) and b.max() == 15 and b.min() == 0


def test_feature_bins_equal_the_integer_formula():
    # the float32 product must floor exactly as floor(floor((F - Fmin)·255/span)·K/256) in
    # integers (checked on all 2^24 colours when written; here every 5th level per channel
    # plus both ends, for K = 64 and two others)
    levels = np.unique(np.r_[np.arange(0, 256, 5), 254, 255])
    rgb = np.stack(np.meshgrid(levels, levels, levels, indexing="ij"), -1).reshape(-1, 3)
    w = FEATURE_WEIGHTS.astype(np.int64)
    v = w @ rgb.T
    fmin = 255 * np.minimum(w, 0).sum(axis=1)[:, None]
    span = 255 * np.abs(w).sum(axis=1)[:, None]
    for k in (64, 16, 100):
        ref = (((v - fmin) * 255 // span) * k) >> 8
        assert np.array_equal(feature_bins(rgb.astype(np.uint8), n_bins=k), ref)


def test_epanechnikov_kernel_and_histogram():
    e = Ellipse(5, 5, 8, 4, 0.0)
    assert epanechnikov_weights(e, np.array([5.0]), np.array([5.0]))[0] == 1.0
    assert epanechnikov_weights(e, np.array([7.0]), np.array([5.0]))[0] == pytest.approx(0.75)
    assert epanechnikov_weights(e, np.array([10.0]), np.array([5.0]))[0] == 0.0
    bins = np.array([[0, 1, 1, 3]], np.uint8)
    h = histograms(bins, np.array([1.0, 0.5, 0.5, 2.0]), 4)
    np.testing.assert_allclose(h, [[0.25, 0.25, 0.0, 0.5]])
    np.testing.assert_allclose(histograms(bins, np.zeros(4), 4), 0.0)


def test_ring_between_margins():
    e = Ellipse(50, 50, 20, 20, 0.0)  # radius 10; inner radius 12, outer 16
    xs = np.array([50 + 11.0, 50 + 13.0, 50 + 15.9, 50 + 17.0])
    np.testing.assert_array_equal(ring_weights(e, xs, np.full(4, 50.0)), [0, 1, 1, 0])


def test_variance_ratio_hand_computed():
    # 2 bins. p = (1, 0), clutter = (0, 1), δ = 0.001: L = (log 1000, -log 1000)
    p = np.array([[1.0, 0.0]])
    q = np.array([[0.0, 1.0]])
    L = math.log(1000.0)
    # var(L; p) = 0, var(L; q) = 0 -> within 0 -> defined as 0
    assert variance_ratio(p, q)[0] == 0.0
    p = np.array([[0.8, 0.2]])
    q = np.array([[0.2, 0.8]])
    L = np.log(np.array([4.0, 0.25]))
    var = lambda phi: (phi * L**2).sum() - ((phi * L).sum()) ** 2
    expected = var(np.array([0.5, 0.5])) / (var(p[0]) + var(q[0]))
    assert variance_ratio(p, q)[0] == pytest.approx(expected)
    # a partner identical to the target makes the clutter look like the target: ratio falls
    assert variance_ratio(p, q, [p])[0] < expected
    # identical target and clutter: no discrimination
    assert variance_ratio(p, p)[0] == pytest.approx(0.0)


def test_bhattacharyya():
    p = np.array([0.5, 0.5, 0.0])
    assert bhattacharyya(p, p) == pytest.approx(1.0)
    assert hellinger(p, np.array([0.0, 0.0, 1.0])) == pytest.approx(1.0)
    assert bhattacharyya(p, np.array([1.0, 0.0, 0.0])) == pytest.approx(math.sqrt(0.5))


def test_model_pool_selection_and_long_run():
    pool = ModelPool(AppearanceConfig(n_current=2, n_long_run=1))
    r = np.zeros(49)
    r[[5, 6]] = [3.0, 2.0]
    pool.select(r)
    assert pool.current == (5, 6) and pool.long_run == ()
    r[:] = 0
    r[[7, 8]] = [3.0, 2.0]
    pool.select(r)
    # 5 and 6 were once in the best M; the tie goes to the earlier index
    assert pool.current == (7, 8) and pool.long_run == (5,)
    r[:] = 0
    r[[9, 7]] = [3.0, 2.0]
    pool.select(r)
    assert pool.current == (9, 7)
    assert pool.long_run == (5,)  # 8 and 6 tie with 5 at one count: 5 stays (not overtaken)
    assert pool.features == (9, 7, 5)


def test_model_updating_rate_and_self_similarity_stats():
    pool = ModelPool(AppearanceConfig(n_current=1, n_long_run=0, alpha_min=0.25))
    r = np.zeros(49)
    r[3] = 1.0
    pool.select(r)
    hs = [np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.0, 1.0]),
          np.array([1.0, 0.0]), np.array([1.0, 0.0])]
    expected = hs[0].copy()
    dists = []
    for n, h in enumerate(hs, start=1):
        if n > 1:
            dists.append(float(hellinger(expected, h)))
            expected = expected + max(1.0 / n, 0.25) * (h - expected)
        pool.update({3: h})
    np.testing.assert_allclose(pool.histogram(3), expected)
    # n = 2: α = 1/2 (recursive mean) -> (0.5, 0.5); n = 5: α = max(1/5, 0.25) = 0.25
    mu, sigma, count = pool.similarity_stats(3)
    assert count == 4
    assert mu == pytest.approx(np.mean(dists))
    assert sigma == pytest.approx(np.std(dists, ddof=1))


def test_target_and_ring_histograms_on_a_constructed_frame():
    from hmtt.highlevel.target_model import ring_histograms, target_histograms

    img = np.zeros((60, 60, 3), np.uint8)
    img[:] = (0, 0, 255)  # blue background
    e = Ellipse(30, 30, 20, 20, 0)
    ys, xs = np.mgrid[0:60, 0:60]
    inside = e.contains(xs, ys)
    img[inside] = (255, 0, 0)  # red target
    r = int(np.flatnonzero((FEATURE_WEIGHTS == [1, 0, 0]).all(axis=1))[0])
    h = target_histograms(img, e, features=[r])
    assert h.shape == (1, 64) and h[0, 63] == pytest.approx(1.0)
    # a silhouette covering only the left half: still only red pixels
    sil = np.zeros((60, 60), bool)
    sil[:, :30] = True
    assert target_histograms(img, e, silhouette=sil, features=[r])[0, 63] == pytest.approx(1.0)
    q = ring_histograms(img, e, features=[r])
    assert q[0, 0] == pytest.approx(1.0)  # the ring sees only blue (R = 0)
    none = target_histograms(img, e, silhouette=np.zeros((60, 60), bool), features=[r])
    assert none.sum() == 0.0
