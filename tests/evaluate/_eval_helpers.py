"""A minimal MOTChallenge txt reader for the evaluation tests only (the product reader is
``hmtt.datasets.formats.load_annotation``; this keeps the tests independent of it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hmtt.annotations import Annotation, SequenceInfo, TargetRecord
from hmtt.geometry import Box


def read_mot(path: Path) -> Annotation:
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    recs = [TargetRecord(int(r[0]), int(r[1]), box=Box(r[2], r[3], r[4], r[5])) for r in rows]
    return Annotation(SequenceInfo(name=Path(path).stem), records=tuple(recs))


def from_arrays(frames, ids, boxes) -> Annotation:
    recs = [TargetRecord(int(f), int(i), box=Box(*b)) for f, i, b in zip(frames, ids, boxes)]
    return Annotation(SequenceInfo(), records=tuple(recs))
