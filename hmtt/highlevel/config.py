"""Parameters of high-level tracking (§5.5), composed from the per-module configs."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hmtt.highlevel.appearance import AppearanceConfig
from hmtt.highlevel.association import AssociationConfig
from hmtt.highlevel.meanshift import MeanShiftConfig
from hmtt.highlevel.scene import SceneConfig

__all__ = ["HighLevelConfig"]


@dataclass(frozen=True, slots=True)
class HighLevelConfig:
    """High-level tracking parameters: TOML tables ``[appearance]``, ``[meanshift]``,
    ``[scene]``, ``[association]`` plus the keys below. The three ablation switches are the
    modules removed in the thesis's Table 6.7."""

    appearance: AppearanceConfig = field(default_factory=AppearanceConfig)
    meanshift: MeanShiftConfig = field(default_factory=MeanShiftConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    association: AssociationConfig = field(default_factory=AssociationConfig)
    bin_weighting: bool = True  # Table 6.7: bin weighting against background and partners in ABT
    abt_updating: bool = True  # Table 6.7: appearance updating during ABT
    motion_cues: bool = True  # Table 6.7: motion-cue pixel weighting in ABT
    support_overlap: float = 0.3  # a target is under a blob when this share of its ellipse is covered (Algorithm 6, default)
    max_lost_frames: int = 75  # frames a lost single-target HLT waits for identity recovery (default)
    max_abt_frames: int = 150  # frames an HLT may be tracked by ABT alone before it counts as lost (default)
    split_min_area: float = 0.25  # a blob splitting off a single HLT must have this share of its area to reveal a group (Fig. 5.45, default)
    split_abt_frames: int = 5  # an HLT that lost its blob at most this many frames ago (ABT meanwhile) can still reveal a group: the parts' LLTs take a few frames to confirm (Fig. 5.45, default)
    recovery_distance: float = 1.0  # a new LLT may take over an ABT-tracked HLT within this × max(h, w) of it (§5.5.8, default)
    merge_fragments: bool = True  # top-down: merge small blobs inside a tracked target's ellipse into one observation (§5.5.9, default)
    merge_scale: float = 1.25  # a fragment's centre must lie inside the predicted ellipse scaled by this (default)
    fragment_gap: float = 0.75  # a new LLT's blob stacked with a tracked HLT's box, at most this × its height away and smaller than split_min_area of it, is a fragment of that person; released when it no longer is (§5.5.9.2 extended, addition; 0: off)
    fragment_box: bool = True  # an HLT's box in MBT joins the boxes of its fragment LLTs observed this frame (§5.5.9.2 extended, addition)
    partial_major: float = 0.85  # a single HLT's observation (not cut by the border) whose ellipse major axis is below this × the median of its last 30 is a part of the person, even from its own established LLT: ABT instead (camouflage, §5.5.6; addition; 0: off)
    min_hlt_area: float = 0.002  # an HLT is instantiated only for a blob of at least this share of the image area (§5.5.2, default)
    abt_min_foreground: float = 0.1  # ABT estimate of a non-occluded target needs this foreground share under its ellipse (motion cue, §5.5.6.3, default)
    group_memory: int = 50  # frames a single HLT lost while interacting still counts under a new blob for group instantiation, and an occluded group member in Algorithm 6's support map (§5.5.2, §5.5.9.1, default)
    support_memory: int = 1  # frames any single HLT lost by ABT while interacting still counts in Algorithm 6's support map (hidden as blobs merge, before a group holds it or it is flagged occluded; §5.5.9.1, default)
    reselect_every: int = 5  # feature selection (all 49 features) every this many appearance updates; pool models every update (§5.5.4, default)
    split_confirm_frames: int = 3  # a splitting event is reported, dated at its first frame, once the split has lasted this many frames; back in the same group sooner (the group's observation flickered), neither it nor the new grouped event is reported (event stream only; 1: every change of state, default)

    def __post_init__(self) -> None:
        if not 0 < self.support_overlap <= 1:
            raise ValueError(f"support_overlap must be in (0, 1]. Got {self.support_overlap}.")
        if self.max_lost_frames < 0 or self.max_abt_frames < 1:
            raise ValueError("max_lost_frames must be >= 0 and max_abt_frames >= 1. "
                             f"Got {self.max_lost_frames}, {self.max_abt_frames}.")
        if not 0 < self.split_min_area <= 1:
            raise ValueError(f"split_min_area must be in (0, 1]. Got {self.split_min_area}.")
        if self.merge_scale < 1:
            raise ValueError(f"merge_scale must be >= 1. Got {self.merge_scale}.")
        if not (math.isfinite(self.fragment_gap) and self.fragment_gap >= 0):
            raise ValueError(f"fragment_gap must be >= 0. Got {self.fragment_gap}.")
        if not 0 <= self.partial_major < 1:
            raise ValueError(f"partial_major must be in [0, 1). Got {self.partial_major}.")
        if not 0 <= self.min_hlt_area < 1:
            raise ValueError(f"min_hlt_area must be in [0, 1). Got {self.min_hlt_area}.")
        if not 0 <= self.abt_min_foreground <= 1:
            raise ValueError(f"abt_min_foreground must be in [0, 1]. Got {self.abt_min_foreground}.")
        if self.split_abt_frames < 0:
            raise ValueError(f"split_abt_frames must be >= 0. Got {self.split_abt_frames}.")
        if self.group_memory < 0:
            raise ValueError(f"group_memory must be >= 0. Got {self.group_memory}.")
        if self.support_memory < 0:
            raise ValueError(f"support_memory must be >= 0. Got {self.support_memory}.")
        if self.reselect_every < 1:
            raise ValueError(f"reselect_every must be >= 1. Got {self.reselect_every}.")
        if self.split_confirm_frames < 1:
            raise ValueError(f"split_confirm_frames must be >= 1. Got {self.split_confirm_frames}.")
        if self.recovery_distance <= 0:
            raise ValueError(f"recovery_distance must be > 0. Got {self.recovery_distance}.")
