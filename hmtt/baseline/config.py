"""Parameters of the classic baseline: OpenCV background subtraction, blobs, SORT."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["BaselineConfig", "SUBTRACTORS"]

SUBTRACTORS = ("mog2", "knn")


@dataclass(frozen=True, slots=True)
class BaselineConfig:
    """Background subtraction + connected-component blobs + SORT (Bewley et al. 2016).

    Defaults are OpenCV's and SORT's published ones unless marked *(default)*; those were
    chosen on the CAVIAR and TUD-Campus sequences of ``../shared/data`` with
    ``bench/bench_baseline.py``. The thesis has no baseline (issue 7 asks for the tracker a
    user would otherwise pick).
    """

    subtractor: str = "mog2"  # "mog2" (Zivkovic 2004) or "knn" (Zivkovic & van der Heijden 2006)
    history: int = 500  # frames of history of the background model (OpenCV default)
    var_threshold: float = 16.0  # MOG2 squared Mahalanobis threshold (OpenCV default)
    dist2_threshold: float = 400.0  # KNN squared distance threshold (OpenCV default)
    detect_shadows: bool = True  # mark shadows (value 127) and drop them from the foreground
    learning_rate: float = -1.0  # background learning rate; -1 = OpenCV's automatic 1/history
    open_size: int = 3  # square kernel of the morphological opening (noise), pixels *(default)*
    close_size: int = 11  # square kernel of the closing (joins a person's fragments), pixels *(default)*
    min_area: int = 150  # smallest blob kept, pixels *(default)*
    ignore_boxes: tuple[tuple[float, float, float, float], ...] = ()  # (x, y, w, h) masked out, e.g. a clock overlay

    max_age: int = 5  # frames a track survives without a detection (SORT: 1; blobs drop out more) *(default)*
    min_hits: int = 3  # SORT: consecutive detections before a track is reported
    iou_threshold: float = 0.3  # SORT: smallest IoU of an accepted detection-track pair

    def __post_init__(self) -> None:
        if self.subtractor not in SUBTRACTORS:
            raise ValueError(f"subtractor must be one of {SUBTRACTORS}. Got {self.subtractor!r}.")
        for name in ("history", "min_area", "min_hits"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer. Got {v!r}.")
        if isinstance(self.max_age, bool) or not isinstance(self.max_age, int) or self.max_age < 0:
            raise ValueError(f"max_age must be a non-negative integer. Got {self.max_age!r}.")
        for name in ("open_size", "close_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative integer (0: off). Got {v!r}.")
        for name in ("var_threshold", "dist2_threshold"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0. Got {v!r}.")
        if not (self.learning_rate == -1.0 or 0.0 <= self.learning_rate <= 1.0):
            raise ValueError(f"learning_rate must be -1 (automatic) or in [0, 1]. Got {self.learning_rate!r}.")
        if not (0.0 < self.iou_threshold <= 1.0):
            raise ValueError(f"iou_threshold must be in (0, 1]. Got {self.iou_threshold!r}.")
        boxes = []
        for b in self.ignore_boxes:
            if len(b) != 4 or b[2] < 0 or b[3] < 0:
                raise ValueError(f"ignore_boxes items are (x, y, w, h) with w, h >= 0. Got {b!r}.")
            boxes.append(tuple(float(v) for v in b))
        object.__setattr__(self, "ignore_boxes", tuple(boxes))
