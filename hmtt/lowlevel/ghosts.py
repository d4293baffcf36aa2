"""Ghosts handed back to the background (extension of §5.4 with the top-down pathway of §5.5).

A *ghost* is a region the background model learnt with an object on it — a person who
hardly moved during the training window, a parked car — that is segmented as foreground
once the object has left (thesis §2, "Ghosts": "only the latter [new] location should be
identified as foreground"). The thesis leaves ghost detection as future work and names the
cues: "an analysis of the speed and contrast of newly created objects" (§7.2), and lists
"the incorporation of motionless objects into the background" among the top-down
pathways (§5.5).

:class:`GhostMonitor` applies both cues to the confirmed LLTs after each frame: an LLT
whose Kalman speed stays below ``ghost_speed`` and whose blob border is mostly an edge of
the *model* image rather than of the frame (:meth:`Detector.edge_contrast` below
``ghost_contrast``) for ``ghost_frames`` frames in a row is a ghost. Its blob is absorbed
into the background (:meth:`Detector.absorb`) and the LLT is dropped from the bank, so
the region stops producing observations from the next frame on. A person standing still
keeps the edges of its own silhouette in the frame (contrast 0.5–0.9 on the synthetic
scenes), so only the speed *and* the contrast together make a ghost.
"""

from __future__ import annotations

import math

import numpy as np

from hmtt.detection.detector import DetectionResult, Detector
from hmtt.lowlevel.config import LowLevelConfig
from hmtt.lowlevel.tracker import LowLevelResult, LowLevelTracker

__all__ = ["GhostMonitor"]


class GhostMonitor:
    """Counts, per confirmed LLT, the consecutive frames it looked like a ghost; hands
    ghosts back to the background. Call :meth:`step` once per frame after the LLT update.
    """

    def __init__(self, config: LowLevelConfig | None = None) -> None:
        self.config = config or LowLevelConfig()
        self._count: dict[int, int] = {}
        self.handed_back: list[tuple[int, int]] = []  # (frame, LLT id) of every ghost

    def step(self, detector: Detector, image: np.ndarray, detection: DetectionResult,
             tracks: LowLevelResult, bank: LowLevelTracker) -> tuple[int, ...]:
        """Update the counts with this frame; absorb the ghosts and drop their LLTs.

        Returns the ids of the LLTs handed back in this frame (their records of this
        frame were already produced by the caller; they have no later records).
        """
        cfg = self.config
        if cfg.ghost_frames <= 0 or not detection.ready:
            return ()
        count: dict[int, int] = {}
        ghosts = []
        for t in tracks.tracks:
            if not t.confirmed or t.observation is None or getattr(t.blob, "mask", None) is None:
                continue
            if math.hypot(float(t.state[1]), float(t.state[3])) >= cfg.ghost_speed:
                continue
            if _mean_under(detector.model.kept, t.blob.mask) >= cfg.ghost_kept:
                continue
            if detector.ring_contrast(t.blob.mask, image) >= cfg.ghost_contrast:
                continue
            n = self._count.get(t.track_id, 0) + 1
            count[t.track_id] = n
            if n >= cfg.ghost_frames:
                ghosts.append(t)
        self._count = count
        for t in ghosts:
            detector.absorb(t.blob.mask, image, detection.foreground)
            self._count.pop(t.track_id, None)
            self.handed_back.append((tracks.frame, t.track_id))
        if ghosts:
            bank.drop(t.track_id for t in ghosts)
        return tuple(t.track_id for t in ghosts)


def _mean_under(values: np.ndarray, mask) -> float:
    """Mean of an (H, W) image over a :class:`~hmtt.geometry.Mask`'s pixels (1.0 if none)."""
    m = mask.cropped()
    h, w = values.shape
    bh, bw = m.bits.shape
    x1, y1 = min(m.x0 + bw, w), min(m.y0 + bh, h)
    bits = m.bits[:y1 - m.y0, :x1 - m.x0]
    if not bits.any():
        return 1.0
    return float(values[m.y0:y1, m.x0:x1][bits].mean())
