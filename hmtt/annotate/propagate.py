"""Tracker-assisted propagation: from a keyframe, follow the target for N frames and propose
records for review, stopping when the tracker's confidence drops.

The tracker sits behind a small interface, :class:`RegionTracker` (``start`` on the
keyframe, then ``step`` per frame returning an ellipse and a confidence in [0, 1]), so the
full hierarchical tracker can replace the default later. The default,
:class:`MeanShiftTracker`, is the colour mean-shift of §5.5.6 reduced to one feature:

* model: an Epanechnikov-weighted hue–saturation histogram of the keyframe ellipse
  (Comaniciu et al.; pixels too dark or too grey for a reliable hue go to one extra bin);
* background: the same histogram of a ring around the ellipse; back-projection weights
  ``p_k / (p_k + q_k)`` favour the target's own colours (a centre-surround ratio in the
  spirit of the bin weighting of eqs. 5.45–5.49);
* each frame: ``cv2.meanShift`` of the back-projection from the previous window, the
  ellipse's size and orientation kept fixed (as the thesis's ABT candidate, §5.5.6);
* confidence: the Bhattacharyya coefficient ρ = Σ √(p_k q_k) of the model and the candidate
  histogram at the new position (§5.5.4).

Records are ``Source.TRACKER`` with the confidence, marked as keyframes (so interpolation
keeps them, as CVAT keeps tracked shapes) — ``accept`` makes them manual once reviewed,
``review`` lists those still to review. Propagation never overwrites a keyframe: it stops
at the first frame where the target has one; tracker or interpolated records on the way
are replaced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hmtt._progress import progress
from hmtt.annotations import Annotation, Kind, Source, TargetRecord
from hmtt.errors import AnnotationError
from hmtt.geometry import Box, Ellipse

__all__ = ["RegionTracker", "MeanShiftTracker", "PropagationConfig", "propagate",
           "TRACKERS", "make_tracker", "PropagationResult"]


@dataclass(frozen=True, slots=True)
class PropagationConfig:
    """Parameters of propagation and of the default mean-shift tracker."""

    min_confidence: float = 0.6  # stop when the Bhattacharyya coefficient falls below (§5.5.4)
    hue_bins: int = 16  # hue bins of the colour model
    sat_bins: int = 8  # saturation bins of the colour model
    min_saturation: int = 40  # pixels below this saturation (0-255) go to the grey bin
    min_value: int = 40  # pixels below this value (0-255) go to the grey bin
    ring: float = 0.5  # background ring width, fraction of the ellipse axes
    max_iterations: int = 20  # mean-shift iterations per frame
    epsilon: float = 0.5  # mean-shift convergence, pixels
    tracker: str = "meanshift"  # name in TRACKERS

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError(f"min_confidence must be in [0, 1]. Got {self.min_confidence}.")
        for name in ("hue_bins", "sat_bins", "max_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1. Got {getattr(self, name)}.")
        if not 0 <= self.min_saturation <= 255 or not 0 <= self.min_value <= 255:
            raise ValueError("min_saturation and min_value must be in 0..255. "
                             f"Got {self.min_saturation}, {self.min_value}.")
        if not self.ring > 0:
            raise ValueError(f"ring must be > 0. Got {self.ring}.")
        if not self.epsilon > 0:
            raise ValueError(f"epsilon must be > 0. Got {self.epsilon}.")
        if self.tracker not in TRACKERS:
            raise ValueError(f"tracker must be one of {', '.join(TRACKERS)}. Got {self.tracker!r}.")


class RegionTracker(Protocol):
    """What propagation needs from a tracker."""

    def start(self, image: np.ndarray, region: Ellipse) -> None:
        """Learn the target from its keyframe: ``image`` (H, W, 3) uint8 RGB."""

    def step(self, image: np.ndarray) -> tuple[Ellipse, float]:
        """The target's region in the next frame and a confidence in [0, 1]."""


class MeanShiftTracker:
    """Colour-histogram mean-shift tracker (see the module docstring)."""

    def __init__(self, config: PropagationConfig | None = None) -> None:
        self.cfg = config or PropagationConfig()
        self.region: Ellipse | None = None
        self.model: np.ndarray | None = None
        self.weights: np.ndarray | None = None

    # -- histograms
    def _bins(self, image: np.ndarray) -> np.ndarray:
        """(H, W) int bin index of every pixel; the last bin holds dark or grey pixels."""
        import cv2

        hsv = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2HSV)
        h = hsv[..., 0].astype(np.int32) * self.cfg.hue_bins // 180
        s = hsv[..., 1].astype(np.int32) * self.cfg.sat_bins // 256
        b = h * self.cfg.sat_bins + s
        grey = (hsv[..., 1] < self.cfg.min_saturation) | (hsv[..., 2] < self.cfg.min_value)
        b[grey] = self.cfg.hue_bins * self.cfg.sat_bins
        return b

    @property
    def _n_bins(self) -> int:
        return self.cfg.hue_bins * self.cfg.sat_bins + 1

    def _hist(self, bins: np.ndarray, e: Ellipse, *, ring: bool = False) -> np.ndarray:
        H, W = bins.shape
        grow = 1.0 + self.cfg.ring if ring else 1.0
        outer = e.scaled(grow)
        bb = outer.bounding_box().clip(W, H)
        x0, y0 = int(math.floor(bb.x)), int(math.floor(bb.y))
        x1, y1 = int(math.ceil(bb.x + bb.w)), int(math.ceil(bb.y + bb.h))
        if x1 <= x0 or y1 <= y0:
            return np.zeros(self._n_bins)
        ys, xs = np.mgrid[y0:y1, x0:x1]
        r2 = e.normalised_radius2(xs, ys)
        if ring:
            w = ((r2 > 1.0) & (r2 <= grow * grow)).astype(float)
        else:
            w = np.clip(1.0 - r2, 0.0, None)  # Epanechnikov profile
        h = np.bincount(bins[y0:y1, x0:x1].ravel(), weights=w.ravel(), minlength=self._n_bins)
        total = h.sum()
        return h / total if total > 0 else h

    # -- interface
    def start(self, image: np.ndarray, region: Ellipse) -> None:
        bins = self._bins(image)
        self.model = self._hist(bins, region)
        if self.model.sum() == 0:
            raise AnnotationError("the keyframe region lies outside the image: nothing to track.")
        background = self._hist(bins, region, ring=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.weights = np.where(self.model + background > 0,
                                    self.model / (self.model + background), 0.0)
        self.region = region

    def step(self, image: np.ndarray) -> tuple[Ellipse, float]:
        import cv2

        if self.region is None:
            raise AnnotationError("MeanShiftTracker.step before start.")
        bins = self._bins(image)
        H, W = bins.shape
        backproj = (self.weights[bins] * 255.0).astype(np.uint8)
        e = self.region
        bb = e.bounding_box()
        w, h = max(int(round(bb.w)), 1), max(int(round(bb.h)), 1)
        x, y = int(round(bb.x)), int(round(bb.y))
        # keep the window inside the image (cv2.meanShift clips it otherwise)
        x = min(max(x, 0), max(W - w, 0))
        y = min(max(y, 0), max(H - h, 0))
        crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, self.cfg.max_iterations,
                self.cfg.epsilon)
        _, (nx, ny, nw, nh) = cv2.meanShift(backproj, (x, y, min(w, W), min(h, H)), crit)
        dx, dy = (nx - x), (ny - y)
        new = Ellipse(e.cx + dx, e.cy + dy, e.major, e.minor, e.angle)
        cand = self._hist(bins, new)
        conf = float(np.sum(np.sqrt(self.model * cand)))  # Bhattacharyya coefficient
        self.region = new
        return new, conf


TRACKERS = {"meanshift": MeanShiftTracker}
"""Propagation trackers by name (the full hmtt tracker registers here when it lands)."""


def make_tracker(config: PropagationConfig) -> RegionTracker:
    return TRACKERS[config.tracker](config)


@dataclass(frozen=True)
class PropagationResult:
    """What a propagation did: the frames proposed, their confidences, and why it stopped."""

    frames: tuple[int, ...]
    confidences: tuple[float, ...]
    stopped: str


def propagate(ann: Annotation, sequence, target_id: int, frame: int, count: int, *,
              kind: Kind = Kind.SINGLE, backward: bool = False,
              config: PropagationConfig | None = None, tracker: RegionTracker | None = None,
              quiet: bool = True, report: list | None = None) -> Annotation:
    """Propose tracker-made records for ``count`` frames after (or before) ``frame``.

    Parameters
    ----------
    ann : Annotation
    sequence : hmtt.datasets.sequence.Sequence
        The frames (``sequence.frame(number)`` by dataset frame number).
    target_id, frame : int
        The target and the frame of the record to start from (any record; its ellipse, or
        the box's inscribed ellipse, is the model region).
    count : int
        How many frames to propose at most.
    tracker : RegionTracker, optional
        Default: ``make_tracker(config)``.
    report : list, optional
        Receives one :class:`PropagationResult`.

    Returns
    -------
    Annotation with the proposed records.
    """
    cfg = config or PropagationConfig()
    if count < 1:
        raise AnnotationError(f"propagate needs a positive frame count. Got {count}.")
    start = next((r for r in ann.records_at(frame, kind) if r.target_id == target_id), None)
    if start is None:
        ann.target(target_id, kind)
        raise AnnotationError(f"frame {frame}: {kind} {target_id} has no record to propagate from.")
    try:
        region = start.region_ellipse()
    except AnnotationError:
        raise AnnotationError(f"frame {frame}: {kind} {target_id} has only a mask file; set an "
                              "ellipse or box to propagate from.") from None
    first, last = sequence.first_frame, sequence.first_frame + sequence.n_frames - 1
    if not first <= frame <= last:
        raise AnnotationError(f"frame {frame} is not in the sequence {sequence.name} "
                              f"({first}..{last}).")
    box0 = start.region_box() if start.box is not None or start.contour is not None \
        else region.bounding_box()
    trk = tracker or make_tracker(cfg)
    trk.start(np.asarray(sequence.frame(frame).image), region)
    existing = {r.frame: r for r in ann.track(target_id, kind)}
    step = -1 if backward else 1
    frames = [frame + step * i for i in range(1, count + 1)]
    new: list[TargetRecord] = []
    confs: list[float] = []
    stopped = f"{count} frames done"
    H, W = sequence.height, sequence.width
    for f in progress(frames, total=len(frames), desc="propagate", quiet=quiet):
        if not first <= f <= last:
            stopped = f"sequence ends at frame {f - step}"
            break
        old = existing.get(f)
        if old is not None and old.keyframe and old.source != Source.TRACKER:
            stopped = f"keyframe at frame {f}"
            break
        e, conf = trk.step(np.asarray(sequence.frame(f).image))
        if conf < cfg.min_confidence:
            stopped = f"confidence {conf:.2f} < {cfg.min_confidence} at frame {f}"
            break
        # the start record's box moves with the ellipse (its size, like the ellipse's, is kept)
        box = Box(box0.x + e.cx - region.cx, box0.y + e.cy - region.cy, box0.w, box0.h)
        if box.clip(W, H).area == 0:
            stopped = f"left the image at frame {f}"
            break
        base = dict(ellipse=e, box=box, contour=None, mask_file=None, keyframe=True,
                    source=Source.TRACKER, confidence=round(conf, 4))
        if old is not None:
            rec = old.replace(occluded_regions=(), occluded=False, visible=True, parts=(),
                              **base)
        else:
            rec = TargetRecord(f, target_id, kind, members=start.members, **base)
        new.append(rec)
        confs.append(conf)
    if report is not None:
        report.append(PropagationResult(tuple(r.frame for r in new), tuple(confs), stopped))
    if not new:
        return ann
    keys = {(r.frame, r.kind, r.target_id) for r in new}
    return ann.with_records([r for r in ann.records if (r.frame, r.kind, r.target_id)
                             not in keys] + new)

