"""Parameters of the evaluation (``hmtt.evaluate``): one frozen dataclass, TOML-loadable
through :mod:`hmtt.config`.

Defaults follow the MOTChallenge conventions for the standard metrics (IoU ≥ 0.5, HOTA
α = 0.05 … 0.95) and the thesis (§6.1.2, §6.3, Tables 6.4–6.6) for its own measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from hmtt.annotations import Kind

__all__ = ["MatchKind", "Extent", "ClearBackend", "MotPreprocessing", "EvalConfig", "DEFAULT_ALPHAS"]


def _default_alphas() -> tuple[float, ...]:
    # exactly TrackEval's ``np.arange(0.05, 0.99, 0.05)`` (0.15000000000000002 etc.), so the
    # per-α thresholds, and hence HOTA, agree to the last bit
    return tuple(0.05 + 0.05 * i for i in range(19))


DEFAULT_ALPHAS: tuple[float, ...] = _default_alphas()


class MatchKind(StrEnum):
    """How a ground-truth region and a result region are compared (similarity in [0, 1])."""

    BOX_IOU = "box-iou"  # IoU of the (derived) axis-aligned boxes
    ELLIPSE_OVERLAP = "ellipse-overlap"  # IoU of the (derived) ellipses
    MASK_OVERLAP = "mask-overlap"  # IoU of rasterised regions (contour, else ellipse, else box)
    CENTRE_DISTANCE = "centre-distance"  # 1 − ‖Δcentre‖ / sqrt(w·h of the GT box), ≥ 0


class Extent(StrEnum):
    """Which part of a ground-truth target the position/size errors use (§6.3)."""

    FULL = "full"  # full extent, occluded parts included (tracking evaluation)
    VISIBLE = "visible"  # visible part only (segmentation evaluation)


class MotPreprocessing(StrEnum):
    """Which MOTChallenge preprocessing is applied to ground truth with a class column
    (hmtt.evaluate.motchallenge)."""

    MOT17 = "mot17"  # MOT16 / MOT17 distractor classes (TrackEval's default benchmark)
    MOT20 = "mot20"  # MOT20: non-MOT vehicles are distractors too
    OFF = "off"  # no class filtering (TrackEval DO_PREPROC = False): flag-0 rows only


class ClearBackend(StrEnum):
    """Who computes CLEAR MOT and the identity measures."""

    NATIVE = "native"  # hmtt's vectorised re-implementation of py-motmetrics' algorithm
    MOTMETRICS = "motmetrics"  # py-motmetrics' MOTAccumulator fed with our distance matrices


@dataclass(frozen=True, slots=True)
class EvalConfig:
    """Evaluation parameters.

    Raises
    ------
    ValueError
        On a value outside its range (``... Got ...``).
    """

    kind: Kind = Kind.SINGLE  # which id namespace is scored: single targets or groups (separate namespaces)
    match: MatchKind = MatchKind.BOX_IOU  # region similarity used by every matching step
    threshold: float = 0.5  # minimum similarity of a CLEAR / identity match (MOTChallenge: IoU 0.5)
    alphas: tuple[float, ...] = field(default_factory=_default_alphas)  # HOTA localisation thresholds α
    backend: ClearBackend = ClearBackend.NATIVE  # CLEAR/identity engine (both give identical numbers)
    extent: Extent = Extent.FULL  # position/size errors on the full extent or visible part (§6.3)
    min_break_frames: int = 2  # an identity hand-over counts as a broken ID when it lasts ≥ this many matched frames (§6.3: "more than one frame")
    track_max_matched_ratio: float = 0.0  # FP/FN track: matched in at most this fraction of its frames (0: never matched; Senior et al.)
    event_window: int = 50  # largest |frame offset| between an annotated and a computed event that still pairs them (frames)
    llt_attribute: str = "level"  # result Target attribute marking low-level tracks (value "llt")
    mask_samples: int = 128  # polygon vertices per ellipse for ellipse overlap (relative error < 1e-3)
    mot_preprocessing: MotPreprocessing = MotPreprocessing.MOT17  # MOTChallenge ground truth with a class column: drop results on distractors and non-pedestrian boxes, as TrackEval (mot17, mot20, off; docs/evaluation.md)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", Kind(self.kind))
        object.__setattr__(self, "match", MatchKind(self.match))
        object.__setattr__(self, "extent", Extent(self.extent))
        object.__setattr__(self, "backend", ClearBackend(self.backend))
        object.__setattr__(self, "mot_preprocessing", MotPreprocessing(self.mot_preprocessing))
        if not (math.isfinite(self.threshold) and 0.0 < self.threshold <= 1.0):
            raise ValueError(f"threshold must be in (0, 1]. Got {self.threshold}.")
        alphas = tuple(float(a) for a in self.alphas)
        if not alphas or any(not (0.0 < a <= 1.0) for a in alphas):
            raise ValueError(f"alphas must be a non-empty list of values in (0, 1]. Got {self.alphas}.")
        if any(b <= a for a, b in zip(alphas, alphas[1:])):
            raise ValueError(f"alphas must be strictly increasing. Got {self.alphas}.")
        object.__setattr__(self, "alphas", alphas)
        if self.min_break_frames < 1:
            raise ValueError(f"min_break_frames must be >= 1. Got {self.min_break_frames}.")
        if not (0.0 <= self.track_max_matched_ratio < 1.0):
            raise ValueError("track_max_matched_ratio must be in [0, 1). "
                             f"Got {self.track_max_matched_ratio}.")
        if self.event_window < 0:
            raise ValueError(f"event_window must be >= 0. Got {self.event_window}.")
        if self.mask_samples < 8:
            raise ValueError(f"mask_samples must be >= 8. Got {self.mask_samples}.")
        if not self.llt_attribute:
            raise ValueError("llt_attribute must be a non-empty name. Got ''.")
