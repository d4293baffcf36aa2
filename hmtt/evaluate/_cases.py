"""Seeded random ground truth / result pairs for parity tests and the benchmark.

Ground-truth people walk (boxes of changing size) through a ``width × height`` image,
entering and leaving at random frames; the result perturbs every box, drops records
(misses), adds false positives, swaps identities between targets for a while and hands a
target to a fresh id (fragmented tracks). Nothing here is used by the scoring itself.
"""

from __future__ import annotations

import numpy as np

from hmtt.annotations import Annotation, SequenceInfo, Source, TargetRecord
from hmtt.geometry import Box

__all__ = ["random_case", "case_arrays"]


def case_arrays(rng: np.random.Generator, *, n_frames: int = 60, n_targets: int = 6,
                width: int = 640, height: int = 480, noise: float = 0.08,
                p_drop: float = 0.1, p_fp: float = 0.3, n_swaps: int = 2,
                n_handovers: int = 2, persistent: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Random case as two ``(N, 6)`` float arrays of rows ``frame, id, x, y, w, h``
    (ground truth, result). Frames start at 1; ids at 1 (results: other numbers).
    ``persistent``: every target is present in every frame (the benchmark's case)."""
    gt_rows = []
    for tid in range(1, n_targets + 1):
        if persistent:
            start, end = 1, n_frames
        else:
            start = int(rng.integers(1, max(2, n_frames - 5)))
            end = min(n_frames, start + int(rng.integers(5, n_frames + 1)))
        w0, h0 = rng.uniform(30, 90), rng.uniform(80, 200)
        x, y = rng.uniform(0, width - w0), rng.uniform(0, height - h0)
        vx, vy = rng.normal(0, 4), rng.normal(0, 2)
        for f in range(start, end + 1):
            s = 1.0 + 0.2 * np.sin(f / 15.0 + tid)
            gt_rows.append((f, tid, x, y, w0 * s, h0 * s))
            x += vx + rng.normal(0, 1)
            y += vy + rng.normal(0, 1)
            if not 0 <= x <= width - w0:  # bounce off the image border
                vx, x = -vx, min(max(x, 0.0), width - w0)
            if not 0 <= y <= height - h0:
                vy, y = -vy, min(max(y, 0.0), height - h0)
    gt = np.array(gt_rows, float)
    # result identities: 100 + gt id, with swaps and hand-overs
    pid = gt[:, 1] + 100
    for _ in range(n_swaps):
        a, b = rng.choice(np.arange(1, n_targets + 1), 2, replace=False)
        f0 = rng.integers(1, n_frames)
        f1 = f0 + rng.integers(2, 12)
        sel = (gt[:, 0] >= f0) & (gt[:, 0] < f1)
        ma, mb = sel & (gt[:, 1] == a), sel & (gt[:, 1] == b)
        pid[ma], pid[mb] = 100 + b, 100 + a
    next_id = 500
    for _ in range(n_handovers):
        a = rng.integers(1, n_targets + 1)
        f0 = rng.integers(1, n_frames)
        sel = (gt[:, 1] == a) & (gt[:, 0] >= f0)
        if rng.random() < 0.5:  # temporary: the old id comes back
            sel &= gt[:, 0] < f0 + rng.integers(2, 8)
        pid[sel] = next_id
        next_id += 1
    pred = gt.copy()
    pred[:, 1] = pid
    scale = pred[:, 4:6].mean(axis=1, keepdims=True)
    pred[:, 2:4] += rng.normal(0, noise, (len(pred), 2)) * scale
    pred[:, 4:6] *= np.exp(rng.normal(0, noise, (len(pred), 2)))
    keep = rng.random(len(pred)) >= p_drop
    pred = pred[keep]
    # a swap can give one id twice in a frame when the two targets are not both present
    _, first = np.unique(pred[:, :2], axis=0, return_index=True)
    pred = pred[np.sort(first)]
    n_fp = int(p_fp * n_frames)
    fp = np.column_stack([
        rng.integers(1, n_frames + 1, n_fp), 900 + rng.integers(0, 5, n_fp),
        rng.uniform(0, width - 60, n_fp), rng.uniform(0, height - 150, n_fp),
        rng.uniform(30, 60, n_fp), rng.uniform(80, 150, n_fp)]).astype(float)
    _, first = np.unique(fp[:, :2], axis=0, return_index=True)
    pred = np.vstack([pred, fp[np.sort(first)]])
    order = np.lexsort((pred[:, 1], pred[:, 0]))
    return gt, pred[order]


def _annotation(rows: np.ndarray, source: Source, width: int, height: int) -> Annotation:
    recs = tuple(TargetRecord(int(r[0]), int(r[1]), box=Box(r[2], r[3], r[4], r[5]), source=source)
                 for r in rows)
    return Annotation(SequenceInfo(width=width, height=height, first_frame=1), records=recs)


def random_case(seed: int, **kwargs) -> tuple[Annotation, Annotation]:
    """``(ground_truth, result)`` Annotations of :func:`case_arrays` with ``seed``."""
    rng = np.random.default_rng(seed)
    gt, pred = case_arrays(rng, **kwargs)
    w, h = kwargs.get("width", 640), kwargs.get("height", 480)
    return _annotation(gt, Source.MANUAL, w, h), _annotation(pred, Source.TRACKER, w, h)
