"""Appearance models of high-level trackers (§5.5.3–§5.5.5).

* The 49 colour features ``F = w_R R + w_G G + w_B B``, ``w ∈ {−2,…,2}³`` with one
  representative per direction (eq. 5.34), each mapped to ``[0, 255]`` by its own range
  and quantised into ``K`` bins.
* Kernel-weighted histograms (eqs. 5.31–5.33): Epanechnikov profile rescaled to the target
  ellipse, hard pixel weighting by the detected silhouette ∩ filtered ellipse.
* Feature selection by the variance ratio of the log-likelihood, with the clutter class
  made of the local background ring and the group partners (§5.5.4.1; thesis-notes §3.3).
* The model pool of M current best + N long-run features with adaptive updating
  (eq. 5.38) and Bhattacharyya self-similarity statistics (eqs. 5.39–5.42).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from hmtt.geometry import Ellipse
from hmtt.histograms import bhattacharyya, hellinger

__all__ = [
    "FEATURE_WEIGHTS",
    "N_FEATURES",
    "AppearanceConfig",
    "feature_bins",
    "epanechnikov_weights",
    "histograms",
    "ring_weights",
    "variance_ratio",
    "bhattacharyya",
    "hellinger",
    "ModelPool",
]


def _feature_weights() -> np.ndarray:
    """(49, 3) int weights: one vector per direction of {−2..2}³ \\ {0} (v ~ −v ~ 2v)."""
    seen: dict[tuple[int, int, int], None] = {}
    for w in itertools.product(range(-2, 3), repeat=3):
        if w == (0, 0, 0):
            continue
        g = math.gcd(math.gcd(abs(w[0]), abs(w[1])), abs(w[2]))
        v = tuple(x // g for x in w)
        if next(x for x in v if x != 0) < 0:
            v = tuple(-x for x in v)
        seen.setdefault(v, None)  # type: ignore[arg-type]
    return np.array(sorted(seen), dtype=np.int32)


FEATURE_WEIGHTS: np.ndarray = _feature_weights()
"""(49, 3) int32 RGB weight vectors of the candidate features (eq. 5.34), sorted."""
FEATURE_WEIGHTS.setflags(write=False)
N_FEATURES = len(FEATURE_WEIGHTS)
# each feature's range over RGB ∈ [0, 255]³, for the normalisation to [0, 255]
_FMIN = 255 * np.minimum(FEATURE_WEIGHTS, 0).sum(axis=1)
_FSPAN = 255 * np.abs(FEATURE_WEIGHTS).sum(axis=1)
_WEIGHTS32 = FEATURE_WEIGHTS.astype(np.float32)
_FMIN32 = _FMIN.astype(np.float32)
_SCALE32 = (255.0 / _FSPAN).astype(np.float32)


@dataclass(frozen=True, slots=True)
class AppearanceConfig:
    """Parameters of appearance modelling (§5.5.3–§5.5.5)."""

    n_bins: int = 64  # K histogram bins per feature (§5.5.4)
    ring_inner: float = 0.1  # local background ring inner margin × max(h, w) (Fig. 4.5)
    ring_outer: float = 0.3  # local background ring outer margin × max(h, w) (Fig. 4.5)
    llr_floor: float = 1e-3  # δ in the log-likelihood ratio (§5.5.4.1)
    n_current: int = 3  # M current best features in the pool (§5.5.5.1, default)
    n_long_run: int = 3  # N long-run features in the pool (§5.5.5.1, default)
    alpha_min: float = 0.1  # steady-state adaptation rate after the recursive mean (eq. 5.38)

    def __post_init__(self) -> None:
        if not 2 <= self.n_bins <= 256:
            raise ValueError(f"n_bins must be in [2, 256]. Got {self.n_bins}.")
        if not 0 <= self.ring_inner < self.ring_outer:
            raise ValueError(f"need 0 <= ring_inner < ring_outer. Got {self.ring_inner}, "
                             f"{self.ring_outer}.")
        if self.llr_floor <= 0:
            raise ValueError(f"llr_floor must be > 0. Got {self.llr_floor}.")
        if self.n_current < 1 or self.n_long_run < 0:
            raise ValueError(f"need n_current >= 1, n_long_run >= 0. Got {self.n_current}, "
                             f"{self.n_long_run}.")
        if not 0 < self.alpha_min <= 1:
            raise ValueError(f"alpha_min must be in (0, 1]. Got {self.alpha_min}.")


def feature_bins(rgb: np.ndarray, n_bins: int = 64,
                 features: np.ndarray | None = None) -> np.ndarray:
    """Quantised feature values of pixels.

    Parameters
    ----------
    rgb : (..., 3) uint8 ndarray
        RGB pixels.
    n_bins : int
        K.
    features : (F,) int array, optional
        Indices into :data:`FEATURE_WEIGHTS` (default: all 49).

    Returns
    -------
    (F, ...) uint8 ndarray of bin indices in ``[0, n_bins)``.
    """
    idx = np.arange(N_FEATURES) if features is None else np.asarray(features, dtype=int)
    flat = np.asarray(rgb, dtype=np.float32).reshape(-1, 3)
    # F = w·RGB as one BLAS product; values are small integers (|F| <= 1020), exact in
    # float32, and so are the two floors below: floor((F − F_min)·255 / span) (the product
    # by 255/span rounds to the same integer part for every 8-bit RGB, tested exhaustively)
    # then floor(v'·K / 256), a division by a power of two
    values = _WEIGHTS32[idx] @ flat.T  # (F, N)
    values -= _FMIN32[idx, None]
    values *= _SCALE32[idx, None]
    np.floor(values, out=values)
    values *= np.float32(n_bins / 256.0)
    return values.astype(np.uint8).reshape((len(idx),) + np.shape(rgb)[:-1])


def epanechnikov_weights(ellipse: Ellipse, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Epanechnikov profile ``k(r²) = 1 − r²`` (0 outside), rescaled to the ellipse (eq. 5.32)."""
    r2 = ellipse.normalised_radius2(xs, ys)
    return np.clip(1.0 - r2, 0.0, None)


def histograms(bins: np.ndarray, weights: np.ndarray, n_bins: int) -> np.ndarray:
    """Weighted, normalised histograms, one per feature.

    Parameters
    ----------
    bins : (F, N) or (F, H, W) uint8 — feature bins of the pixels
    weights : (N,) or (H, W) float — pixel weights (kernel × masks)

    Returns
    -------
    (F, n_bins) float64, each row summing to 1 (all zeros when the weights sum to 0).
    """
    f = bins.shape[0]
    b = bins.reshape(f, -1).astype(np.int64)
    w = np.asarray(weights, dtype=float).reshape(-1)
    offsets = (np.arange(f) * n_bins)[:, None]
    h = np.bincount((b + offsets).ravel(), weights=np.broadcast_to(w, b.shape).ravel(),
                    minlength=f * n_bins).reshape(f, n_bins).astype(np.float64, copy=False)
    total = h.sum(axis=1, keepdims=True)  # (bincount of no pixels is int64: cast above)
    return np.divide(h, total, out=np.zeros_like(h), where=total > 0)


def ring_weights(ellipse: Ellipse, xs: np.ndarray, ys: np.ndarray,
                 cfg: AppearanceConfig = AppearanceConfig()) -> np.ndarray:
    """1 on the centre-surround ring of the local background (Fig. 4.5), 0 elsewhere: outside
    the ellipse enlarged by ``ring_inner·max(h, w)`` on each side and inside the one enlarged
    by ``ring_outer·max(h, w)``."""
    m = max(ellipse.major, ellipse.minor)
    inner = Ellipse(ellipse.cx, ellipse.cy, ellipse.major + 2 * cfg.ring_inner * m,
                    ellipse.minor + 2 * cfg.ring_inner * m, ellipse.angle)
    outer = Ellipse(ellipse.cx, ellipse.cy, ellipse.major + 2 * cfg.ring_outer * m,
                    ellipse.minor + 2 * cfg.ring_outer * m, ellipse.angle)
    return (outer.contains(xs, ys) & ~inner.contains(xs, ys)).astype(float)


def safety_ellipse(ellipse: Ellipse, cfg: AppearanceConfig = AppearanceConfig()) -> Ellipse:
    """The safety area of collisions (§5.5.7.1): the target ellipse with each axis scaled
    by ``1 + 2·ring_outer`` (1.6 by default), the outer centre-surround ellipse of Fig. 4.5
    in the operational form the synthetic ground truth uses (docs/synthetic.md). (Margins of
    ``ring_outer·max(h, w)`` on both axes would make an upright person's safety area almost
    round, three times as wide as the person, and grouping start far too early.)"""
    s = 1.0 + 2.0 * cfg.ring_outer
    return Ellipse(ellipse.cx, ellipse.cy, ellipse.major * s, ellipse.minor * s, ellipse.angle)


def variance_ratio(target: np.ndarray, background: np.ndarray,
                   partners: list[np.ndarray] | tuple[np.ndarray, ...] = (),
                   floor: float = 1e-3) -> np.ndarray:
    """Variance ratio of the log-likelihood per feature (§5.5.4.1, thesis-notes §3.3).

    ``clutter = (q + Σ_partners p^j) / J`` with ``J`` = partners + 1;
    ``L = log(max(p, δ) / max(clutter, δ))``;
    ``VR = var(L; (p + clutter)/2) / (var(L; p) + var(L; clutter))``.

    Parameters
    ----------
    target, background : (F, K) histograms (rows sum to 1)
    partners : list of (F, K) histograms of the group partners

    Returns
    -------
    (F,) float64: higher is more discriminative (0 where both variances vanish).
    """
    p = np.asarray(target, float)
    clutter = np.asarray(background, float).copy()
    for q in partners:
        clutter = clutter + np.asarray(q, float)
    clutter /= 1 + len(partners)
    llr = np.log(np.maximum(p, floor) / np.maximum(clutter, floor))

    def var(phi: np.ndarray) -> np.ndarray:  # eq. 5.36
        return (phi * llr**2).sum(axis=1) - (phi * llr).sum(axis=1) ** 2

    within = var(p) + var(clutter)
    between = var((p + clutter) / 2.0)
    return np.divide(between, within, out=np.zeros_like(between), where=within > 1e-12)


@dataclass
class _FeatureModel:
    hist: np.ndarray  # smoothed histogram p̄ (K,)
    n_updates: int = 1  # n: number of updates so far
    sim_mean: float = 0.0  # μ of the self-similarity distance (eq. 5.41)
    sim_var: float = 0.0  # σ² of the self-similarity distance (eq. 5.42)
    n_sim: int = 0  # how many distances the statistics hold


@dataclass
class ModelPool:
    """The pool of M current best + N long-run feature models of one target (§5.5.5).

    ``top_counts[i]`` counts how many times feature ``i`` was among the best M; the long-run
    features are the N most counted outside the current best (ties broken by the earlier
    feature index, deterministic). A long-run feature leaves only when another overtakes it.
    """

    cfg: AppearanceConfig = field(default_factory=AppearanceConfig)
    models: dict[int, _FeatureModel] = field(default_factory=dict)
    top_counts: np.ndarray = field(default_factory=lambda: np.zeros(N_FEATURES, int))
    current: tuple[int, ...] = ()
    long_run: tuple[int, ...] = ()

    @property
    def features(self) -> tuple[int, ...]:
        """The pool's features: current best first, then long-run ones."""
        return self.current + tuple(f for f in self.long_run if f not in self.current)

    def select(self, ratios: np.ndarray) -> None:
        """Re-rank features by variance ratio (higher first) and refresh the pool."""
        order = np.lexsort((np.arange(len(ratios)), -np.asarray(ratios)))
        self.current = tuple(int(i) for i in order[: self.cfg.n_current])
        self.top_counts[list(self.current)] += 1
        # long-run: most often among the best M; keep the present ones unless overtaken
        candidates = [i for i in np.lexsort((np.arange(N_FEATURES), -self.top_counts))
                      if int(i) not in self.current and self.top_counts[i] > 0]
        new_long = [int(i) for i in candidates[: self.cfg.n_long_run]]
        kept = [f for f in self.long_run if f not in self.current]
        for f in kept:
            if f not in new_long:
                # f leaves only if every feature in new_long strictly beats it
                weakest = min(new_long, key=lambda g: (self.top_counts[g], -g)) if new_long else None
                if weakest is not None and self.top_counts[weakest] <= self.top_counts[f]:
                    new_long[new_long.index(weakest)] = f
        self.long_run = tuple(sorted(new_long, key=lambda g: (-self.top_counts[g], g)))
        for f in list(self.models):
            if f not in self.features:
                del self.models[f]

    def update(self, hists: dict[int, np.ndarray]) -> None:
        """Adaptive update of every pool model with new histograms (eq. 5.38): rate
        ``α = max(1/n, α_min)``, a recursive mean first, a fixed rate after (Fig. 5.33); the
        self-similarity distance ``d = sqrt(1 − ρ(p̄_{t−1}, p_t))`` feeds the running mean and
        unbiased variance (eqs. 5.41–5.42)."""
        for f in self.features:
            if f not in hists:
                continue
            h = np.asarray(hists[f], float)
            m = self.models.get(f)
            if m is None:
                self.models[f] = _FeatureModel(hist=h.copy())
                continue
            d = float(hellinger(m.hist, h))
            m.n_sim += 1
            n = m.n_sim
            prev_mean = m.sim_mean
            m.sim_mean = prev_mean + (d - prev_mean) / n  # eq. 5.41 (recursive mean)
            if n >= 2:  # eq. 5.42: recursive unbiased variance
                m.sim_var = (n - 2) / (n - 1) * m.sim_var + (d - prev_mean) ** 2 / n
            m.n_updates += 1
            alpha = max(1.0 / m.n_updates, self.cfg.alpha_min)
            m.hist = m.hist + alpha * (h - m.hist)  # eq. 5.38

    def histogram(self, feature: int) -> np.ndarray:
        return self.models[feature].hist

    def similarity_stats(self, feature: int) -> tuple[float, float, int]:
        """(μ, σ, count) of the self-similarity distance of a feature's model."""
        m = self.models[feature]
        return m.sim_mean, math.sqrt(max(m.sim_var, 0.0)), m.n_sim
