"""The detection level as one stateful object (§5.3, Fig. 5.4).

:class:`Detector` trains the background model (``T`` frames, §5.3.1), estimates the
thresholds (``T_θ`` more frames, §5.3.1.1), then per frame segments it (§5.3.2), updates
the background from a window of segmentation results (§5.3.4), extracts blobs (§5.3.3)
and keeps the blobs the scene regions accept as observations (§5.3.4).

Two ways to train: :meth:`Detector.fit` on the first ``T + T_θ`` frames of a sequence
(offline: the same frames are segmented afterwards, so no output is lost to training —
needed for short sequences such as TUD-Campus), or streaming :meth:`Detector.update`
calls, which buffer frames until the model is ready and return ``ready=False`` results
meanwhile.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import cv2
import numpy as np

from hmtt.detection.background import (BackgroundModel, BackgroundUpdater, check_image,
                                       estimate_thresholds, train_background)
from hmtt.detection.blobs import Blob, clean_mask, extract_blobs
from hmtt.detection.classes import PixelClass
from hmtt.detection.config import DetectionConfig
from hmtt.detection.regions import RegionMasks, SceneRegions
from hmtt.detection.segmentation import Workspace, _segment
from hmtt.errors import SequenceError
from hmtt.frame import Frame

__all__ = ["Detector", "DetectionResult"]

_SHADOW_HIGHLIGHT = np.zeros(256, np.uint8)  # class → 1 for S and H (a cv2.LUT table)
_SHADOW_HIGHLIGHT[[PixelClass.S, PixelClass.H]] = 1


@dataclass(frozen=True, slots=True, eq=False)
class DetectionResult:
    """Output of the detection level for one frame.

    Attributes
    ----------
    frame_index : int
        Position of the frame in the stream (0-based count of ``update`` calls).
    ready : bool
        False while the model is still being trained (everything else empty then).
    class_map : (H, W) uint8 ndarray of PixelClass, or None while training
    foreground : (H, W) bool ndarray (fused foreground, ignored areas cleared), or None
    blob_mask : (H, W) bool ndarray, the foreground after the majority, closing and opening
        filters (the pixels grouped into blobs before the minimum-area filter), or None
    blobs : tuple of Blob, every blob after filtering
    observations : tuple of Blob, the blobs accepted by the scene regions
    model_updated : bool, the background model was re-estimated after this frame
    """

    frame_index: int
    ready: bool
    class_map: np.ndarray | None
    foreground: np.ndarray | None
    blob_mask: np.ndarray | None
    blobs: tuple[Blob, ...]
    observations: tuple[Blob, ...]
    model_updated: bool = False

    @property
    def z(self) -> np.ndarray:
        """(N, 5) float64 observations ``(x, y, h, w, θ)``."""
        if not self.observations:
            return np.zeros((0, 5))
        return np.stack([b.z for b in self.observations])


def _image(frame: Frame | np.ndarray) -> np.ndarray:
    return frame.image if isinstance(frame, Frame) else np.asarray(frame)


class Detector:
    """Background subtraction, blob extraction and region filtering (§5.3).

    Parameters
    ----------
    config : DetectionConfig
    regions : SceneRegions, optional
        ROI, security border and ignored areas; default: the whole image.
    """

    def __init__(self, config: DetectionConfig | None = None,
                 regions: SceneRegions | None = None) -> None:
        self.config = config or DetectionConfig()
        self.regions = regions or SceneRegions()
        self.model: BackgroundModel | None = None
        self._masks: RegionMasks | None = None
        self._has_ignore = False
        self._updater: BackgroundUpdater | None = None
        self._buffer: list[np.ndarray] = []
        self._prev_intensity: np.ndarray | None = None
        self._workspace: Workspace | None = None
        self._count = 0

    @property
    def frames_needed(self) -> int:
        """Frames the training needs: ``training_frames + threshold_frames``."""
        return self.config.training_frames + self.config.threshold_frames

    @property
    def ready(self) -> bool:
        return self.model is not None

    def fit(self, frames: Iterable[Frame | np.ndarray]) -> BackgroundModel:
        """Train the model and thresholds on the first ``frames_needed`` frames.

        Raises
        ------
        SequenceError
            Fewer frames than needed (the message says how many), grey frames, mixed sizes.
        """
        cfg = self.config
        imgs: list[np.ndarray] = []
        for f in frames:
            imgs.append(check_image(_image(f), imgs[0].shape[:2] if imgs else None,
                                    what=f"training frame {len(imgs)}"))
            if len(imgs) == self.frames_needed:
                break
        if len(imgs) < self.frames_needed:
            raise SequenceError(
                f"only {len(imgs)} frames to train on: the detection level needs "
                f"training_frames={cfg.training_frames} + threshold_frames="
                f"{cfg.threshold_frames} = {self.frames_needed} frames (§5.3.1); lower them "
                "in the detection config for shorter sequences")
        model = train_background(imgs[:cfg.training_frames], cfg)
        th = estimate_thresholds(model, imgs[cfg.training_frames:], cfg)
        self._set_model(model.with_thresholds(th))
        return self.model

    def _set_model(self, model: BackgroundModel) -> None:
        self.model = model
        h, w = model.shape
        if self._masks is None:
            self._masks = self.regions.masks(w, h)
            self._has_ignore = bool(self._masks.ignore.any())
        if self.config.update_window > 0:
            self._updater = BackgroundUpdater(model)

    def update(self, frame: Frame | np.ndarray) -> DetectionResult:
        """Process the next frame (call once per frame, in order)."""
        img = _image(frame)
        idx = self._count
        self._count += 1
        if self.model is None:
            shape = self._buffer[0].shape[:2] if self._buffer else None
            self._buffer.append(check_image(img, shape, what=f"frame {idx}").copy())
            if len(self._buffer) == self.frames_needed:
                self.fit(self._buffer)
                self._buffer = []
            return DetectionResult(idx, False, None, None, None, (), ())
        model = self.model
        cfg = self.config
        img = check_image(img, model.shape, what=f"frame {idx}")
        if self._workspace is None:
            self._workspace = Workspace(model.shape)
        seg, internals = _segment(img, model, self._prev_intensity, cfg.frame_diff_threshold,
                                  cfg.shadows_are_foreground, self._workspace)
        self._prev_intensity = internals.intensity
        updated = False
        if self._updater is not None:
            cm = seg.class_map
            new = self._updater.accumulate(internals.planes, cm == PixelClass.BGC,
                                           cv2.LUT(cm, _SHADOW_HIGHLIGHT).view(bool),
                                           cm == PixelClass.BGI)
            if new is not None:
                self.model = new
                updated = True
        masks = self._masks
        ignore = masks.ignore if self._has_ignore else None
        fg = seg.foreground & ~masks.ignore if ignore is not None else seg.foreground  # fresh, read-only
        fg.setflags(write=False)
        cleaned = clean_mask(fg, majority_size=cfg.majority_size, closing_size=cfg.closing_size,
                             opening_size=cfg.opening_size, ignore=ignore)
        cleaned.setflags(write=False)
        blobs = tuple(extract_blobs(cleaned, cfg.min_blob_area))
        obs = tuple(b for b in blobs if masks.accepts(b))
        return DetectionResult(idx, True, seg.class_map, fg, cleaned, blobs, obs, updated)
