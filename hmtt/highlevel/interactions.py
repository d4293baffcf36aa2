"""Interaction events between targets (§5.5.7.1, Fig. 5.42–5.43, Table 5.1).

Each single-target tracker carries a three-bit interaction state — *grouping*, *grouped*,
*splitting*; 000 is *single* — with attributes: the grouping partners, the splitting
partners and the group label. A group tracker carries the list of its members.

Definitions (thesis §5.5.7.1; "collide" = the safety areas, i.e. the outer
centre-surround ellipses, overlap):

* **grouped** (bit GR ∧ GR(OB)): the target collides with others, lies over a group
  tracker's area, and that group tracker has an observation;
* **grouping** (COL ∧ NEW PRT): it collides with partners with which it is neither grouped
  nor splitting — no group tracks them together;
* **splitting** (SPL PRT): former group partners (or partners already splitting) still
  collide, but the group has no observation any more (GR(¬OB)) or it is gone;
* the frame rate is assumed high enough that *grouped* never turns *single* without
  *splitting* first: a target that leaves its group with no collision passes through
  *splitting* with its former partners for one frame (the event is still reported).

The update is a pure function of the previous states and this frame's collision facts, so
every transition of the state machine can be tested on its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from hmtt.geometry import Ellipse, iou_ellipse

__all__ = [
    "InteractionState",
    "GroupState",
    "SceneFacts",
    "update_interactions",
    "collision_pairs",
    "support_map",
]


@dataclass(frozen=True, slots=True)
class InteractionState:
    """Interaction state of one single-target tracker (Fig. 5.42)."""

    grouping: frozenset[int] = frozenset()  # partners the target is grouping with
    group: int | None = None  # label of the group tracker it is grouped in
    splitting: frozenset[int] = frozenset()  # partners it is splitting from
    grouped_with: frozenset[int] = frozenset()  # the other members of its group

    @property
    def is_grouping(self) -> bool:
        return bool(self.grouping)

    @property
    def is_grouped(self) -> bool:
        return self.group is not None

    @property
    def is_splitting(self) -> bool:
        return bool(self.splitting)

    @property
    def partners(self) -> frozenset[int]:
        """Every target it interacts with: grouping, grouped or splitting partners."""
        return self.grouping | self.grouped_with | self.splitting

    @property
    def bits(self) -> tuple[int, int, int]:
        """(grouping, grouped, splitting) as 0/1 — the three-bit code of Fig. 5.42."""
        return (int(self.is_grouping), int(self.is_grouped), int(self.is_splitting))

    @property
    def name(self) -> str:
        parts = [n for n, b in zip(("grouping", "grouped", "splitting"), self.bits) if b]
        return "+".join(parts) if parts else "single"


SINGLE = InteractionState()


@dataclass(frozen=True, slots=True)
class GroupState:
    """A group tracker's attributes: its members and whether it has an observation."""

    members: frozenset[int]
    has_observation: bool


@dataclass(frozen=True, slots=True)
class SceneFacts:
    """What the event module knows at one frame.

    ``collisions[i]`` is the set of single targets whose safety areas overlap target ``i``'s
    (COL); ``over_group[i]`` the group tracker whose area holds target ``i`` (GR), or None;
    ``groups[g]`` each group tracker's members and observation flag (GR(OB)).
    """

    collisions: Mapping[int, frozenset[int]]
    over_group: Mapping[int, int | None] = field(default_factory=dict)
    groups: Mapping[int, GroupState] = field(default_factory=dict)


def update_interactions(previous: Mapping[int, InteractionState], facts: SceneFacts
                        ) -> tuple[dict[int, InteractionState], list[tuple[str, int, tuple[int, ...], int | None]]]:
    """One step of the group-management state machine (Fig. 5.43).

    Parameters
    ----------
    previous : target id -> state at t−1 (missing ids are *single*)
    facts : this frame's collisions, group areas and group observations

    Returns
    -------
    states : target id -> state at t, for every target in ``facts.collisions``
    events : ``(kind, target, partners, group)`` for every bit that switched on
             (``grouping``, ``grouped``, ``splitting``), sorted.
    """
    states: dict[int, InteractionState] = {}
    events: list[tuple[str, int, tuple[int, ...], int | None]] = []
    for tid in sorted(facts.collisions):
        col = frozenset(facts.collisions[tid]) - {tid}
        prev = previous.get(tid, SINGLE)
        g = facts.over_group.get(tid)
        gstate = facts.groups.get(g) if g is not None else None
        grouped_with: frozenset[int] = frozenset()
        group = None
        if gstate is not None and gstate.has_observation and col:
            # GR ∧ GR(OB) ∧ COL: grouped in g with the members it collides with
            group = g
            grouped_with = (gstate.members - {tid}) & col if gstate.members else frozenset()
            if not grouped_with:  # the group's membership is not known yet: its partners here
                grouped_with = frozenset(o for o in col if facts.over_group.get(o) == g)
        # partners that were grouped with it or already splitting from it (SPL PRT)
        former = prev.grouped_with | prev.splitting
        if prev.is_grouped and group == prev.group:
            former = prev.splitting  # still in the same observed group: nobody splits
        splitting = (former & col) - grouped_with
        if prev.is_grouped and group is None and not splitting:
            # grouped cannot become single directly: split from the former partners once
            if not prev.splitting:
                splitting = prev.grouped_with
        # NEW PRT: colliding partners it is neither grouped with nor splitting from
        grouping = col - grouped_with - splitting
        state = InteractionState(grouping=frozenset(grouping), group=group,
                                 splitting=frozenset(splitting), grouped_with=frozenset(grouped_with))
        states[tid] = state
        if state.is_grouping and not prev.is_grouping:
            events.append(("grouping", tid, tuple(sorted(state.grouping)), None))
        if state.is_grouped and (not prev.is_grouped or prev.group != state.group):
            events.append(("grouped", tid, tuple(sorted(state.grouped_with)), state.group))
        if state.is_splitting and not prev.is_splitting:
            events.append(("splitting", tid, tuple(sorted(state.splitting)), prev.group))
    events.sort(key=lambda e: (e[0], e[1]))
    return states, events


def collision_pairs(safety: Mapping[int, Ellipse]) -> dict[int, frozenset[int]]:
    """Collision map (§5.5.7.1): which targets' safety ellipses overlap, per target."""
    ids = sorted(safety)
    out = {i: set() for i in ids}
    if len(ids) > 1:
        boxes = [safety[i].bounding_box() for i in ids]
        for a in range(len(ids)):
            ba = boxes[a]
            for b in range(a + 1, len(ids)):
                bb = boxes[b]  # pairs whose bounding boxes miss cannot overlap
                if (ba.x > bb.x + bb.w or bb.x > ba.x + ba.w or ba.y > bb.y + bb.h
                        or bb.y > ba.y + ba.h):
                    continue
                if iou_ellipse(safety[ids[a]], safety[ids[b]], n=48) > 0:
                    out[ids[a]].add(ids[b])
                    out[ids[b]].add(ids[a])
    return {i: frozenset(v) for i, v in out.items()}


def support_map(regions: Mapping[int, Ellipse], width: int, height: int
                ) -> tuple[np.ndarray, list[int]]:
    """Support map (§5.5.7): for each pixel, the bit set of the targets covering it.

    Returns
    -------
    bits : (H, W, n_words) uint64 — bit ``k`` of word ``k // 64`` is target ``ids[k]``
    ids : target ids in bit order
    """
    ids = sorted(regions)
    words = max(1, (len(ids) + 63) // 64)
    bits = np.zeros((height, width, words), np.uint64)
    for k, tid in enumerate(ids):
        m = regions[tid].to_mask(width, height)
        if m.area == 0:
            continue
        h, w = m.bits.shape
        view = bits[m.y0:m.y0 + h, m.x0:m.x0 + w, k // 64]
        view[m.bits] |= np.uint64(1) << np.uint64(k % 64)
    return bits, ids


def targets_at(bits: np.ndarray, ids: Iterable[int], x: int, y: int) -> list[int]:
    """Target ids whose bit is set at pixel ``(x, y)`` of a support map."""
    out = []
    for k, tid in enumerate(ids):
        if int(bits[y, x, k // 64]) >> (k % 64) & 1:
            out.append(tid)
    return out


def count_in_region(bits: np.ndarray, mask: np.ndarray) -> int:
    """How many distinct targets of a support map cover some pixel of ``mask`` (H, W) bool
    — the count used by the high-level validation of gated observations (Algorithm 6)."""
    sel = bits[np.asarray(mask, bool)]
    if sel.size == 0:
        return 0
    total = 0
    for w in range(bits.shape[2]):
        acc = np.bitwise_or.reduce(sel[:, w])
        total += bin(int(acc)).count("1")
    return total
