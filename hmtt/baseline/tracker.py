"""The classic baseline tracker: OpenCV background subtraction (MOG2 or KNN), connected
components as blobs, and the SORT-style tracker of :mod:`hmtt.baseline.sort`.

Registry entry: name ``"baseline"``, config :class:`BaselineConfig`, runner
:func:`run_tracker`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import cv2
import numpy as np

from hmtt import __version__
from hmtt.annotations import Annotation, Provenance, Source, TargetRecord, attrs
from hmtt.baseline.config import BaselineConfig
from hmtt.baseline.sort import Sort, SortTrack
from hmtt.datasets.sequence import Sequence
from hmtt.errors import ConfigError
from hmtt.frame import Frame
from hmtt.geometry import Box

__all__ = ["BlobDetector", "BaselineSnapshot", "BaselineTracker", "run_tracker"]


class BlobDetector:
    """Foreground blobs of one frame from an OpenCV background subtractor.

    The foreground mask (shadows, value 127, dropped; ``ignore_boxes`` zeroed) is opened
    and closed with square kernels; every 8-connected component of at least ``min_area``
    pixels is a blob.
    """

    def __init__(self, config: BaselineConfig) -> None:
        self.config = config
        if config.subtractor == "mog2":
            self.model = cv2.createBackgroundSubtractorMOG2(
                history=config.history, varThreshold=config.var_threshold,
                detectShadows=config.detect_shadows)
        else:
            self.model = cv2.createBackgroundSubtractorKNN(
                history=config.history, dist2Threshold=config.dist2_threshold,
                detectShadows=config.detect_shadows)
        self._open = (cv2.getStructuringElement(cv2.MORPH_RECT, (config.open_size,) * 2)
                      if config.open_size > 1 else None)
        self._close = (cv2.getStructuringElement(cv2.MORPH_RECT, (config.close_size,) * 2)
                       if config.close_size > 1 else None)

    def foreground(self, image_rgb: np.ndarray) -> np.ndarray:
        """(H, W) bool foreground mask of the next frame (updates the background model)."""
        bgr = np.ascontiguousarray(image_rgb[..., ::-1])
        raw = self.model.apply(bgr, learningRate=self.config.learning_rate)
        fg = (raw > 200).astype(np.uint8)  # 255 foreground, 127 shadow, 0 background
        h, w = fg.shape
        for x, y, bw, bh in self.config.ignore_boxes:
            b = Box(x, y, bw, bh).clip(w, h)
            fg[int(b.y):int(math.ceil(b.y + b.h)), int(b.x):int(math.ceil(b.x + b.w))] = 0
        if self._open is not None:
            fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, self._open)
        if self._close is not None:
            fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, self._close)
        return fg.astype(bool)

    def detect(self, image_rgb: np.ndarray) -> np.ndarray:
        """(D, 4) float64 boxes ``(x, y, w, h)`` in pixels of the frame's blobs, in
        connected-component label order."""
        fg = self.foreground(image_rgb).astype(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=8)
        keep = stats[1:, cv2.CC_STAT_AREA] >= self.config.min_area
        s = stats[1:][keep]
        return s[:, [cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                     cv2.CC_STAT_HEIGHT]].astype(np.float64).reshape(-1, 4)


@dataclass(frozen=True, slots=True, eq=False)
class BaselineSnapshot:
    """The baseline after one frame: the frame's ``detections`` ((D, 4) float64 boxes
    ``(x, y, w, h)``, pixels) and every live track (``reported`` ones are its output)."""

    frame_index: int
    frame_number: int
    detections: np.ndarray = field(repr=False)
    tracks: tuple[SortTrack, ...]

    @property
    def reported(self) -> tuple[SortTrack, ...]:
        return tuple(t for t in self.tracks if t.reported)


class BaselineTracker:
    """Background subtraction + blobs + SORT; call :meth:`update` once per frame in order."""

    def __init__(self, config: BaselineConfig | None = None) -> None:
        self.config = config or BaselineConfig()
        self.detector = BlobDetector(self.config)
        self.sort = Sort(max_age=self.config.max_age, min_hits=self.config.min_hits,
                         iou_threshold=self.config.iou_threshold)

    def update(self, frame: Frame) -> BaselineSnapshot:
        dets = self.detector.detect(frame.image)
        tracks = self.sort.update(dets)
        return BaselineSnapshot(frame.index, frame.number, dets, tracks)


def run_tracker(sequence: Sequence, config: BaselineConfig | None = None, *, init=None,
                quiet: bool = False) -> Annotation:
    """Run the baseline over a whole sequence.

    Parameters
    ----------
    sequence : Sequence
    config : BaselineConfig, optional
    init : must be None: the baseline finds its targets itself (it takes the argument only
        to share the trackers' calling convention)
    quiet : bool, no progress bar

    Returns
    -------
    Annotation with one box record (``source=Source.TRACKER``) per reported track and frame.
    """
    from hmtt._progress import progress

    if init is not None:
        raise ConfigError("the baseline tracker initialises itself from its detections; "
                          "init must be None.")
    cfg = config or BaselineConfig()
    tracker = BaselineTracker(cfg)
    records = []
    for frame in progress(sequence, total=sequence.n_frames, desc=f"baseline {sequence.name}",
                          quiet=quiet):
        snap = tracker.update(frame)
        for t in snap.reported:
            records.append(TargetRecord(frame=frame.number, target_id=t.track_id,
                                        box=Box(*t.box_xywh), source=Source.TRACKER))
    params = attrs((f.name, getattr(cfg, f.name)) for f in fields(cfg))
    return Annotation(sequence=sequence.info(), records=tuple(records),
                      provenance=Provenance("hmtt.baseline", __version__, params))
