"""Appearance-based tracking by multiple-cue mean-shift (§5.5.6, Algorithm 5).

One run localises one target with one feature model. The tracker runs a bank of them (one
per pool feature) and fuses the results (:func:`fuse_positions`, §5.5.6.6).

Cues combined in one run:

* appearance: the (bin-weighted) model histogram ``p̄`` against the candidate histogram
  ``p(y)`` computed in the previous ellipse (size and orientation fixed, §5.5.6.2);
* motion (§5.5.6.3): pixel weights from the segmentation — segmented pixels weigh 1, the
  others the error-segmentation rate — multiplying the Epanechnikov kernel of the candidate
  and the back-projected weights; occluded parts weigh 0;
* bin weighting (§5.5.6.4, eqs. 5.45–5.49): bins shared with the learnt local background
  and with partners lose weight (:func:`bin_weights`, :func:`weighted_model`);
* spatial exclusion (§5.5.6.5): partner regions multiplied by an exclusion rate, folded into
  the pixel weights by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hmtt.geometry import Ellipse
from hmtt.highlevel.appearance import bhattacharyya, epanechnikov_weights, histograms

__all__ = [
    "MeanShiftConfig",
    "MeanShiftResult",
    "bin_weights",
    "combine_bin_weights",
    "weighted_model",
    "basin",
    "mean_shift",
    "fuse_positions",
]


@dataclass(frozen=True, slots=True)
class MeanShiftConfig:
    """Parameters of appearance-based tracking (§5.5.6)."""

    basin_margin: float = 0.1  # κ_m: basin of attraction margin × max(h, w) (§5.5.6.2)
    error_segmentation_rate: float = 0.3  # weight of non-segmented pixels (§5.5.6.3, default)
    max_exclusion_background: float = 0.5  # η^q: max exclusion rate of background bins (eq. 5.47, default)
    max_exclusion_partner: float = 0.5  # η^j: max exclusion rate of partner bins (eq. 5.47, default)
    spatial_exclusion_rate: float = 0.2  # weight of pixels in partner regions (§5.5.6.5, default)
    epsilon: float = 0.5  # ε: stop when the shift is below this many pixels (Algorithm 5)
    max_iterations: int = 20  # stop after this many iterations (Algorithm 5)
    appearance_gate: float = 3.0  # κ_ABT: d < μ + κ_ABT σ (eq. 5.50, default)
    min_gate_sigma: float = 0.02  # floor of σ in the gate while statistics are young (default)
    min_gate_samples: int = 3  # a feature with fewer self-similarity samples is left out of the fusion while one with enough is in the pool (addition; 0 = every feature, §5.5.6.6)
    outlier_sigma: float = 2.0  # position outliers beyond this many σ are dropped (§5.5.6.6, default)

    def __post_init__(self) -> None:
        for name in ("basin_margin", "epsilon", "appearance_gate", "outlier_sigma"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0. Got {getattr(self, name)}.")
        for name in ("error_segmentation_rate", "max_exclusion_background",
                     "max_exclusion_partner", "spatial_exclusion_rate"):
            v = getattr(self, name)
            if not 0 <= v <= 1:
                raise ValueError(f"{name} must be in [0, 1]. Got {v}.")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1. Got {self.max_iterations}.")
        if self.min_gate_samples < 0:
            raise ValueError(f"min_gate_samples must be >= 0. Got {self.min_gate_samples}.")


@dataclass(frozen=True, slots=True)
class MeanShiftResult:
    """Outcome of one mean-shift run: final centre (pixels), whether it converged, the
    iterations used, the Bhattacharyya coefficient and distance at the final position."""

    cx: float
    cy: float
    converged: bool
    iterations: int
    rho: float

    @property
    def distance(self) -> float:
        return math.sqrt(max(1.0 - self.rho, 0.0))


def bin_weights(distracter: np.ndarray, max_exclusion: float) -> np.ndarray:
    """Bin weights against one distracter histogram (eqs. 5.46–5.47).

    ``w_k = min(q*/q_k, 1)`` with ``q*`` the smallest non-zero bin (1 where ``q_k = 0``),
    then equalised to ``[1 − η, 1]``: ``w' = η (w − min w)/(max w − min w) + (1 − η)``.
    Works on (K,) or (F, K) histograms (row-wise).
    """
    q = np.atleast_2d(np.asarray(distracter, float))
    out = np.ones_like(q)
    for i, row in enumerate(q):
        nz = row[row > 0]
        if nz.size == 0:
            continue
        w = np.where(row > 0, np.minimum(nz.min() / np.where(row > 0, row, 1.0), 1.0), 1.0)
        lo, hi = w.min(), w.max()
        if hi - lo > 1e-12:
            out[i] = max_exclusion * (w - lo) / (hi - lo) + (1.0 - max_exclusion)
    return out.reshape(np.shape(distracter))


def combine_bin_weights(background_w: np.ndarray, partner_ws: list[np.ndarray]) -> np.ndarray:
    """Total bin weight: the background's times every partner's (eq. 5.48)."""
    w = np.asarray(background_w, float).copy()
    for pw in partner_ws:
        w = w * pw
    return w


def weighted_model(model: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Model histogram with bin weights applied and renormalised (eq. 5.49)."""
    h = np.asarray(model, float) * weights
    s = h.sum(axis=-1, keepdims=True)
    return np.divide(h, s, out=np.zeros_like(h), where=s > 0)


def basin(ellipse: Ellipse, width: int, height: int, margin: float) -> tuple[int, int, int, int]:
    """Basin of attraction (§5.5.6.2): the ellipse's bounding rectangle plus
    ``margin·max(h, w)`` on every side, clipped to the image; ``(x0, y0, x1, y1)`` ints."""
    from hmtt.highlevel.target_model import crop_box

    return crop_box(ellipse, width, height, margin)


def mean_shift(bins: np.ndarray, model: np.ndarray, ellipse: Ellipse, *,
               pixel_weights: np.ndarray | None = None, origin: tuple[int, int] = (0, 0),
               n_bins: int = 64, cfg: MeanShiftConfig = MeanShiftConfig()) -> MeanShiftResult:
    """Kernel mean-shift with an Epanechnikov kernel (Comaniciu et al. 2003; eqs. 5.43–5.44).

    Parameters
    ----------
    bins : (H, W) uint8
        Feature bins of the search window (usually the basin of attraction).
    model : (K,) float
        Target model ``p̄`` (already bin-weighted if wanted), sums to 1.
    ellipse : Ellipse
        Start position and the fixed size and orientation, in image pixels.
    pixel_weights : (H, W) float, optional
        Motion-cue / occlusion / spatial-exclusion weights of the window pixels (default 1).
    origin : (x0, y0)
        Image position of the window's top-left pixel.

    With the Epanechnikov profile the kernel derivative is constant, so the new centre is
    the weighted mean ``y₁ = Σ x_a w_a / Σ w_a`` of the pixels inside the candidate ellipse,
    ``w_a = sqrt(p̄_b / p_b(y₀))`` (eq. 5.44) times the pixel weight.
    """
    h, w = bins.shape
    if pixel_weights is None:
        pixel_weights = np.ones((h, w))
    pixel_weights = np.asarray(pixel_weights, float)
    model = np.asarray(model, float)
    sqrt_model = np.sqrt(model)
    ox, oy = origin
    a2 = max(ellipse.major / 2.0, 1e-9) ** 2
    b2 = max(ellipse.minor / 2.0, 1e-9) ** 2
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    # half extents of the (fixed-size) candidate ellipse's bounding box, pixels
    hx = math.sqrt(a2 * c * c + b2 * s * s)
    hy = math.sqrt(a2 * s * s + b2 * c * c)
    xs_all = np.arange(w, dtype=float) + ox
    ys_all = np.arange(h, dtype=float) + oy

    def evaluate(cx: float, cy: float):
        """Kernel × pixel weights on the candidate's bounding box within the window (outside
        it the Epanechnikov kernel is 0, so the restriction is exact)."""
        x0 = max(int(math.floor(cx - hx - ox)), 0)
        x1 = min(int(math.ceil(cx + hx - ox)) + 1, w)
        y0 = max(int(math.floor(cy - hy - oy)), 0)
        y1 = min(int(math.ceil(cy + hy - oy)) + 1, h)
        if x1 <= x0 or y1 <= y0:
            return None
        dx = xs_all[None, x0:x1] - cx
        dy = ys_all[y0:y1, None] - cy
        u = dx * c + dy * s
        v = dy * c - dx * s
        k = np.clip(1.0 - (u * u / a2 + v * v / b2), 0.0, None) * pixel_weights[y0:y1, x0:x1]
        return (x0, x1, y0, y1), k

    def hist(sub, k):
        x0, x1, y0, y1 = sub
        hh = np.bincount(bins[y0:y1, x0:x1].ravel(), weights=k.ravel(), minlength=n_bins)
        t = hh.sum()
        return hh / t if t > 0 else hh

    cx, cy = ellipse.cx, ellipse.cy
    converged = False
    it = 0
    rho = 0.0
    for it in range(1, cfg.max_iterations + 1):
        ev = evaluate(cx, cy)
        if ev is None or ev[1].sum() <= 0:
            break
        sub, kernel = ev
        p = hist(sub, kernel)
        rho = float(np.sqrt(model * p).sum())
        ratio = np.divide(sqrt_model, np.sqrt(p), out=np.zeros_like(model), where=p > 0)
        x0, x1, y0, y1 = sub
        wa = ratio[bins[y0:y1, x0:x1]] * np.where(kernel > 0, pixel_weights[y0:y1, x0:x1], 0.0)
        total = wa.sum()
        if total <= 0:
            break
        nx = float((wa.sum(axis=0) * xs_all[x0:x1]).sum() / total)
        ny = float((wa.sum(axis=1) * ys_all[y0:y1]).sum() / total)
        shift = math.hypot(nx - cx, ny - cy)
        cx, cy = nx, ny
        if shift < cfg.epsilon:
            converged = True
            break
    ev = evaluate(cx, cy)
    if ev is not None and ev[1].sum() > 0:
        rho = float(np.sqrt(model * hist(*ev)).sum())
    return MeanShiftResult(cx, cy, converged, it, rho)


def fuse_positions(results: list[MeanShiftResult], gates: list[tuple[float, float]],
                   cfg: MeanShiftConfig = MeanShiftConfig(), *,
                   samples: list[int] | None = None
                   ) -> tuple[tuple[float, float] | None, list[int]]:
    """Robust fusion of a bank of runs (§5.5.6.6).

    Drops runs that did not converge, applies the appearance gate ``d < μ + κ σ`` per
    feature (eq. 5.50; ``gates[i] = (μ, σ)``), then removes position outliers iteratively
    (beyond ``outlier_sigma`` standard deviations of the mean) until none is left.

    ``samples[i]``: how many distances feature ``i``'s ``(μ, σ)`` come from. **Addition:**
    while any feature has ``min_gate_samples``, the runs of those with fewer (just selected
    into the pool) are left out: their σ, from one or two distances, says nothing yet, and
    an estimate they alone pass would be learnt into every model, widening their gates
    further (docs/tracking.md, "Young features").

    Returns
    -------
    (position or None, indices of the surviving runs). The position is the mean of the
    survivors; None when no run survives the gates (the tracker then keeps the previous
    position, a deviation from §5.5.6.6 that docs/tracking.md lists).
    """
    established = None
    if samples is not None and any(n >= cfg.min_gate_samples for n in samples):
        established = {i for i, n in enumerate(samples) if n >= cfg.min_gate_samples}
    keep = []
    for i, (r, (mu, sigma)) in enumerate(zip(results, gates)):
        if established is not None and i not in established:
            continue
        if r.converged and r.distance < mu + cfg.appearance_gate * max(sigma, cfg.min_gate_sigma):
            keep.append(i)
    keep = _drop_outliers(results, keep, cfg.outlier_sigma)
    if not keep:
        return None, []
    pts = np.array([[results[i].cx, results[i].cy] for i in keep])
    return (float(pts[:, 0].mean()), float(pts[:, 1].mean())), keep


def _drop_outliers(results: list[MeanShiftResult], keep: list[int], k: float,
                   floor: float = 1.0) -> list[int]:
    """Iteratively drop the run farthest from the mean of the others when it lies beyond
    ``k`` times their RMS spread (floored at ``floor`` pixels): mean and variance as in
    §5.5.6.6, leave-one-out so that one distracter cannot inflate the spread it is judged by."""
    keep = list(keep)
    while len(keep) > 2:
        pts = np.array([[results[i].cx, results[i].cy] for i in keep])
        worst, worst_ratio = -1, 0.0
        for j in range(len(keep)):
            others = np.delete(pts, j, axis=0)
            mean = others.mean(axis=0)
            spread = max(math.sqrt(((others - mean) ** 2).sum(axis=1).mean()), floor)
            ratio = math.hypot(*(pts[j] - mean)) / spread
            if ratio > worst_ratio:
                worst, worst_ratio = j, ratio
        if worst_ratio <= k:
            break
        del keep[worst]
    return keep
