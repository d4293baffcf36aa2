"""The group-management state machine (§5.5.7.1, Fig. 5.43) transition by transition,
and Table 5.1's example."""

import numpy as np

from hmtt.geometry import Ellipse
from hmtt.highlevel.interactions import (GroupState, InteractionState, SceneFacts,
                                         collision_pairs, count_in_region, support_map,
                                         targets_at, update_interactions)

fs = frozenset


def facts(collisions, over_group=None, groups=None):
    return SceneFacts({k: fs(v) for k, v in collisions.items()}, over_group or {},
                      groups or {})


def test_single_to_grouping_to_grouped_to_splitting_to_single():
    s, ev = update_interactions({}, facts({1: {2}, 2: {1}}))
    assert s[1].name == "grouping" and s[1].grouping == {2} and s[1].bits == (1, 0, 0)
    assert ev == [("grouping", 1, (2,), None), ("grouping", 2, (1,), None)]
    g = {10: GroupState(fs({1, 2}), True)}
    s, ev = update_interactions(s, facts({1: {2}, 2: {1}}, {1: 10, 2: 10}, g))
    assert s[1].name == "grouped" and s[1].group == 10 and s[1].grouped_with == {2}
    assert ("grouped", 1, (2,), 10) in ev
    g = {10: GroupState(fs({1, 2}), False)}  # GR(¬OB): the group lost its observation
    s, ev = update_interactions(s, facts({1: {2}, 2: {1}}, {1: 10, 2: 10}, g))
    assert s[1].name == "splitting" and s[1].splitting == {2}
    assert ev == [("splitting", 1, (2,), 10), ("splitting", 2, (1,), 10)]
    s, ev = update_interactions(s, facts({1: set(), 2: set()}))
    assert s[1].name == "single" and s[1].bits == (0, 0, 0) and ev == []


def test_grouped_never_becomes_single_directly():
    prev = {1: InteractionState(group=10, grouped_with=fs({2})),
            2: InteractionState(group=10, grouped_with=fs({1}))}
    s, ev = update_interactions(prev, facts({1: set(), 2: set()}))
    assert s[1].name == "splitting" and s[1].splitting == {2}
    s, _ = update_interactions(s, facts({1: set(), 2: set()}))
    assert s[1].name == "single"


def test_grouped_and_grouping_with_a_newcomer():
    prev = {1: InteractionState(group=10, grouped_with=fs({2})),
            2: InteractionState(group=10, grouped_with=fs({1}))}
    g = {10: GroupState(fs({1, 2}), True)}
    s, ev = update_interactions(prev, facts({1: {2, 3}, 2: {1}, 3: {1}}, {1: 10, 2: 10}, g))
    assert s[1].bits == (1, 1, 0) and s[1].grouping == {3} and s[1].group == 10
    assert s[3].name == "grouping" and s[3].grouping == {1}
    assert ("grouped", 1, (2,), 10) not in ev  # no transition in the grouped bit


def test_attribute_change_without_transition():
    s, _ = update_interactions({}, facts({1: {2}, 2: {1}}))
    s, ev = update_interactions(s, facts({1: {2, 3}, 2: {1}, 3: {1}}))
    assert s[1].grouping == {2, 3}
    assert ev == [("grouping", 3, (1,), None)]  # 1 was already grouping: no new event


def test_partners_are_the_grouping_grouped_and_splitting_ones():
    from hmtt.highlevel.interactions import InteractionState

    st = InteractionState(grouping=frozenset({1}), group=7, splitting=frozenset({3}),
                          grouped_with=frozenset({2}))
    assert st.partners == {1, 2, 3}
    assert InteractionState().partners == frozenset()


def test_table_5_1_example():
    """Fig. 5.44 / Table 5.1: frames 877 -> 882."""
    t877 = {5: InteractionState(group=10, grouped_with=fs({9})),
            9: InteractionState(group=10, grouped_with=fs({5})),
            13: InteractionState(group=17, grouped_with=fs({15})),
            15: InteractionState(group=17, grouped_with=fs({13}), splitting=fs({16})),
            16: InteractionState(splitting=fs({15}))}
    groups = {10: GroupState(fs({5, 9}), False), 17: GroupState(fs({13, 15}), True)}
    f = facts({5: {9}, 9: {5, 13}, 13: {9, 15}, 15: {13, 16}, 16: {15}},
              {5: 10, 9: 10, 13: 17, 15: 17}, groups)
    s, ev = update_interactions(t877, f)
    assert s[5].name == "splitting" and s[5].splitting == {9}
    # target 9: grouped -> grouping and splitting (COL, GR(¬OB), NEW PRT)
    assert s[9].bits == (1, 0, 1) and s[9].splitting == {5} and s[9].grouping == {13}
    assert s[13].bits == (1, 1, 0) and s[13].group == 17 and s[13].grouping == {9}
    assert s[15].bits == (0, 1, 1) and s[15].group == 17 and s[15].splitting == {16}
    assert s[16].name == "splitting" and s[16].splitting == {15}
    kinds = {(k, t) for k, t, _, _ in ev}
    assert kinds == {("splitting", 5), ("splitting", 9), ("grouping", 9), ("grouping", 13)}


def test_collision_map_and_support_map():
    safety = {1: Ellipse(10, 10, 10, 10, 0), 2: Ellipse(18, 10, 10, 10, 0),
              3: Ellipse(60, 10, 10, 10, 0)}
    assert collision_pairs(safety) == {1: {2}, 2: {1}, 3: frozenset()}
    bits, ids = support_map(safety, 80, 20)
    assert ids == [1, 2, 3]
    assert targets_at(bits, ids, 14, 10) == [1, 2]
    assert targets_at(bits, ids, 60, 10) == [3]
    assert targets_at(bits, ids, 40, 10) == []
    mask = np.zeros((20, 80), bool)
    mask[8:12, 5:25] = True
    assert count_in_region(bits, mask) == 2
