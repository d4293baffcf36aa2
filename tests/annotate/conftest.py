"""Small hand-made annotations for the annotation-tool tests."""

from __future__ import annotations

import pytest

from hmtt.annotations import (Annotation, Event, EventKind, Kind, SequenceInfo, Target,
                              TargetRecord)
from hmtt.geometry import Box


def rec(frame, tid, x=None, kind=Kind.SINGLE, **kw):
    """A 10x20 box record whose x is ``x`` (default ``10 * frame``)."""
    x = 10.0 * frame if x is None else x
    kw.setdefault("box", Box(x, 50.0 + tid * 30, 10, 20))
    return TargetRecord(frame, tid, kind, **kw)


@pytest.fixture
def small() -> Annotation:
    """Targets 1 and 2 in frames 0..9 (1 moves right 10 px/frame), group 0 in frames 4..5
    with members (1, 2), a grouping event at 4; a 200x150 image, 20 frames."""
    records = [rec(f, 1) for f in range(10)] + [rec(f, 2, x=100.0 - f) for f in range(10)]
    records += [rec(f, 0, kind=Kind.GROUP, members=(1, 2)) for f in (4, 5)]
    return Annotation(SequenceInfo("small", 200, 150, 25.0, 0, 20),
                      targets=(Target(1, label="person"), Target(2), Target(0, Kind.GROUP,
                                                                             members=(1, 2))),
                      records=tuple(records),
                      events=(Event(EventKind.GROUPING, 4, (1, 2), group=0),
                              Event(EventKind.ENTERING, 0, (1,))))
