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
from hmtt.geometry import Mask
from hmtt.histograms import hellinger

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
        self._blob_mask: np.ndarray | None = None  # the last frame's cleaned foreground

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

    def ring_contrast(self, mask: Mask, image: np.ndarray) -> float:
        """How much more a blob stands out from its surroundings in the frame than in the
        background model, as a share in [0, 1].

        ``d_f / (d_f + d_m)``, with ``d_f`` the distance sqrt(1 − ρ) between the colour
        histograms (8 levels per channel) of the blob's pixels and of a ring around it
        (width a quarter of the blob's smaller side, at least 3 px; the blob itself and the
        last :meth:`update`'s cleaned foreground left out) in the frame, and ``d_m`` the
        same in the model's mean image. A person differs from the background around it in
        the frame, not in the model: a share near 1. A *ghost* — a region the model learnt
        with an object on it that has since left — looks like its surroundings in the
        frame and differs from them in the model: a share near 0 (the "contrast of newly
        created objects" the thesis proposes for ghost detection, §7.2). 0.5 when neither
        differs, or when the blob or its ring has no pixel in the image.
        """
        if self.model is None:
            raise SequenceError("ring_contrast needs a trained background model")
        h, w = self.model.shape
        m = mask.cropped()
        bh, bw = m.bits.shape
        if not m.bits.any():
            return 0.5
        r = max(3, int(0.25 * min(bh, bw)))
        x0, y0 = max(m.x0 - r, 0), max(m.y0 - r, 0)
        x1, y1 = min(m.x0 + bw + r, w), min(m.y0 + bh + r, h)
        if x1 <= x0 or y1 <= y0:
            return 0.5
        inside = m.window(x0, y0, x1, y1)
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        # dilating the window's part of the blob: a blob cut by the image border keeps its
        # ring inside the image
        ring = cv2.dilate(inside.view(np.uint8), disk).astype(bool) & ~inside
        if self._blob_mask is not None:
            ring &= ~self._blob_mask[y0:y1, x0:x1]
        if not ring.any() or not inside.any():
            return 0.5
        img = _image(image)[y0:y1, x0:x1]
        bg = self.model.mean_image[y0:y1, x0:x1]
        d = [float(hellinger(_colour_hist(x, inside), _colour_hist(x, ring))) for x in (img, bg)]
        total = d[0] + d[1]
        return 0.5 if total <= 1e-9 else d[0] / total

    def absorb(self, mask: Mask, image: np.ndarray, foreground: np.ndarray | None = None) -> int:
        """Hand a region back to the background now (the top-down "incorporation of
        motionless objects into the background", §5.5): every pixel of ``mask``, and the
        ``foreground`` pixels within 2 px of it ((H, W) bool), takes the frame's colour as
        its mean; its spread (σ, a, b; σ^I for BIM pixels) becomes the median of the other
        pixels of the same model kind, until the updating window re-estimates it from its
        own samples (§5.3.4); its kept share becomes 0 (learnt from one frame, not over a
        clean window). Unmodelled pixels are left to their own re-modelling.
        Returns the pixels changed.
        """
        if self.model is None:
            raise SequenceError("absorb needs a trained background model")
        model = self.model
        h, w = model.shape
        sel = mask.to_full(w, h)
        if foreground is not None:
            foreground = np.asarray(foreground)
            if foreground.shape != (h, w) or foreground.dtype != bool:
                raise ValueError(f"foreground must be a ({h}, {w}) bool array. Got "
                                 f"{foreground.shape} {foreground.dtype}.")
            sel = sel | (cv2.dilate(sel.view(np.uint8), np.ones((5, 5), np.uint8)).view(bool)
                         & foreground)
        img = check_image(_image(image), model.shape, what="absorbed frame").astype(np.float32)
        bcm = sel & model.bcm_mask
        bim = sel & model.bim_mask
        mean, std, a, b = model.mean.copy(), model.std.copy(), model.a.copy(), model.b.copy()
        imean, istd = model.intensity_mean.copy(), model.intensity_std.copy()
        if bcm.any():
            ref = model.bcm_mask & ~sel
            ref = ref if ref.any() else model.bcm_mask
            mean[bcm] = img[bcm]
            std[bcm] = np.median(model.std[ref], axis=0)
            a[bcm] = np.median(model.a[ref])
            b[bcm] = np.median(model.b[ref])
        if bim.any():
            ref = model.bim_mask & ~sel
            ref = ref if ref.any() else model.bim_mask
            imean[bim] = img[bim].mean(axis=1)
            istd[bim] = np.median(model.intensity_std[ref])
        # one frame is no clean window: whatever it held when handed back (a person who
        # stood on the ghost, say) leaves a ghost of its own when it goes, and that one
        # must pass the "learnt over motion" cue too. The updating marks the pixels clean
        # once it re-estimates them from a window of their background samples
        kept = model.kept.copy()
        kept[bcm | bim] = 0.0
        new = BackgroundModel(model.kind, mean, std, a, b, imean, istd, model.cfg,
                              model.thresholds, kept)
        self.model = new
        if self._updater is not None:
            self._updater.model = new
        return int(bcm.sum() + bim.sum())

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
        self._blob_mask = cleaned
        blobs = tuple(extract_blobs(cleaned, cfg.min_blob_area))
        obs = tuple(b for b in blobs if masks.accepts(b))
        return DetectionResult(idx, True, seg.class_map, fg, cleaned, blobs, obs, updated)


def _colour_hist(img: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """Normalised 512-bin colour histogram (8 levels per channel) of the pixels ``sel``."""
    q = (img[sel] >> 5).astype(np.int32)
    h = np.bincount(q[:, 0] * 64 + q[:, 1] * 8 + q[:, 2], minlength=512).astype(np.float64)
    return h / max(h.sum(), 1.0)

