"""The classic baseline (issue 7): OpenCV MOG2/KNN background subtraction, connected-component
blobs and a SORT-style tracker (constant-velocity Kalman on boxes, Hungarian assignment on
IoU, hit/age rules).

Tracker-registry entry: name ``"baseline"``, config :class:`BaselineConfig`, runner
:func:`run_tracker` (``run_tracker(sequence, config, *, init=None, quiet=False) -> Annotation``).
"""

from hmtt.baseline.config import BaselineConfig
from hmtt.baseline.sort import Sort, SortTrack, associate
from hmtt.baseline.tracker import BaselineSnapshot, BaselineTracker, BlobDetector, run_tracker

TRACKER_NAME = "baseline"
TRACKER_CONFIG = BaselineConfig

__all__ = ["BaselineConfig", "BaselineTracker", "BaselineSnapshot", "BlobDetector", "Sort",
           "SortTrack", "associate", "run_tracker", "TRACKER_NAME", "TRACKER_CONFIG"]
