"""Motion-based tracking end to end: the detection level feeding the LLT bank (§5.3–§5.4).

:func:`track_sequence` trains the detector on the first ``T + T_θ`` frames of a sequence
(offline, so those frames are tracked too), then yields one :class:`MotionStep` per frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator

from hmtt.datasets.sequence import Sequence
from hmtt.detection.config import DetectionConfig
from hmtt.detection.detector import DetectionResult, Detector
from hmtt.detection.regions import SceneRegions
from hmtt.errors import SequenceError
from hmtt.frame import Frame
from hmtt.lowlevel.config import LowLevelConfig
from hmtt.lowlevel.ghosts import GhostMonitor
from hmtt.lowlevel.tracker import LowLevelResult, LowLevelTracker

__all__ = ["MotionTrackingConfig", "MotionStep", "track_sequence"]


@dataclass(frozen=True, slots=True)
class MotionTrackingConfig:
    """Detection (§5.3) and low-level tracking (§5.4) parameters: TOML tables
    ``[detection]`` and ``[lowlevel]``."""

    detection: DetectionConfig = field(default_factory=DetectionConfig)
    lowlevel: LowLevelConfig = field(default_factory=LowLevelConfig)


@dataclass(frozen=True, slots=True, eq=False)
class MotionStep:
    """One frame's results: the frame, the detection level's output, the LLT bank's, and
    the ids of the LLTs handed back to the background as ghosts after this frame."""

    frame: Frame
    detection: DetectionResult
    tracks: LowLevelResult
    ghosts: tuple[int, ...] = ()


def track_sequence(sequence: Sequence, config: MotionTrackingConfig | None = None,
                   regions: SceneRegions | None = None) -> Iterator[MotionStep]:
    """Run detection + LLT over a whole sequence.

    Raises
    ------
    SequenceError
        The sequence is shorter than the training and threshold windows.
    """
    cfg = config or MotionTrackingConfig()
    det = Detector(cfg.detection, regions)
    need = det.frames_needed
    if len(sequence) < need:
        raise SequenceError(
            f"{sequence.name}: {len(sequence)} frames, shorter than the detection level's "
            f"training window (training_frames={cfg.detection.training_frames} + "
            f"threshold_frames={cfg.detection.threshold_frames} = {need}); lower them in the "
            "[detection] table of the config")
    det.fit(sequence.iter_range(0, need))
    llt = LowLevelTracker(cfg.lowlevel)
    ghosts = GhostMonitor(cfg.lowlevel)
    for frame in sequence:
        d = det.update(frame)
        tracks = llt.update(d.observations, frame=frame.number)
        yield MotionStep(frame, d, tracks, ghosts.step(det, frame.image, d, tracks, llt))
