"""Ghosts handed back to the background (extension of §5.4 with the top-down pathway of §5.5).

A *ghost* is a region the background model learnt with an object on it — a person who
hardly moved during the training window, a parked car — that is segmented as foreground
once the object has left (thesis §2.2.1.1, "Ghosts": "only the latter [new] location
should be identified as foreground"). The thesis leaves ghost detection as future work and
names the cues: "an analysis of the speed and contrast of newly created objects" (§7.2),
and lists "the incorporation of a motionless objects into the background" among the
top-down pathways (§5.5).

:class:`GhostMonitor` applies three cues to the confirmed LLTs after each frame. An LLT is
a ghost when, for ``ghost_frames`` frames in a row,

1. its Kalman speed is below ``ghost_speed`` (the speed cue);
2. the model under its blob was learnt over motion: the mean share of training samples
   the motion filter kept there (:attr:`BackgroundModel.kept`) is below ``ghost_kept`` —
   only where something moved during training can the model hold an object that left;
3. its blob stands out from its surroundings less in the frame than in the model
   (:meth:`Detector.ring_contrast` below ``ghost_contrast``; the contrast cue).

Its blob is then absorbed into the background (:meth:`Detector.absorb`) and the LLT is
dropped from the bank, so the region stops producing observations from the next frame
on. A person standing still stands out from its surroundings in the frame (contrast
0.5–0.85 on the synthetic scenes); a person standing where someone walked during training
(low kept share) is kept by the contrast cue, and one with a look-alike background by the
kept share when its pixels were clean in training.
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
        self._frame = -1  # frame of the last find

    def step(self, detector: Detector, image: np.ndarray, detection: DetectionResult,
             tracks: LowLevelResult, bank: LowLevelTracker) -> tuple[int, ...]:
        """Update the counts with this frame; absorb the ghosts and drop their LLTs
        (:meth:`find`, then :meth:`hand_back` of all their pixels).

        Returns the ids of the LLTs handed back in this frame (their records of this
        frame were already produced by the caller; they have no later records).
        """
        return self.hand_back(detector, image, detection, self.find(detector, image, detection,
                                                                     tracks), bank)

    def find(self, detector: Detector, image: np.ndarray, detection: DetectionResult,
             tracks: LowLevelResult) -> tuple:
        """Update the counts with this frame and return the LLTs (``tracks``' tracks) that
        are ghosts now; nothing is absorbed yet (:meth:`hand_back` does it)."""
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
            if not self.ghost_like(detector, image, t.blob.mask):
                continue
            n = self._count.get(t.track_id, 0) + 1
            count[t.track_id] = n
            if n >= cfg.ghost_frames:
                ghosts.append(t)
        self._count = count
        self._frame = tracks.frame
        return tuple(ghosts)

    def ghost_like(self, detector: Detector, image: np.ndarray, mask) -> bool:
        """Cues 2 and 3 on a region: the model under ``mask`` was learnt over motion and
        the region stands out from its surroundings less in the frame than in the model."""
        cfg = self.config
        return (_mean_under(detector.model.kept, mask) < cfg.ghost_kept
                and detector.ring_contrast(mask, image) < cfg.ghost_contrast)

    def hand_back(self, detector: Detector, image: np.ndarray, detection: DetectionResult,
                  ghosts, bank: LowLevelTracker, spare=None) -> tuple[int, ...]:
        """Absorb the blobs of the LLTs ``ghosts`` (from :meth:`find` this frame) into the
        background and drop them from the bank. ``spare`` maps an LLT id to a
        :class:`~hmtt.geometry.Mask` of its blob's pixels to leave out of the absorption
        (the high level's people standing on the ghost,
        :meth:`hmtt.highlevel.tracker.HighLevelTracker.ghost_members`); those pixels stay
        foreground. Returns the ids handed back."""
        spare = spare or {}
        fg = detection.foreground
        for t in ghosts:
            mask, keep = t.blob.mask, spare.get(t.track_id)
            if keep is not None and keep.area:
                mask = mask.difference(keep)
                if fg is not None:
                    h, w = fg.shape
                    fg = fg & ~keep.to_full(w, h)
            detector.absorb(mask, image, fg)
            self._count.pop(t.track_id, None)
            self.handed_back.append((self._frame, t.track_id))
        if ghosts:
            bank.drop(t.track_id for t in ghosts)
        return tuple(t.track_id for t in ghosts)


def _mean_under(values: np.ndarray, mask) -> float:
    """Mean of an (H, W) image over a :class:`~hmtt.geometry.Mask`'s pixels inside the
    image (1.0 if none)."""
    c = mask.clipped(values.shape[1], values.shape[0])
    if not c.bits.any():
        return 1.0
    return float(values[c.y0:c.y0 + c.bits.shape[0], c.x0:c.x0 + c.bits.shape[1]][c.bits].mean())
