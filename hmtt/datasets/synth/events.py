"""Events derived from exact scene geometry, with the thesis definitions (§5.5.7).

The generator knows every person's full silhouette ``F_i(t)`` (clipped to the image), its
visible part ``V_i(t)`` (pixels not covered by a nearer person) and its full ellipse
``E_i(t)`` (the moment-preserving ellipse of ``F_i(t)``, §5.3.3). From these alone, frame
by frame, the ground-truth interaction, occlusion and scene events are:

* **collide(i, j)**: the safety areas overlap. A safety area is the outer ellipse of the
  centre-surround approach (Fig. 4.5, §5.5.7.1): ``E_i`` scaled by
  ``safety_scale = 1 + 2 × 0.3 = 1.6``. Overlap is tested on 90-gon approximations.
* **touch(i, j)**: collide(i, j) and the silhouettes ``F_i`` and ``F_j`` overlap or lie
  within ``touch_gap`` pixels of each other (8-connectivity): a detector would see one
  blob, so a group tracker would have an observation (GR(OB) of §5.5.7.1).
* **group formation**: two people who are in no group and have touched for
  ``group_frames`` (K) consecutive frames form a new group (a ``Kind.GROUP`` target with
  its own id, numbered 1, 2, … in order of formation) at the K-th frame. A person in no
  group who has touched a non-splitting member of group G for K frames joins G. Groups
  never merge with each other.
* **grouped / splitting**: every frame, the members of a group still present are split
  into the connected components of the touch graph restricted to them. The largest
  component with at least two members (ties: the one holding the smallest id) is the
  group's blob: its members are *grouped*; the other members are *splitting* (all of
  them when no component has two members — the group has no observation, §5.5.7.1).
  A member that no longer collides with any other member leaves the group (it has split
  off). A group with fewer than two members left ends.
* **grouping(i, j)**: collide(i, j) and i, j are not members of the same group
  (§5.5.7.1: colliding, with no group tracked in their area yet).
* **occluded(i)**: with hysteresis, as the thesis keeps the status "while any ambiguity
  exists" (§5.5.7.2): a person becomes occluded when its hidden fraction
  ``1 − |V_i| / |F_i|`` reaches ``occlusion_min`` (a significant occlusion) and stays
  occluded until the fraction falls below ``occlusion_release`` (or it leaves the
  image); the occluders are the people whose silhouettes cover pixels of ``F_i``.
* **inside(i)**: the whole silhouette lies inside the image (no pixel clipped).

Events (:class:`~hmtt.annotations.Event`, interval events carry ``end_frame``, the last
frame of the state):

* ``ENTERING``: the not-inside stretch that opens a presence stretch of a person (present
  = at least one pixel inside the image), targets ``(i,)``.
* ``EXITING``: every not-inside stretch of a presence stretch that follows an inside
  frame, targets ``(i,)``.
* ``GROUPING``: every maximal stretch of grouping(i, j), targets ``(i, j)`` with i < j.
* ``GROUP``: a group's lifetime, ``group`` its id, targets all its members ever.
* ``GROUPED``: every maximal stretch in which i is a grouped (non-splitting) member of
  group g, targets ``(i,)``, partners the other members at its first frame.
* ``SPLITTING``: likewise for the splitting state.
* ``DISSOLVING``: instant event at the first frame after a group's last frame, when at
  least one of its last members is still present then (a group whose members all left
  the image together does not dissolve), targets the group's last members.
* ``OCCLUDED``: every maximal stretch of occluded(i), partners the occluders over the
  stretch, attribute ``max_hidden`` (largest hidden fraction, ``1.0000`` = complete).
* ``OCCLUSION_END``: instant event at the frame after an occluded stretch when i is still
  present then.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import cv2
import numpy as np

from hmtt.annotations import Event, EventKind, Kind, Source, TargetRecord, attrs, frame_runs
from hmtt.geometry import Box, Ellipse, Mask, ellipse_from_mask

__all__ = ["EventConfig", "PersonGeom", "GroupState", "EventResult", "derive_events",
           "group_records", "collide", "touch"]


@dataclass(frozen=True, slots=True)
class EventConfig:
    """Parameters of the geometric event definitions."""

    safety_scale: float = 1.6  # 1 + 2 × outer centre-surround margin 0.3 (Fig. 4.5, §5.5.7.1)
    group_frames: int = 5  # K: frames of one merged blob before a group forms (default)
    occlusion_min: float = 0.2  # hidden fraction of a significant occlusion (§5.5.7.2, default)
    occlusion_release: float = 0.1  # occlusion ends below this hidden fraction (§5.5.7.2, default)
    touch_gap: int = 1  # silhouettes within this many pixels form one blob (default)

    def __post_init__(self) -> None:
        if not self.safety_scale >= 1.0:
            raise ValueError(f"safety_scale must be >= 1. Got {self.safety_scale}.")
        if self.group_frames < 1:
            raise ValueError(f"group_frames must be >= 1. Got {self.group_frames}.")
        if not 0.0 < self.occlusion_min <= 1.0:
            raise ValueError(f"occlusion_min must be in (0, 1]. Got {self.occlusion_min}.")
        if not 0.0 < self.occlusion_release <= self.occlusion_min:
            raise ValueError("occlusion_release must be in (0, occlusion_min]. "
                             f"Got {self.occlusion_release}.")
        if self.touch_gap < 0:
            raise ValueError(f"touch_gap must be >= 0. Got {self.touch_gap}.")


@dataclass(frozen=True, slots=True, eq=False)
class PersonGeom:
    """One person in one frame, as the event definitions see it.

    Attributes
    ----------
    full : Mask
        The person's own silhouette, clipped to the image (non-empty).
    visible : Mask
        The part of ``full`` not covered by nearer people.
    ellipse : Ellipse
        Full ellipse (moment-preserving ellipse of ``full``).
    inside : bool
        Whether the whole silhouette lies inside the image.
    occluders : tuple of int
        Ids of the people covering pixels of ``full``.
    """

    full: Mask
    visible: Mask
    ellipse: Ellipse
    inside: bool = True
    occluders: tuple[int, ...] = ()

    @property
    def hidden_fraction(self) -> float:
        area = self.full.area
        return 0.0 if area == 0 else 1.0 - self.visible.area / area


@dataclass(frozen=True, slots=True)
class GroupState:
    """A group in one frame: all current members and those of them that are splitting."""

    members: tuple[int, ...]
    splitting: tuple[int, ...] = ()


@dataclass(frozen=True)
class EventResult:
    """Output of :func:`derive_events`: the events and, per frame, the groups
    (``groups[t]`` maps group id → :class:`GroupState`) and the occluded people
    (``occluded[t]``)."""

    events: tuple[Event, ...]
    groups: tuple[dict[int, GroupState], ...] = field(repr=False)
    occluded: tuple[frozenset[int], ...] = field(default=(), repr=False)


def collide(a: Ellipse, b: Ellipse, scale: float) -> bool:
    """Whether the safety ellipses (``a``, ``b`` scaled by ``scale``) overlap."""
    sa, sb = a.scaled(scale), b.scaled(scale)
    ba, bb = sa.bounding_box(), sb.bounding_box()
    if (ba.x > bb.x + bb.w or bb.x > ba.x + ba.w or ba.y > bb.y + bb.h
            or bb.y > ba.y + ba.h):
        return False
    pa = sa.to_polygon(90).as_array().astype(np.float32)
    pb = sb.to_polygon(90).as_array().astype(np.float32)
    area, _ = cv2.intersectConvexConvex(pa, pb)
    return area > 0.0


def touch(a: Mask, b: Mask, gap: int) -> bool:
    """Whether two masks overlap or come within ``gap`` pixels (8-connectivity)."""
    if a.bits.size == 0 or b.bits.size == 0:
        return False
    ax1, ay1 = a.x0 + a.bits.shape[1], a.y0 + a.bits.shape[0]
    bx1, by1 = b.x0 + b.bits.shape[1], b.y0 + b.bits.shape[0]
    if a.x0 - gap >= bx1 or b.x0 - gap >= ax1 or a.y0 - gap >= by1 or b.y0 - gap >= ay1:
        return False
    if gap == 0:
        return a.intersection(b).area > 0
    pad = np.pad(a.bits.astype(np.uint8), gap)
    grown = cv2.dilate(pad, np.ones((2 * gap + 1, 2 * gap + 1), np.uint8))
    return Mask(a.x0 - gap, a.y0 - gap, grown.astype(bool)).intersection(b).area > 0


def _components(nodes: Sequence[int], edges: set[tuple[int, int]]) -> list[tuple[int, ...]]:
    """Connected components (sorted tuples, sorted by smallest id)."""
    parent = {n: n for n in nodes}

    def find(n: int) -> int:
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for i, j in edges:
        if i in parent and j in parent:
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    comps: dict[int, list[int]] = {}
    for n in sorted(nodes):
        comps.setdefault(find(n), []).append(n)
    return sorted((tuple(c) for c in comps.values()), key=lambda c: c[0])




def derive_events(frames: Sequence[Mapping[int, PersonGeom]],
                  config: EventConfig = EventConfig()) -> EventResult:
    """Ground-truth events of a scene from its per-frame geometry.

    Parameters
    ----------
    frames : sequence of mappings
        ``frames[t]`` maps the id of every person present in frame ``t`` (0-based) to its
        :class:`PersonGeom`.
    config : EventConfig

    Returns
    -------
    EventResult
        Events sorted by frame, and the per-frame group states. The definitions are in
        the module docstring.
    """
    n = len(frames)
    K = config.group_frames
    run: dict[tuple[int, int], int] = {}
    groups: dict[int, set[int]] = {}
    next_gid = 1
    group_states: list[dict[int, GroupState]] = []
    grouping_frames: dict[tuple[int, int], list[int]] = {}
    occluded_frames: dict[int, list[int]] = {}
    occluders_at: dict[tuple[int, int], tuple[int, ...]] = {}
    hidden_at: dict[tuple[int, int], float] = {}
    occluded_sets: list[frozenset[int]] = []

    for t, geoms in enumerate(frames):
        ids = sorted(geoms)
        col: set[tuple[int, int]] = set()
        tch: set[tuple[int, int]] = set()
        for ai, i in enumerate(ids):
            for j in ids[ai + 1:]:
                if collide(geoms[i].ellipse, geoms[j].ellipse, config.safety_scale):
                    col.add((i, j))
                    if touch(geoms[i].full, geoms[j].full, config.touch_gap):
                        tch.add((i, j))
        run = {p: run.get(p, 0) + 1 for p in tch}

        # existing groups: drop absent members and members that no longer collide
        states: dict[int, GroupState] = {}
        for gid in sorted(groups):
            members = sorted(m for m in groups[gid] if m in geoms)
            changed = True
            while changed:
                changed = False
                for m in list(members):
                    if not any((min(m, o), max(m, o)) in col for o in members if o != m):
                        members.remove(m)
                        changed = True
            if len(members) < 2:
                del groups[gid]
                continue
            groups[gid] = set(members)
            comps = [c for c in _components(members, tch) if len(c) >= 2]
            main = max(comps, key=lambda c: (len(c), -c[0])) if comps else ()
            states[gid] = GroupState(tuple(members), tuple(m for m in members if m not in main))
        # formation and joining after K frames of one blob
        for i, j in sorted(p for p, r in run.items() if r >= K):
            gi = next((g for g, s in states.items() if i in s.members), None)
            gj = next((g for g, s in states.items() if j in s.members), None)
            if gi is None and gj is None:
                gid, next_gid = next_gid, next_gid + 1
                groups[gid] = {i, j}
                states[gid] = GroupState((i, j))
            elif (gi is None) != (gj is None):
                g, newcomer, member = (gj, i, j) if gi is None else (gi, j, i)
                if member in states[g].splitting:
                    continue
                groups[g].add(newcomer)
                s = states[g]
                states[g] = GroupState(tuple(sorted(s.members + (newcomer,))), s.splitting)
        group_states.append(dict(sorted(states.items())))

        for p in sorted(col):
            same = any(p[0] in s.members and p[1] in s.members for s in states.values())
            if not same:
                grouping_frames.setdefault(p, []).append(t)
        now: set[int] = set()
        for i in ids:
            g = geoms[i]
            hidden = g.hidden_fraction
            was = t > 0 and i in occluded_sets[t - 1]
            if hidden >= config.occlusion_min or (was and hidden >= config.occlusion_release):
                now.add(i)
                occluded_frames.setdefault(i, []).append(t)
                occluders_at[(i, t)] = g.occluders
                hidden_at[(i, t)] = hidden
        occluded_sets.append(frozenset(now))

    events: list[Event] = []
    # scene events
    all_ids = sorted({i for g in frames for i in g})
    for i in all_ids:
        present = [t for t in range(n) if i in frames[t]]
        for a, b in frame_runs(present):
            inside = [t for t in range(a, b + 1) if frames[t][i].inside]
            outside = [t for t in range(a, b + 1) if not frames[t][i].inside]
            for s, e in frame_runs(outside):
                if s == a:
                    events.append(Event(EventKind.ENTERING, s, (i,), end_frame=e))
                elif inside and inside[0] < s:
                    events.append(Event(EventKind.EXITING, s, (i,), end_frame=e))
    # interaction events
    for (i, j), fr in sorted(grouping_frames.items()):
        for s, e in frame_runs(fr):
            events.append(Event(EventKind.GROUPING, s, (i, j), end_frame=e))
    gids = sorted({g for st in group_states for g in st})
    for gid in gids:
        present = [t for t in range(n) if gid in group_states[t]]
        first, last = present[0], present[-1]
        everyone = sorted({m for t in present for m in group_states[t][gid].members})
        events.append(Event(EventKind.GROUP, first, tuple(everyone), group=gid, end_frame=last))
        for i in everyone:
            for kind in (EventKind.GROUPED, EventKind.SPLITTING):
                fr = []
                for t in present:
                    st = group_states[t][gid]
                    if i in st.members and ((i in st.splitting) == (kind == EventKind.SPLITTING)):
                        fr.append(t)
                for s, e in frame_runs(fr):
                    partners = tuple(m for m in group_states[s][gid].members if m != i)
                    events.append(Event(kind, s, (i,), partners, group=gid, end_frame=e))
        if last + 1 < n:
            final = group_states[last][gid].members
            if any(m in frames[last + 1] for m in final):
                events.append(Event(EventKind.DISSOLVING, last + 1, final, group=gid))
    # occlusion events
    for i, fr in sorted(occluded_frames.items()):
        for s, e in frame_runs(fr):
            partners = tuple(sorted({o for t in range(s, e + 1) for o in occluders_at[(i, t)]}))
            worst = max(hidden_at[(i, t)] for t in range(s, e + 1))
            events.append(Event(EventKind.OCCLUDED, s, (i,), partners, end_frame=e,
                                attributes=attrs({"max_hidden": f"{worst:.4f}"})))
            if e + 1 < n and i in frames[e + 1]:
                events.append(Event(EventKind.OCCLUSION_END, e + 1, (i,), partners))
    events.sort(key=lambda ev: (ev.frame, ev.kind.value, ev.targets, ev.partners,
                                -1 if ev.group is None else ev.group))
    return EventResult(tuple(events), tuple(group_states), tuple(occluded_sets))


def group_records(frames: Sequence[Mapping[int, PersonGeom]], result: EventResult, *,
                  first_frame: int = 0) -> list[TargetRecord]:
    """Per-frame ``Kind.GROUP`` records: box the union of the members' boxes, ellipse the
    moment-preserving ellipse of the union of their silhouettes, ``members`` the current
    members (attribute ``splitting`` lists the splitting ones)."""
    out: list[TargetRecord] = []
    for t, states in enumerate(result.groups):
        for gid, st in states.items():
            union = Mask.empty()
            x1 = y1 = np.inf
            x2 = y2 = -np.inf
            for m in st.members:
                full = frames[t][m].full
                union = union.union(full)
                bb = full.bounding_box()
                x1, y1 = min(x1, bb.x), min(y1, bb.y)
                x2, y2 = max(x2, bb.x + bb.w), max(y2, bb.y + bb.h)
            out.append(TargetRecord(
                frame=first_frame + t, target_id=gid, kind=Kind.GROUP,
                ellipse=ellipse_from_mask(union), box=Box.from_xyxy(x1, y1, x2, y2),
                members=st.members, source=Source.SYNTHETIC,
                attributes=attrs({"splitting": " ".join(map(str, st.splitting))})
                if st.splitting else ()))
    return out
