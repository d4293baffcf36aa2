"""Keyframe interpolation: hand-computed values, shortest-arc angles, easing, never
overwriting keyframes, outside marks and max gap."""

from __future__ import annotations

import math

import pytest

from hmtt.annotate import edits
from hmtt.annotate.interpolate import (InterpolationConfig, SkippedGap, interpolate,
                                       interpolate_records, lerp_angle, skipped_gaps)
from hmtt.annotations import Annotation, Kind, SequenceInfo, Source, TargetRecord
from hmtt.errors import AnnotationError
from hmtt.geometry import Box, Ellipse, Polygon

SEQ = SequenceInfo("i", 320, 240, 25.0, 0, 50)


def test_lerp_angle_shortest_arc():
    a0, a1 = math.radians(170), math.radians(10)
    assert math.degrees(lerp_angle(a0, a1, 0.5)) == pytest.approx(0.0, abs=1e-9) or \
        math.degrees(lerp_angle(a0, a1, 0.5)) == pytest.approx(180.0)
    assert math.degrees(lerp_angle(a0, a1, 0.25)) == pytest.approx(175.0)
    assert math.degrees(lerp_angle(a0, a1, 0.75)) == pytest.approx(5.0)
    assert math.degrees(lerp_angle(math.radians(20), math.radians(80), 0.5)) == pytest.approx(50)


def test_boxes_ellipses_parts_linear():
    k0 = TargetRecord(0, 1, box=Box(0, 0, 10, 20), ellipse=Ellipse(5, 10, 20, 10, math.radians(80)),
                      parts=(("head", 5, 0), ("feet", 5, 20)))
    k1 = TargetRecord(10, 1, box=Box(100, 50, 20, 40), ellipse=Ellipse(110, 70, 40, 20,
                                                                        math.radians(100)),
                      parts=(("head", 105, 50),))
    r = interpolate_records(k0, k1, 3)
    assert r.box.xywh == pytest.approx((30, 15, 13, 26))
    assert (r.ellipse.cx, r.ellipse.cy, r.ellipse.major, r.ellipse.minor) == pytest.approx(
        (36.5, 28, 26, 13))
    assert math.degrees(r.ellipse.angle) == pytest.approx(86)
    assert r.parts == (("head", 35.0, 15.0),)        # feet is only in k0
    assert (r.source, r.keyframe) == (Source.INTERPOLATED, False)
    smooth = interpolate_records(k0, k1, 3, easing="smooth")   # s = 0.09*(3-0.6) = 0.216
    assert smooth.box.x == pytest.approx(21.6)
    assert interpolate_records(k0, k1, 3, easing="ease-in").box.x == pytest.approx(9.0)
    assert interpolate_records(k0, k1, 3, easing="ease-out").box.x == pytest.approx(51.0)


def test_contours_with_same_vertex_count():
    p0 = Polygon(((0, 0), (10, 0), (10, 10)))
    p1 = Polygon(((10, 0), (20, 0), (20, 20)))
    r = interpolate_records(TargetRecord(0, 1, contour=p0), TargetRecord(2, 1, contour=p1), 1)
    assert r.contour.points == ((5, 0), (15, 0), (15, 15))
    assert r.box == Box(5, 0, 10, 15)


def test_interpolate_fills_gaps_keeps_keyframes_and_respects_marks():
    recs = [TargetRecord(0, 1, box=Box(0, 0, 10, 10)), TargetRecord(4, 1, box=Box(40, 0, 10, 10)),
            TargetRecord(2, 1, box=Box(99, 99, 5, 5), keyframe=False, source=Source.TRACKER),
            TargetRecord(10, 1, box=Box(100, 0, 10, 10)),
            TargetRecord(0, 2, box=Box(0, 50, 10, 10)), TargetRecord(3, 2, box=Box(30, 50, 10, 10))]
    ann = Annotation(SEQ, records=tuple(recs))
    out = interpolate(ann)
    xs = {r.frame: r.box.x for r in out.track(1)}
    assert xs == {f: 10.0 * f for f in range(11)}       # the tracker record at 2 was replaced
    assert [r.keyframe for r in out.track(1)] == [True, False, False, False, True] + [False] * 5 + [True]
    assert {r.frame: r.box.x for r in out.track(2)} == {0: 0, 1: 10, 2: 20, 3: 30}
    only1 = interpolate(ann, target_id=1, frames=(0, 4))
    assert len(only1.track(1)) == 6 and len(only1.track(2)) == 2
    capped = interpolate(ann, config=InterpolationConfig(max_gap=3))
    assert sorted(r.frame for r in capped.track(1)) == [0, 1, 2, 3, 4, 10]
    marked = interpolate(edits.mark_outside(ann, 1, (7, 7)))
    assert sorted(r.frame for r in marked.track(1)) == [0, 1, 2, 3, 4, 10]
    with pytest.raises(ValueError, match="easing must be one of"):
        InterpolationConfig(easing="bouncy")
    with pytest.raises(AnnotationError, match="no target 9 in the annotation"):
        interpolate(ann, target_id=9)


def test_the_gaps_left_empty_are_listed_with_their_reason():
    recs = [TargetRecord(0, 1, box=Box(0, 0, 10, 10)), TargetRecord(4, 1, box=Box(40, 0, 10, 10)),
            TargetRecord(10, 1, box=Box(100, 0, 10, 10)),
            TargetRecord(0, 2, box=Box(0, 50, 10, 10)), TargetRecord(3, 2, box=Box(30, 50, 10, 10))]
    ann = edits.mark_outside(Annotation(SEQ, records=tuple(recs)), 1, (6, 7))
    assert skipped_gaps(ann) == [SkippedGap(Kind.SINGLE, 1, 5, 9, (6, 7), False)]
    cfg = InterpolationConfig(max_gap=2)
    assert skipped_gaps(ann, config=cfg) == [SkippedGap(Kind.SINGLE, 1, 1, 3, (), True),
                                             SkippedGap(Kind.SINGLE, 1, 5, 9, (6, 7), True)]
    assert skipped_gaps(ann, target_id=2, config=cfg) == []
    # exactly the gaps interpolate leaves empty
    out = interpolate(ann, config=cfg)
    assert sorted(r.frame for r in out.track(1)) == [0, 4, 10]
    assert sorted(r.frame for r in out.track(2)) == [0, 1, 2, 3]


def test_mask_only_keyframes_are_refused():
    ann = Annotation(SEQ, records=(TargetRecord(0, 1, mask_file="a.png"),
                                   TargetRecord(3, 1, mask_file="b.png")))
    with pytest.raises(AnnotationError, match="only mask files"):
        interpolate(ann)


def test_groups_interpolate_in_their_own_namespace():
    ann = Annotation(SEQ, records=(TargetRecord(0, 1, Kind.GROUP, box=Box(0, 0, 10, 10), members=(1, 2)),
                                   TargetRecord(2, 1, Kind.GROUP, box=Box(20, 0, 10, 10), members=(1, 2)),
                                   TargetRecord(1, 1, box=Box(0, 0, 1, 1))))
    out = interpolate(ann, target_id=1, kind=Kind.GROUP)
    r = out.records_at(1, Kind.GROUP)[0]
    assert r.box.x == 10 and r.members == (1, 2)
    assert out.records_at(1, Kind.SINGLE)[0].box == Box(0, 0, 1, 1)


def test_caviar_appearance_of_the_first_keyframe_is_not_copied():
    k0 = TargetRecord(0, 1, box=Box(0, 0, 10, 10), attributes=(("caviar.appearance", "appear"),
                                                               ("caviar.role", "walker")))
    k1 = TargetRecord(2, 1, box=Box(2, 0, 10, 10), attributes=(("caviar.appearance", "visible"),))
    r = interpolate_records(k0, k1, 1)
    assert dict(r.attributes) == {"caviar.appearance": "visible", "caviar.role": "walker"}


def test_interpolating_again_keeps_a_part_set_on_an_interpolated_frame():
    recs = (TargetRecord(0, 1, box=Box(0, 0, 10, 20)), TargetRecord(4, 1, box=Box(40, 0, 10, 20)))
    ann = interpolate(Annotation(SEQ, records=recs))
    assert not ann.track(1)[2].keyframe
    # the annotator marks the head at frame 2 (interpolated), then moves keyframe 4 and
    # interpolates again: frame 2 became a keyframe, so its head and its box stay
    ann = edits.set_part(ann, 1, 2, "head", 25, 1)
    ann = edits.set_region(ann, 1, 4, box=Box(80, 0, 10, 20))
    again = interpolate(ann)
    r2 = again.track(1)[2]
    assert r2.head == (25.0, 1.0) and r2.box.x == 20.0 and r2.keyframe
    assert again.track(1)[3].box.x == pytest.approx(50.0)      # 2 -> 4: 20, 50, 80
    # a point interpolation does not give (only on this frame) is kept on a record that
    # stays interpolated, e.g. one written before set-part made keyframes
    old = again.with_records(r.replace(keyframe=False, parts=(("feet", 55, 20),))
                             if r.frame == 3 else r for r in again.records)
    assert interpolate(old).track(1)[3].feet == (55.0, 20.0)


def test_generated_records_drop_a_mask_place_and_follow_a_caviar_orientation():
    from hmtt.annotations import attrs

    k0 = TargetRecord(0, 1, box=Box(40, 50, 10, 20), mask_file="m.png",
                      attributes=attrs({"mask.origin": "40,50", "caviar.orientation": "90"}))
    k1 = TargetRecord(4, 1, ellipse=Ellipse(65, 60, 20, 10, 0.0), box=Box(55, 55, 20, 10))
    r = interpolate_records(k0, k1, 2)
    assert r.mask_file is None and r.attribute("mask.origin") is None
    # k0's box stands for an upright ellipse (90 degrees), k1's lies flat (0): half way the
    # shortest arc is at 45 (or 135) degrees, and the CVML orientation says so
    assert r.attribute("caviar.orientation") in ("45", "135")
    assert r.attribute("caviar.orientation") == str(round(math.degrees(r.ellipse.angle)) % 180)
    # keyframes without ellipses (a CAVIAR file's boxes) leave the orientation as it was
    boxes = interpolate_records(k0, k1.replace(ellipse=None), 2)
    assert boxes.ellipse is None and boxes.attribute("caviar.orientation") == "90"
