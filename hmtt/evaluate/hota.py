"""HOTA (Luiten et al. 2021, IJCV 129:548) with DetA, AssA, DetRe, DetPr, AssRe, AssPr,
LocA and their per-α curves — hmtt's own vectorised implementation of the algorithm of
TrackEval 1.3.0's ``metrics/hota.py`` (issue 5, item 3), equal to it within rounding.

Algorithm, for one sequence:

1. Global alignment between identities: for every frame, each pair's similarity ``s`` is
   turned into a soft IoU ``s / (Σ_row s + Σ_col s − s)``; summed over frames it gives the
   potential matches ``P(g, p)``; ``A(g, p) = P / (n_g + n_p − P)`` with ``n_g``, ``n_p`` the
   identities' numbers of records.
2. Per frame, one assignment maximising ``Σ A(g, p) · s(g, p)`` (Hungarian).
3. For every α: assigned pairs with ``s ≥ α`` are true positives (TPA); FN = ground-truth
   records − TP, FP = result records − TP; LocA(α) = mean ``s`` of the TPs.
4. With ``C(g, p)`` the number of TP pairs of the two identities:
   AssA = Σ C² / (n_g + n_p − C) / TP, AssRe = Σ C² / n_g / TP, AssPr = Σ C² / n_p / TP;
   DetA = TP / (TP + FN + FP), DetRe = TP / (TP + FN), DetPr = TP / (TP + FP),
   HOTA = sqrt(DetA · AssA). The summary numbers are means over α.

Memory is linear in the number of records and in the number of ground-truth × result pairs
that share a frame; nothing of size (identities × identities) is allocated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from hmtt.evaluate.matching import FrameData

__all__ = ["HotaResult", "hota"]

_EPS = np.finfo("float").eps
_CURVES = ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA", "OWTA")


@dataclass(frozen=True, slots=True, eq=False)
class HotaResult:
    """Per-α curves, each an (A,) float64 array over ``alphas``; scalars are their means."""

    alphas: np.ndarray
    HOTA: np.ndarray
    DetA: np.ndarray
    AssA: np.ndarray
    DetRe: np.ndarray
    DetPr: np.ndarray
    AssRe: np.ndarray
    AssPr: np.ndarray
    LocA: np.ndarray
    OWTA: np.ndarray
    TP: np.ndarray
    FN: np.ndarray
    FP: np.ndarray

    def mean(self, name: str) -> float:
        """Mean over α of one curve (``HOTA``, ``DetA`` …), the number TrackEval reports."""
        return float(np.mean(getattr(self, name)))

    def curves(self) -> dict[str, list[float]]:
        out = {"alpha": self.alphas.tolist()}
        for n in _CURVES + ("TP", "FN", "FP"):
            out[n] = getattr(self, n).tolist()
        return out


def _final(alphas, tp, fn, fp, ass_a, ass_re, ass_pr, loc_a) -> HotaResult:
    det_re = tp / np.maximum(1, tp + fn)
    det_pr = tp / np.maximum(1, tp + fp)
    det_a = tp / np.maximum(1, tp + fn + fp)
    return HotaResult(np.asarray(alphas, float), np.sqrt(det_a * ass_a), det_a, ass_a, det_re,
                      det_pr, ass_re, ass_pr, loc_a, np.sqrt(det_re * ass_a), tp, fn, fp)


def hota(fd: FrameData, alphas) -> HotaResult:
    """HOTA and its sub-metrics for aligned ground truth and results.

    Parameters
    ----------
    fd : FrameData
        From :func:`hmtt.evaluate.matching.build_frames` (similarities in [0, 1]).
    alphas : sequence of float
        Localisation thresholds (TrackEval: ``np.arange(0.05, 0.99, 0.05)``).
    """
    alphas = np.asarray(alphas, float)
    n_a = len(alphas)
    n_gt_dets, n_pr_dets = len(fd.gt_index), len(fd.pred_index)
    zeros = np.zeros(n_a)
    if n_pr_dets == 0 or n_gt_dets == 0:  # TrackEval's early returns
        return _final(alphas, zeros.copy(), np.full(n_a, float(n_gt_dets)),
                      np.full(n_a, float(n_pr_dets)), zeros.copy(), zeros.copy(), zeros.copy(),
                      np.ones(n_a))
    n_g, n_p = len(fd.gt_labels), len(fd.pred_labels)
    gt_count = np.bincount(fd.gt_index, minlength=n_g).astype(float)
    pr_count = np.bincount(fd.pred_index, minlength=n_p).astype(float)

    # flat list of every (frame, gt, pred) pair sharing a frame
    sizes = np.array([s.size for s in fd.sims], np.int64)
    flat_sim = np.concatenate([s.ravel() for s in fd.sims]) if sizes.sum() else np.zeros(0)
    soft = np.concatenate([_soft_iou(s).ravel() for s in fd.sims]) if sizes.sum() else np.zeros(0)
    g_of, p_of = [], []
    for t, s in enumerate(fd.sims):
        if s.size:
            gi, pi = fd.gt_ids_at(t), fd.pred_ids_at(t)
            g_of.append(np.repeat(gi, len(pi)))
            p_of.append(np.tile(pi, len(gi)))
    if not g_of:  # no frame has both: nothing can match
        return _final(alphas, zeros.copy(), np.full(n_a, float(n_gt_dets)),
                      np.full(n_a, float(n_pr_dets)), zeros.copy(), zeros.copy(), zeros.copy(),
                      np.ones(n_a))  # TrackEval: max(1e-10, 0) / max(1e-10, 0)
    g_flat = np.concatenate(g_of)
    p_flat = np.concatenate(p_of)
    keys = g_flat * n_p + p_flat
    ukeys, inverse = np.unique(keys, return_inverse=True)
    potential = np.bincount(inverse, weights=soft, minlength=len(ukeys))
    ug, up = ukeys // n_p, ukeys % n_p
    alignment = potential / (gt_count[ug] + pr_count[up] - potential)  # step 1
    score_flat = alignment[inverse] * flat_sim

    # step 2: one assignment per frame
    mg, mp, msim = [], [], []
    offsets = np.concatenate(([0], np.cumsum(sizes)))
    for t, s in enumerate(fd.sims):
        if s.size == 0:
            continue
        score = score_flat[offsets[t]:offsets[t + 1]].reshape(s.shape)
        rows, cols = linear_sum_assignment(-score)
        mg.append(fd.gt_ids_at(t)[rows])
        mp.append(fd.pred_ids_at(t)[cols])
        msim.append(s[rows, cols])
    mg, mp, msim = np.concatenate(mg), np.concatenate(mp), np.concatenate(msim)

    # steps 3-4, all α at once
    ok = msim[None, :] >= alphas[:, None] - _EPS  # (A, M)
    tp = ok.sum(axis=1).astype(float)
    fn = n_gt_dets - tp
    fp = n_pr_dets - tp
    loc_sum = (ok * msim[None, :]).sum(axis=1)
    pair_keys, pair_inv = np.unique(mg * n_p + mp, return_inverse=True)
    pg, pp = pair_keys // n_p, pair_keys % n_p
    ass_a, ass_re, ass_pr = np.zeros(n_a), np.zeros(n_a), np.zeros(n_a)
    for a in range(n_a):
        c = np.bincount(pair_inv[ok[a]], minlength=len(pair_keys)).astype(float)
        denom = max(1.0, tp[a])
        ass_a[a] = np.sum(c * (c / np.maximum(1, gt_count[pg] + pr_count[pp] - c))) / denom
        ass_re[a] = np.sum(c * (c / np.maximum(1, gt_count[pg]))) / denom
        ass_pr[a] = np.sum(c * (c / np.maximum(1, pr_count[pp]))) / denom
    loc_a = np.maximum(1e-10, loc_sum) / np.maximum(1e-10, tp)
    return _final(alphas, tp, fn, fp, ass_a, ass_re, ass_pr, loc_a)


def _soft_iou(s: np.ndarray) -> np.ndarray:
    """Per-frame soft IoU ``s / (Σ_row + Σ_col − s)`` of a similarity matrix (step 1)."""
    if s.size == 0:
        return s
    denom = s.sum(0)[None, :] + s.sum(1)[:, None] - s
    out = np.zeros_like(s)
    mask = denom > 0 + _EPS
    out[mask] = s[mask] / denom[mask]
    return out
