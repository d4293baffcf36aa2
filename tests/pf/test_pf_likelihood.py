"""Hand-computed values of the particle filter's likelihoods (eqs. 4.36, 4.42–4.47)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmtt.pf import likelihood as lk

N0_10 = 1.0 / (math.sqrt(2 * math.pi) * 10.0)  # N(0; 0, 10²)


def test_gaussian_pdf_values():
    assert lk.gaussian_pdf(0.0, 10.0) == pytest.approx(0.03989422804014327)
    assert lk.gaussian_pdf(10.0, 10.0) == pytest.approx(0.024197072451914336)


def test_template_likelihood_constant_offset():
    # eq. 4.36 with every pixel 10 grey levels off the template, σ = 10: N(10; 0, 10²)
    grey = np.full((40, 40), 110.0, np.float32)
    template = np.full((10, 10), 100.0)
    assert lk.template_likelihood(grey, template, 20.0, 20.0, 10.0, 10.0, 10.0) == pytest.approx(
        math.exp(-0.5) * N0_10)


def test_template_likelihood_half_mismatch_and_alignment():
    # box centred at x = 25 of width 10 reads columns 20..29 exactly (scale 1, no blending)
    grey = np.full((40, 40), 100.0, np.float32)
    grey[:, 25:] = 120.0
    template = np.full((10, 10), 100.0)
    crop = lk.extract_template(grey, 25.0, 20.0, 10.0, 10.0, (10, 10))
    assert np.array_equal(crop[:, :5], np.full((10, 5), 100.0, np.float32))
    assert np.array_equal(crop[:, 5:], np.full((10, 5), 120.0, np.float32))
    expected = 0.5 * N0_10 + 0.5 * math.exp(-2.0) * N0_10
    assert lk.template_likelihood(grey, template, 25.0, 20.0, 10.0, 10.0, 10.0) == pytest.approx(expected)


def test_template_outside_image_matches_nothing():
    grey = np.full((40, 40), 100.0, np.float32)
    assert lk.template_likelihood(grey, np.full((10, 10), 100.0), 200.0, 20.0, 10.0, 10.0, 10.0) == 0.0


def test_bin_image_values():
    img = np.array([[[255, 0, 0], [0, 0, 255], [128, 128, 128], [127, 127, 127]]], np.uint8)
    assert lk.bin_image(img, 2).tolist() == [[4, 1, 7, 0]]
    assert lk.bin_image(img, 8).tolist() == [[7 * 64, 7, 4 * 64 + 4 * 8 + 4, 3 * 64 + 3 * 8 + 3]]


def test_colour_histogram_counts_pixel_centres():
    # circle of diameter 9 at (10, 10): 69 lattice points with dx² + dy² <= 4.5², 30 of them
    # with dx < 0 (red, bin 4) and 39 with dx >= 0 (blue, bin 1)
    img = np.zeros((20, 20, 3), np.uint8)
    img[:, :10] = (255, 0, 0)
    img[:, 10:] = (0, 0, 255)
    h = lk.colour_histogram(lk.bin_image(img, 2), 8, 10.0, 10.0, 9.0, 9.0, 0.0)
    expected = np.zeros(8)
    expected[4], expected[1] = 30 / 69, 39 / 69
    np.testing.assert_allclose(h, expected)
    assert lk.colour_histogram(lk.bin_image(img, 2), 8, 100.0, 100.0, 9.0, 9.0, 0.0) is None


def test_colour_histogram_respects_angle():
    # a thin 21x3 ellipse along y (angle π/2) sees only the column x = 10
    img = np.zeros((30, 30, 3), np.uint8)
    img[:, 10] = (255, 0, 0)
    h = lk.colour_histogram(lk.bin_image(img, 2), 8, 10.0, 15.0, 21.0, 1.0, math.pi / 2)
    assert h[4] == 1.0


def test_surround_histogram_excludes_safety_margin():
    # target diameter 10 at (30, 30): safety margin up to diameter 12, surround up to 16.
    # Everything within radius 6 is red: a ring that included the margin would see red.
    ys, xs = np.mgrid[0:60, 0:60]
    img = np.zeros((60, 60, 3), np.uint8)
    img[:] = (0, 0, 255)
    img[(xs - 30) ** 2 + (ys - 30) ** 2 <= 36] = (255, 0, 0)
    q = lk.surround_histogram(lk.bin_image(img, 2), 8, 30.0, 30.0, 10.0, 10.0, 0.0,
                              inner_margin=0.1, outer_margin=0.3)
    assert q[1] == 1.0 and q.sum() == 1.0
    # with no safety margin, the ring (radius 5..8) includes red pixels (radius in (5, 6])
    q0 = lk.surround_histogram(lk.bin_image(img, 2), 8, 30.0, 30.0, 10.0, 10.0, 0.0,
                               inner_margin=0.0, outer_margin=0.3)
    assert 0 < q0[4] < 1


def test_bin_weights_eq_4_46():
    np.testing.assert_allclose(lk.bin_weights(np.array([0.5, 0.25, 0.25, 0.0])), [0.5, 1, 1, 1])
    np.testing.assert_allclose(lk.bin_weights(None, 3), [1, 1, 1])
    with pytest.raises(ValueError):
        lk.bin_weights(None)


def test_bhattacharyya_and_colour_likelihood():
    p = np.array([0.5, 0.5, 0.0, 0.0])
    q = np.array([0.5, 0.0, 0.5, 0.0])
    assert lk.bhattacharyya(p, q) == pytest.approx(0.5)
    n0 = 1.0 / (math.sqrt(2 * math.pi) * 0.1)
    # d² = 1 − ρ = 0.5 → N(d; 0, 0.1²) = n0 · exp(−0.5 · 0.5 / 0.01)
    assert lk.colour_likelihood(p, q, 0.1) == pytest.approx(n0 * math.exp(-25.0))
    # eq. 4.47 on renormalised weighted histograms: Σ w sqrt(p q) = 0.5 · 0.5 = 0.25,
    # Σ w p = Σ w q = 0.75 → ρ_w = 0.25 / 0.75 = 1/3, d² = 2/3
    w = np.array([0.5, 1.0, 1.0, 1.0])
    assert lk.bhattacharyya(p, q, w) == pytest.approx(1 / 3)
    assert lk.colour_likelihood(p, q, 0.1, w) == pytest.approx(n0 * math.exp(-0.5 * (2 / 3) / 0.01))
    assert lk.bhattacharyya(p, p, w) == pytest.approx(1.0)  # identical histograms still give 1
    assert lk.bhattacharyya(p, q, np.array([0.0, 1.0, 0.0, 1.0])) == 0.0  # no weighted mass
    assert lk.colour_likelihood(p, p, 0.1) == pytest.approx(n0)
    assert lk.colour_likelihood(p, None, 0.1) == 0.0


def test_banded_histograms_split_along_the_major_axis():
    # upright circle (angle π/2: 'along' points down): band 0 is the top half (y < 10, red),
    # band 1 the rest (blue); the centre row (u = 0) belongs to band 1
    img = np.zeros((20, 20, 3), np.uint8)
    img[:10] = (255, 0, 0)
    img[10:] = (0, 0, 255)
    h = lk.colour_histogram(lk.bin_image(img, 2), 8, 10.0, 10.0, 9.0, 9.0, math.pi / 2, parts=2)
    assert h.shape == (2, 8)
    assert h[0, 4] == 1.0 and h[1, 1] == 1.0
    # a flipped target matches neither band: ρ = 0 → d = 1
    flipped = h[::-1].copy()
    n0 = 1.0 / (math.sqrt(2 * math.pi) * 0.1)
    assert lk.colour_likelihood(h, flipped, 0.1) == pytest.approx(n0 * math.exp(-50.0))
    assert lk.colour_likelihood(h, h, 0.1) == pytest.approx(n0)
