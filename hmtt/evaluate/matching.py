"""Per-frame similarity between ground-truth and result regions (issue 5, item 1).

:func:`build_frames` turns two :class:`~hmtt.annotations.Annotation` s into the arrays every
metric reads (the same "preprocessed data" TrackEval's metrics consume): for each frame of
the union of both frame sets, the ground-truth and result identities present (as contiguous
indices) and the ``(n_gt, n_pred)`` similarity matrix. Similarities are in [0, 1], higher is
better: box IoU, ellipse IoU, mask IoU, or ``1 − ‖Δc‖ / sqrt(w·h)`` (centre distance
normalised by the size of the ground-truth box, §6.2: a target is lost when its size-
normalised error exceeds 0.5).

:func:`assign` is the optimal one-to-one assignment the CLEAR step uses (maximum number of
pairs, then minimum total distance, as py-motmetrics' solver does).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from hmtt.annotations import Annotation, Kind, TargetRecord
from hmtt.errors import EvaluationError
from hmtt.evaluate.config import EvalConfig, MatchKind
from hmtt.geometry import Ellipse, Mask, iou_boxes, iou_ellipses, polygon_mask

__all__ = ["EvaluationWarning", "FrameData", "build_frames", "similarity_matrix", "assign",
           "region_mask", "select_records", "align_first_frame"]


class EvaluationWarning(UserWarning):
    """Scoring is still correct, but the input looks suspicious (documented cases)."""


@dataclass(frozen=True, slots=True, eq=False)
class FrameData:
    """Ground truth and results aligned frame by frame.

    Attributes
    ----------
    frames : (F,) int64 ndarray
        Frame numbers (union of the frames of both inputs), increasing.
    gt_labels, pred_labels : (G,), (P,) int64 ndarray
        Original target ids; index ``k`` of a ``*_index`` array refers to ``labels[k]``.
    gt_index, pred_index : (Ng,), (Np,) int64 ndarray
        Identity index of every record, records sorted by frame then id.
    gt_frame, pred_frame : (Ng,), (Np,) int64 ndarray
        Frame number of every record.
    gt_start, pred_start : (F + 1,) int64 ndarray
        Records of frame ``frames[t]`` are ``gt_start[t]:gt_start[t + 1]``.
    sims : list of F (n_gt_t, n_pred_t) float64 ndarray
        Similarity in [0, 1] of every ground-truth / result pair of the frame.
    gt_records, pred_records : tuple of TargetRecord
        The records scored, in the order of the arrays.
    gt_boxes, pred_boxes : (Ng, 4), (Np, 4) float64 ndarray
        ``(x, y, w, h)`` box of every record in pixels (derived from the ellipse or contour
        when the record has no box).
    """

    frames: np.ndarray
    gt_labels: np.ndarray
    pred_labels: np.ndarray
    gt_index: np.ndarray
    pred_index: np.ndarray
    gt_frame: np.ndarray
    pred_frame: np.ndarray
    gt_start: np.ndarray
    pred_start: np.ndarray
    sims: list
    gt_records: tuple
    pred_records: tuple
    gt_boxes: np.ndarray
    pred_boxes: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.frames)

    def gt_ids_at(self, t: int) -> np.ndarray:
        """(n_gt_t,) identity indices of the ground truth in frame slot ``t``."""
        return self.gt_index[self.gt_start[t]:self.gt_start[t + 1]]

    def pred_ids_at(self, t: int) -> np.ndarray:
        """(n_pred_t,) identity indices of the results in frame slot ``t``."""
        return self.pred_index[self.pred_start[t]:self.pred_start[t + 1]]


def align_first_frame(gt: Annotation, pred: Annotation) -> Annotation:
    """The result numbered like the ground truth. Each annotation says which number its
    first image has (CAVIAR and CVAT 0, MOTChallenge 1): a MOTChallenge result for a CAVIAR
    ground truth has frame 1 where the ground truth has frame 0. Warns
    (:class:`EvaluationWarning`) when it renumbers."""
    gf, pf = gt.sequence.first_frame, pred.sequence.first_frame
    if gf == pf:
        return pred
    warnings.warn(f"the result numbers its first frame {pf} and the ground truth {gf}: result "
                  f"frames renumbered by {gf - pf:+d} (result frame {pf} is ground-truth frame "
                  f"{gf}).", EvaluationWarning, stacklevel=3)
    return pred.renumbered(gf)


def select_records(ann: Annotation, config: EvalConfig, *, exclude_llt: bool) -> tuple:
    """The records of ``ann`` that are scored: those of ``config.kind``, without the
    low-level tracks (targets whose ``config.llt_attribute`` is ``"llt"``) when asked."""
    skip: set[int] = set()
    if exclude_llt:
        for t in ann.targets:
            if t.kind == config.kind and dict(t.attributes).get(config.llt_attribute) == "llt":
                skip.add(t.target_id)
    return tuple(r for r in ann.records if r.kind == config.kind and r.target_id not in skip)


def _index(records: tuple, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ids = np.fromiter((r.target_id for r in records), np.int64, len(records))
    frames = np.fromiter((r.frame for r in records), np.int64, len(records))
    labels = np.unique(ids)
    return labels, np.searchsorted(labels, ids), frames


def _boxes(records: tuple, what: str) -> np.ndarray:
    try:
        arr = np.array([r.region_box().xywh for r in records], float).reshape(-1, 4)
    except (ValueError, OverflowError) as exc:  # a mask file only (AnnotationError), overflow
        raise EvaluationError(f"{what}: {exc}") from exc
    return arr


def region_mask(record: TargetRecord, *, n: int = 128) -> Mask:
    """The region of a record sampled on the unit-square grid (:func:`hmtt.geometry.polygon_mask`:
    pixel ``(i, j)`` is ``[i, i+1) × [j, j+1)``, inside when its centre is), as a cropped mask.

    The contour when there is one, else the ellipse (``n``-gon), else the box.
    """
    if record.mask_file is not None and record.contour is None and record.ellipse is None \
            and record.box is None:
        raise EvaluationError(f"frame {record.frame}, {record.kind.who(record.target_id)}: only a "
                              "mask file; mask overlap needs a contour, ellipse or box.")
    if record.contour is not None:
        poly = record.contour
    elif record.ellipse is not None:
        poly = record.ellipse.to_polygon(n)
    else:
        poly = record.region_box().to_polygon()
    return polygon_mask(poly)


def _mask_iou_matrix(ma: list, mb: list, ba: np.ndarray, bb: np.ndarray) -> np.ndarray:
    out = np.zeros((len(ma), len(mb)))
    if not len(ma) or not len(mb):
        return out
    touch = iou_boxes(ba, bb) > 0
    for i, j in zip(*np.nonzero(touch)):
        inter = ma[i].intersection(mb[j]).area
        union = ma[i].area + mb[j].area - inter
        out[i, j] = inter / union if union else 0.0
    return out


def similarity_matrix(gt: tuple, pred: tuple, config: EvalConfig, *,
                      gt_boxes: np.ndarray | None = None,
                      pred_boxes: np.ndarray | None = None) -> np.ndarray:
    """(len(gt), len(pred)) similarity of two lists of records of one frame.

    Parameters
    ----------
    gt, pred : sequence of TargetRecord
    config : EvalConfig
        ``config.match`` selects the similarity.
    gt_boxes, pred_boxes : (N, 4), (M, 4) ndarray, optional
        Precomputed ``(x, y, w, h)`` boxes of the records (pixels).
    """
    ba = _boxes(tuple(gt), "ground truth") if gt_boxes is None else gt_boxes
    bb = _boxes(tuple(pred), "result") if pred_boxes is None else pred_boxes
    kind = config.match
    if kind == MatchKind.BOX_IOU:
        return iou_boxes(ba, bb)
    if kind == MatchKind.ELLIPSE_OVERLAP:
        ea: list[Ellipse] = [r.region_ellipse() for r in gt]
        eb: list[Ellipse] = [r.region_ellipse() for r in pred]
        return iou_ellipses(ea, eb, n=config.mask_samples)
    if kind == MatchKind.MASK_OVERLAP:
        ma = [region_mask(r, n=config.mask_samples) for r in gt]
        mb = [region_mask(r, n=config.mask_samples) for r in pred]
        return _mask_iou_matrix(ma, mb, ba, bb)
    # centre distance normalised by the ground-truth size sqrt(w h) (§6.2)
    ca = ba[:, :2] + ba[:, 2:] / 2.0
    cb = bb[:, :2] + bb[:, 2:] / 2.0
    d = np.sqrt(((ca[:, None, :] - cb[None, :, :]) ** 2).sum(-1))
    size = np.sqrt(ba[:, 2] * ba[:, 3])[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        sim = np.where(size > 0, 1.0 - d / np.where(size > 0, size, 1.0), 0.0)
    return np.clip(sim, 0.0, 1.0)


def _check_inputs(gt: Annotation, pred: Annotation, gt_recs: tuple, pred_recs: tuple,
                  gt_boxes: np.ndarray, pred_boxes: np.ndarray) -> None:
    """Bad-input checks that make scoring meaningless (errors) or suspicious (warnings)."""
    if not gt_recs:
        raise EvaluationError("the ground truth has no records to score "
                              "(empty file, or no target of the scored kind).")
    gs, ps = gt.sequence, pred.sequence
    if gs.width and gs.height and ps.width and ps.height and (gs.width, gs.height) != (ps.width, ps.height):
        raise EvaluationError(f"the result is for a {ps.width}x{ps.height} sequence but the ground "
                              f"truth for a {gs.width}x{gs.height} one ({gs.name or 'ground truth'}).")
    for what, recs, boxes in (("ground truth", gt_recs, gt_boxes), ("result", pred_recs, pred_boxes)):
        if len(boxes) and not np.isfinite(boxes).all():
            k = int(np.nonzero(~np.isfinite(boxes).all(axis=1))[0][0])
            raise EvaluationError(f"{what}: frame {recs[k].frame}, id {recs[k].target_id}: "
                                  "non-finite region.")
        bad = np.nonzero((boxes[:, 2] < 0) | (boxes[:, 3] < 0))[0] if len(boxes) else []
        if len(bad):
            k = int(bad[0])
            raise EvaluationError(f"{what}: frame {recs[k].frame}, id {recs[k].target_id}: "
                                  "negative size.")
        neg = [r for r in recs if r.target_id < 0]
        if neg:
            raise EvaluationError(f"{what}: frame {neg[0].frame}: id {neg[0].target_id} is not an "
                                  "identity (a detection file, not tracking output?).")
        zero = np.nonzero((boxes[:, 2] * boxes[:, 3]) <= 0)[0] if len(boxes) else []
        if len(zero):
            k = int(zero[0])
            warnings.warn(f"{what}: {len(zero)} record(s) with zero area (first: frame "
                          f"{recs[k].frame}, id {recs[k].target_id}); they can never be matched.",
                          EvaluationWarning, stacklevel=3)
    for what, a in (("ground truth", gt), ("result", pred)):
        known = set(a.target_ids(Kind.SINGLE))
        groups = set(a.target_ids(Kind.GROUP))
        bad_ev = [e for e in a.events if any(t not in known for t in (*e.targets, *e.partners))
                  or (e.group is not None and e.group not in groups)]
        if bad_ev:
            e = bad_ev[0]
            warnings.warn(f"{what}: {len(bad_ev)} event(s) name ids without any track (first: "
                          f"{e.kind.value} at frame {e.frame}, targets {list(e.targets)}); they "
                          "cannot be paired and count as missed / spurious.",
                          EvaluationWarning, stacklevel=3)
    # frame ranges
    if gs.n_frames is not None and pred_recs:
        lo, hi = gs.first_frame, gs.first_frame + gs.n_frames - 1
        outside = [r.frame for r in pred_recs if r.frame < lo or r.frame > hi]
        if outside:
            raise EvaluationError(f"the result has records in frames {min(outside)}..{max(outside)} "
                                  f"outside the ground truth's sequence (frames {lo}..{hi}): "
                                  "a result for a different sequence?")
    if not pred_recs:
        warnings.warn("the result has no records: every ground-truth record is a miss.",
                      EvaluationWarning, stacklevel=3)
    else:
        # the files' frame ranges, both kinds: a question of sequence and numbering. The
        # scored kind alone can miss by a real tracking error (a group tracker only where
        # the annotated group is not), a result to score, not a wrong file.
        g0, g1 = gt.records[0].frame, gt.records[-1].frame
        p0, p1 = pred.records[0].frame, pred.records[-1].frame
        if p1 < g0 or p0 > g1:
            raise EvaluationError(f"the result's frames {p0}..{p1} and the ground truth's frames "
                                  f"{g0}..{g1} do not overlap: a result for another sequence, or "
                                  "another frame numbering (0- vs 1-based)?")
        if gs.width and gs.height:
            c = pred_boxes[:, :2] + pred_boxes[:, 2:] / 2.0
            off = (c[:, 0] < 0) | (c[:, 1] < 0) | (c[:, 0] > gs.width) | (c[:, 1] > gs.height)
            if off.mean() > 0.5:
                warnings.warn(f"{int(off.sum())} of {len(off)} result regions have their centre "
                              f"outside the {gs.width}x{gs.height} image: a result for a different "
                              "image size?", EvaluationWarning, stacklevel=3)


def _check_masks(masks: tuple[list, list], recs: tuple[tuple, tuple]) -> None:
    """Mask overlap: a region that covers no pixel centre (a sliver at the image border)
    has an empty mask and can never be matched, not even to itself: say so, as the
    zero-area check does for boxes."""
    for what, ms, rs in zip(("ground truth", "result"), masks, recs):
        empty = [r for m, r in zip(ms, rs) if m.area == 0]
        if empty:
            warnings.warn(f"{what}: {len(empty)} record(s) whose region covers no pixel centre "
                          f"(first: frame {empty[0].frame}, id {empty[0].target_id}); with mask "
                          "overlap they can never be matched.", EvaluationWarning, stacklevel=3)


def build_frames(gt: Annotation, pred: Annotation, config: EvalConfig | None = None) -> FrameData:
    """Align ground truth and results frame by frame and compute the similarities.

    Raises
    ------
    EvaluationError
        Empty ground truth, different image sizes, results outside the sequence, negative ids.
    """
    config = config or EvalConfig()
    gt_recs = select_records(gt, config, exclude_llt=False)
    pred_recs = select_records(pred, config, exclude_llt=True)
    gt_boxes = _boxes(gt_recs, "ground truth")
    pred_boxes = _boxes(pred_recs, "result")
    _check_inputs(gt, pred, gt_recs, pred_recs, gt_boxes, pred_boxes)
    masks = None
    if config.match == MatchKind.MASK_OVERLAP:  # each record's region sampled once
        masks = ([region_mask(r, n=config.mask_samples) for r in gt_recs],
                 [region_mask(r, n=config.mask_samples) for r in pred_recs])
        _check_masks(masks, (gt_recs, pred_recs))
    gl, gi, gf = _index(gt_recs, "ground truth")
    pl, pi, pf = _index(pred_recs, "result")
    frames = np.union1d(gf, pf).astype(np.int64)
    gs = np.searchsorted(gf, frames, "left")
    ps = np.searchsorted(pf, frames, "left")
    gstart = np.append(gs, len(gf)).astype(np.int64)
    pstart = np.append(ps, len(pf)).astype(np.int64)
    sims = []
    box_iou = config.match == MatchKind.BOX_IOU
    for t in range(len(frames)):
        a0, a1, b0, b1 = gstart[t], gstart[t + 1], pstart[t], pstart[t + 1]
        if box_iou:
            sims.append(iou_boxes(gt_boxes[a0:a1], pred_boxes[b0:b1]))
        elif masks is not None:
            sims.append(_mask_iou_matrix(masks[0][a0:a1], masks[1][b0:b1], gt_boxes[a0:a1],
                                         pred_boxes[b0:b1]))
        else:
            sims.append(similarity_matrix(gt_recs[a0:a1], pred_recs[b0:b1], config,
                                          gt_boxes=gt_boxes[a0:a1], pred_boxes=pred_boxes[b0:b1]))
    return FrameData(frames, gl, pl, gi, pi, gf, pf, gstart, pstart, sims, gt_recs, pred_recs,
                     gt_boxes, pred_boxes)


def assign(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal assignment on a distance matrix with NaN for forbidden pairs.

    Maximises the number of pairs, then minimises their total distance (py-motmetrics'
    ``add_expensive_edges`` construction: a forbidden edge costs more than any feasible
    alternative), and drops forbidden pairs from the answer.

    Parameters
    ----------
    dist : (N, M) float ndarray

    Returns
    -------
    rows, cols : (K,) int ndarray
    """
    if dist.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    valid = np.isfinite(dist)
    if not valid.any():
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if valid.all():
        cost = dist
    else:
        c = np.abs(dist[valid]).max() + 1.0
        cost = np.where(valid, dist, 2 * min(dist.shape) * c + 1)
    r, c_ = linear_sum_assignment(cost)
    keep = valid[r, c_]
    return r[keep], c_[keep]
