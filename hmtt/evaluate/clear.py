"""CLEAR MOT (Bernardin & Stiefelhagen 2008) and the identity measures IDF1/IDP/IDR
(Ristani et al. 2016), with py-motmetrics 1.4.0's conventions (issue 5, item 3).

Two engines give the same numbers (tests check it on random cases):

* ``native`` — :func:`clear_native`, a re-implementation of ``MOTAccumulator.update``'s
  event generation (carry established pairs forward, then optimal assignment of the rest,
  switches against the last hypothesis an object was matched to) and of motmetrics'
  metric functions, with the per-frame work on small arrays and the rest vectorised;
* ``motmetrics`` — :func:`clear_motmetrics`, which feeds our own distance matrices
  (``1 − similarity``, NaN below the threshold) to ``motmetrics.MOTAccumulator.update``
  and evaluates ``motmetrics.metrics`` on its events.

MOTP is reported in the MOTChallenge convention, the mean *similarity* (IoU) of the matched
pairs (higher is better); motmetrics' own ``motp`` is the mean distance ``1 − IoU``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from hmtt.evaluate.config import EvalConfig
from hmtt.evaluate.matching import FrameData, assign

__all__ = ["ClearResult", "clear_native", "clear_motmetrics", "identity_counts"]


@dataclass(frozen=True, slots=True, eq=False)
class ClearResult:
    """CLEAR MOT and identity results, plus the matches they come from.

    Counts follow py-motmetrics: ``TP`` matched pairs (its MATCH + SWITCH events), ``FN``
    misses, ``FP`` false positives, ``IDSW`` switches, ``MT``/``PT``/``ML`` ground-truth
    targets tracked in ≥ 80 %, [20, 80) %, < 20 % of their frames, ``Frag`` returns to
    tracked after a miss within a target's tracked span.

    ``match_slot``, ``match_gt``, ``match_pred``, ``match_sim`` and ``match_switch`` list
    every matched pair: frame slot (index into ``FrameData.frames``), identity indices,
    similarity, and whether it was an identity switch. ``gt_tracked`` (Ng,) bool says which
    ground-truth records were matched, ``pred_matched`` (Np,) which results were.
    """

    n_gt: int
    n_pred: int
    TP: int
    FN: int
    FP: int
    IDSW: int
    MT: int
    PT: int
    ML: int
    Frag: int
    motp_sum: float
    IDTP: int
    IDFN: int
    IDFP: int
    n_gt_ids: int
    id_map: dict  # ground-truth identity index -> result identity index (identity assignment)
    match_slot: np.ndarray
    match_gt: np.ndarray
    match_pred: np.ndarray
    match_sim: np.ndarray
    match_switch: np.ndarray
    gt_tracked: np.ndarray
    pred_matched: np.ndarray

    @property
    def MOTA(self) -> float:
        # 1 − (FN + IDSW + FP) / number of ground-truth records (motmetrics' quiet_divide: nan on 0)
        return 1.0 - (self.FN + self.IDSW + self.FP) / self.n_gt if self.n_gt else float("nan")

    @property
    def MOTP(self) -> float:
        return self.motp_sum / self.TP if self.TP else float("nan")

    @property
    def recall(self) -> float:
        return self.TP / self.n_gt if self.n_gt else float("nan")

    @property
    def precision(self) -> float:
        return self.TP / (self.TP + self.FP) if self.TP + self.FP else float("nan")

    @property
    def IDF1(self) -> float:
        d = self.n_gt + self.n_pred
        return 2 * self.IDTP / d if d else float("nan")

    @property
    def IDP(self) -> float:
        d = self.IDTP + self.IDFP
        return self.IDTP / d if d else float("nan")

    @property
    def IDR(self) -> float:
        d = self.IDTP + self.IDFN
        return self.IDTP / d if d else float("nan")


def identity_counts(fd: FrameData, threshold: float) -> tuple[int, int, int, dict]:
    """IDTP, IDFN, IDFP and the identity map of the global one-to-one assignment of
    ground-truth to result identities that minimises IDFN + IDFP (Ristani et al. 2016; the
    cost matrices of motmetrics' ``id_global_assignment`` and TrackEval's ``Identity``).

    A pair counts as a potential identity match in a frame when its similarity passes the
    threshold (``1 − s ≤ 1 − threshold``, motmetrics' rule).
    """
    n_g, n_p = len(fd.gt_labels), len(fd.pred_labels)
    gt_count = np.bincount(fd.gt_index, minlength=n_g).astype(float)
    pr_count = np.bincount(fd.pred_index, minlength=n_p).astype(float)
    if n_g == 0 or n_p == 0:
        return 0, int(gt_count.sum()), int(pr_count.sum()), {}
    keys = []
    dmax = 1.0 - threshold
    for t, s in enumerate(fd.sims):
        if s.size == 0:
            continue
        ii, jj = np.nonzero((1.0 - s) <= dmax)
        if len(ii):
            keys.append(fd.gt_ids_at(t)[ii] * n_p + fd.pred_ids_at(t)[jj])
    potential = np.zeros((n_g, n_p))
    if keys:
        k = np.concatenate(keys)
        potential = np.bincount(k, minlength=n_g * n_p).astype(float).reshape(n_g, n_p)
    # square (G + P) problem: real pairs cost the frames they disagree on; a ground-truth
    # identity left alone costs all its frames (FN), a result identity likewise (FP)
    size = n_g + n_p
    fn = np.zeros((size, size))
    fp = np.zeros((size, size))
    fn[:n_g, :n_p] = gt_count[:, None] - potential
    fp[:n_g, :n_p] = pr_count[None, :] - potential
    big = 1e10  # forbidden: a ground-truth identity to another identity's dummy, and vice versa
    fn[:n_g, n_p:] = big
    fp[n_g:, :n_p] = big
    fn[np.arange(n_g), n_p + np.arange(n_g)] = gt_count
    fp[n_g + np.arange(n_p), np.arange(n_p)] = pr_count
    rows, cols = linear_sum_assignment(fn + fp)
    idfn = int(round(float(fn[rows, cols].sum())))
    idfp = int(round(float(fp[rows, cols].sum())))
    idtp = int(gt_count.sum()) - idfn
    id_map = {int(r): int(c) for r, c in zip(rows, cols)
              if r < n_g and c < n_p and potential[r, c] > 0}
    return idtp, idfn, idfp, id_map


def _track_stats(fd: FrameData, gt_tracked: np.ndarray) -> tuple[int, int, int, int]:
    """MT, PT, ML and Frag from which ground-truth records were matched (motmetrics'
    ``track_ratios`` / ``num_fragmentations``)."""
    n_g = len(fd.gt_labels)
    freq = np.bincount(fd.gt_index, minlength=n_g)
    hit = np.bincount(fd.gt_index, weights=gt_tracked.astype(float), minlength=n_g)
    present = freq > 0
    ratio = hit[present] / freq[present]
    mt = int((ratio >= 0.8).sum())
    ml = int((ratio < 0.2).sum())
    pt = int(present.sum()) - mt - ml
    # Frag: per target, number of tracked runs minus one (each return to tracked after a miss)
    order = np.lexsort((fd.gt_frame, fd.gt_index))
    g = fd.gt_index[order]
    s = gt_tracked[order]
    starts = s & np.concatenate(([True], (g[1:] != g[:-1]) | ~s[:-1]))
    runs = np.bincount(g[starts], minlength=n_g)
    frag = int(np.maximum(runs - 1, 0).sum())
    return mt, pt, ml, frag


def clear_native(fd: FrameData, config: EvalConfig) -> ClearResult:
    """CLEAR MOT + identity measures by hmtt's re-implementation of motmetrics' algorithm.

    Per frame (Bernardin & Stiefelhagen 2008 / ``MOTAccumulator.update``):

    1. every ground-truth target still paired with the result it was last matched to keeps
       that pair when the result is present and the pair passes the threshold (targets in
       frame order; a result already taken is skipped);
    2. the remaining targets and results are assigned optimally (most pairs, then least
       total distance ``1 − s``), pairs below the threshold forbidden;
    3. a pair from step 2 whose target was last matched to another result is a switch;
    4. unpaired targets are misses, unpaired results false positives.
    """
    n_g, n_p = len(fd.gt_labels), len(fd.pred_labels)
    dmax = 1.0 - config.threshold
    last = np.full(n_g, -1, np.int64)  # result each target was last matched to
    gt_tracked = np.zeros(len(fd.gt_index), bool)
    pred_matched = np.zeros(len(fd.pred_index), bool)
    slots, mg, mp, ms, msw = [], [], [], [], []
    fp = fn = 0
    col_of = np.full(n_p, -1, np.int64)
    for t in range(fd.n_frames):
        g0, g1 = fd.gt_start[t], fd.gt_start[t + 1]
        p0, p1 = fd.pred_start[t], fd.pred_start[t + 1]
        oids = fd.gt_index[g0:g1]
        hids = fd.pred_index[p0:p1]
        no, nh = len(oids), len(hids)
        if no == 0 or nh == 0:
            fn += no
            fp += nh
            continue
        s = fd.sims[t]
        ok = (1.0 - s) <= dmax
        # step 1: carry established pairs forward
        col_of[hids] = np.arange(nh)
        prev = last[oids]
        cand_rows = np.nonzero(prev >= 0)[0]
        cand_cols = col_of[prev[cand_rows]]
        present = cand_cols >= 0
        cand_rows, cand_cols = cand_rows[present], cand_cols[present]
        good = ok[cand_rows, cand_cols]
        cand_rows, cand_cols = cand_rows[good], cand_cols[good]
        if len(cand_cols) > 1:  # the first target (in order) takes a result claimed twice
            _, first = np.unique(cand_cols, return_index=True)
            first.sort()
            cand_rows, cand_cols = cand_rows[first], cand_cols[first]
        col_of[hids] = -1
        row_free = np.ones(no, bool)
        col_free = np.ones(nh, bool)
        row_free[cand_rows] = False
        col_free[cand_cols] = False
        # step 2: optimal assignment of the rest, solved on the whole frame's matrix with
        # the step-1 rows and columns forbidden (as py-motmetrics does: between tied
        # optima the solver's choice depends on the matrix it is given, so a sub-matrix
        # of the free rows and columns can pick another one and count another switch)
        if row_free.any() and col_free.any():
            full = np.where(ok, 1.0 - s, np.nan)
            full[~row_free, :] = np.nan
            full[:, ~col_free] = np.nan
            r2, c2 = assign(full)
        else:
            r2 = c2 = np.zeros(0, np.int64)
        sw = (last[oids[r2]] >= 0) & (last[oids[r2]] != hids[c2])
        rows = np.concatenate((cand_rows, r2))
        cols = np.concatenate((cand_cols, c2))
        last[oids[rows]] = hids[cols]
        gt_tracked[g0 + rows] = True
        pred_matched[p0 + cols] = True
        fn += no - len(rows)
        fp += nh - len(rows)
        if len(rows):
            slots.append(np.full(len(rows), t, np.int64))
            mg.append(oids[rows])
            mp.append(hids[cols])
            ms.append(s[rows, cols])
            msw.append(np.concatenate((np.zeros(len(cand_rows), bool), sw)))
    cat = (lambda xs, dt: np.concatenate(xs) if xs else np.zeros(0, dt))
    match_sim = cat(ms, float)
    match_switch = cat(msw, bool)
    mt, pt, ml, frag = _track_stats(fd, gt_tracked)
    idtp, idfn, idfp, id_map = identity_counts(fd, config.threshold)
    return ClearResult(
        n_gt=len(fd.gt_index), n_pred=len(fd.pred_index), TP=len(match_sim), FN=int(fn),
        FP=int(fp), IDSW=int(match_switch.sum()), MT=mt, PT=pt, ML=ml, Frag=frag,
        motp_sum=float(match_sim.sum()), IDTP=idtp, IDFN=idfn, IDFP=idfp,
        n_gt_ids=int((np.bincount(fd.gt_index, minlength=n_g) > 0).sum()), id_map=id_map,
        match_slot=cat(slots, np.int64), match_gt=cat(mg, np.int64), match_pred=cat(mp, np.int64),
        match_sim=match_sim, match_switch=match_switch, gt_tracked=gt_tracked,
        pred_matched=pred_matched)


def clear_motmetrics(fd: FrameData, config: EvalConfig) -> ClearResult:
    """CLEAR MOT + identity measures computed by py-motmetrics from our distance matrices.

    Each frame's ``1 − similarity`` matrix, NaN where ``1 − s > 1 − threshold``, goes to
    ``MOTAccumulator.update`` (never ``mm.distances.iou_matrix``, broken on numpy 2); the
    metrics are motmetrics' own functions on the resulting events.
    """
    import motmetrics as mm

    dmax = 1.0 - config.threshold
    acc = mm.MOTAccumulator(auto_id=False)
    for t in range(fd.n_frames):
        s = fd.sims[t]
        d = np.where((1.0 - s) <= dmax, 1.0 - s, np.nan)
        acc.update(fd.gt_ids_at(t).tolist(), fd.pred_ids_at(t).tolist(), d, frameid=int(t))
    mh = mm.metrics.create()
    names = ["num_objects", "num_predictions", "num_matches", "num_switches", "num_misses",
             "num_false_positives", "mostly_tracked", "partially_tracked", "mostly_lost",
             "num_fragmentations", "idtp", "idfn", "idfp", "num_unique_objects"]
    summary = mh.compute(acc, metrics=names, name="seq")
    row = summary.loc["seq"]
    ev = acc.mot_events
    m = ev[ev.Type.isin(["MATCH", "SWITCH"])]
    slot = m.index.get_level_values(0).to_numpy(np.int64)
    mg = m.OId.to_numpy(float).astype(np.int64)
    mp = m.HId.to_numpy(float).astype(np.int64)
    msim = 1.0 - m.D.to_numpy(float)
    msw = (m.Type == "SWITCH").to_numpy(bool)
    gt_tracked = np.zeros(len(fd.gt_index), bool)
    pred_matched = np.zeros(len(fd.pred_index), bool)
    # which records were matched: find each matched identity among its frame's records
    for arr, start, index, ids in ((gt_tracked, fd.gt_start, fd.gt_index, mg),
                                   (pred_matched, fd.pred_start, fd.pred_index, mp)):
        for k in range(len(slot)):
            a, b = start[slot[k]], start[slot[k] + 1]
            arr[a + int(np.nonzero(index[a:b] == ids[k])[0][0])] = True
    _, _, _, id_map = identity_counts(fd, config.threshold)
    n_matches = int(row["num_matches"]) + int(row["num_switches"])
    return ClearResult(
        n_gt=int(row["num_objects"]), n_pred=int(row["num_predictions"]), TP=n_matches,
        FN=int(row["num_misses"]), FP=int(row["num_false_positives"]),
        IDSW=int(row["num_switches"]), MT=int(row["mostly_tracked"]),
        PT=int(row["partially_tracked"]), ML=int(row["mostly_lost"]),
        Frag=int(row["num_fragmentations"]), motp_sum=float(msim.sum()),
        IDTP=int(round(float(row["idtp"]))), IDFN=int(round(float(row["idfn"]))),
        IDFP=int(round(float(row["idfp"]))), n_gt_ids=int(row["num_unique_objects"]),
        id_map=id_map, match_slot=slot, match_gt=mg, match_pred=mp, match_sim=msim,
        match_switch=msw, gt_tracked=gt_tracked, pred_matched=pred_matched)
