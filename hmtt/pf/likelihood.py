"""Sample likelihoods of the Chapter 4 particle filter.

Two appearance models (§4.7.3, §4.7.7):

* a **grey template** ``A`` (eq. 4.36): the mean, over the template's ``M`` pixels, of the
  Gaussian likelihood ``N(I(a, b); A(a, b), σ²)`` of each pixel of the sample's box resampled
  to the template grid;
* a **colour histogram** on an ellipse (eqs. 4.41–4.45): ``K`` RGB bins, Bhattacharyya
  coefficient ``ρ``, distance ``d = sqrt(1 − ρ)`` and weight ``N(d; 0, σ²)``; with the
  centre-surround bin weights of eqs. 4.46–4.47, ``w_k = min(q*/q_k, 1)`` computed from the
  local background histogram ``q`` of the ring between two ellipses enlarged by
  ``k_s · max(axes)`` (``k_s`` = 0.1 and 0.3), and ``ρ_w = Σ w_k sqrt(p_k p̂_k)``
  renormalised (see :func:`bhattacharyya`).

Geometry follows :mod:`hmtt.geometry`: pixel ``(col, row)`` has its centre at ``(col, row)``;
a pixel belongs to an ellipse when its centre does. Ellipse axes here are full lengths
``along`` the angle direction and ``across`` it (they need not be ordered, since samples
perturb them independently).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = [
    "gaussian_pdf",
    "bin_image",
    "grey_image",
    "ellipse_pixels",
    "colour_histogram",
    "surround_histogram",
    "bin_weights",
    "bhattacharyya",
    "colour_likelihood",
    "extract_template",
    "template_likelihood",
]

_SQRT_2PI = math.sqrt(2.0 * math.pi)
_FAR = 1.0e6  # grey value given to template pixels that fall outside the image


def gaussian_pdf(x: np.ndarray | float, sigma: float) -> np.ndarray | float:
    """Zero-mean normal density ``N(x; 0, σ²)`` (any shape)."""
    return np.exp(-0.5 * (np.asarray(x, float) / sigma) ** 2) / (_SQRT_2PI * sigma)


def bin_image(image: np.ndarray, bins_per_channel: int) -> np.ndarray:
    """Histogram bin ``b(x)`` of every pixel (eq. 4.42).

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray, RGB
    bins_per_channel : int, ``B``; the bin of ``(r, g, b)`` is
        ``(r·B//256)·B² + (g·B//256)·B + b·B//256``

    Returns
    -------
    (H, W) int64 ndarray with values in ``[0, B³)``.
    """
    q = (image.astype(np.int64) * bins_per_channel) >> 8
    return (q[..., 0] * bins_per_channel + q[..., 1]) * bins_per_channel + q[..., 2]


def grey_image(image: np.ndarray) -> np.ndarray:
    """(H, W) float32 intensity of an RGB uint8 image (OpenCV luma weights)."""
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY).astype(np.float32)


def _r2(cx: float, cy: float, along: float, across: float, angle: float,
        xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    a, b = max(along / 2.0, 1e-9), max(across / 2.0, 1e-9)
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = xs - cx, ys - cy
    u = dx * c + dy * s
    v = -dx * s + dy * c
    return (u / a) ** 2 + (v / b) ** 2


def _window(cx: float, cy: float, along: float, across: float, angle: float,
            width: int, height: int) -> tuple[int, int, int, int]:
    a, b = along / 2.0, across / 2.0
    c, s = math.cos(angle), math.sin(angle)
    hw = math.sqrt((a * c) ** 2 + (b * s) ** 2)
    hh = math.sqrt((a * s) ** 2 + (b * c) ** 2)
    x0 = max(int(math.ceil(cx - hw)), 0)
    x1 = min(int(math.floor(cx + hw)) + 1, width)
    y0 = max(int(math.ceil(cy - hh)), 0)
    y1 = min(int(math.floor(cy + hh)) + 1, height)
    return x0, y0, x1, y1


def ellipse_pixels(cx: float, cy: float, along: float, across: float, angle: float,
                   width: int, height: int) -> tuple[int, int, np.ndarray]:
    """Pixels of a ``width × height`` image whose centres lie inside an ellipse.

    Returns
    -------
    x0, y0 : int, top-left pixel of the window
    mask : (h, w) bool ndarray, the window's pixels inside the ellipse (possibly empty)
    """
    x0, y0, x1, y1 = _window(cx, cy, along, across, angle, width, height)
    if x1 <= x0 or y1 <= y0:
        return 0, 0, np.zeros((0, 0), bool)
    ys, xs = np.mgrid[y0:y1, x0:x1]
    return x0, y0, _r2(cx, cy, along, across, angle, xs, ys) <= 1.0


def colour_histogram(bins: np.ndarray, n_bins: int, cx: float, cy: float, along: float,
                     across: float, angle: float, *, parts: int = 1) -> np.ndarray | None:
    """Normalised colour histogram ``p`` of the pixels inside an ellipse (eq. 4.42).

    Parameters
    ----------
    bins : (H, W) int ndarray from :func:`bin_image`
    n_bins : int, K
    cx, cy, along, across, angle : the ellipse (pixels, radians)
    parts : int, keyword-only
        1 (the thesis): one histogram. ``P > 1``: one histogram per band of the ellipse cut
        across its ``along`` axis into ``P`` equal slices (band 0 at the end the angle points
        away from, i.e. the head of an upright person with angle π/2).

    Returns
    -------
    (K,) float64 ndarray summing to 1 (``parts == 1``), or (P, K) with each non-empty band's
    row summing to 1 and empty bands all zero; None when no pixel centre is inside the
    image part of the ellipse.
    """
    x0, y0, mask = ellipse_pixels(cx, cy, along, across, angle, bins.shape[1], bins.shape[0])
    if not mask.any():
        return None
    win = bins[y0:y0 + mask.shape[0], x0:x0 + mask.shape[1]]
    if parts == 1:
        h = np.bincount(win[mask], minlength=n_bins).astype(float)
        return h / h.sum()
    ys, xs = np.nonzero(mask)
    u = ((xs + x0 - cx) * math.cos(angle) + (ys + y0 - cy) * math.sin(angle)) / max(along / 2.0, 1e-9)
    band = np.clip(((u + 1.0) * 0.5 * parts).astype(np.int64), 0, parts - 1)
    h = np.bincount(band * n_bins + win[ys, xs], minlength=parts * n_bins).astype(float)
    h = h.reshape(parts, n_bins)
    tot = h.sum(axis=1, keepdims=True)
    return np.divide(h, tot, out=np.zeros_like(h), where=tot > 0)


def surround_histogram(bins: np.ndarray, n_bins: int, cx: float, cy: float, along: float,
                       across: float, angle: float, *, inner_margin: float = 0.1,
                       outer_margin: float = 0.3) -> np.ndarray | None:
    """Local background histogram ``q`` (§4.7.7.1, Fig. 4.5).

    The ring between two ellipses concentric with the target whose axes are enlarged by
    ``2 · k_s · max(along, across)`` (a margin of ``k_s · max`` on each side), for
    ``k_s = inner_margin`` (the safety margin) and ``k_s = outer_margin``.

    Returns
    -------
    (K,) float64 ndarray summing to 1, or None when the ring has no pixel in the image.
    """
    m = max(along, across)
    oa, ob = along + 2 * outer_margin * m, across + 2 * outer_margin * m
    ia, ib = along + 2 * inner_margin * m, across + 2 * inner_margin * m
    x0, y0, x1, y1 = _window(cx, cy, oa, ob, angle, bins.shape[1], bins.shape[0])
    if x1 <= x0 or y1 <= y0:
        return None
    ys, xs = np.mgrid[y0:y1, x0:x1]
    ring = (_r2(cx, cy, oa, ob, angle, xs, ys) <= 1.0) & (_r2(cx, cy, ia, ib, angle, xs, ys) > 1.0)
    if not ring.any():
        return None
    h = np.bincount(bins[y0:y1, x0:x1][ring], minlength=n_bins).astype(float)
    return h / h.sum()


def bin_weights(q: np.ndarray | None, n_bins: int | None = None) -> np.ndarray:
    """Centre-surround bin weights of eq. 4.46: ``w_k = min(q*/q_k, 1)``.

    ``q*`` is the smallest non-zero background bin; bins absent from the background get
    weight 1. With no background histogram (None) every weight is 1.

    Returns
    -------
    (K,) float64 ndarray in ``(0, 1]``.
    """
    if q is None:
        if n_bins is None:
            raise ValueError("bin_weights needs n_bins when q is None.")
        return np.ones(n_bins)
    q = np.asarray(q, float)
    nz = q > 0
    if not nz.any():
        return np.ones_like(q)
    q_star = q[nz].min()
    w = np.ones_like(q)
    w[nz] = np.minimum(q_star / q[nz], 1.0)
    return w


def bhattacharyya(p: np.ndarray, p_hat: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Bhattacharyya coefficient ``ρ = Σ sqrt(p_k p̂_k)`` (eq. 4.44), or its bin-weighted
    form (eq. 4.47).

    The weighted form is the coefficient of the two *weighted histograms* ``w_k p_k`` and
    ``w_k p̂_k``, each renormalised to sum 1 as every histogram is (eq. 4.42):
    ``ρ_w = Σ w_k sqrt(p_k p̂_k) / sqrt(Σ w_k p_k · Σ w_k p̂_k)``. The OCR of eq. 4.47 shows
    the numerator only; without the renormalisation ``ρ_w`` of a target whose colours also
    fill its surround tends to 0 for every candidate and the likelihood becomes flat.
    """
    s = np.sqrt(np.asarray(p, float) * np.asarray(p_hat, float))
    if weights is None:
        return float(s.sum())
    w = np.asarray(weights, float)
    den = math.sqrt(float(np.dot(w, p)) * float(np.dot(w, p_hat)))
    return float(np.dot(s, w) / den) if den > 0 else 0.0


def colour_likelihood(model: np.ndarray, candidate: np.ndarray | None, sigma: float,
                      weights: np.ndarray | None = None) -> float:
    """Sample weight ``N(d; 0, σ²)`` with ``d = sqrt(1 − ρ_w)`` (eqs. 4.43, 4.45, 4.47).

    For banded histograms ((P, K) arrays, see :func:`colour_histogram`) ``ρ`` is the mean of
    the bands' coefficients (an empty band contributes 0). A candidate with no pixel in the
    image (None) has likelihood 0.
    """
    if candidate is None:
        return 0.0
    if np.ndim(model) == 2:
        rho = float(np.mean([bhattacharyya(m, c, weights) if c.any() else 0.0
                             for m, c in zip(model, candidate)]))
    else:
        rho = bhattacharyya(model, candidate, weights)
    rho = min(max(rho, 0.0), 1.0)
    return float(gaussian_pdf(math.sqrt(1.0 - rho), sigma))


def extract_template(grey: np.ndarray, cx: float, cy: float, box_w: float, box_h: float,
                     size: tuple[int, int]) -> np.ndarray:
    """The image box of centre ``(cx, cy)`` and size ``box_w × box_h`` resampled (bilinear)
    onto a ``size = (tw, th)`` grid: template pixel ``(a, b)`` reads the image at
    ``x = cx − box_w/2 + (a + ½)·box_w/tw − ½`` (and likewise ``y``).

    Returns
    -------
    (th, tw) float32 ndarray; pixels outside the image get the value 1e6 (they match
    nothing).
    """
    tw, th = size
    sx, sy = box_w / tw, box_h / th
    m = np.array([[sx, 0.0, cx - box_w / 2.0 + 0.5 * sx - 0.5],
                  [0.0, sy, cy - box_h / 2.0 + 0.5 * sy - 0.5]], dtype=np.float64)
    return cv2.warpAffine(grey, m, (tw, th), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=_FAR)


def template_likelihood(grey: np.ndarray, template: np.ndarray, cx: float, cy: float,
                        box_w: float, box_h: float, sigma: float) -> float:
    """Grey-template likelihood of eq. 4.36:
    ``(1/M) Σ_{a,b} N(I_s(a, b); A(a, b), σ²)`` over the ``M`` template pixels, where ``I_s``
    is the sample's box resampled to the template grid (:func:`extract_template`)."""
    th, tw = template.shape
    crop = extract_template(grey, cx, cy, box_w, box_h, (tw, th))
    return float(np.mean(gaussian_pdf(crop.astype(np.float64) - template, sigma)))
