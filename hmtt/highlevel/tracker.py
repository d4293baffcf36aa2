"""High-level trackers (HLT): identities through grouping, splitting and occlusion (§5.5).

One :class:`HighLevelTracker` per sequence. Call :meth:`HighLevelTracker.validation` with the
frame's observations *before* the LLT bank updates (top-down validation, Algorithm 6), then
:meth:`HighLevelTracker.update` with the LLT result. Per frame (Fig. 5.26):

1. **Matching module** (§5.5.1–5.5.2): an HLT whose LLT has a validated observation is in
   *motion-based tracking* (MBT): position and shape from the LLT, appearance updated while
   the LLT is confirmed — unless the LLT's blob is only a part of the target (a new LLT on
   under half its usual silhouette area, or any LLT whose blob got much shorter:
   :meth:`HighLevelTracker._partial`), when ABT locates the target instead. A confirmed LLT without an HLT first tries to take over an existing
   single HLT without observation (identity recovery, §5.5.8, and multiple LLT correspondence,
   §5.5.9.2); otherwise a new HLT is instantiated — a *group* tracker when it lies over a
   collision zone of existing targets, else a single target (*entering*, or *appearing* when
   it comes out of a group).
2. **Appearance-based tracking** (ABT, §5.5.6) for single HLTs without observation: a bank of
   mean-shift runs, one per pool feature, fused robustly; models updated only when the fused
   estimate is still similar to them.
3. **Event management** (§5.5.7): collision map, interaction states (grouping, grouped,
   splitting), group trackers' membership and dissolution, occlusion inference, scene events.
4. Lost HLTs wait ``max_lost_frames`` for identity recovery; HLTs outside the ROI and its
   border are removed.

Single targets that entered together are tracked as one HLT; when a part of it splits off as
a separate confirmed blob, the HLT is recognised as a group (a group tracker is created over
it, the larger part keeps the HLT's id, the other is a new single HLT; Fig. 5.45). When that
HLT never interacted with anybody it had followed the group since it appeared, and
:attr:`HighLevelResult.regrouped` tells the caller to turn its past records into the group's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace as dc_replace
from enum import StrEnum

import numpy as np

from hmtt.annotations import EventKind
from hmtt.geometry import Box, Ellipse, Mask
from hmtt.highlevel.appearance import (N_FEATURES, ModelPool, feature_bins, hellinger,
                                       safety_ellipse, variance_ratio)
from hmtt.highlevel.association import shape_distance2
from hmtt.highlevel.config import HighLevelConfig
from hmtt.highlevel.interactions import (GroupState, InteractionState, SceneFacts,
                                         collision_pairs, update_interactions)
from hmtt.highlevel.meanshift import (MeanShiftResult, basin, bin_weights, combine_bin_weights,
                                      fuse_positions, mean_shift, weighted_model)
from hmtt.highlevel.scene import (SceneStatus, next_scene_status, occlusion_status,
                                  region_fractions)
from hmtt.highlevel.target_model import ring_histograms, target_histograms

_OBS_VAR = 4.0  # pixels², observation noise of a blob centre added to an LLT's position covariance
_AREA_MEMORY = 30  # frames of observed areas kept per HLT (split detection, Fig. 5.45)
_PARTIAL_NEW_LLT = 10  # an LLT younger than this (frames) may be only a part of its HLT's target
_CUT_SHARE = 0.95  # share inside given to a silhouette cut by the image border (not completely inside)
_INSIDE_SHARE = 0.97  # an ellipse with less of its area rasterised in the image sticks out of it


def _restart_areas(h: "_HLT") -> None:
    """The area history of an HLT that now follows one part of what it followed (Fig. 5.45):
    only its current silhouette."""
    h.areas = [float(h.mask.area)] if h.mask is not None else []
    h.area_ellipses = [h.ellipse] if h.mask is not None else []


def _stacked(a: Box, b: Box) -> bool:
    """Whether two boxes stand one above the other: their horizontal extents overlap by at
    least half the narrower one."""
    overlap = min(a.x + a.w, b.x + b.w) - max(a.x, b.x)
    return overlap >= 0.5 * min(a.w, b.w)


def _cut_by_border(box: Box, width: int, height: int) -> bool:
    """Whether a silhouette's bounding box touches the image border (the target is cut by
    it: partly outside the image)."""
    return box.x <= 0 or box.y <= 0 or box.x + box.w >= width or box.y + box.h >= height

__all__ = ["Mode", "HLTSnapshot", "HLTEvent", "HighLevelResult", "HighLevelTracker"]


class Mode(StrEnum):
    """Operation mode of an HLT (§5.5.1)."""

    MBT = "mbt"  # motion-based: an LLT with a validated observation
    ABT = "abt"  # appearance-based: mean-shift
    GROUP = "group"  # a group tracker (rectangle from the detection, no appearance model)


@dataclass(frozen=True, slots=True)
class HLTSnapshot:
    """One HLT after a frame.

    ``ellipse`` and ``box`` in pixels; ``members`` of a group; ``interaction`` its three bits
    and partners; ``tracked`` False when lost (no LLT and no confident ABT); ``updating``
    whether its appearance was updated this frame; ``llts`` its low-level trackers.
    """

    hlt_id: int
    is_group: bool
    ellipse: Ellipse
    box: Box
    mode: Mode
    tracked: bool
    members: tuple[int, ...]
    interaction: InteractionState
    occluded: bool
    scene: SceneStatus
    updating: bool
    llts: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class HLTEvent:
    """An event of the Table 6.5 vocabulary at a frame."""

    kind: EventKind
    frame: int
    targets: tuple[int, ...]
    partners: tuple[int, ...] = ()
    group: int | None = None
    end_frame: int | None = None  # last frame of an interval event (``group``)


@dataclass(frozen=True, slots=True)
class HighLevelResult:
    """Output of one frame: the live HLTs (by id) and the events of the frame."""

    frame: int
    trackers: tuple[HLTSnapshot, ...]
    events: tuple[HLTEvent, ...]
    # (single HLT id, group HLT id, first frame): a group revealed by a split (Fig. 5.45)
    # over a single HLT that had followed the pair since it appeared; that HLT's records
    # from the first frame up to the previous frame were the group's
    regrouped: tuple[tuple[int, int, int], ...] = ()


@dataclass
class _HLT:
    hlt_id: int
    is_group: bool
    ellipse: Ellipse
    box: Box
    created: int
    llts: set[int] = field(default_factory=set)
    origin_llt: int | None = None  # the LLT it was instantiated from
    fragment_llts: set[int] = field(default_factory=set)  # LLTs taken as fragments of its person (_fragment_host)
    pool: ModelPool | None = None
    members: set[int] = field(default_factory=set)
    interaction: InteractionState = field(default_factory=InteractionState)
    occluded: bool = False
    scene: SceneStatus = SceneStatus.ENTERING
    mode: Mode = Mode.MBT
    tracked: bool = True
    updating: bool = False
    observed: bool = False  # a validated observation this frame
    abt_frames: int = 0
    lost_frames: int = 0
    lost_interacting: bool = False  # it was grouping, grouped or splitting when it got lost
    confident_updates: int = 0
    from_split: bool = False
    velocity: tuple[float, float] = (0.0, 0.0)
    areas: list[float] = field(default_factory=list)  # observed silhouette areas, last frames
    area_ellipses: list[Ellipse] = field(default_factory=list)  # the ellipse of each of those frames
    last_distance: float = 0.0
    mask: Mask | None = None  # silhouette of the frame's observation
    last_mask: Mask | None = None  # silhouette of the last observation
    revealed: bool = False  # a group tracker revealed by a split (Fig. 5.45), without LLT
    members_ever: set[int] = field(default_factory=set)  # a group's members over its lifetime
    interacted: bool = False  # ever grouping, grouped or splitting with another HLT
    entered: int | None = None  # frame of its entering event, if it entered


class HighLevelTracker:
    """The high level of the architecture (§5.5). See the module docstring for the cycle.

    Parameters
    ----------
    config : HighLevelConfig
    roi, roi_border : (H, W) bool, optional
        The ROI and the ROI grown by the security border (default: the whole image).
    """

    def __init__(self, config: HighLevelConfig | None = None, *, roi: np.ndarray | None = None,
                 roi_border: np.ndarray | None = None) -> None:
        self.config = config or HighLevelConfig()
        self._roi = roi
        self._roi_border = roi_border if roi_border is not None else roi
        self._hlts: dict[int, _HLT] = {}
        self._llt_owner: dict[int, int] = {}  # LLT id -> HLT id
        self._next_id = 1
        self._regrouped: list[tuple[int, int, int]] = []  # this frame's (single, group, first frame)
        self._live_llts: dict = {}  # this frame's LLTs by id
        self._frame = -1
        self._interactions: dict[int, InteractionState] = {}
        self._grouping_pairs: set[tuple[int, int]] = set()
        self._pending_splits: dict[int, HLTEvent] = {}  # target -> its splitting event, not yet confirmed
        from scipy.stats import chi2

        self._shape_gate3 = float(chi2.ppf(self.config.association.shape_confidence, 3))

    # ------------------------------------------------------------------ top-down pathways
    def merge_observations(self, observations, width: int, height: int) -> tuple:
        """Top-down fragment merging (§5.5.9), run before :meth:`validation`: blobs whose
        centre lies inside a tracked single target's predicted ellipse (scaled by
        ``merge_scale``; the nearest target in normalised radius when several contain it)
        and that are smaller than ``split_min_area`` of that target's area are fragments of
        it (a head or the legs cut off by the segmentation): they are merged with the
        largest blob of that target into one observation. A blob at least that large, or
        one standing beside the largest blob rather than above or below it
        (:meth:`_side_by_side`), is kept apart, so a person splitting off a target that
        entered with others still reveals the group (Fig. 5.45). Returns the observations
        (Blob) in their order, a merged blob taking the place of its largest part."""
        obs = tuple(observations)
        cfg = self.config
        singles = [h for h in self._hlts.values() if not h.is_group and h.tracked]
        if not cfg.merge_fragments or len(obs) < 2 or not singles:
            return obs
        from hmtt.detection.blobs import blob_from_mask

        preds = [self._predicted(h) for h in singles]
        scaled = [Ellipse(e.cx, e.cy, e.major * cfg.merge_scale, e.minor * cfg.merge_scale,
                          e.angle) for e in preds]
        owner: dict[int, list[int]] = {}
        for j, b in enumerate(obs):
            r2 = [float(e.normalised_radius2(b.ellipse.cx, b.ellipse.cy)) for e in scaled]
            k = int(np.argmin(r2))
            if r2[k] <= 1.0:
                owner.setdefault(k, []).append(j)
        replace: dict[int, object] = {}
        drop: set[int] = set()
        for k, js in owner.items():
            if len(js) < 2:
                continue
            main = max(js, key=lambda j: (obs[j].area, -j))
            limit = cfg.split_min_area * max(preds[k].area, 1.0)
            # a part cut off a person (head, legs) lies within its horizontal extent; a
            # blob beside the main one is another person moving away (Fig. 5.45)
            frags = [j for j in js if j != main and obs[j].area < limit
                     and not self._side_by_side(obs[j].mask, obs[main].mask)]
            if not frags:
                continue
            m = obs[main].mask
            for j in frags:
                m = m.union(obs[j].mask)
            merged = blob_from_mask(m, label=obs[main].label)
            if merged is None:
                continue
            replace[main] = merged
            drop.update(frags)
        if not replace:
            return obs
        return tuple(replace.get(j, b) for j, b in enumerate(obs) if j not in drop)

    def validation(self, observations, width: int, height: int) -> dict[int, list[int]]:
        """Algorithm 6 (§5.5.9.1), run before the LLT bank: which observations must not be
        validated for which LLTs. An observation covering two or more tracked targets is
        validated only for group LLTs (never for a single target's); one covering one target
        or fewer is not validated for a group's LLTs. The support map holds the tracked
        targets; the occluded members of a live group tracker, lost by ABT, grouped in it or
        already splitting from it as the group missed an observation (§5.5.7.2: the target
        is still there, behind its partners; it counts while its status holds, up to
        ``group_memory`` frames); and, for ``support_memory`` frames, any target ABT lost
        while interacting (one hidden as the blobs merge, before a group tracker holds it
        or before it is flagged occluded). An occluded target outside any group does not
        count: its last position goes stale, and would refuse the blob of whoever walks
        there to that person's LLT."""
        out: dict[int, list[int]] = {}
        singles = [h for h in self._hlts.values() if self._in_support_map(h)]
        for j, blob in enumerate(observations):
            under = self._targets_under(blob.mask, singles, width, height)
            if len(under) >= 2:
                refuse = [l for h in singles for l in h.llts]
            else:
                refuse = [l for h in self._hlts.values() if h.is_group for l in h.llts]
            if refuse:
                out[j] = sorted(refuse)
        return out

    def _in_support_map(self, h: _HLT) -> bool:
        """Whether single target ``h`` counts in Algorithm 6's support map (see
        :meth:`validation`)."""
        cfg = self.config
        return not h.is_group and (
            h.tracked
            or (h.occluded and self._member_of(h) is not None and h.lost_frames <= cfg.group_memory)
            or (h.lost_interacting and h.lost_frames <= cfg.support_memory))

    def _targets_under(self, mask: Mask, hlts, width: int, height: int) -> list[int]:
        """Those of the single targets ``hlts`` whose predicted ellipse is covered by
        ``mask`` for at least the support share (the support-map count of Algorithm 6)."""
        under = []
        bb = mask.bounding_box()
        for h in hlts:
            e = self._predicted(h)
            eb = e.bounding_box()
            if (eb.x > bb.x + bb.w or bb.x > eb.x + eb.w or eb.y > bb.y + bb.h
                    or bb.y > eb.y + eb.h):
                continue
            em = e.to_mask(width, height)
            if em.area == 0:
                continue
            if em.intersection(mask).area >= self.config.support_overlap * em.area:
                under.append(h.hlt_id)
        return under

    @staticmethod
    def _predicted(h: _HLT) -> Ellipse:
        vx, vy = h.velocity
        e = h.ellipse
        return Ellipse(e.cx + vx, e.cy + vy, e.major, e.minor, e.angle)

    # ------------------------------------------------------------------ the cycle
    def update(self, image: np.ndarray, frame: int, llt_result, *, foreground: np.ndarray | None,
               background: np.ndarray | None) -> HighLevelResult:
        """Process one frame.

        Parameters
        ----------
        image : (H, W, 3) uint8 RGB frame
        frame : the frame number
        llt_result : :class:`hmtt.lowlevel.tracker.LowLevelResult` of this frame
        foreground : (H, W) bool fused foreground mask (motion cue), or None
        background : (H, W, 3) uint8 learnt background image (bin weighting), or None
        """
        cfg = self.config
        self._frame = frame
        h_img, w_img = image.shape[:2]
        if self._roi is None:
            self._roi = np.ones((h_img, w_img), bool)
            self._roi_border = self._roi
        events: list[HLTEvent] = []
        for h in self._hlts.values():
            h.observed = False
            h.updating = False
            h.mask = None
        live = {t.track_id: t for t in llt_result.tracks}
        self._live_llts = live
        # forget removed LLTs
        for t in llt_result.removed:
            owner = self._llt_owner.pop(t.track_id, None)
            if owner is not None and owner in self._hlts:
                self._disown(self._hlts[owner], t.track_id)
        for lid in list(self._llt_owner):
            if lid not in live:
                hid = self._llt_owner.pop(lid)
                if hid in self._hlts:
                    self._disown(self._hlts[hid], lid)
        self._release_fragments(live)

        # 1. matching module: MBT for HLTs whose LLT has an observation (§5.5.2)
        for hid, h in sorted(self._hlts.items()):
            best = self._matching_llt(h, live, w_img, h_img)
            if best is not None:
                self._motion_update(h, best, image, foreground)

        # 2. new confirmed LLTs without an HLT
        for t in sorted(llt_result.confirmed, key=lambda t: t.track_id):
            if t.track_id in self._llt_owner or t.observation is None:
                continue
            self._new_confirmed_llt(t, image, foreground, events)

        # 3. ABT for single HLTs without an observation (§5.5.6)
        for hid, h in sorted(self._hlts.items()):
            if h.observed:
                continue
            if h.is_group:
                h.mode = Mode.GROUP
                continue
            self._appearance_track(h, image, foreground, background)

        # 4. event management (§5.5.7)
        self._event_management(image, events)
        self._scene_events(events)
        snaps = tuple(self._snapshot(h) for _, h in sorted(self._hlts.items()))
        events.sort(key=lambda e: (e.kind.value, e.targets, e.partners))
        regrouped, self._regrouped = tuple(self._regrouped), []
        return HighLevelResult(frame, snaps, tuple(events), regrouped)

    # ------------------------------------------------------------------ MBT
    def _matching_llt(self, h: _HLT, live, width: int, height: int):
        """The LLT whose observation updates ``h`` this frame (§5.5.2), or None: of its
        LLTs with an observation, confirmed first, then the best fit (lowest d²; ties: the
        lowest LLT id); an HLT with several LLTs (merged parts) takes the first that is not
        just a part of its target (:meth:`_partial`), else that best one."""
        ids = [lid for lid in sorted(h.llts) if lid in live and live[lid].observation is not None]
        if not ids:
            return None
        # its fragments' LLTs (_fragment_host) after the others
        ids.sort(key=lambda lid: (lid not in h.fragment_llts, live[lid].confirmed,
                                  -(live[lid].d2 or 0.0)), reverse=True)  # stable
        cands = [live[lid] for lid in ids]
        return next((t for t in cands if not self._partial(h, t, width, height)), cands[0])

    def _partial(self, h: _HLT, t, width: int, height: int) -> bool:
        """Whether LLT ``t``'s blob is only a part of single HLT ``h``'s target (a head or
        the legs the segmentation kept), when not cut by the image border (a target leaving
        shrinks for real): much smaller than the target's recent silhouettes (a new LLT's,
        or any after ABT), or, from any LLT, shorter than ``partial_major`` × their median
        major axis (camouflage took the legs: the blob compacts, so its area need not fall);
        a fragment LLT's (:meth:`_fragment_host`) always while there is no history to
        judge. Never once the HLT has been in ABT for ``max_abt_frames`` − 1 frames: a
        person whose size changed for good (walking away, sitting down) would otherwise stay
        "partial" until ABT alone loses it, and its own LLT would start a new identity."""
        if h.is_group or t.blob is None:
            return False
        if self._patience_out(h):
            return False  # one frame before ABT alone would lose it: its LLT is the target now
        fragment = t.track_id in h.fragment_llts
        if len(h.areas) < 3:
            return fragment
        if _cut_by_border(t.blob.box, width, height):
            return False
        shrink = self.config.partial_major
        if shrink and h.area_ellipses:
            major = t.ellipse.major / float(np.median([e.major for e in h.area_ellipses]))
            if major < shrink:
                return True  # shorter than the person: a part, even on its own established LLT
        if h.abt_frames == 0 and t.age >= _PARTIAL_NEW_LLT and not fragment:
            # its own established LLT (a fragment's never is): the target's blob changed
            return False
        return t.blob.area < 0.5 * float(np.median(h.areas))

    def _patience_out(self, h: _HLT) -> bool:
        """Whether ``h`` has been in ABT so long that one more frame would lose it (the
        limit of :meth:`_partial`)."""
        return h.abt_frames >= self.config.max_abt_frames - 1

    def _motion_update(self, h: _HLT, t, image: np.ndarray, foreground) -> None:
        if self._partial(h, t, image.shape[1], image.shape[0]):
            return  # not the whole target: ABT locates it this frame (its LLT stays)
        stale = self._patience_out(h)  # not partial for that reason: its history is stale
        prev = h.ellipse
        h.ellipse = t.ellipse
        h.box = t.box if not h.is_group else (t.blob.box if t.blob is not None else t.box)
        if not h.is_group and h.fragment_llts and self.config.fragment_box:
            h.box = self._person_box(h, t)
        h.velocity = (float(t.state[1]), float(t.state[3]))
        h.observed = True
        h.tracked = True
        h.lost_frames = 0
        h.abt_frames = 0
        h.mask = t.blob.mask if t.blob is not None else None
        h.last_mask = h.mask
        h.areas = (h.areas + [float(h.mask.area if h.mask is not None else t.ellipse.area)]
                   )[-_AREA_MEMORY:]
        h.area_ellipses = (h.area_ellipses + [t.ellipse])[-_AREA_MEMORY:]  # same frames
        if stale:  # the sizes it was judged against are gone: start again from this one
            _restart_areas(h)
        if h.is_group:
            h.mode = Mode.GROUP
            return
        h.mode = Mode.MBT
        if t.confirmed and h.pool is not None:
            self._update_appearance(h, image, foreground, silhouette=self._silhouette_full(
                h.mask, image.shape[1], image.shape[0]))
        del prev

    def _person_box(self, h: _HLT, t) -> Box:
        """The box of single HLT ``h``'s person this frame: its observing LLT ``t``'s box
        joined with the boxes of its fragment LLTs (:meth:`_fragment_host`) observed this
        frame that stand one above the other with ``t``'s (one HLT, several LLTs of one
        person, §5.5.9.2; the parts of a silhouette cut by camouflage, as the top-down
        fragment merging of §5.5.9 joins those inside the ellipse). The LLTs' boxes (their
        filtered ellipses' bounds, as every HLT box in MBT), not the blobs'. Only the box: the
        ellipse, silhouette and appearance stay ``t``'s, the part the HLT follows (its
        kernel in ABT)."""
        x0, y0, x1, y1 = t.box.xyxy
        for lid in sorted(h.fragment_llts):
            f = self._live_llts.get(lid)
            if f is None or lid == t.track_id or f.observation is None or not _stacked(f.box, t.box):
                continue
            bx0, by0, bx1, by1 = f.box.xyxy
            x0, y0, x1, y1 = min(x0, bx0), min(y0, by0), max(x1, bx1), max(y1, by1)
        return Box.from_xyxy(x0, y0, x1, y1)

    def _silhouette_full(self, mask: Mask | None, width: int, height: int) -> np.ndarray | None:
        return None if mask is None else mask.to_full(width, height)

    def _update_appearance(self, h: _HLT, image, foreground, *,
                           silhouette: np.ndarray | None) -> None:
        """Feature selection and model updating (§5.5.4–5.5.5) from the silhouette ∩ ellipse
        (``silhouette``: (H, W) bool or None for the whole ellipse), occluded parts left out,
        partners in the clutter class."""
        cfg = self.config
        hh, ww = image.shape[:2]
        sil = silhouette
        excluded = self._occluded_area(h, ww, hh) if h.occluded else None
        pool = h.pool
        reselect = not pool.models or h.confident_updates % cfg.reselect_every == 0
        if not reselect:
            # between feature selections only the pool's models are updated (§5.5.5)
            feats = list(pool.features)
            hists = target_histograms(image, h.ellipse, silhouette=sil, excluded=excluded,
                                      features=feats, cfg=cfg.appearance)
            if hists.sum() == 0:
                return
            pool.update({f: hists[k] for k, f in enumerate(feats)})
        else:
            hists = target_histograms(image, h.ellipse, silhouette=sil, excluded=excluded,
                                      cfg=cfg.appearance)
            if hists.sum() == 0:
                return
            ring = ring_histograms(image, h.ellipse, exclude=foreground, cfg=cfg.appearance)
            if ring.sum() == 0:
                ring = ring_histograms(image, h.ellipse, cfg=cfg.appearance)
            partners = [self._partner_histograms(p, image) for p in self._partners(h)]
            ratios = variance_ratio(hists, ring, [p for p in partners if p is not None],
                                    cfg.appearance.llr_floor)
            pool.select(ratios)
            pool.update({f: hists[f] for f in pool.features})
        h.updating = True
        h.confident_updates += 1
        h.last_distance = 0.0

    def _partner_histograms(self, p: _HLT, image) -> np.ndarray | None:
        if p.is_group:
            return None
        return target_histograms(image, p.ellipse, silhouette=self._silhouette_full(
            p.mask, image.shape[1], image.shape[0]), cfg=self.config.appearance)

    def _partners(self, h: _HLT) -> list[_HLT]:
        return [self._hlts[i] for i in sorted(h.interaction.partners) if i in self._hlts]

    def _occluded_area(self, h: _HLT, width: int, height: int) -> np.ndarray:
        """The collision area with partners: pixels of the target's ellipse inside a
        partner's ellipse (§5.5.7.2)."""
        out = np.zeros((height, width), bool)
        mine = h.ellipse.to_mask(width, height)
        for p in self._partners(h):
            out |= mine.intersection(p.ellipse.to_mask(width, height)).to_full(width, height)
        return out

    # ------------------------------------------------------------------ instantiation
    def _new_confirmed_llt(self, t, image, foreground, events: list[HLTEvent]) -> None:
        cfg = self.config
        hh, ww = image.shape[:2]
        mask = t.blob.mask if t.blob is not None else t.ellipse.to_mask(ww, hh)
        in_roi, in_border = self._fractions(t.ellipse, mask)
        if in_roi <= 0:
            return  # an HLT needs an observation at least partly inside the ROI (§5.5.7.3)
        # targets under the blob, one pass for both uses below: those of Algorithm 6's
        # support map, and for group instantiation the tracked ones and those lost a few
        # frames ago while interacting (an ABT that lost its target inside a group is still
        # in the group; one lost alone, often a fragment, may be anywhere and makes no group)
        def for_group(h: _HLT) -> bool:
            return h.tracked or (h.lost_interacting and h.lost_frames <= cfg.group_memory)

        support = {hid for hid, h in self._hlts.items() if self._in_support_map(h)}
        singles = [h for h in self._hlts.values() if not h.is_group and (
            for_group(h) or h.hlt_id in support)]
        covered = self._targets_under(mask, singles, ww, hh)
        # (a) identity recovery: an existing single HLT without observation near this LLT,
        # whose shape and appearance agree (§5.5.8) -- unless the LLT lies over targets
        # that were interacting with one another: a collision zone, whose LLT is a group
        # tracker (b); the thesis recovers only targets not colliding with the candidate
        zone = self._interacting([i for i in covered if i in support])
        # no identity recovery from far away for an LLT that lies on a target whose own LLT
        # is still there (the host of multiple LLT correspondence, §5.5.9.2): the LLT is
        # another view of that target, not another lost target come back
        host = self._host(t)  # the target the LLT lies on, if one: (a) and (c) below
        target = None if zone else self._recover(t, image, mask, not self._llt_host(host))
        if target is not None:
            self._attach(self._hlts[target], t, image, foreground)
            return
        under = [i for i in covered if for_group(self._hlts[i])]
        colliding = self._colliding(under)
        parts = self._parts_of_one(under, colliding)
        # (b) over a collision zone of two or more targets: a group tracker (§5.5.2); an
        # existing group tracker without observation that holds some of them continues with
        # this LLT and takes the others in (a person joining a group; groups never merge).
        # Targets under the blob that collide with none of the others are no collision zone:
        # when they also stand one above the other they are parts of one person (head and
        # feet HLTs of a fragmented silhouette) and make no group (a blob bridging people
        # side by side still makes one)
        if len(under) >= 2 and not parts:
            if len(colliding) >= 2:
                under = colliding
            for gid, g in sorted(self._hlts.items()):
                if g.is_group and not g.revealed and not g.observed and g.members & set(under):
                    g.members |= set(under)
                    g.members_ever |= set(under)
                    self._attach(g, t, image, foreground)
                    return
            g = self._create(t, is_group=True)
            g.members = set(under)
            g.members_ever = set(under)
            g.mode = Mode.GROUP
            return
        # (c) multiple LLT correspondence (§5.5.9.2): the LLT lies inside one tracked single
        # target and no other target claims it; a part large enough to split off a target in
        # MBT that is not interacting reveals a group (Fig. 5.45)
        parent = self._split_parent(t, mask)
        host = host if parent is None else None
        if host is None and parent is None:
            host = self._covered_target(under, parts)
            if host is not None:  # the other parts of that person merge into it
                self._merge_parts(host, [pid for pid in under if pid != host], events)
        if host is None and parent is None:
            host = self._fragment_host(mask)
            if host is not None:
                self._hlts[host].fragment_llts.add(t.track_id)
        if host is not None:
            self._attach(self._hlts[host], t, image, foreground)
            return
        if mask.area < cfg.min_hlt_area * ww * hh:
            return  # too small to be a person: wait (the LLT stays without an HLT, §5.5.2)
        h = self._create(t, is_group=False)
        h.pool = ModelPool(cfg.appearance)
        if parent is not None:
            h.from_split = True
        self._update_appearance(h, image, foreground, silhouette=mask.to_full(ww, hh))
        h.scene = next_scene_status(None, in_roi, in_border, from_split=h.from_split,
                                    cfg=cfg.scene)
        # entering / appearing are dated from the first frame of the LLT that revealed the
        # target (its blob's first detection): the HLT only exists once the LLT is
        # confirmed, a few frames later, but the target entered (appeared) when it was seen
        start = min(int(t.first_frame), self._frame)
        if h.scene == SceneStatus.ENTERING:
            h.entered = start
            events.append(HLTEvent(EventKind.ENTERING, start, (h.hlt_id,)))
        elif h.scene == SceneStatus.APPEARING:
            events.append(HLTEvent(EventKind.APPEARING, start, (h.hlt_id,)))
        else:
            events.append(HLTEvent(EventKind.OBSERVED, self._frame, (h.hlt_id,)))
        if parent is not None:
            self._reveal_group(parent, h, image, foreground, events)

    def _interacting(self, under: list[int]) -> bool:
        """Whether the targets ``under`` a new LLT's blob -- those of the support map
        (:meth:`_in_support_map`: tracked, occluded in a group, or just lost while
        interacting) -- are two or more, each interacting (§5.5.7.1: grouping, grouped or
        splitting) with another of them at the last frame: the blob is their collision zone
        (§5.5.2), for a group tracker (a new one, or their group continuing), not a target
        to recover (§5.5.8 recovers lost targets that do not collide with the candidate)."""
        if len(under) < 2:
            return False
        states = self._interactions
        return all(i in states and any(o in states[i].partners for o in under if o != i)
                   for i in under)

    def _split_parent(self, t, mask: Mask) -> int | None:
        """The single HLT in MBT (now or until at most ``split_abt_frames`` ago) this
        confirmed LLT splits off (Fig. 5.45): one not in
        interaction with others, whose safety area holds the LLT's centre, whose current
        observation is another blob standing beside this person-sized one, and whose observed area was recently at least
        ``split_min_area`` larger than now by the new part's size (it was following several
        people; the LLT's centre in its safety area now or when its area peaked) — or whose
        ellipse still holds the new part of a substantial size."""
        cfg = self.config
        x, y = t.ellipse.cx, t.ellipse.cy
        for hid, h in sorted(self._hlts.items()):
            # in MBT now, or -- a target that never met anybody, so perhaps people who
            # entered together -- until a few frames ago: its blob may have split into parts
            # that were all outside its gate and are only now confirmed LLTs (``now`` = 0)
            if h.is_group or h.pool is None or h.interaction.is_grouped \
                    or h.interaction.is_grouping or not h.areas:
                continue
            fresh = (not h.observed and not h.interacted and h.abt_frames <= cfg.split_abt_frames
                     and h.lost_frames <= cfg.split_abt_frames and h.last_mask is not None
                     and self._parts_under(h) >= 2)
            if not (h.observed or fresh):
                continue
            if not self._apart(t, h):
                continue
            if h.observed and not self._side_by_side(mask, h.mask):
                continue
            if not h.observed and not (mask.bounding_box().w
                                       <= 0.75 * h.last_mask.bounding_box().w):
                continue  # a part of the lost blob is narrower than the people it held
            if mask.area < cfg.min_hlt_area * self._roi.size:
                continue  # not person-sized: a fragment
            inside = float(h.ellipse.normalised_radius2(x, y)) <= 1.0
            near = float(safety_ellipse(h.ellipse, cfg.appearance).normalised_radius2(x, y)) <= 1.0
            k = int(np.argmax(h.areas))
            peak, now = h.areas[k], (h.areas[-1] if h.observed else 0.0)
            if inside and mask.area >= cfg.split_min_area * max(h.ellipse.area, 1.0):
                return hid
            # near the target now, or near where it was when it covered the most: its LLT may
            # already follow the other part (the first to split off a pair that entered
            # together, Fig. 5.45)
            near = near or float(safety_ellipse(
                h.area_ellipses[k], cfg.appearance).normalised_radius2(x, y)) <= 1.0
            if near and peak - now >= 0.5 * mask.area and mask.area >= cfg.split_min_area * peak:
                return hid
        return None

    def _parts_under(self, h: _HLT) -> int:
        """LLTs (tentative or confirmed) of no other HLT whose centre lies in ``h``'s last
        observed box: two or more where its blob was are the parts of a split."""
        return sum(1 for lid, t in self._live_llts.items()
                   if self._llt_owner.get(lid, h.hlt_id) == h.hlt_id
                   and h.box.contains(t.ellipse.cx, t.ellipse.cy))

    @staticmethod
    def _side_by_side(a: Mask, b: Mask | None) -> bool:
        """Whether two silhouettes stand side by side rather than one above the other: their
        horizontal extents overlap by less than half the narrower one. People are upright,
        so a part of the same person cut off by the segmentation (head, legs) lies within
        the person's horizontal extent, while a person splitting off a group moves aside."""
        if b is None or a.area == 0 or b.area == 0:
            return True
        return not _stacked(a.bounding_box(), b.bounding_box())

    def _parts_of_one(self, ids: list[int], colliding: list[int] | None = None) -> bool:
        """Whether the targets ``ids`` (two or more) look like parts of one person: no two
        collide (§5.5.7.1; ``colliding``: :meth:`_colliding` of ``ids`` if already known)
        and each pair stands one above the other (their predicted ellipses' horizontal
        extents overlap by at least half the narrower one)."""
        if len(ids) < 2:
            return False
        if (self._colliding(ids) if colliding is None else colliding):
            return False
        boxes = [self._predicted(self._hlts[i]).bounding_box() for i in ids]
        return all(_stacked(boxes[a], boxes[b]) for a in range(len(boxes))
                   for b in range(a + 1, len(boxes)))

    def _attach(self, h: _HLT, t, image, foreground) -> None:
        """Make LLT ``t`` one of ``h``'s low-level trackers; MBT from it unless ``h`` already
        has an observation this frame."""
        h.llts.add(t.track_id)
        self._llt_owner[t.track_id] = h.hlt_id
        if not h.observed:
            self._motion_update(h, t, image, foreground)

    def _host(self, t) -> int | None:
        """The single HLT, tracked or lost for at most ``group_memory`` frames (it stays where
        it was last seen), whose ellipse (its safety area while entering) holds the LLT's
        centre
        or whose centre lies in the LLT's position gate, when exactly one does
        and no group tracker it is not a member of holds it too (the gate of multiple LLT
        correspondence, Fig. 5.50; a member splitting off its group is found here)."""
        x, y = t.ellipse.cx, t.ellipse.cy
        memory = self.config.group_memory

        def region(h: _HLT) -> Ellipse:
            # a target still entering grows and moves into the image fast: its safety area
            return (safety_ellipse(h.ellipse, self.config.appearance)
                    if h.scene == SceneStatus.ENTERING else h.ellipse)

        # the new LLT's position gate (its covariance plus the observation noise, χ²₂ at the
        # correspondence confidence): an HLT whose centre falls in it corresponds (Fig. 5.50)
        from scipy.stats import chi2

        P = t.covariance[np.ix_([0, 2], [0, 2])] + np.eye(2) * _OBS_VAR
        Pinv = np.linalg.inv(P)
        gate2 = chi2.ppf(self.config.association.llt_confidence, 2)

        def in_gate(h: _HLT) -> bool:
            d = np.array([h.ellipse.cx - x, h.ellipse.cy - y])
            return float(d @ Pinv @ d) <= gate2

        inside = [hid for hid, h in sorted(self._hlts.items()) if not h.is_group
                  and (h.tracked or h.lost_frames <= memory)
                  and (float(region(h).normalised_radius2(x, y)) <= 1.0 or in_gate(h))]
        if len(inside) != 1 or self._in_foreign_group(inside[0], x, y):
            return None  # none, several, or inside another group's area: ambiguous
        return inside[0]

    @staticmethod
    def _disown(h: _HLT, lid: int) -> None:
        h.llts.discard(lid)
        h.fragment_llts.discard(lid)

    def _fragment_of(self, h: _HLT, box: Box, area: float) -> bool:
        """Whether a blob of bounding box ``box`` and ``area`` pixels can be a fragment of
        single HLT ``h``'s person (:meth:`_fragment_host`): it stands one above the other
        with the HLT's box (:func:`_stacked`), at most ``fragment_gap`` × the box's height
        above or below it, and is smaller than ``split_min_area`` of the HLT's ellipse."""
        cfg = self.config
        hb = h.box
        if not _stacked(box, hb):
            return False
        gap = max(box.y - (hb.y + hb.h), hb.y - (box.y + box.h), 0.0)
        return (gap <= cfg.fragment_gap * hb.h
                and area < cfg.split_min_area * max(h.ellipse.area, 1.0))

    def _release_fragments(self, live) -> None:
        """Fragment LLTs whose observation no longer passes :meth:`_fragment_of` against
        their HLT (another person standing above or below it, or one that grew into a whole
        person) leave it before matching: they are new confirmed LLTs without an HLT again,
        and step 4 of the cycle decides (recovery, groups, a new HLT)."""
        for hid, h in sorted(self._hlts.items()):
            for lid in sorted(h.fragment_llts):
                t = live.get(lid)
                if t is None or t.observation is None or t.blob is None:
                    continue
                if not self._fragment_of(h, t.blob.box, float(t.blob.area)):
                    self._disown(h, lid)
                    if self._llt_owner.get(lid) == hid:
                        del self._llt_owner[lid]

    def _fragment_host(self, mask: Mask) -> int | None:
        """The one tracked single HLT whose person the new LLT's blob ``mask`` is a
        fragment of, or None: the blob stands one above the other with the HLT's box
        (within its horizontal extent, :func:`_stacked`), at most ``fragment_gap`` × the
        box's height above or below it, and is smaller than ``split_min_area`` of the HLT's
        ellipse (the legs or the head the segmentation cut off a camouflaged person, beyond
        the HLT's ellipse and the LLT's gate). An extension of multiple LLT correspondence
        (§5.5.9.2): "a LLT may be instantiated on a target already tracked" when camouflage
        parts the silhouette; the LLT joins that HLT instead of starting a second one. None
        when no HLT or several qualify, or a group tracker the HLT is not a member of holds
        the blob's centre."""
        if self.config.fragment_gap <= 0 or mask.area == 0:
            return None
        bb = mask.bounding_box()
        cx, cy = bb.x + 0.5 * bb.w, bb.y + 0.5 * bb.h
        found = [hid for hid, h in sorted(self._hlts.items())
                 if not h.is_group and h.tracked and h.pool is not None
                 and self._fragment_of(h, bb, float(mask.area))]
        if len(found) != 1 or self._in_foreign_group(found[0], cx, cy):
            return None
        return found[0]

    def _colliding(self, ids: list[int]) -> list[int]:
        """Those of ``ids`` whose safety area (§5.5.7.1), at the predicted position,
        overlaps another one's."""
        if len(ids) < 2:
            return []
        safety = {i: safety_ellipse(self._predicted(self._hlts[i]), self.config.appearance)
                  for i in ids}
        pairs = collision_pairs(safety)
        return [i for i in ids if pairs[i]]

    def _in_foreign_group(self, hid: int, x: float, y: float) -> bool:
        """Whether a group tracker that ``hid`` is not a member of holds the point in its box."""
        return any(g.is_group and hid not in g.members and g.box.contains(x, y)
                   for g in self._hlts.values())

    def _covered_target(self, under: list[int], parts: bool | None = None) -> int | None:
        """The one single target under the new LLT's blob (its predicted ellipse covered for
        the support share) when it has no observation and no group it is not a member of
        holds its centre: the LLT is a fuller view of the target that HLT was following on
        a fragment or by ABT (camouflage cuts a person into parts), so it continues that
        HLT even when its centre is off the HLT's small ellipse and gate (an extension of
        multiple LLT correspondence, §5.5.9.2). Several targets under the blob that collide
        with none of one another are parts of one person: the one with the most confident
        appearance updates (ties: the lowest id) is returned, and the caller merges the
        others into it. None when any of them is observed or inside a group it is not a
        member of. ``parts``: :meth:`_parts_of_one` of ``under`` if already known."""
        free = [self._hlts[i] for i in under]
        free = [h for h in free if not (h.is_group or h.observed or self._in_foreign_group(
            h.hlt_id, h.ellipse.cx, h.ellipse.cy))]
        if len(free) != len(under) or not free:
            return None
        if len(free) > 1 and not (self._parts_of_one(under) if parts is None else parts):
            return None
        # several parts of one person: the HLT with the most confident appearance updates
        return max(free, key=lambda h: (h.confident_updates, -h.hlt_id)).hlt_id

    def _apart(self, t, h: _HLT) -> bool:
        """Whether the new LLT's blob and the host's current observation are separate blobs
        (they are when the host's silhouette does not hold the new LLT's centre)."""
        if h.mask is None:
            return True
        m = h.mask
        x, y = int(round(t.ellipse.cx)) - m.x0, int(round(t.ellipse.cy)) - m.y0
        return not (0 <= y < m.bits.shape[0] and 0 <= x < m.bits.shape[1] and m.bits[y, x])

    def _fractions(self, ellipse: Ellipse, mask: Mask) -> tuple[float, float]:
        """Shares of a target inside the ROI and inside the ROI plus border; the parts of
        its ellipse beyond the image count as outside, and a silhouette touching the image
        border is cut by it, so not completely inside (§5.5.7.3)."""
        in_roi, in_border = region_fractions(mask, self._roi, self._roi_border)
        hh, ww = self._roi.shape
        if mask.area and _cut_by_border(mask.bounding_box(), ww, hh):
            in_roi, in_border = min(in_roi, _CUT_SHARE), min(in_border, _CUT_SHARE)
        bb = ellipse.bounding_box()
        if bb.x >= 0 and bb.y >= 0 and bb.x + bb.w <= ww and bb.y + bb.h <= hh:
            return in_roi, in_border  # wholly in the image
        # the share of its rasterised pixels inside the image, against the same raster
        # unclipped (an integer shift keeps the pixel-centre sampling); not against π·a·b:
        # a thin ellipse rasterises to a few % fewer pixels than its area
        clipped = ellipse.to_mask(ww, hh).area
        dx, dy = 1 - math.floor(bb.x), 1 - math.floor(bb.y)
        whole = Ellipse(ellipse.cx + dx, ellipse.cy + dy, ellipse.major, ellipse.minor,
                        ellipse.angle).to_mask(math.ceil(bb.w) + 3, math.ceil(bb.h) + 3).area
        share = min(clipped / whole, 1.0) if clipped > 0 and whole > 0 else 0.0
        if share < _INSIDE_SHARE:  # the ellipse sticks out of the image
            return in_roi * share, in_border * share
        return in_roi, in_border

    def _create(self, t, *, is_group: bool) -> _HLT:
        hid = self._next_id
        self._next_id += 1
        box = t.blob.box if (is_group and t.blob is not None) else t.box
        h = _HLT(hid, is_group, t.ellipse, box, self._frame, llts={t.track_id},
                 origin_llt=t.track_id)
        h.velocity = (float(t.state[1]), float(t.state[3]))
        h.observed = True
        h.mask = h.last_mask = t.blob.mask if t.blob is not None else None
        self._hlts[hid] = h
        self._llt_owner[t.track_id] = hid
        return h

    def _llt_host(self, hid: int | None) -> bool:
        """Whether the new LLT's host ``hid`` (:meth:`_host`: the one single HLT, tracked or
        just lost, whose ellipse or gate holds it) still has an LLT of its own and interacts
        with nobody: the case of multiple LLT correspondence (§5.5.9.2, Fig. 5.49: a second
        LLT instantiated on a target already tracked)."""
        if hid is None:
            return False
        h = self._hlts[hid]
        return bool(h.llts) and not h.interaction.partners

    def _recover(self, t, image, mask: Mask, lost: bool = True) -> int | None:
        """The single HLT (without observation) that this confirmed LLT continues, or None.

        Candidates: single HLTs with no observing LLT — tracked by ABT or lost — whose
        position is within ``recovery_distance·max(h, w)`` of the LLT (lost ones: anywhere),
        whose shape passes the gate of the LLT's innovation covariance on (h, w, θ), and
        whose learnt models pass the appearance gate (eq. 5.50) on the LLT's silhouette; the
        nearest in mean appearance distance wins (§5.5.8). ``lost``: False leaves lost HLTs
        out (the LLT lies on a target with an LLT of its own, :meth:`_llt_host`)."""
        cfg = self.config
        hh, ww = image.shape[:2]
        sil = mask.to_full(ww, hh)
        best: tuple[float, int] | None = None
        for hid, h in sorted(self._hlts.items()):
            if h.is_group or h.observed or h.pool is None or not h.pool.models:
                continue
            if not (h.tracked or lost):
                continue
            reach = cfg.recovery_distance * max(h.ellipse.major, h.ellipse.minor)
            dist = math.hypot(h.ellipse.cx - t.ellipse.cx, h.ellipse.cy - t.ellipse.cy)
            if h.tracked and dist > reach:
                continue
            if not self._shape_gate(h, t):
                continue
            feats = sorted(h.pool.models)
            cand = target_histograms(image, t.ellipse, silhouette=sil, features=feats,
                                     cfg=cfg.appearance)
            passed = []
            for k, f in enumerate(feats):
                mu, sigma, _ = h.pool.similarity_stats(f)
                d = float(hellinger(h.pool.histogram(f), cand[k]))
                if d < mu + cfg.association.appearance_gate * max(sigma, cfg.association.min_sigma):
                    passed.append(d)
            if len(passed) < cfg.association.min_features:
                continue
            score = float(np.mean(passed)) + (0.0 if h.tracked else 0.05)
            if best is None or score < best[0]:
                best = (score, hid)
        return None if best is None else best[1]

    def _shape_gate(self, h: _HLT, t) -> bool:
        """Shape gate of appearance association (§5.5.8): the HLT's axes and orientation
        against the LLT's, Mahalanobis in the LLT's innovation covariance on (h, w, θ) plus
        the observation noise, at the χ²₃ quantile ``shape_confidence``. Extension: the
        covariance also holds the variance of the HLT's own observed axes over its last
        frames — a tracker that followed fragments of varying size (camouflage, noise)
        knows its shape only that well — and the gate also passes against its typical
        (median-area) observed shape of those frames, as an HLT lost while being occluded
        keeps the shrunken ellipse of its last observations."""
        S = t.covariance[np.ix_([4, 6, 8], [4, 6, 8])] + np.diag([16.0, 16.0, 0.04])
        obs = (t.ellipse.major, t.ellipse.minor, t.ellipse.angle)
        shapes = [(h.ellipse.major, h.ellipse.minor, h.ellipse.angle)]
        if len(h.area_ellipses) >= 3:
            axes = np.array([(e.major, e.minor) for e in h.area_ellipses])
            S = S + np.diag([*axes.var(axis=0), 0.0])
            # its typical observed shape too (the median-area one of those frames): a
            # target lost while being occluded keeps the shrunken ellipse of its last frames
            k = int(np.argsort(axes[:, 0] * axes[:, 1])[len(axes) // 2])
            e = h.area_ellipses[k]
            shapes.append((e.major, e.minor, e.angle))
        return any(shape_distance2(sh, obs, S) < self._shape_gate3 for sh in shapes)

    def _reveal_group(self, parent_id: int, split: _HLT, image, foreground,
                      events: list[HLTEvent]) -> None:
        """A part split off a single HLT that was tracking several people who entered
        together (Fig. 5.45): the HLT is recognised as a group. A group tracker (group
        namespace) is created over it with the parent and the split part as members; the
        larger part keeps the parent's identity (and the LLT that follows it) and relearns its
        appearance from that part alone (its model mixed the members); the other part is a
        new *appearing* single target. (The thesis creates new
        single trackers for every part; keeping the parent's id for the part its LLT follows
        keeps that person's identity continuous.)"""
        parent = self._hlts[parent_id]
        g = _HLT(self._next_id, True, parent.ellipse, parent.box, self._frame)
        self._next_id += 1
        g.members = {parent_id, split.hlt_id}
        g.members_ever = set(g.members)
        g.mode = Mode.GROUP
        g.revealed = True
        self._hlts[g.hlt_id] = g
        if not parent.interacted and parent.created < self._frame:
            # it never met anybody: it followed the pair since it appeared, so its past
            # records were the group's (they entered together), and both were grouped in
            # it from then on
            g.created = parent.created
            self._regrouped.append((parent_id, g.hlt_id, parent.created))
            pair = (min(parent_id, split.hlt_id), max(parent_id, split.hlt_id))
            events.append(HLTEvent(EventKind.GROUPING, g.created, pair))
            for a, b in ((parent_id, split.hlt_id), (split.hlt_id, parent_id)):
                events.append(HLTEvent(EventKind.GROUPED, g.created, (a,), (b,), g.hlt_id))
            if parent.entered is not None and split.entered is None:
                # the part that split off entered with the HLT's other person(s), then
                split.entered = parent.entered
                events.append(HLTEvent(EventKind.ENTERING, parent.entered, (split.hlt_id,)))
        # both members are grouped in the revealed group now: the state machine takes them
        # through *splitting* (the group has no observation of its own) to single, as any
        # group that splits (Fig. 5.43), rather than into *grouping*
        for a, b in ((parent_id, split.hlt_id), (split.hlt_id, parent_id)):
            self._interactions[a] = InteractionState(group=g.hlt_id, grouped_with=frozenset({b}))
        # the pair has been interacting since before this frame: no new grouping stretch
        self._grouping_pairs.add((min(parent_id, split.hlt_id), max(parent_id, split.hlt_id)))
        parent.interacted = split.interacted = True
        if split.mask is not None and parent.mask is not None and split.mask.area > parent.mask.area:
            # the larger part keeps the parent's identity: it dominated the region the parent
            # tracked; the LLTs, regions and motion are exchanged, and the new target relearns
            for a in ("llts", "fragment_llts", "ellipse", "box", "mask", "velocity"):
                va, vb = getattr(parent, a), getattr(split, a)
                setattr(parent, a, vb)
                setattr(split, a, va)
            for lid in parent.llts:
                self._llt_owner[lid] = parent.hlt_id
            for lid in split.llts:
                self._llt_owner[lid] = split.hlt_id
            _restart_areas(split)
            split.pool = ModelPool(self.config.appearance)
            split.confident_updates = 0
            self._update_appearance(split, image, foreground, silhouette=self._silhouette_full(
                split.mask, image.shape[1], image.shape[0]))
        _restart_areas(parent)
        parent.pool = ModelPool(self.config.appearance)
        parent.confident_updates = 0
        parent.occluded = False
        self._update_appearance(parent, image, foreground, silhouette=self._silhouette_full(
            parent.mask, image.shape[1], image.shape[0]))

    # ------------------------------------------------------------------ ABT
    def _appearance_track(self, h: _HLT, image, foreground, background) -> None:
        """Multiple-cue mean-shift bank and robust fusion (§5.5.6)."""
        cfg = self.config
        ms = cfg.meanshift
        h.mode = Mode.ABT
        h.abt_frames += 1
        if h.pool is None or not h.pool.models:
            h.tracked = False
            self._lose(h)
            return
        hh, ww = image.shape[:2]
        start = self._predicted(h)
        x0, y0, x1, y1 = basin(start, ww, hh, ms.basin_margin)
        if x1 <= x0 or y1 <= y0:
            h.tracked = False
            self._lose(h)
            return
        window = image[y0:y1, x0:x1]
        pixel_w = np.ones((y1 - y0, x1 - x0))
        if cfg.motion_cues and foreground is not None:
            pixel_w = np.where(foreground[y0:y1, x0:x1], 1.0, ms.error_segmentation_rate)
        partners = self._partners(h)
        ys, xs = np.mgrid[y0:y1, x0:x1]
        for p in partners:  # spatial exclusion (§5.5.6.5)
            if p.is_group:
                continue
            inside = p.ellipse.contains(xs, ys)
            pixel_w = np.where(inside, pixel_w * ms.spatial_exclusion_rate, pixel_w)
        if h.occluded:  # occluded parts left out (§5.5.7.2)
            occ = self._occluded_area(h, ww, hh)[y0:y1, x0:x1]
            pixel_w = np.where(occ, 0.0, pixel_w)
        feats = list(h.pool.features)
        feats = [f for f in feats if f in h.pool.models]
        bins = feature_bins(window, cfg.appearance.n_bins, feats)
        results: list[MeanShiftResult] = []
        gates: list[tuple[float, float]] = []
        samples: list[int] = []
        bg_hists = (target_histograms(background, start, features=feats, cfg=cfg.appearance)
                    if cfg.bin_weighting and background is not None else None)
        for k, f in enumerate(feats):
            model = h.pool.histogram(f)
            if cfg.bin_weighting:
                ws = []
                if bg_hists is not None:
                    bw = bin_weights(bg_hists[k], ms.max_exclusion_background)
                else:
                    bw = np.ones_like(model)
                for p in partners:
                    if p.pool is not None and f in p.pool.models:
                        ws.append(bin_weights(p.pool.histogram(f), ms.max_exclusion_partner))
                model = weighted_model(model, combine_bin_weights(bw, ws))
            r = mean_shift(bins[k], model, start, pixel_weights=pixel_w, origin=(x0, y0),
                           n_bins=cfg.appearance.n_bins, cfg=ms)
            results.append(r)
            mu, sigma, n = h.pool.similarity_stats(f)
            gates.append((mu, sigma))
            samples.append(n)
        pos, keep = fuse_positions(results, gates, ms, samples=samples)
        if pos is None:
            # no run survived the gates: the target is not found; it stays where it was last
            # seen (no extrapolation, which would carry a lost target away) and its velocity
            # decays
            pos = (h.ellipse.cx, h.ellipse.cy)
            confident = False
            h.velocity = (0.5 * h.velocity[0], 0.5 * h.velocity[1])
        else:
            confident = True
            h.velocity = (0.7 * h.velocity[0] + 0.3 * (pos[0] - h.ellipse.cx),
                          0.7 * h.velocity[1] + 0.3 * (pos[1] - h.ellipse.cy))
        new = Ellipse(pos[0], pos[1], h.ellipse.major, h.ellipse.minor, h.ellipse.angle)
        h.ellipse = new
        h.box = new.bounding_box()
        # similarity at the fused position: update only when it is still good (§5.5.6.6)
        hists = target_histograms(image, new, excluded=(self._occluded_area(h, ww, hh)
                                                        if h.occluded else None),
                                  features=feats, cfg=cfg.appearance)
        dists = [float(hellinger(h.pool.histogram(f), hists[k])) for k, f in enumerate(feats)]
        h.last_distance = float(np.mean(dists)) if dists else 1.0
        good = confident and all(
            dists[k] < h.pool.similarity_stats(f)[0] + ms.appearance_gate *
            max(h.pool.similarity_stats(f)[1], ms.min_gate_sigma) for k, f in enumerate(feats)
            if k in keep)
        if confident and cfg.motion_cues and foreground is not None \
                and not self._may_be_hidden(h, new):
            # the motion cue must support an estimate of a target nobody hides (§5.5.6.3)
            m = new.to_mask(ww, hh)
            if m.area and float(foreground[m.y0:m.y0 + m.bits.shape[0],
                                           m.x0:m.x0 + m.bits.shape[1]][m.bits].mean()) \
                    < cfg.abt_min_foreground:
                confident = False
                good = False
        h.tracked = confident and h.abt_frames <= cfg.max_abt_frames
        if h.tracked:
            h.lost_frames = 0
        else:
            self._lose(h)
        if good and cfg.abt_updating:  # occluded parts are left out of it (§5.5.7.2)
            sil = foreground if (cfg.motion_cues and foreground is not None) else None
            self._update_appearance(h, image, foreground, silhouette=sil)

    def _may_be_hidden(self, h: _HLT, e: Ellipse) -> bool:
        """Whether a partner may hide the target at the ABT estimate ``e``: its centre lies
        inside a single partner's ellipse or inside the box of the group the target is
        grouped in. Elsewhere the target is in view, so the motion cue must support the
        estimate (§5.5.6.3) even while it interacts or is flagged occluded: an estimate that
        ran off its partners into a look-alike background is not a hidden target."""
        x, y = e.cx, e.cy
        g = self._group_of(h)
        if g is not None and g.box.contains(x, y):
            return True
        return any(float(p.ellipse.normalised_radius2(x, y)) <= 1.0
                   for p in self._partners(h) if not p.is_group)

    def _member_of(self, h: _HLT) -> "_HLT | None":
        """The live group tracker that lists ``h`` among its members while ``h`` is grouped
        in it or splitting from another of them. A hidden member's own state turns from
        grouped to splitting as soon as the group misses one observation (GR(¬OB),
        §5.5.7.1), but it is still behind its partners until the group tracker dissolves.
        The list alone is not enough: it is rebuilt only in frames where someone is
        grouped in the group, so a member that walked off (now single, or grouping with
        someone else) can stay listed while the others still collide."""
        st = h.interaction
        for gid, g in sorted(self._hlts.items()):
            if (g.is_group and h.hlt_id in g.members
                    and (st.group == gid or st.splitting & g.members)):
                return g
        return None

    def _group_of(self, h: _HLT) -> "_HLT | None":
        """The group tracker ``h`` is grouped in by its interaction state, if it still
        exists (a group dropped this frame leaves its id in the members' states)."""
        g = self._hlts.get(h.interaction.group) if h.interaction.group is not None else None
        return g if g is not None and g.is_group else None

    @staticmethod
    def _lose(h: _HLT) -> None:
        """One more frame without observation or confident ABT; the first one records
        whether the target was interacting then (its state is still last frame's)."""
        if h.lost_frames == 0:
            h.lost_interacting = any(h.interaction.bits)
        h.lost_frames += 1

    # ------------------------------------------------------------------ events
    def _event_management(self, image, events: list[HLTEvent]) -> None:
        cfg = self.config
        hh, ww = image.shape[:2]
        singles = {hid: h for hid, h in self._hlts.items() if not h.is_group}
        groups = {hid: h for hid, h in self._hlts.items() if h.is_group}
        safety = {hid: safety_ellipse(h.ellipse, cfg.appearance) for hid, h in singles.items()}
        collisions = collision_pairs(safety)
        over_group: dict[int, int | None] = {}
        for hid, h in singles.items():
            over_group[hid] = None
            for gid, g in sorted(groups.items()):
                if g.box.contains(h.ellipse.cx, h.ellipse.cy):
                    over_group[hid] = gid
                    break
        facts = SceneFacts(collisions, over_group,
                           {gid: GroupState(frozenset(g.members), g.observed)
                            for gid, g in groups.items()})
        states, ev = update_interactions(self._interactions, facts)
        self._interactions = states
        confirm = cfg.split_confirm_frames
        for kind, tid, partners, gid in ev:
            if kind == "grouping":
                continue
            e = HLTEvent(EventKind(kind), self._frame, (tid,), partners, gid)
            if kind == "splitting" and confirm > 1:
                self._pending_splits[tid] = e  # reported once the split has lasted
                continue
            pending = self._pending_splits.get(tid)
            if kind == "grouped" and pending is not None and pending.group == gid:
                # back in the same group before the split lasted: the group's observation
                # flickered; neither the splitting nor this grouped is an event
                del self._pending_splits[tid]
                continue
            events.append(e)
        for tid, e in sorted(self._pending_splits.items()):
            if self._frame - e.frame + 1 >= confirm or tid not in singles:
                events.append(e)
                del self._pending_splits[tid]
        # grouping is an event of a pair: one per stretch in which i and j interact —
        # grouping, grouped together or splitting from each other (the Table 6.5 form); a
        # pair that becomes grouped at once (a target joining a group takes every member as
        # a partner in the same frame) starts its stretch then
        pairs = {(min(i, j), max(i, j)) for i, st in states.items()
                 for j in st.partners}
        for pair in sorted(pairs - self._grouping_pairs):
            events.append(HLTEvent(EventKind.GROUPING, self._frame, pair))
        self._grouping_pairs = pairs
        for hid, h in singles.items():
            h.interaction = states.get(hid, InteractionState())
            h.interacted |= any(h.interaction.bits)
        # group membership and dissolution
        for gid, g in sorted(groups.items()):
            grouped = {hid for hid, s in states.items() if s.group == gid}
            if grouped:
                g.members = grouped | {m for m in g.members if m in singles and
                                       states.get(m, InteractionState()).is_splitting}
                g.members_ever |= g.members
            alive_members = {m for m in g.members if m in singles}
            still = any(collisions.get(m, frozenset()) & alive_members for m in alive_members)
            if not g.observed and not still:
                for m in sorted(alive_members):  # the split was real
                    if m in self._pending_splits:
                        events.append(self._pending_splits.pop(m))
                events.append(HLTEvent(EventKind.DISSOLVING, self._frame,
                                       tuple(sorted(alive_members)), (), gid))
                events.append(self._group_event(g, self._frame - 1))
                self._drop(gid)
        # occlusion inference (§5.5.7.2)
        for hid, h in singles.items():
            if h.pool is None or not h.pool.models:
                continue
            share = self._collision_share(h, ww, hh)
            f = h.pool.features[0] if h.pool.features else None
            mu, sigma = (h.pool.similarity_stats(f)[:2] if f in h.pool.models else (0.0, 0.0))
            was = h.occluded
            h.occluded = occlusion_status(was, share, h.last_distance, mu, sigma,
                                          can_update=h.updating, cfg=cfg.scene)
            if h.occluded and not was:
                partners = tuple(sorted(p.hlt_id for p in self._partners(h)))
                events.append(HLTEvent(EventKind.OCCLUDED, self._frame, (hid,), partners))
            elif was and not h.occluded:
                events.append(HLTEvent(EventKind.OCCLUSION_END, self._frame, (hid,)))

    def _collision_share(self, h: _HLT, width: int, height: int) -> float:
        partners = [p for p in self._partners(h) if not p.is_group]
        if not partners:
            return 0.0
        mine = h.ellipse.to_mask(width, height)
        if mine.area == 0:
            return 0.0
        cover = Mask.empty()
        for p in partners:
            cover = cover.union(mine.intersection(p.ellipse.to_mask(width, height)))
        return cover.area / mine.area

    def _scene_events(self, events: list[HLTEvent]) -> None:
        cfg = self.config
        hh, ww = self._roi.shape
        for hid, h in sorted(self._hlts.items()):
            if h.created == self._frame:
                continue
            if h.is_group:
                m = Mask(int(h.box.x), int(h.box.y),
                         np.ones((max(int(h.box.h), 1), max(int(h.box.w), 1)), bool))
                in_roi, in_border = region_fractions(m, self._roi, self._roi_border)
            else:
                in_roi, in_border = self._fractions(h.ellipse, h.mask if h.mask is not None
                                                    and h.observed else h.ellipse.to_mask(ww, hh))
            prev = h.scene
            h.scene = next_scene_status(prev, in_roi, in_border,
                                        confident_updates=h.confident_updates,
                                        low_confidence_abt=(h.mode == Mode.ABT and not h.tracked
                                                            and prev != SceneStatus.ENTERING),
                                        cfg=cfg.scene)
            if h.scene == SceneStatus.EXITING and prev != SceneStatus.EXITING:
                events.append(HLTEvent(EventKind.EXITING, self._frame, (hid,)))
            removed = h.scene == SceneStatus.REMOVED
            if not h.is_group and not h.observed and h.lost_frames > cfg.max_lost_frames:
                removed = True
            if h.is_group and not h.llts and not h.members:
                removed = True
            if removed:
                if h.is_group:
                    events.append(self._group_event(h, self._frame - 1))
                    self._drop(hid)
                else:
                    self._remove(hid, events)

    def _group_event(self, g: _HLT, last: int) -> HLTEvent:
        """The ``group`` interval event of a group tracker: its lifetime (creation to
        ``last``) with all its members ever (Table 6.5)."""
        return HLTEvent(EventKind.GROUP, g.created, tuple(sorted(g.members_ever)), (),
                        g.hlt_id, end_frame=max(last, g.created))

    def ghost_members(self, llt_id: int, blob: Mask, ghost_like: Callable[[Mask], bool],
                      width: int, height: int) -> tuple[tuple[int, ...], Mask]:
        """Sort the members of the group tracker whose LLT ``llt_id`` (blob ``blob``) is a
        ghost about to be handed back (:class:`~hmtt.lowlevel.ghosts.GhostMonitor`; the
        top-down "incorporation of motionless objects into the background", §5.5): the
        merged blob of a ghost and of people standing on or beside it is one group
        observation (§5.5.7.1), but only the ghost is a motionless object.

        A member *followed the ghost* when it has no LLT of its own, its last silhouette
        lies mostly (at least half) on the blob and that region still looks like a ghost
        now (``ghost_like``: the GhostMonitor's learnt-over-motion and contrast cues on a
        mask, before the absorption; a ghost stays where it was seen). Every other member
        is a person: its ellipse within the blob is spared — left out of the absorption,
        so it stays foreground.

        Returns the followers' ids (for :meth:`hand_back`) and the spared region (empty
        when the LLT is not a group's)."""
        g = self._hlts.get(self._llt_owner.get(llt_id, -1))
        followers: list[int] = []
        spare = Mask.empty()
        if g is None or not g.is_group:
            return (), spare
        for mid in sorted(g.members):
            m = self._hlts.get(mid)
            if m is None or m.is_group:
                continue
            last = m.last_mask
            if (not m.llts and last is not None and last.area
                    and 2 * last.intersection(blob).area >= last.area and ghost_like(last)):
                followers.append(mid)
            else:
                spare = spare.union(m.ellipse.to_mask(width, height).intersection(blob))
        return tuple(followers), spare

    def hand_back(self, llt_ids, followers=()) -> tuple[HLTEvent, ...]:
        """The LLTs ``llt_ids`` were ghosts handed back to the background this frame
        (:class:`~hmtt.lowlevel.ghosts.GhostMonitor`; §5.5's "incorporation of motionless
        objects into the background"): a single HLT instantiated from one of them that
        follows no other LLT was tracking the ghost, not a person, and is removed with
        them rather than left to an ABT that would latch onto the next person passing by;
        so are the group members ``followers`` that followed the ghost
        (:meth:`ghost_members`). Other HLTs (one that followed a person before its LLT
        settled on the ghost, one with other LLTs, group trackers) only lose those LLTs.
        Returns the ``removed`` events; the caller leaves this frame's records of those
        HLTs out, as for every removal (:meth:`update` drops removed HLTs before the
        frame's snapshots)."""
        gone = set(llt_ids)
        events: list[HLTEvent] = []
        for lid in sorted(gone):
            hid = self._llt_owner.pop(lid, None)
            h = self._hlts.get(hid) if hid is not None else None
            if h is None:
                continue
            self._disown(h, lid)
            if not h.is_group and not (h.llts - h.fragment_llts) and h.origin_llt in gone:
                self._remove(hid, events)
        for hid in sorted(set(followers)):
            h = self._hlts.get(hid)
            if h is not None and not h.is_group:
                self._remove(hid, events)
        return tuple(events)

    def finish(self) -> tuple[HLTEvent, ...]:
        """Events still open at the end of the sequence: the splitting events not yet
        confirmed and the ``group`` event of every live group tracker (its lifetime up to
        the last frame). Call once after the last frame."""
        pending = tuple(e for _, e in sorted(self._pending_splits.items()))
        self._pending_splits = {}
        return pending + tuple(self._group_event(g, self._frame)
                               for _, g in sorted(self._hlts.items()) if g.is_group)

    def _merge_parts(self, host: int, parts: list[int], events: list[HLTEvent]) -> None:
        """The HLTs ``parts`` followed parts of ``host``'s person: ``host`` takes their LLTs
        and they are removed."""
        h = self._hlts[host]
        for pid in parts:
            part = self._hlts[pid]
            for lid in part.llts:
                self._llt_owner[lid] = host
            h.llts |= part.llts
            h.fragment_llts |= part.fragment_llts
            part.llts = set()  # so that dropping it leaves their new owner in place
            self._remove(pid, events)

    def _remove(self, hid: int, events: list[HLTEvent]) -> None:
        """Remove single HLT ``hid`` now, with its ``removed`` event."""
        events.append(HLTEvent(EventKind.REMOVED, self._frame, (hid,)))
        self._drop(hid)

    def _drop(self, hid: int) -> None:
        h = self._hlts.pop(hid, None)
        if h is None:
            return
        for lid in h.llts:
            self._llt_owner.pop(lid, None)
        self._interactions.pop(hid, None)
        gone = frozenset({hid})
        for k, st in self._interactions.items():  # partners forget it (no events naming it)
            if hid in st.grouping or hid in st.splitting or hid in st.grouped_with:
                self._interactions[k] = dc_replace(st, grouping=st.grouping - gone,
                                                splitting=st.splitting - gone,
                                                grouped_with=st.grouped_with - gone)
        for g in self._hlts.values():
            g.members.discard(hid)

    def _snapshot(self, h: _HLT) -> HLTSnapshot:
        return HLTSnapshot(h.hlt_id, h.is_group, h.ellipse, h.box,
                           Mode.GROUP if h.is_group else h.mode, h.tracked,
                           tuple(sorted(h.members)), h.interaction, h.occluded, h.scene,
                           h.updating, tuple(sorted(h.llts)))
