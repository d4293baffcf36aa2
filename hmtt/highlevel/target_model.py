"""Pixel-level glue between frames and appearance models (§5.5.3–§5.5.4).

Histograms are computed on crops around a target so the cost grows with the target's
size, not the image's.
"""

from __future__ import annotations

import math

import numpy as np

from hmtt.geometry import Ellipse
from hmtt.highlevel.appearance import (AppearanceConfig, epanechnikov_weights, feature_bins,
                                       histograms, ring_weights)

__all__ = ["crop_box", "target_histograms", "ring_histograms", "region_histograms"]


def crop_box(ellipse: Ellipse, width: int, height: int, margin: float = 0.0
             ) -> tuple[int, int, int, int]:
    """Integer crop ``(x0, y0, x1, y1)`` holding the ellipse plus ``margin·max(h, w)`` on each
    side, clipped to the image."""
    bb = ellipse.bounding_box()
    m = margin * max(ellipse.major, ellipse.minor)
    x0 = max(int(math.floor(bb.x - m)), 0)
    y0 = max(int(math.floor(bb.y - m)), 0)
    x1 = min(int(math.ceil(bb.x + bb.w + m)) + 1, width)
    y1 = min(int(math.ceil(bb.y + bb.h + m)) + 1, height)
    return x0, y0, max(x0, x1), max(y0, y1)


def _grid(x0: int, y0: int, x1: int, y1: int) -> tuple[np.ndarray, np.ndarray]:
    ys, xs = np.mgrid[y0:y1, x0:x1]
    return xs, ys


def _weighted_histograms(crop: np.ndarray, weights: np.ndarray, features, n_bins: int) -> np.ndarray:
    """Histograms of the crop's pixels with a nonzero weight (only those are binned: the
    ring is a third of its box, the kernel ellipse π/4 of its own)."""
    keep = weights > 0
    return histograms(feature_bins(crop[keep], n_bins, features), weights[keep], n_bins)


def target_histograms(image: np.ndarray, ellipse: Ellipse, *, silhouette: np.ndarray | None = None,
                      excluded: np.ndarray | None = None, features=None,
                      cfg: AppearanceConfig = AppearanceConfig()) -> np.ndarray:
    """Kernel-weighted target histograms (eq. 5.32) with hard pixel weighting (§5.5.3).

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB frame
    ellipse : the filtered (LLT) ellipse, pixels
    silhouette : (H, W) bool, optional — the detected silhouette; only pixels in both it and
        the ellipse count. None uses the whole ellipse.
    excluded : (H, W) bool, optional — occluded parts, left out (§5.5.7.2)
    features : indices of the features to compute (default all 49)

    Returns
    -------
    (F, K) float64 histograms (rows sum to 1; zero rows when no pixel qualifies).
    """
    h, w = image.shape[:2]
    x0, y0, x1, y1 = crop_box(ellipse, w, h)
    xs, ys = _grid(x0, y0, x1, y1)
    weights = epanechnikov_weights(ellipse, xs, ys)
    if silhouette is not None:
        weights = weights * silhouette[y0:y1, x0:x1]
    if excluded is not None:
        weights = weights * ~excluded[y0:y1, x0:x1]
    return _weighted_histograms(image[y0:y1, x0:x1], weights, features, cfg.n_bins)


def ring_histograms(image: np.ndarray, ellipse: Ellipse, *, features=None,
                    exclude: np.ndarray | None = None,
                    cfg: AppearanceConfig = AppearanceConfig()) -> np.ndarray:
    """Histograms of the local background: the centre-surround ring (Fig. 4.5) between the
    ellipse enlarged by ``ring_inner`` and by ``ring_outer`` times ``max(h, w)``; pixels in
    ``exclude`` (other targets' silhouettes) are left out. (F, K)."""
    h, w = image.shape[:2]
    x0, y0, x1, y1 = crop_box(ellipse, w, h, margin=cfg.ring_outer)
    xs, ys = _grid(x0, y0, x1, y1)
    weights = ring_weights(ellipse, xs, ys, cfg)
    if exclude is not None:
        weights = weights * ~exclude[y0:y1, x0:x1]
    return _weighted_histograms(image[y0:y1, x0:x1], weights, features, cfg.n_bins)


def region_histograms(image: np.ndarray, ellipse: Ellipse, *, features=None,
                      cfg: AppearanceConfig = AppearanceConfig()) -> np.ndarray:
    """Kernel-weighted histograms of a region without masks — e.g. of the *learnt background
    image* under a target for bin weighting (eq. 5.45). (F, K)."""
    return target_histograms(image, ellipse, features=features, cfg=cfg)
