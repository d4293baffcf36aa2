"""Distances between normalised histograms, shared by every level that compares
appearances: the detection level's ghost test and the high level's appearance models."""

from __future__ import annotations

import numpy as np

__all__ = ["bhattacharyya", "hellinger"]


def bhattacharyya(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Bhattacharyya coefficient ρ = Σ_k sqrt(p_k q_k) along the last axis (eq. 5.40)."""
    return np.sqrt(np.asarray(p, float) * np.asarray(q, float)).sum(axis=-1)


def hellinger(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Histogram distance d = sqrt(1 − ρ(p, q)) (eq. 5.39)."""
    return np.sqrt(np.clip(1.0 - bhattacharyya(p, q), 0.0, None))
