"""The annotation model: ordering, namespaces, validation, queries."""

import pytest

from hmtt.annotations import (Annotation, Event, EventKind, Kind, Target, TargetRecord, attrs)
from hmtt.errors import AnnotationError
from hmtt.geometry import Box, Ellipse


def rec(frame, tid, kind=Kind.SINGLE, **kw):
    kw.setdefault("box", Box(frame, tid, 2, 3))
    return TargetRecord(frame, tid, kind, **kw)


def test_sorting_namespaces_and_stats():
    ann = Annotation(records=[rec(3, 1), rec(1, 2), rec(1, 0, Kind.GROUP, members=(1, 2)),
                              rec(1, 0)],
                     events=[Event("grouping", 1, (1, 2)), Event(EventKind.ENTERING, 0, (1,))])
    assert [(r.frame, r.kind, r.target_id) for r in ann.records] == [
        (1, Kind.SINGLE, 0), (1, Kind.SINGLE, 2), (1, Kind.GROUP, 0), (3, Kind.SINGLE, 1)]
    # object 0 and group 0 are distinct targets
    assert ann.target_ids(Kind.SINGLE) == [0, 1, 2]
    assert ann.target_ids(Kind.GROUP) == [0]
    assert ann.stats() == {"frames": 2, "first_frame": 1, "last_frame": 3, "targets": 3,
                           "groups": 1, "objects": 3, "group_records": 1, "events": 2}
    assert ann.events[0].kind is EventKind.ENTERING
    assert ann.records_at(1, Kind.GROUP)[0].members == (1, 2)
    assert ann.records_at(2) == ()
    assert [r.frame for r in ann.track(1)] == [3]


def test_duplicate_record_rejected():
    with pytest.raises(AnnotationError, match="two records"):
        Annotation(records=[rec(1, 1), rec(1, 1)])
    with pytest.raises(AnnotationError, match="declared twice"):
        Annotation(targets=[Target(1), Target(1)])


def test_record_needs_region_and_derives_geometry():
    with pytest.raises(AnnotationError, match="needs a region"):
        TargetRecord(0, 1)
    r = TargetRecord(0, 1, ellipse=Ellipse(10, 10, 20, 10, 0), parts=(("head", 1, 2), ("feet", 3, 4)))
    assert r.region_box() == Box(0.0, 5.0, 20.0, 10.0)
    assert r.head == (1.0, 2.0) and r.feet == (3.0, 4.0) and r.part("hand") is None
    assert rec(0, 1).region_ellipse().centre == (1.0, 2.5)


def test_event_validation_and_attrs():
    with pytest.raises(ValueError):
        Event("not-a-kind", 1)
    with pytest.raises(AnnotationError, match="before the start"):
        Event("occluded", 5, end_frame=3)
    assert attrs({"b": 2, "a": "x"}) == (("a", "x"), ("b", "2"))


def test_frame_runs():
    from hmtt.annotations import frame_runs

    assert frame_runs([]) == []
    assert frame_runs([3, 4, 5, 8, 10, 11]) == [(3, 5), (8, 8), (10, 11)]
