"""Top-down pathways of the HighLevelTracker on constructed blobs (§5.5.9): fragment merging
before the LLT bank, Algorithm 6, and the side-by-side test of split detection."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.detection.blobs import blob_from_mask
from hmtt.geometry import Box, Ellipse, Mask
from hmtt.highlevel.appearance import ModelPool
from hmtt.highlevel.config import HighLevelConfig
from hmtt.highlevel.scene import SceneStatus
from hmtt.highlevel.tracker import HighLevelTracker, _HLT

W, H = 120, 100


def _rect_blob(x, y, w, h, label=1):
    bits = np.zeros((H, W), bool)
    bits[y:y + h, x:x + w] = True
    return blob_from_mask(Mask(0, 0, bits), label=label)


def _rect_mask(x, y, w, h):
    return Mask(x, y, np.ones((h, w), bool))


def _tracker_with(*ellipses, cfg=HighLevelConfig()):
    t = HighLevelTracker(cfg)
    for i, e in enumerate(ellipses, start=1):
        t._hlts[i] = _HLT(i, False, e, e.bounding_box(), 0, pool=ModelPool(cfg.appearance))
    return t


def test_a_head_fragment_inside_a_target_is_merged_with_its_body():
    # person: upright ellipse 60 tall, 20 wide at (40, 50) -> area 942 px²
    person = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(person)
    body = _rect_blob(31, 36, 18, 42, label=1)  # 756 px, centre (39.5, 56.5)
    head = _rect_blob(35, 22, 10, 10, label=2)  # 100 px < 25 % of 942, centre (39.5, 26.5)
    other = _rect_blob(90, 40, 12, 30, label=3)  # far away: untouched
    out = t.merge_observations([body, head, other], W, H)
    assert len(out) == 2
    merged = out[0]
    assert merged.area == 756 + 100 and merged.label == 1
    assert merged.box.y == 22 and merged.box.h == 56  # rows 22..77
    assert out[1] is other


def test_a_large_part_is_not_merged_and_nothing_without_targets():
    person = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(person)
    left = _rect_blob(31, 30, 8, 45, label=1)  # 360 px
    right = _rect_blob(41, 30, 8, 45, label=2)  # 360 px >= 25 % of the target: kept apart
    assert len(t.merge_observations([left, right], W, H)) == 2
    assert len(HighLevelTracker().merge_observations([left, right], W, H)) == 2
    off = _tracker_with(person, cfg=HighLevelConfig(merge_fragments=False))
    head = _rect_blob(35, 22, 10, 10, label=2)
    body = _rect_blob(31, 36, 18, 42, label=1)
    assert len(off.merge_observations([body, head], W, H)) == 2


def test_a_small_blob_beside_the_body_is_not_merged():
    # a wide target (two people who entered together, one leaving at the side): the small
    # blob beside the main one is another person, not a head or legs cut off (Fig. 5.45)
    wide = Ellipse(50.0, 50.0, 60, 40, 0.0)  # 60 wide, 40 tall
    t = _tracker_with(wide)
    body = _rect_blob(28, 30, 22, 40, label=1)  # 880 px, columns 28..49
    beside = _rect_blob(62, 40, 10, 20, label=2)  # 200 px < 25 % of 1885, columns 62..71
    below = _rect_blob(32, 71, 14, 6, label=3)  # 84 px, under the body: merged
    out = t.merge_observations([body, beside, below], W, H)
    assert len(out) == 2
    assert out[0].area == 880 + 84 and out[1] is beside


def test_fragments_go_to_the_nearest_target():
    a = Ellipse(30.0, 50.0, 60, 20, np.pi / 2)
    b = Ellipse(52.0, 50.0, 60, 20, np.pi / 2)  # scaled ellipses overlap around x = 41
    t = _tracker_with(a, b)
    body_a = _rect_blob(22, 30, 16, 45, label=1)
    body_b = _rect_blob(45, 30, 14, 45, label=2)
    frag = _rect_blob(47, 78, 6, 6, label=3)  # centre (49.5, 80.5): nearer b in radius
    out = t.merge_observations([body_a, body_b, frag], W, H)
    assert len(out) == 2
    assert out[0] is body_a and out[1].area == body_b.area + frag.area


def test_algorithm_6_refuses_a_two_person_blob_to_single_llts():
    a = Ellipse(30.0, 50.0, 60, 20, np.pi / 2)
    b = Ellipse(52.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(a, b)
    t._hlts[1].llts = {7}
    t._hlts[2].llts = {8}
    both = _rect_blob(20, 20, 42, 60)
    one = _rect_blob(90, 20, 20, 60)
    refuse = t.validation([both, one], W, H)
    assert refuse == {0: [7, 8]}  # the blob under both: refused to their LLTs only


def test_side_by_side_versus_stacked_silhouettes():
    body = _rect_blob(30, 40, 20, 40).mask
    head = _rect_blob(34, 25, 10, 12).mask  # above, inside the horizontal extent
    beside = _rect_blob(55, 40, 20, 40).mask  # next to it
    overlapping = _rect_blob(42, 40, 20, 40).mask  # overlap 8 px < half of 20
    assert not HighLevelTracker._side_by_side(head, body)
    assert HighLevelTracker._side_by_side(beside, body)
    assert HighLevelTracker._side_by_side(overlapping, body)
    assert not HighLevelTracker._side_by_side(_rect_blob(35, 40, 20, 40).mask, body)


def test_grouping_is_one_event_per_pair_stretch_and_groups_report_their_lifetime():
    from hmtt.annotations import EventKind

    a = Ellipse(30.0, 50.0, 60, 20, np.pi / 2)
    b = Ellipse(45.0, 50.0, 60, 20, np.pi / 2)  # safety areas (x1.6: 32 wide) overlap
    c = Ellipse(100.0, 50.0, 60, 20, np.pi / 2)  # far
    t = _tracker_with(a, b, c)
    t._roi = np.ones((H, W), bool)
    img = np.zeros((H, W, 3), np.uint8)
    kinds = []
    for frame in (10, 11, 12):
        t._frame = frame
        ev = []
        t._event_management(img, ev)
        kinds.append([(e.kind, e.frame, e.targets) for e in ev if e.kind == EventKind.GROUPING])
    assert kinds == [[(EventKind.GROUPING, 10, (1, 2))], [], []]
    # a group tracker created at frame 11 whose members grew to three reports its lifetime
    g = _HLT(9, True, a, a.bounding_box(), 11)
    g.members = {1, 2}
    g.members_ever = {1, 2, 3}
    t._hlts[9] = g
    (e,) = t.finish()
    assert (e.kind, e.frame, e.end_frame, e.targets, e.group) == (EventKind.GROUP, 11, 12,
                                                                   (1, 2, 3), 9)


def test_a_young_llt_on_a_part_of_the_target_is_a_partial_observation():
    # an HLT that has followed a 1000-px person meets a new LLT on a 15x17 part of it (a
    # torso or the legs): MBT would shrink the HLT onto the part, so ABT locates the person
    from types import SimpleNamespace

    person = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(person)
    h = t._hlts[1]
    h.areas = [1000.0, 980.0, 1010.0]
    part = _rect_blob(33, 40, 15, 17)  # 255 px < 50 % of the median 1000
    young = SimpleNamespace(track_id=2, blob=part, age=2)
    old = SimpleNamespace(track_id=2, blob=part, age=40)
    assert t._partial(h, young, W, H)
    assert not t._partial(h, old, W, H)  # its own established LLT: the blob itself changed
    h.abt_frames = 3  # after ABT any LLT re-acquiring it is checked
    assert t._partial(h, old, W, H)
    whole = SimpleNamespace(track_id=3, blob=_rect_blob(31, 20, 20, 50), age=2)  # 1000 px
    assert not t._partial(h, whole, W, H)
    at_border = SimpleNamespace(track_id=4, blob=_rect_blob(0, 40, 15, 17), age=2)  # a target leaving
    assert not t._partial(h, at_border, W, H)
    h.areas = [1000.0, 1000.0]  # too little history to judge
    assert not t._partial(h, young, W, H)


def test_an_own_llt_shorter_than_the_person_is_a_partial_observation():
    # camouflage (§5.5.6, Fig. 5.50(b)): the HLT's own established LLT keeps a blob of
    # nearly the person's area but only 45 of its usual 60 px height (the legs lost to the
    # floor, the blob widened by the shadow): MBT would shrink the HLT, so ABT locates it
    from types import SimpleNamespace

    person = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    cfg = HighLevelConfig(partial_major=0.85)
    t = _tracker_with(person, cfg=cfg)
    h = t._hlts[1]
    h.areas = [1000.0, 980.0, 1010.0]
    h.area_ellipses = [person, Ellipse(40.0, 51.0, 62, 20, np.pi / 2),
                       Ellipse(40.0, 49.0, 58, 21, np.pi / 2)]  # median major 60
    blob = _rect_blob(30, 30, 20, 45)  # 900 px: not under half the usual area
    short = SimpleNamespace(track_id=2, blob=blob, age=40, ellipse=Ellipse(40.0, 52.0, 45, 22, np.pi / 2))
    tall = SimpleNamespace(track_id=2, blob=blob, age=40, ellipse=Ellipse(40.0, 52.0, 55, 22, np.pi / 2))
    assert h.abt_frames == 0 and t._partial(h, short, W, H)  # 45 < 0.85 x 60 = 51
    assert not t._partial(h, tall, W, H)  # 55 >= 51: the target's blob itself changed
    at_border = SimpleNamespace(track_id=3, blob=_rect_blob(0, 30, 20, 45), age=40, ellipse=short.ellipse)
    assert not t._partial(h, at_border, W, H)  # a target leaving shrinks for real
    off = _tracker_with(person, cfg=HighLevelConfig(partial_major=0.0))
    off._hlts[1].areas, off._hlts[1].area_ellipses = h.areas, h.area_ellipses
    assert not off._partial(off._hlts[1], short, W, H)  # off: its own LLT is trusted
    with pytest.raises(ValueError, match="partial_major"):
        HighLevelConfig(partial_major=1.0)


def test_a_target_joining_a_group_starts_a_grouping_stretch_with_each_member():
    # 1 and 2 are grouped in observed group 9, which has just taken 3 in (its new LLT
    # covers the three, §5.5.2 (b)); 3 collides with both over the group's area: all three
    # are grouped at once, nobody is ever *grouping*, and each new pair (1, 3), (2, 3)
    # starts its interaction stretch there; (1, 2) already interacts: no event
    from hmtt.annotations import EventKind
    from hmtt.highlevel.interactions import InteractionState

    a = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    b = Ellipse(55.0, 50.0, 60, 20, np.pi / 2)
    c = Ellipse(70.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(a, b, c, cfg=HighLevelConfig(split_confirm_frames=1))  # every change
    t._roi = np.ones((H, W), bool)
    g = _HLT(9, True, a, Box(20, 10, 80, 80), 0)
    g.members, g.observed = {1, 2, 3}, True
    t._hlts[9] = g
    t._interactions = {1: InteractionState(group=9, grouped_with=frozenset({2})),
                       2: InteractionState(group=9, grouped_with=frozenset({1}))}
    t._grouping_pairs = {(1, 2)}
    t._frame = 30
    ev = []
    t._event_management(np.zeros((H, W, 3), np.uint8), ev)
    assert sorted(e.targets for e in ev if e.kind == EventKind.GROUPING) == [(1, 3), (2, 3)]
    assert [(e.targets, e.partners) for e in ev if e.kind == EventKind.GROUPED] == [((3,), (1, 2))]
    ev = []
    t._frame = 31
    t._event_management(np.zeros((H, W, 3), np.uint8), ev)
    assert [e for e in ev if e.kind == EventKind.GROUPING] == []  # one event per stretch
    # the group loses its observation (the members are splitting), then has it again
    # (grouped again): the same stretch of interaction, no new grouping event
    kinds = []
    for frame, observed in ((32, False), (33, True)):
        g.observed = observed
        t._frame = frame
        ev = []
        t._event_management(np.zeros((H, W, 3), np.uint8), ev)
        kinds.append(sorted({e.kind for e in ev}, key=str))
    assert kinds == [[EventKind.SPLITTING], [EventKind.GROUPED]]


def _scene_tracker(*ellipses):
    """A tracker at frame 20 with single HLTs on ``ellipses``, all tracked, none observed
    this frame, inside a whole-image ROI."""
    t = _tracker_with(*ellipses)
    t._frame, t._next_id = 20, len(ellipses) + 1
    t._roi = t._roi_border = np.ones((H, W), bool)
    for h in t._hlts.values():
        h.tracked, h.observed, h.scene = True, False, SceneStatus.INSIDE
    return t


def _confirmed_llt_on(blob):
    from hmtt.lowlevel.tracker import LowLevelTracker

    bank = LowLevelTracker()
    for k in range(20):
        res = bank.update([blob], frame=k)
    (llt,) = res.tracks
    assert llt.confirmed
    return llt


def test_a_fuller_view_of_a_fragment_tracked_target_continues_its_hlt():
    # an HLT that followed an 8x16 fragment of a person (camouflage) and has no observation
    # now; a confirmed LLT appears on the whole 16x44 person, its centre 12 px below the
    # fragment's: outside the small ellipse (r² = (12/8)² > 1) and the LLT's position gate,
    # so neither recovery (no appearance model yet) nor the host test takes it; the
    # fragment's ellipse is covered by the blob, the only target under it: same HLT
    image = np.zeros((H, W, 3), np.uint8)
    blob = _rect_blob(52, 30, 16, 44)  # centre (59.5, 51.5)
    llt = _confirmed_llt_on(blob)
    frag = Ellipse(59.5, 39.5, 16, 8, np.pi / 2)
    t = _tracker_with(frag)
    t._frame, t._next_id = 20, 2
    t._roi = t._roi_border = np.ones((H, W), bool)
    h = t._hlts[1]
    h.tracked, h.observed, h.scene = True, False, SceneStatus.INSIDE
    assert t._host(llt) is None and t._recover(llt, image, blob.mask) is None
    events = []
    t._new_confirmed_llt(llt, image, None, events)
    assert sorted(t._hlts) == [1] and t._llt_owner[llt.track_id] == 1
    assert llt.track_id in h.llts
    # not when that target is observed this frame, or when another group holds its centre
    h.observed = True
    assert t._covered_target([1]) is None
    h.observed = False
    assert t._covered_target([1]) == 1
    # a second target colliding with it (safety areas overlap): a collision zone, not parts
    t._hlts[2] = _HLT(2, False, Ellipse(59.5, 47.5, 16, 8, np.pi / 2), Box(56, 40, 8, 16), 0)
    assert t._colliding([1, 2]) == [1, 2] and t._covered_target([1, 2]) is None
    del t._hlts[2]
    g = _HLT(7, True, Ellipse(60.0, 45.0, 40, 30, 0.0), Box(40, 25, 40, 40), 0)
    t._hlts[7] = g
    assert t._covered_target([1]) is None
    g.members = {1}
    assert t._covered_target([1]) == 1


def test_the_shape_gate_widens_with_the_spread_of_the_hlts_own_axes():
    # an HLT last seen as a 27x9 fragment against the whole person's LLT (about 51x18 px):
    # outside the gate of the LLT's covariance; the same HLT whose observed axes ranged
    # over 22-47 x 9-18 px (it followed fragments of varying size) passes
    llt = _confirmed_llt_on(_rect_blob(52, 30, 16, 44))
    t = _tracker_with(Ellipse(59.5, 40.0, 27, 9, np.pi / 2))
    h = t._hlts[1]
    assert not t._shape_gate(h, llt)
    h.area_ellipses = [Ellipse(59.5, 40.0, 27, 9, np.pi / 2)] * 5
    assert not t._shape_gate(h, llt)  # steady: no spread
    h.area_ellipses = [Ellipse(59.5, 40.0, a, b, np.pi / 2)
                       for a, b in ((22, 9), (47, 18), (33, 11), (24, 14), (27, 9))]
    assert t._shape_gate(h, llt)
    # a tracker of the whole person's size passes either way
    assert t._shape_gate(_HLT(2, False, llt.ellipse, llt.box, 0), llt)


def _grouped_pair(cfg=HighLevelConfig()):
    """A tracker with targets 1 and 2 grouped in observed group tracker 9."""
    from hmtt.highlevel.interactions import InteractionState

    a = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    b = Ellipse(55.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(a, b, cfg=cfg)
    t._roi = np.ones((H, W), bool)
    g = _HLT(9, True, a, Box(20, 10, 80, 80), 0)
    g.members, g.observed = {1, 2}, True
    t._hlts[9] = g
    t._interactions = {1: InteractionState(group=9, grouped_with=frozenset({2})),
                       2: InteractionState(group=9, grouped_with=frozenset({1}))}
    t._grouping_pairs = {(1, 2)}
    return t, g


def test_a_flickering_group_observation_reports_no_split_and_a_lasting_one_is_dated_back():
    # 1 and 2 grouped in group 9; its observation drops for one frame (31) and comes back:
    # with split_confirm_frames = 3 neither splitting nor grouped-again is reported; then
    # it drops for good at 40: one splitting event per member, dated 40, reported at 42
    from hmtt.annotations import EventKind

    t, g = _grouped_pair()
    img = np.zeros((H, W, 3), np.uint8)
    reported = {}
    for frame in range(30, 44):
        g.observed = frame != 31 and frame < 40
        t._frame = frame
        ev = []
        t._event_management(img, ev)
        reported[frame] = [(e.kind, e.frame, e.targets) for e in ev
                           if e.kind in (EventKind.SPLITTING, EventKind.GROUPED)]
    assert all(reported[f] == [] for f in range(30, 42)), reported
    assert sorted(reported[42]) == [(EventKind.SPLITTING, 40, (1,)), (EventKind.SPLITTING, 40, (2,))]
    assert reported[43] == []
    # every change of state reported with split_confirm_frames = 1
    t1, g1 = _grouped_pair(HighLevelConfig(split_confirm_frames=1))
    g1.observed = False
    t1._frame = 31
    ev = []
    t1._event_management(img, ev)
    assert sorted(e.targets for e in ev if e.kind == EventKind.SPLITTING) == [(1,), (2,)]


def test_an_hlt_that_followed_only_a_handed_back_ghost_is_removed():
    # HLT 1 was instantiated from LLT 7 and follows it only; HLT 2 follows LLTs 8 and 9;
    # group 3 LLT 10; HLT 4 follows LLT 11 but was instantiated from LLT 5 (it followed a
    # person before). LLTs 7, 8, 10 and 11 are ghosts handed back (GhostMonitor)
    from hmtt.annotations import EventKind

    e = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(e, e, e, e)
    t._hlts[3].is_group = True
    for hid, lids, origin in ((1, {7}, 7), (2, {8, 9}, 8), (3, {10}, 10), (4, {11}, 5)):
        t._hlts[hid].llts = set(lids)
        t._hlts[hid].origin_llt = origin
        for lid in lids:
            t._llt_owner[lid] = hid
    t._frame = 12
    events = t.hand_back([7, 8, 10, 11, 99])  # 99: an LLT no HLT follows
    assert [(ev.kind, ev.frame, ev.targets) for ev in events] == [(EventKind.REMOVED, 12, (1,))]
    assert set(t._hlts) == {2, 3, 4}
    # the others only lose them
    assert t._hlts[2].llts == {9} and t._hlts[3].llts == set() and t._hlts[4].llts == set()
    assert t._llt_owner == {9: 2}


def test_a_group_on_a_ghost_loses_the_ghosts_follower_and_spares_its_person():
    # pf-crossing seed 4 (docs/tracking.md): group 3's LLT 10 is the merged blob of a ghost
    # (left, x 20-39) and of a person standing beside it (right, x 40-59). Member 1 was last
    # seen on the ghost (its silhouette wholly in the blob, still ghost-like: it followed
    # the ghost); member 2 was last seen on the person (ghost_like says no). Member 1 goes
    # with the ghost; member 2's ellipse within the blob is spared from the absorption.
    from hmtt.annotations import EventKind

    ghost_side = Ellipse(30.0, 50.0, 40, 16, np.pi / 2)
    person_side = Ellipse(50.0, 50.0, 40, 16, np.pi / 2)
    t = _tracker_with(ghost_side, person_side, Ellipse(40.0, 50.0, 44, 40, np.pi / 2))
    g = t._hlts[3]
    g.is_group, g.members, g.llts = True, {1, 2}, {10}
    t._llt_owner[10] = 3
    blob = _rect_mask(20, 30, 40, 40)
    t._hlts[1].last_mask = _rect_mask(22, 32, 14, 36)
    t._hlts[2].last_mask = _rect_mask(44, 32, 14, 36)
    asked = []

    def ghost_like(m):
        asked.append(m)
        return m.x0 < 40
    followers, spare = t.ghost_members(10, blob, ghost_like, W, H)
    assert followers == (1,)
    assert spare == person_side.to_mask(W, H).intersection(blob)
    assert asked == [t._hlts[1].last_mask, t._hlts[2].last_mask]
    t._frame = 87
    events = t.hand_back([10], followers)
    assert [(e.kind, e.frame, e.targets) for e in events] == [(EventKind.REMOVED, 87, (1,))]
    assert set(t._hlts) == {2, 3} and t._hlts[3].llts == set() and 10 not in t._llt_owner
    # a member last seen mostly off the blob is no follower, whatever ghost_like says; one
    # with an LLT of its own neither; a single HLT's LLT has no members to sort
    t = _tracker_with(ghost_side, person_side, Ellipse(40.0, 50.0, 44, 40, np.pi / 2))
    g = t._hlts[3]
    g.is_group, g.members, g.llts = True, {1, 2}, {10}
    t._llt_owner[10] = 3
    t._hlts[1].last_mask = _rect_mask(2, 32, 30, 36)  # 12 of 30 columns in the blob
    t._hlts[2].last_mask = _rect_mask(22, 32, 14, 36)
    t._hlts[2].llts = {4}
    followers, spare = t.ghost_members(10, blob, lambda m: True, W, H)
    assert followers == ()
    assert spare == ghost_side.to_mask(W, H).union(person_side.to_mask(W, H)).intersection(blob)
    t._llt_owner[11] = 1
    assert t.ghost_members(11, blob, lambda m: True, W, H) == ((), Mask.empty())
    assert t.ghost_members(99, blob, lambda m: True, W, H) == ((), Mask.empty())


def test_the_shape_gate_also_holds_the_typical_shape_of_a_target_lost_in_occlusion():
    # 29 observations of a 40×15 upright ellipse, then one of 20×8 (being occluded): the HLT
    # keeps the shrunken ellipse. Gate covariance: the LLT's (0 here) + diag(16, 16, 0.04) +
    # the observed axes' variances (major: mean 39.33, var 12.89; minor: mean 14.77,
    # var 1.58) = diag(28.89, 17.58, 0.04); χ²₃(0.99) = 11.34
    from types import SimpleNamespace

    up = np.pi / 2
    t = HighLevelTracker()
    h = _HLT(1, False, Ellipse(50, 50, 20, 8, up), Box(0, 0, 1, 1), 0)
    h.area_ellipses = [Ellipse(50, 50, 40, 15, up)] * 29 + [Ellipse(50, 50, 20, 8, up)]
    back = SimpleNamespace(covariance=np.zeros((9, 9)), ellipse=Ellipse(60, 50, 40, 15, up))
    # against the shrunken ellipse alone: 20²/28.89 + 7²/17.58 = 16.6 > 11.34; against the
    # typical (median-area) 40×15 one: 0
    assert t._shape_gate(h, back)
    other = SimpleNamespace(covariance=np.zeros((9, 9)), ellipse=Ellipse(60, 50, 70, 30, up))
    assert not t._shape_gate(h, other)  # 30²/28.89 + 15²/17.58 = 43.9 from the typical shape
    h.area_ellipses = []  # no history: the HLT's ellipse only
    assert not t._shape_gate(h, back)


def test_a_target_lost_alone_makes_no_group_and_one_lost_while_interacting_does():
    # a 16x44 blob is detected over two HLTs that collide (upright 10x8 ellipses side by
    # side 6 px apart, safety half-widths 6.4 px) near its top, far from its centre (no
    # multiple LLT correspondence): one tracked by ABT (no observation this frame) and
    # one lost 5 frames ago. Lost while single (a fragment that vanished), the lost HLT may
    # be anywhere: it is not under the blob for group instantiation, so the tracked HLT
    # continues with the blob. Lost while grouping, it is still in the group (within
    # group_memory): a group tracker.
    image = np.zeros((H, W, 3), np.uint8)
    blob = _rect_blob(52, 30, 16, 44)  # centre (59.5, 51.5)
    llt = _confirmed_llt_on(blob)
    for interacting, expect_group in ((False, False), (True, True)):
        left = Ellipse(56.5, 35.5, 10, 8, np.pi / 2)
        right = Ellipse(62.5, 35.5, 10, 8, np.pi / 2)
        t = _tracker_with(left, right)
        t._frame, t._next_id = 20, 3
        t._roi = t._roi_border = np.ones((H, W), bool)
        h1, h2 = t._hlts[1], t._hlts[2]
        h1.tracked, h1.observed, h1.scene = True, False, SceneStatus.INSIDE
        h2.tracked, h2.observed, h2.scene = False, False, SceneStatus.INSIDE
        h2.lost_frames, h2.lost_interacting = 5, interacting
        assert t._recover(llt, image, blob.mask) is None
        t._new_confirmed_llt(llt, image, None, [])
        groups = [g for g in t._hlts.values() if g.is_group]
        if expect_group:
            assert len(groups) == 1 and groups[0].members == {1, 2}
            assert llt.track_id in groups[0].llts
        else:
            assert groups == [] and t._llt_owner[llt.track_id] == 1
    # beyond group_memory a lost target never counts, even one lost while interacting
    t = _tracker_with(left, right)
    t._frame, t._next_id = 20, 3
    t._roi = t._roi_border = np.ones((H, W), bool)
    h1, h2 = t._hlts[1], t._hlts[2]
    h1.tracked, h1.observed, h1.scene = True, False, SceneStatus.INSIDE
    h2.tracked, h2.lost_interacting = False, True
    h2.lost_frames = HighLevelConfig().group_memory + 1
    t._new_confirmed_llt(llt, image, None, [])
    assert not any(g.is_group for g in t._hlts.values()) and t._llt_owner[llt.track_id] == 1


def test_the_interaction_at_the_first_lost_frame_is_recorded():
    from hmtt.highlevel.interactions import InteractionState

    h = _HLT(1, False, Ellipse(50, 50, 20, 10, 0.0), Box(40, 45, 20, 10), 0)
    h.interaction = InteractionState(grouping=frozenset({2}))
    HighLevelTracker._lose(h)
    assert h.lost_frames == 1 and h.lost_interacting
    h.interaction = InteractionState()  # the partner moved away: still lost while grouping
    HighLevelTracker._lose(h)
    assert h.lost_frames == 2 and h.lost_interacting
    h.lost_frames = 0  # found again, then lost alone
    HighLevelTracker._lose(h)
    assert h.lost_frames == 1 and not h.lost_interacting
    h.interaction = InteractionState(group=9)
    h.lost_frames = 0
    HighLevelTracker._lose(h)
    assert h.lost_interacting


def test_parts_of_one_person_under_a_blob_make_no_group_and_people_side_by_side_do():
    # §5.5.2: a new LLT over a *collision zone* of targets is a group tracker. A head HLT
    # and a feet HLT 32 px below it (safety areas 1.6 x their 10x8 ellipses: 8 px and
    # 6.4 px half-heights, far apart) under one whole-person blob collide with nobody:
    # no group; the HLT with the more confident appearance updates (the feet one here)
    # continues with the whole person and takes the head HLT's LLTs, the head HLT is
    # removed (one person, one tracker; Algorithm 6 would otherwise refuse the whole blob
    # to the chosen HLT while the head HLT still lies under it). Two upright 10x8 targets
    # side by side, centres 10 px apart (safety half-widths 6.4 px each), collide: a group
    # tracker with both.
    image = np.zeros((H, W, 3), np.uint8)
    blob = _rect_blob(52, 30, 16, 44)  # centre (59.5, 51.5)
    llt = _confirmed_llt_on(blob)
    head = Ellipse(59.5, 36.5, 10, 8, np.pi / 2)
    feet = Ellipse(59.5, 68.5, 10, 8, np.pi / 2)
    t = _scene_tracker(head, feet)
    t._hlts[2].confident_updates = 7
    t._hlts[1].confident_updates = 3
    t._hlts[1].llts = {41}
    t._llt_owner[41] = 1
    assert t._targets_under(blob.mask, list(t._hlts.values()), W, H) == [1, 2]
    assert t._colliding([1, 2]) == []
    assert t.validation([blob], W, H) == {0: [41]}  # two tracked targets under it, before
    events = []
    t._new_confirmed_llt(llt, image, None, events)
    assert sorted(t._hlts) == [2] and t._llt_owner[llt.track_id] == 2
    assert t._hlts[2].llts == {41, llt.track_id} and t._llt_owner[41] == 2
    assert [(e.kind.value, e.targets) for e in events] == [("removed", (1,))]
    assert t.validation([blob], W, H) == {}  # one target under the blob now: validated
    # equal confidence: the lower id continues (deterministic)
    t = _tracker_with(head, feet)
    for h in t._hlts.values():
        h.tracked, h.observed = True, False
    assert t._covered_target([1, 2]) == 1
    t._hlts[2].confident_updates = 1
    assert t._covered_target([1, 2]) == 2
    # one of the parts observed this frame: the blob is not a fuller view of the others
    t = _tracker_with(head, feet)
    t._hlts[1].observed = True
    assert t._covered_target([1, 2]) is None
    # side by side: a collision zone
    wide = _rect_blob(40, 40, 40, 12)  # centre (59.5, 45.5)
    llt2 = _confirmed_llt_on(wide)
    t = _scene_tracker(Ellipse(54.5, 45.5, 10, 8, np.pi / 2), Ellipse(64.5, 45.5, 10, 8, np.pi / 2))
    assert t._colliding([1, 2]) == [1, 2]
    t._new_confirmed_llt(llt2, image, None, [])
    (g,) = [g for g in t._hlts.values() if g.is_group]
    assert g.members == {1, 2} and llt2.track_id in g.llts


def test_only_the_targets_that_collide_with_another_are_a_collision_zone():
    # three upright 10x8 targets: 1 and 2 side by side 10 px apart (safety half-widths
    # 6.4 px: they overlap), 3 40 px below them: 1 and 2 collide, 3 with nobody
    t = _tracker_with(Ellipse(54.5, 30.0, 10, 8, np.pi / 2), Ellipse(64.5, 30.0, 10, 8, np.pi / 2),
                      Ellipse(59.5, 70.0, 10, 8, np.pi / 2))
    assert t._colliding([1, 2, 3]) == [1, 2]
    assert t._colliding([1, 3]) == [] and t._colliding([3]) == []


def test_a_target_lost_by_abt_while_grouping_records_it():
    # the ABT step itself goes through _lose: an HLT with no appearance model cannot be
    # tracked by ABT; lost while grouping, it remembers it
    from hmtt.highlevel.interactions import InteractionState

    t = _tracker_with(Ellipse(50.0, 50.0, 20, 10, 0.0))
    h = t._hlts[1]
    h.pool = None
    h.interaction = InteractionState(grouping=frozenset({2}))
    image = np.zeros((H, W, 3), np.uint8)
    t._appearance_track(h, image, None, None)
    assert not h.tracked and h.lost_frames == 1 and h.lost_interacting
    h.lost_frames = 0
    h.interaction = InteractionState()
    t._appearance_track(h, image, None, None)
    assert h.lost_frames == 1 and not h.lost_interacting


def test_people_side_by_side_bridged_by_one_blob_stay_two_and_make_a_group():
    # two upright 40x14 people, centres 26 px apart: their safety areas (half-widths 11.2
    # px) do not overlap, but one 40x40 blob bridges them (a shadow, the closing). They
    # stand side by side, not one above the other: not parts of one person, so nobody is
    # merged away and the blob is their group's (helper-16's case)
    image = np.zeros((H, W, 3), np.uint8)
    blob = _rect_blob(40, 30, 40, 40)
    llt = _confirmed_llt_on(blob)
    t = _scene_tracker(Ellipse(47.0, 50.0, 40, 14, np.pi / 2), Ellipse(73.0, 50.0, 40, 14, np.pi / 2))
    t._hlts[1].confident_updates = 30
    assert t._colliding([1, 2]) == [] and not t._parts_of_one([1, 2])
    assert t._covered_target([1, 2]) is None
    events = []
    t._new_confirmed_llt(llt, image, None, events)
    assert {1, 2} <= set(t._hlts) and not [e for e in events if e.kind.value == "removed"]
    (g,) = [g for g in t._hlts.values() if g.is_group]
    assert g.members == {1, 2}
    # the same two one above the other (head and legs of one person) are parts
    t = _tracker_with(Ellipse(60.0, 20.0, 14, 10, np.pi / 2), Ellipse(62.0, 70.0, 14, 10, np.pi / 2))
    assert t._parts_of_one([1, 2]) and not t._parts_of_one([1])


def test_an_hlt_with_several_llts_takes_the_first_that_is_not_a_part_of_it():
    from types import SimpleNamespace

    t = _tracker_with(Ellipse(40.0, 50.0, 60, 20, np.pi / 2))
    h = t._hlts[1]
    h.areas = [1000.0, 980.0, 1010.0]
    h.llts = {5, 6, 7}
    part = SimpleNamespace(track_id=5, observation=1, confirmed=True, d2=0.5, age=2,
                           blob=_rect_blob(33, 40, 15, 17))  # 255 px: a part of it
    whole = SimpleNamespace(track_id=6, observation=1, confirmed=True, d2=2.0, age=2,
                            blob=_rect_blob(31, 20, 20, 50))  # 1000 px
    tentative = SimpleNamespace(track_id=7, observation=1, confirmed=False, d2=0.1, age=1,
                                blob=_rect_blob(31, 20, 20, 50))
    live = {5: part, 6: whole, 7: tentative}
    assert t._matching_llt(h, live, W, H) is whole  # the best fit is only a part
    live = {5: part, 7: tentative}
    assert t._matching_llt(h, live, W, H) is tentative  # whole beats a part, even unconfirmed
    assert t._matching_llt(h, {5: part}, W, H) is part  # only parts: the best (MBT skips it)
    live = {6: whole, 7: tentative}
    assert t._matching_llt(h, live, W, H) is whole  # confirmed before tentative
    assert t._matching_llt(h, {}, W, H) is None
    # ties on (confirmed, d²): the lowest LLT id
    twin = SimpleNamespace(track_id=9, observation=1, confirmed=True, d2=2.0, age=2, blob=whole.blob)
    h.llts = {6, 9}
    assert t._matching_llt(h, {9: twin, 6: whole}, W, H) is whole


def test_a_removed_target_is_forgotten_by_its_partners():
    from hmtt.highlevel.interactions import InteractionState

    t = _tracker_with(Ellipse(40.0, 50.0, 20, 10, 0.0), Ellipse(60.0, 50.0, 20, 10, 0.0),
                      Ellipse(80.0, 50.0, 20, 10, 0.0))
    t._interactions = {1: InteractionState(grouping=frozenset({2, 3})),
                       2: InteractionState(group=9, grouped_with=frozenset({1, 3})),
                       3: InteractionState(splitting=frozenset({2}))}
    t._drop(2)
    assert 2 not in t._hlts and 2 not in t._interactions
    assert t._interactions[1].grouping == frozenset({3})
    assert t._interactions[3].splitting == frozenset()


def test_algorithm_6_counts_occluded_group_members_in_the_support_map():
    # §5.5.7.2: an occluded target is still there, behind its partners. Target 2 was lost
    # by ABT 3 frames ago behind target 1, both members of group tracker 3: while it is
    # flagged occluded (up to group_memory frames) the blob over both is refused to the
    # single LLTs (it is the group's observation). That holds too once its state turned
    # splitting because the group missed one observation (GR(¬OB)): it is still a member
    # of the live group tracker. Occluded outside any group, its last position goes stale:
    # it does not count. Lost while interacting but not (yet) flagged occluded it counts for
    # support_memory frame(s) only, since its occlusion is inferred at the end of the frame
    # that lost it
    from hmtt.highlevel.interactions import InteractionState

    a = Ellipse(30.0, 50.0, 60, 20, np.pi / 2)
    b = Ellipse(52.0, 50.0, 60, 20, np.pi / 2)
    both = _rect_blob(20, 20, 42, 60)
    cfg = HighLevelConfig()

    def tracker(occluded, lost_frames, interacting=True, state="grouped", group_alive=True):
        t = _tracker_with(a, b)
        t._hlts[1].llts, t._hlts[2].llts = {7}, {8}
        if group_alive:  # group tracker 3 with LLT 9
            g = _HLT(3, True, Ellipse(41.0, 50.0, 60, 42, np.pi / 2),
                     Box(20, 20, 42, 60), 0, llts={9})
            g.members = {1, 2} if state in ("grouped", "splitting", "stale") else {1}
            t._hlts[3] = g
        h = t._hlts[2]
        h.tracked, h.occluded, h.lost_frames, h.lost_interacting = (
            False, occluded, lost_frames, interacting)
        if state == "grouped":
            h.interaction = InteractionState(group=3, grouped_with=frozenset({1}))
        elif state == "splitting":
            h.interaction = InteractionState(splitting=frozenset({1}))
        elif state == "stale":  # still listed, but it walked off: grouping with someone else
            h.interaction = InteractionState(grouping=frozenset({5}))
        return t

    assert tracker(True, 3).validation([both], W, H) == {0: [7, 8]}
    assert tracker(True, cfg.group_memory).validation([both], W, H) == {0: [7, 8]}
    assert tracker(True, cfg.group_memory + 1).validation([both], W, H) == {0: [9]}
    assert tracker(True, 3, state="splitting").validation([both], W, H) == {0: [7, 8]}
    assert tracker(True, 3, state="outside").validation([both], W, H) == {0: [9]}
    # the group's list is rebuilt only in frames where someone is grouped in it: a member
    # that left (its state names other partners) may still be listed, and does not count
    assert tracker(True, 3, state="stale").validation([both], W, H) == {0: [9]}
    # its group was dropped this frame: the id left in its state names no group
    assert tracker(True, 3, group_alive=False).validation([both], W, H) == {}
    # one target under it: refused to the group's LLT
    assert tracker(False, cfg.support_memory + 1).validation([both], W, H) == {0: [9]}
    assert tracker(False, cfg.support_memory).validation([both], W, H) == {0: [7, 8]}
    assert tracker(False, 1, interacting=False).validation([both], W, H) == {0: [9]}  # lost alone
    t = _tracker_with(a, b, cfg=HighLevelConfig(support_memory=0))
    t._hlts[2].tracked, t._hlts[2].lost_frames, t._hlts[2].lost_interacting = False, 1, True
    t._hlts[1].llts = {7}
    assert t.validation([both], W, H) == {}


def _zone(t, blob):
    """Whether ``blob`` is a collision zone of interacting targets of the support map (the
    test that comes before recovery in _new_confirmed_llt)."""
    support = [h for h in t._hlts.values() if t._in_support_map(h)]
    return t._interacting(t._targets_under(blob.mask, support, W, H))


def test_a_blob_over_targets_grouping_with_each_other_is_their_group_not_a_recovery():
    # two upright 10x8 targets side by side 10 px apart collide (safety half-widths 6.4 px),
    # both tracked by ABT, without observation: a new confirmed LLT on a 40x12 blob over
    # both. Were they interacting (here: grouping, COL ∧ NEW PRT) at the last frame, the blob is
    # their collision zone: a group tracker with both (§5.5.2), even when appearance
    # association would give it to one of them (here it would: _recover is made to answer
    # target 1). Were they not, recovery takes it.
    from hmtt.highlevel.interactions import InteractionState

    image = np.zeros((H, W, 3), np.uint8)
    wide = _rect_blob(40, 40, 40, 12)
    up = np.pi / 2
    for grouping, expect_group in ((True, True), (False, False)):
        llt = _confirmed_llt_on(wide)
        t = _scene_tracker(Ellipse(54.5, 45.5, 10, 8, up), Ellipse(64.5, 45.5, 10, 8, up))
        if grouping:
            t._interactions = {1: InteractionState(grouping=frozenset({2})),
                               2: InteractionState(grouping=frozenset({1}))}
        t._recover = lambda *args: 1
        assert _zone(t, wide) is grouping
        t._new_confirmed_llt(llt, image, None, [])
        groups = [g for g in t._hlts.values() if g.is_group]
        if expect_group:
            assert len(groups) == 1 and groups[0].members == {1, 2}
            assert t._llt_owner[llt.track_id] == groups[0].hlt_id
        else:
            assert groups == [] and t._llt_owner[llt.track_id] == 1
    # grouping, but with a target that is not under the blob: no collision zone of them
    t = _scene_tracker(Ellipse(54.5, 45.5, 10, 8, up), Ellipse(64.5, 45.5, 10, 8, up))
    t._interactions = {1: InteractionState(grouping=frozenset({3})),
                       2: InteractionState(grouping=frozenset({1}))}
    assert not _zone(t, wide)
    # members of one group (grouped with each other, or splitting from each other since
    # their group lost its observation) are interacting too
    t._interactions = {1: InteractionState(group=9, grouped_with=frozenset({2})),
                       2: InteractionState(group=9, grouped_with=frozenset({1}))}
    assert _zone(t, wide)
    t._interactions = {1: InteractionState(splitting=frozenset({2})),
                       2: InteractionState(splitting=frozenset({1}))}
    assert _zone(t, wide)
    # one of them just lost by ABT while interacting (hidden as the blobs merge) still counts
    # (Algorithm 6's support map, support_memory frames); lost alone, or longer ago, not
    t._hlts[2].tracked = False
    t._hlts[2].lost_frames, t._hlts[2].lost_interacting = 1, True
    assert _zone(t, wide)
    t._hlts[2].lost_interacting = False
    assert not _zone(t, wide)
    t._hlts[2].lost_frames, t._hlts[2].lost_interacting = HighLevelConfig().support_memory + 1, True
    assert not _zone(t, wide)


def test_an_llt_on_a_target_with_its_own_llt_is_not_a_far_lost_target_recovered():
    # pf-crossing seed 3, frame 58: a far person's HLT 4 followed an upper-body fragment and
    # was lost by ABT a frame ago, its own LLT still alive; a confirmed LLT appears on the
    # whole person, its centre inside HLT 4's ellipse. HLT 3, lost 15 frames before on
    # another person's fragment (far away), passes the shape and appearance gates of
    # recovery (§5.5.8: lost HLTs anywhere) -- but the LLT lies on a target whose own LLT is
    # there: multiple LLT correspondence (§5.5.9.2), HLT 4 continues, HLT 3 stays lost
    image = np.zeros((H, W, 3), np.uint8)
    image[30:74, 52:68] = (200, 40, 40)  # the person
    blob = _rect_blob(52, 30, 16, 44)  # centre (59.5, 51.5)
    llt = _confirmed_llt_on(blob)
    up = np.pi / 2

    def scene():
        t = _scene_tracker(Ellipse(59.5, 45.5, 24, 14, up), llt.ellipse)
        host, far = t._hlts[1], t._hlts[2]
        t._update_appearance(far, image, None, silhouette=blob.mask.to_full(W, H))
        far.ellipse = Ellipse(15.0, 80.0, llt.ellipse.major, llt.ellipse.minor,
                              llt.ellipse.angle)
        for h, lost in ((host, 1), (far, 15)):
            h.tracked, h.lost_frames, h.abt_frames = False, lost, lost
        host.pool = None  # a fragment's model: no recovery candidate itself
        return t, host, far

    t, host, far = scene()
    host.llts = {99}  # its own LLT, still alive
    t._llt_owner[99] = 1
    assert t._host(llt) == 1 and t._recover(llt, image, blob.mask) == 2
    t._new_confirmed_llt(llt, image, None, [])
    assert t._llt_owner[llt.track_id] == 1 and llt.track_id in host.llts
    assert not far.tracked and not far.llts
    # without an LLT of its own the host is no longer being followed: recovery as before
    t, host, far = scene()
    t._new_confirmed_llt(llt, image, None, [])
    assert t._llt_owner[llt.track_id] == 2


def test_a_fragment_llt_below_a_tracked_person_joins_its_hlt():
    # pf-crossing seed 1, frame 114: camouflage cuts target 1 at the thighs; its HLT follows
    # the upper body and a confirmed LLT appears on the legs below it, beyond the HLT's
    # ellipse, the merging ellipse and the LLT's gate. Multiple LLT correspondence
    # (§5.5.9.2, extended): the legs' LLT joins the person's HLT; no second HLT
    image = np.zeros((H, W, 3), np.uint8)
    torso = Ellipse(40.0, 30.0, 50, 24, np.pi / 2)  # box rows 5..55, area 942 px²
    legs = _rect_blob(35, 65, 10, 20)  # 200 px < 25 % of 942, rows 65..84: a 10 px gap
    llt = _confirmed_llt_on(legs)

    def scene(cfg=HighLevelConfig()):
        t = _tracker_with(torso, cfg=cfg)
        t._frame, t._next_id = 20, 2
        t._roi = t._roi_border = np.ones((H, W), bool)
        t._hlts[1].tracked, t._hlts[1].scene = True, SceneStatus.INSIDE
        return t

    t = scene()
    assert t._host(llt) is None and t._covered_target([]) is None
    t._new_confirmed_llt(llt, image, None, [])
    assert sorted(t._hlts) == [1] and t._llt_owner[llt.track_id] == 1
    assert llt.track_id in t._hlts[1].llts and llt.track_id in t._hlts[1].fragment_llts
    # a fragment LLT is never taken for the HLT's own established LLT: only a part of it
    h = t._hlts[1]
    h.areas = [900.0, 910.0, 905.0]
    assert t._partial(h, llt, W, H)
    # off: a second HLT, as before
    t = scene(HighLevelConfig(fragment_gap=0.0))
    t._new_confirmed_llt(llt, image, None, [])
    assert sorted(t._hlts) == [1, 2]
    # too far below the box (gap 10 > 0.15 x 50), beside the person, or under two people:
    # no host
    assert scene(HighLevelConfig(fragment_gap=0.15))._fragment_host(legs.mask) is None
    assert scene()._fragment_host(_rect_blob(70, 65, 10, 20).mask) is None
    t = scene()
    t._hlts[2] = _HLT(2, False, torso, torso.bounding_box(), 0,
                      pool=ModelPool(HighLevelConfig().appearance))
    assert t._fragment_host(legs.mask) is None
    # a blob as large as a quarter of the person is no fragment
    assert scene()._fragment_host(_rect_blob(30, 62, 20, 20).mask) is None


def test_an_hlt_with_an_observed_fragment_llt_reports_the_whole_persons_box():
    # pf-crossing seed 1 after frame 114: HLT 1 follows target 1's upper body in MBT and
    # owns the legs' LLT (a fragment LLT); both observed this frame: the HLT's box is the
    # person's (both LLTs' boxes), its ellipse stays the upper body's
    from types import SimpleNamespace

    def llt(track_id, x, y, w, h, observed=True):
        blob = _rect_blob(x, y, w, h)
        return SimpleNamespace(track_id=track_id, ellipse=blob.ellipse, box=blob.box,
                               blob=blob, state=np.zeros(9), confirmed=False, age=20,
                               observation=1 if observed else None, d2=0.0)

    def scene(cfg=HighLevelConfig()):
        t = _tracker_with(Ellipse(40.0, 30.0, 50, 24, np.pi / 2), cfg=cfg)
        h = t._hlts[1]
        h.llts, h.fragment_llts = {1, 2}, {2}
        return t, h

    image = np.zeros((H, W, 3), np.uint8)
    upper = llt(1, 28, 5, 24, 50)  # rows 5..54
    legs = llt(2, 35, 65, 10, 20)  # rows 65..84, within the upper body's columns
    t, h = scene()
    t._live_llts = {1: upper, 2: legs}
    assert t._matching_llt(h, t._live_llts, W, H) is upper
    t._motion_update(h, upper, image, None)
    assert h.box == Box(28, 5, 24, 80) and h.ellipse == upper.ellipse
    # the legs not observed this frame, standing beside the body, or the option off: the
    # observing LLT's box
    for live, cfg in (({1: upper, 2: llt(2, 35, 65, 10, 20, observed=False)}, HighLevelConfig()),
                      ({1: upper, 2: llt(2, 80, 65, 10, 20)}, HighLevelConfig()),
                      ({1: upper, 2: legs}, HighLevelConfig(fragment_box=False))):
        t, h = scene(cfg)
        t._live_llts = live
        t._motion_update(h, upper, image, None)
        assert h.box == upper.box


def test_a_fragment_llt_without_history_and_one_that_is_no_fragment_any_more():
    # a fragment LLT never gives its HLT position and shape before the HLT has a history
    # of its own to judge it by (an HLT just made or restarted); and one whose blob grew
    # to a quarter of the person, or moved beside it, leaves the HLT before matching, a
    # confirmed LLT without HLT again
    from types import SimpleNamespace

    torso = Ellipse(40.0, 30.0, 50, 24, np.pi / 2)
    t = _tracker_with(torso)
    h = t._hlts[1]
    legs = _rect_blob(35, 65, 10, 20)
    frag = SimpleNamespace(track_id=5, blob=legs, age=40, ellipse=legs.ellipse,
                           observation=1)
    h.llts, h.fragment_llts, t._llt_owner = {1, 5}, {5}, {1: 1, 5: 1}
    h.areas = []
    assert t._partial(h, frag, W, H)
    own = SimpleNamespace(track_id=1, blob=_rect_blob(28, 5, 24, 50), age=40,
                          ellipse=torso, observation=1)
    assert not t._partial(h, own, W, H)
    t._release_fragments({1: own, 5: frag})  # still a fragment: kept
    assert h.fragment_llts == {5} and t._llt_owner[5] == 1
    for blob in (_rect_blob(30, 62, 20, 20),  # 400 px >= 25 % of 942
                 _rect_blob(70, 65, 10, 20)):  # beside the person
        h.llts, h.fragment_llts, t._llt_owner = {1, 5}, {5}, {1: 1, 5: 1}
        moved = SimpleNamespace(track_id=5, blob=blob, age=40, ellipse=blob.ellipse,
                                observation=1)
        t._release_fragments({1: own, 5: moved})
        assert h.llts == {1} and h.fragment_llts == set() and t._llt_owner == {1: 1}


def test_an_hlt_left_with_only_fragment_llts_goes_with_its_ghost():
    # the ghost hand-back removes an HLT that followed only the ghost: a fragment LLT (a
    # shadow blob under the ghost) does not keep it alive
    e = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    t = _tracker_with(e)
    h = t._hlts[1]
    h.llts, h.fragment_llts, h.origin_llt = {7, 8}, {8}, 7
    t._llt_owner = {7: 1, 8: 1}
    t._frame = 12
    t.hand_back([7])
    assert 1 not in t._hlts and t._llt_owner == {}


def test_a_target_whose_size_changed_for_good_is_its_llts_again_before_abt_loses_it():
    # a person walking away from the camera shrinks below partial_major of its history:
    # ABT follows it; one frame before ABT alone would count it lost (max_abt_frames) its
    # own LLT is taken again and the size history starts over from that observation
    from types import SimpleNamespace

    person = Ellipse(40.0, 50.0, 60, 20, np.pi / 2)
    cfg = HighLevelConfig(partial_major=0.85, max_abt_frames=20)
    t = _tracker_with(person, cfg=cfg)
    h = t._hlts[1]
    h.areas, h.area_ellipses = [1000.0] * 3, [person] * 3
    blob = _rect_blob(30, 30, 15, 37)
    small = SimpleNamespace(track_id=1, blob=blob, age=40, confirmed=False,
                            ellipse=Ellipse(40.0, 48.0, 40, 14, np.pi / 2),
                            box=blob.box, state=np.zeros(9))
    image = np.zeros((H, W, 3), np.uint8)
    h.abt_frames = 18
    assert t._partial(h, small, W, H)
    t._motion_update(h, small, image, None)
    assert h.ellipse == person  # still ABT's
    h.abt_frames = 19
    assert not t._partial(h, small, W, H)
    t._motion_update(h, small, image, None)
    assert h.ellipse == small.ellipse and h.abt_frames == 0
    assert h.areas == [float(blob.mask.area)] and h.area_ellipses == [small.ellipse]
