"""Scene events and occlusion inference of high-level trackers (§5.5.7.2–§5.5.7.3).

Scene regions (Fig. 5.46): the ROI, a security border around it, and the outer zone. A
high-level tracker (HLT) is

* **entering** from its instantiation until it lies completely inside the ROI;
* **appearing** instead when it comes from a split group, for a fixed number of frames in
  which it was confidently updated;
* **exiting** while part of it lies outside the ROI and the security border;
* **removed** when it lies completely outside the ROI and the border, or when it is partly
  in the outer zone and tracked only by a low-confidence ABT.

Occlusion (§5.5.7.2): a significant collision together with a marked fall of the target's
likelihood against its history means the target is occluded by a partner; the status
holds while any ambiguity exists and ends only when the collision is gone (or no longer
significant) *and* the likelihood is high enough to update the appearance.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from hmtt.geometry import Mask

__all__ = ["SceneConfig", "SceneStatus", "region_fractions", "next_scene_status",
           "occlusion_status"]


@dataclass(frozen=True, slots=True)
class SceneConfig:
    """Parameters of scene events and occlusion inference (§5.5.7.2–3)."""

    appearing_frames: int = 10  # frames of confident updating an HLT stays appearing (default)
    significant_collision: float = 0.1  # overlap share of the target's area that is significant (default)
    likelihood_fall: float = 2.0  # occluded when d > μ + this × σ of the self-similarity (default)
    min_sigma: float = 0.02  # floor of σ while the statistics are young (default)

    def __post_init__(self) -> None:
        if self.appearing_frames < 0:
            raise ValueError(f"appearing_frames must be >= 0. Got {self.appearing_frames}.")
        if not 0 < self.significant_collision <= 1:
            raise ValueError(f"significant_collision must be in (0, 1]. Got {self.significant_collision}.")
        if self.likelihood_fall <= 0 or self.min_sigma < 0:
            raise ValueError("likelihood_fall must be > 0 and min_sigma >= 0. "
                             f"Got {self.likelihood_fall}, {self.min_sigma}.")


class SceneStatus(StrEnum):
    """Where an HLT stands with respect to the scene regions (§5.5.7.3)."""

    ENTERING = "entering"
    APPEARING = "appearing"
    INSIDE = "inside"
    EXITING = "exiting"
    REMOVED = "removed"


def region_fractions(target: Mask, roi: np.ndarray, roi_with_border: np.ndarray) -> tuple[float, float]:
    """Shares of a target's pixels inside the ROI and inside the ROI plus its border.

    Parameters
    ----------
    target : Mask — the target region (its ellipse rasterised, or its silhouette)
    roi, roi_with_border : (H, W) bool — the ROI and the ROI dilated by the security border

    Pixels of the target outside the image count as outside both regions.
    """
    area = target.area
    if area == 0:
        return 0.0, 0.0
    h, w = roi.shape
    c = target.clipped(w, h)
    win = (slice(c.y0, c.y0 + c.bits.shape[0]), slice(c.x0, c.x0 + c.bits.shape[1]))
    return (float((c.bits & roi[win]).sum()) / area,
            float((c.bits & roi_with_border[win]).sum()) / area)


def next_scene_status(previous: SceneStatus | None, in_roi: float, in_roi_border: float, *,
                      from_split: bool = False, confident_updates: int = 0,
                      low_confidence_abt: bool = False,
                      cfg: SceneConfig = SceneConfig()) -> SceneStatus:
    """Scene status of an HLT this frame (§5.5.7.3).

    ``previous`` None means the tracker is being instantiated (it must be at least partly in
    the ROI). ``in_roi`` and ``in_roi_border`` come from :func:`region_fractions`;
    ``confident_updates`` counts the frames an *appearing* tracker has been confidently
    updated; ``low_confidence_abt`` says it is tracked only by an ABT that did not update.
    """
    if in_roi_border <= 0.0:
        return SceneStatus.REMOVED  # completely outside the ROI and the border
    if in_roi_border < 1.0 and low_confidence_abt:
        return SceneStatus.REMOVED  # partly in the outer zone with a low-confidence ABT
    if previous is None:
        if from_split:
            return SceneStatus.APPEARING
        return SceneStatus.INSIDE if in_roi >= 1.0 else SceneStatus.ENTERING
    if previous == SceneStatus.APPEARING and confident_updates < cfg.appearing_frames:
        return SceneStatus.APPEARING
    if previous == SceneStatus.ENTERING:
        return SceneStatus.INSIDE if in_roi >= 1.0 else SceneStatus.ENTERING
    if in_roi_border < 1.0:
        return SceneStatus.EXITING
    return SceneStatus.INSIDE


def occlusion_status(previously_occluded: bool, collision_share: float, distance: float,
                     sim_mean: float, sim_sigma: float, *, can_update: bool,
                     cfg: SceneConfig = SceneConfig()) -> bool:
    """Occlusion inference (§5.5.7.2).

    Parameters
    ----------
    collision_share : share of the target's area covered by partners' regions
    distance : appearance distance ``sqrt(1 − ρ)`` of the current estimate (eq. 5.39)
    sim_mean, sim_sigma : the target's self-similarity statistics (eqs. 5.41–5.42)
    can_update : whether the likelihood is high enough to update the appearance (eq. 5.50)
    """
    significant = collision_share >= cfg.significant_collision
    fall = distance > sim_mean + cfg.likelihood_fall * max(sim_sigma, cfg.min_sigma)
    if not previously_occluded:
        return significant and fall
    # the status holds while any ambiguity exists
    return not ((not significant) and can_update)
