"""Identity recovery and top-down pathways (§5.5.8–§5.5.9).

* :func:`associate_appearance` — appearance association (§5.5.8): new *appearing*
  single-target trackers (candidates) take the identity of *lost* trackers after a shape
  gate on the candidate LLT's innovation covariance, an appearance gate per shared pool
  feature with the lost tracker's self-similarity statistics (eq. 5.50), and a
  nearest-neighbour assignment on the mean appearance distance.
* :func:`validate_group_observation` — high-level validation of gated observations
  (Algorithm 6).
* :func:`corresponding_llt` — multiple LLT correspondence (§5.5.9.2, Fig. 5.50).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import chi2

from hmtt.highlevel.appearance import hellinger

__all__ = [
    "AssociationConfig",
    "Candidate",
    "LostTracker",
    "associate_appearance",
    "validate_group_observation",
    "corresponding_llt",
    "shape_distance2",
]


@dataclass(frozen=True, slots=True)
class AssociationConfig:
    """Parameters of appearance association and top-down pathways (§5.5.8–9)."""

    shape_confidence: float = 0.99  # χ²₃ confidence of the shape gate on (h, w, θ) (§5.5.8, default)
    appearance_gate: float = 3.0  # κ: feature passes when d < μ + κ σ (eq. 5.50, default)
    min_sigma: float = 0.02  # floor of σ in the gate while statistics are young (default)
    min_features: int = 1  # features that must pass the gate for a match (default)
    llt_confidence: float = 0.99  # χ²₅ confidence of the LLT correspondence gate (eq. 5.29)

    def __post_init__(self) -> None:
        for name in ("shape_confidence", "llt_confidence"):
            v = getattr(self, name)
            if not 0 < v < 1:
                raise ValueError(f"{name} must be in (0, 1). Got {v}.")
        if self.appearance_gate <= 0 or self.min_features < 1:
            raise ValueError("appearance_gate must be > 0 and min_features >= 1. "
                             f"Got {self.appearance_gate}, {self.min_features}.")


@dataclass(frozen=True)
class Candidate:
    """A new appearing single-target HLT with a confirmed LLT.

    ``shape`` is ``(h, w, θ)`` (major, minor axis in pixels, angle in radians) and
    ``shape_cov`` the (3, 3) block of its LLT's innovation covariance on them;
    ``histogram(feature)`` computes its histogram for any feature (the pool features of a
    lost tracker may differ from the candidate's own).
    """

    hlt_id: int
    shape: tuple[float, float, float]
    shape_cov: np.ndarray
    histogram: Callable[[int], np.ndarray]
    colliding: frozenset[int] = frozenset()


@dataclass(frozen=True)
class LostTracker:
    """A lost single-target HLT: no LLT, not a group, not successfully tracked by ABT.

    ``models`` maps pool features to ``(histogram p̄, μ, σ)`` of the learnt model and its
    self-similarity statistics."""

    hlt_id: int
    shape: tuple[float, float, float]
    models: Mapping[int, tuple[np.ndarray, float, float]] = field(default_factory=dict)


def shape_distance2(a: Sequence[float], b: Sequence[float], cov: np.ndarray) -> float:
    """Mahalanobis squared distance between shapes ``(h, w, θ)``, the angle difference taken
    modulo π (an ellipse turned by π is the same ellipse)."""
    d = np.array([a[0] - b[0], a[1] - b[1], (a[2] - b[2] + math.pi / 2) % math.pi - math.pi / 2])
    return float(d @ np.linalg.solve(np.asarray(cov, float), d))


def associate_appearance(candidates: Sequence[Candidate], lost: Sequence[LostTracker],
                         cfg: AssociationConfig = AssociationConfig()) -> dict[int, int]:
    """Match candidates to lost trackers (§5.5.8).

    Returns
    -------
    ``{candidate hlt_id: lost hlt_id}`` — a candidate takes the lost tracker's identity. Lost
    trackers colliding with the candidate are not considered; unmatched lost trackers stay
    lost (tried again next frame).
    """
    if not candidates or not lost:
        return {}
    gate3 = chi2.ppf(cfg.shape_confidence, 3)
    cost = np.full((len(candidates), len(lost)), np.inf)
    for i, c in enumerate(candidates):
        cache: dict[int, np.ndarray] = {}
        for j, t in enumerate(lost):
            if t.hlt_id in c.colliding:
                continue
            if shape_distance2(t.shape, c.shape, c.shape_cov) >= gate3:
                continue
            passed = []
            for feat, (model, mu, sigma) in sorted(t.models.items()):
                if feat not in cache:
                    cache[feat] = np.asarray(c.histogram(feat), float)
                d = float(hellinger(model, cache[feat]))
                if d < mu + cfg.appearance_gate * max(sigma, cfg.min_sigma):
                    passed.append(d)
            if len(passed) >= cfg.min_features:
                cost[i, j] = float(np.mean(passed))
    finite = np.isfinite(cost)
    if not finite.any():
        return {}
    big = cost[finite].max() + 1.0
    rows, cols = linear_sum_assignment(np.where(finite, cost, big))
    return {candidates[r].hlt_id: lost[c].hlt_id for r, c in zip(rows, cols) if finite[r, c]}


def validate_group_observation(n_targets_in_support: int, validated_llts: Sequence[int],
                               group_members: Mapping[int, int], over_collision: bool) -> list[int]:
    """High-level validation of a gated observation (Algorithm 6).

    Parameters
    ----------
    n_targets_in_support : targets of the support map under the observation
    validated_llts : LLTs whose gate holds the observation
    group_members : for LLTs that belong to a *group* HLT, its number of members
    over_collision : whether the observation lies over a collision area

    Returns
    -------
    The LLTs for which the observation stays validated.
    """
    llts = list(validated_llts)
    if not over_collision:
        return llts
    groups = [l for l in llts if l in group_members]
    if n_targets_in_support > 1:
        for g in groups:  # 3(a)-(b): a group whose member count matches the support
            if group_members[g] == n_targets_in_support:
                return [g]
        return llts
    # 4: one target or fewer: not validated for the group's LLT
    return [l for l in llts if l not in group_members]


def corresponding_llt(new_z: np.ndarray, new_S: np.ndarray, others: Mapping[int, np.ndarray],
                      hlt_of: Mapping[int, int], overlapping_hlts: Callable[[int], int],
                      cfg: AssociationConfig = AssociationConfig()) -> int | None:
    """Multiple LLT correspondence (§5.5.9.2): when an unassociated LLT is confirmed, gate
    the other LLTs' predicted observations with its innovation covariance (eq. 5.29); when
    one lies inside and no other HLT overlaps that region, return that LLT's HLT (the new
    LLT is attached to it: both LLTs coexist, one HLT). ``overlapping_hlts(hlt)`` counts the
    other HLTs overlapping the region of ``hlt``."""
    gate = chi2.ppf(cfg.llt_confidence, len(new_z))
    best: tuple[float, int] | None = None
    S_inv = np.linalg.inv(np.asarray(new_S, float))
    for llt, z in sorted(others.items()):
        if llt not in hlt_of:
            continue
        d = np.asarray(z, float) - np.asarray(new_z, float)
        d2 = float(d @ S_inv @ d)
        if d2 < gate and (best is None or d2 < best[0]):
            best = (d2, llt)
    if best is None:
        return None
    hlt = hlt_of[best[1]]
    return hlt if overlapping_hlts(hlt) == 0 else None
