"""Hand-worked cases for the geometric event definitions of hmtt.datasets.synth.events.

People are 11×20-pixel rectangles (masks) on one row with circular full ellipses of
radius 10 (so the safety areas are circles of radius 16: two people collide when their
centres are closer than 32 px) and touch (gap 1) when their centres are at most 11 px
apart. Every distance below is far from both thresholds.
"""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.annotations import EventKind
from hmtt.datasets.synth.events import (EventConfig, PersonGeom, collide, derive_events,
                                        touch)
from hmtt.geometry import Ellipse, Mask


def rect_person(cx: int, *, visible_area: int | None = None, inside: bool = True,
                occluders: tuple[int, ...] = ()) -> PersonGeom:
    bits = np.ones((20, 11), bool)
    full = Mask(cx - 5, 40, bits)
    if visible_area is None:
        visible = full
    else:
        vb = np.zeros(bits.size, bool)
        vb[:visible_area] = True
        visible = Mask(cx - 5, 40, vb.reshape(bits.shape))
    return PersonGeom(full, visible, Ellipse(cx, 50, 20, 20, 0.0), inside, occluders)


def kinds(events, kind):
    return [(e.frame, e.end_frame, e.targets, e.partners, e.group) for e in events
            if e.kind == kind]


def test_collide_and_touch_thresholds():
    a = Ellipse(100, 50, 20, 20, 0.0)
    assert collide(a, Ellipse(130, 50, 20, 20, 0.0), 1.6)       # 30 < 32
    assert not collide(a, Ellipse(133, 50, 20, 20, 0.0), 1.6)   # 33 > 32
    assert not collide(a, Ellipse(130, 50, 20, 20, 0.0), 1.4)   # 30 > 28
    assert touch(rect_person(100).full, rect_person(111).full, 1)      # gap of 0 columns
    assert not touch(rect_person(100).full, rect_person(112).full, 1)  # gap of 1 column
    assert touch(rect_person(100).full, rect_person(112).full, 2)
    assert not touch(rect_person(100).full, rect_person(111).full, 0)
    assert touch(rect_person(100).full, rect_person(110).full, 0)       # overlap


def test_two_people_meet_group_split_and_dissolve():
    d = [60, 50, 40, 30, 20, 10, 10, 10, 10, 10, 10, 20, 30, 40, 50]
    frames = [{1: rect_person(100), 2: rect_person(100 + di)} for di in d]
    res = derive_events(frames, EventConfig(group_frames=5))
    ev = res.events
    # collide: d < 32 at frames 3..12; touch: d <= 11 at frames 5..10; K = 5 -> group at 9
    assert kinds(ev, EventKind.GROUPING) == [(3, 8, (1, 2), (), None)]
    assert kinds(ev, EventKind.GROUP) == [(9, 12, (1, 2), (), 1)]
    assert kinds(ev, EventKind.GROUPED) == [(9, 10, (1,), (2,), 1), (9, 10, (2,), (1,), 1)]
    assert kinds(ev, EventKind.SPLITTING) == [(11, 12, (1,), (2,), 1), (11, 12, (2,), (1,), 1)]
    assert kinds(ev, EventKind.DISSOLVING) == [(13, None, (1, 2), (), 1)]
    assert [sorted(g) for g in res.groups] == [[]] * 9 + [[1]] * 4 + [[]] * 2
    assert res.groups[11][1].splitting == (1, 2)
    assert res.groups[10][1].splitting == ()
    # a longer K never forms the group: only grouping over the whole collision
    ev7 = derive_events(frames, EventConfig(group_frames=7)).events
    assert kinds(ev7, EventKind.GROUPING) == [(3, 12, (1, 2), (), None)]
    assert kinds(ev7, EventKind.GROUP) == []


def test_third_person_joins_then_splits_off_while_group_continues():
    x3 = [80, 70, 60, 50, 40, 30, 20, 20, 20, 20, 20, 20, 30, 40, 50, 60]
    frames = [{1: rect_person(100), 2: rect_person(110), 3: rect_person(100 + x)} for x in x3]
    ev = derive_events(frames, EventConfig(group_frames=5)).events
    # 1 and 2 touch from frame 0 (they "enter together"): group at frame K - 1 = 4.
    # 3 collides with 2 at frames 4..13 and with 1 at 5..12, touches 2 at 6..11:
    # joins at 10, splitting at 12..13 (still colliding with 2), leaves at 14.
    assert kinds(ev, EventKind.GROUP) == [(4, 15, (1, 2, 3), (), 1)]
    assert kinds(ev, EventKind.GROUPING) == [(0, 3, (1, 2), (), None),
                                            (4, 9, (2, 3), (), None),
                                            (5, 9, (1, 3), (), None)]
    assert kinds(ev, EventKind.GROUPED) == [(4, 15, (1,), (2,), 1), (4, 15, (2,), (1,), 1),
                                           (10, 11, (3,), (1, 2), 1)]
    assert kinds(ev, EventKind.SPLITTING) == [(12, 13, (3,), (1, 2), 1)]
    assert kinds(ev, EventKind.DISSOLVING) == []  # the group lasts to the last frame


def test_groups_do_not_merge_and_splitting_members_do_not_recruit():
    # 1+2 and 3+4 form two groups, then the groups touch each other: no merge.
    frames = []
    for t in range(12):
        gap = 60 if t < 6 else 21  # 2 and 3 touch from frame 6 (centres 11 apart)
        frames.append({1: rect_person(100), 2: rect_person(110),
                       3: rect_person(110 + gap - 10), 4: rect_person(120 + gap - 10)})
    res = derive_events(frames, EventConfig(group_frames=5))
    assert kinds(res.events, EventKind.GROUP) == [(4, 11, (1, 2), (), 1),
                                                 (4, 11, (3, 4), (), 2)]
    assert res.groups[11] == {1: res.groups[11][1], 2: res.groups[11][2]}
    assert res.groups[11][1].members == (1, 2) and res.groups[11][2].members == (3, 4)


def test_entering_and_exiting_stretches():
    inside1 = {2: False, 3: False, 4: True, 5: True, 6: True, 7: False, 8: True, 9: False}
    frames = []
    for t in range(12):
        f = {}
        if t in inside1:
            f[1] = rect_person(100, inside=inside1[t])
        if t <= 3:
            f[2] = rect_person(300)
        if t <= 2:
            f[3] = rect_person(500, inside=False)
        frames.append(f)
    ev = derive_events(frames).events
    assert kinds(ev, EventKind.ENTERING) == [(0, 2, (3,), (), None), (2, 3, (1,), (), None)]
    assert kinds(ev, EventKind.EXITING) == [(7, 7, (1,), (), None), (9, 9, (1,), (), None)]


def test_occlusion_stretch_and_end():
    area = 20 * 11
    visible = [area, area - 22, area - 66, 0, area - 110, area - 33, area]
    # hidden fractions 0, .1, .3, 1, .5, .15, 0; occlusion_min .2 -> frames 2..4
    frames = [{1: rect_person(100, visible_area=v, occluders=(7,) if v < area else ())}
              for v in visible]
    # without hysteresis (release = min): occluded where hidden >= .2, frames 2..4
    cfg = EventConfig(occlusion_min=0.2, occlusion_release=0.2)
    res = derive_events(frames, cfg)
    occ = [e for e in res.events if e.kind == EventKind.OCCLUDED]
    assert [(e.frame, e.end_frame, e.targets, e.partners) for e in occ] == [(2, 4, (1,), (7,))]
    assert dict(occ[0].attributes)["max_hidden"] == "1.0000"
    assert kinds(res.events, EventKind.OCCLUSION_END) == [(5, None, (1,), (7,), None)]
    assert [sorted(o) for o in res.occluded] == [[], [], [1], [1], [1], [], []]
    # with hysteresis (release .1): frame 5 (hidden .15) stays occluded; frame 1 (.1) does
    # not start an occlusion
    res = derive_events(frames, EventConfig(occlusion_min=0.2, occlusion_release=0.1))
    assert kinds(res.events, EventKind.OCCLUDED) == [(2, 5, (1,), (7,), None)]
    assert kinds(res.events, EventKind.OCCLUSION_END) == [(6, None, (1,), (7,), None)]
    # occluded up to the last frame: no end event
    ev2 = derive_events(frames[:5], cfg).events
    assert kinds(ev2, EventKind.OCCLUSION_END) == []


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="Got 0"):
        EventConfig(group_frames=0)
    with pytest.raises(ValueError, match="safety_scale"):
        EventConfig(safety_scale=0.5)
    with pytest.raises(ValueError, match="occlusion_min"):
        EventConfig(occlusion_min=0.0)
    with pytest.raises(ValueError, match="occlusion_release"):
        EventConfig(occlusion_min=0.2, occlusion_release=0.3)
