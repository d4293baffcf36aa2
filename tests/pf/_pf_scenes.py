"""Tiny constructed scenes for the particle-filter tests: coloured ellipses moving on a
noisy grey background, with exact ground truth."""

from __future__ import annotations

import math

import numpy as np

from hmtt.annotations import Annotation, SequenceInfo, Source, TargetRecord
from hmtt.datasets.sequence import Sequence
from hmtt.frame import Frame
from hmtt.geometry import Ellipse


class ArraySequence(Sequence):
    """A Sequence over in-memory RGB frames with an exact ground truth."""

    def __init__(self, frames, gt: Annotation | None, name: str = "constructed",
                 first_frame: int = 0) -> None:
        self._frames = [np.ascontiguousarray(f) for f in frames]
        self._gt = gt
        self.name = name
        self.n_frames = len(self._frames)
        self.height, self.width = self._frames[0].shape[:2]
        self.fps = 25.0
        self.first_frame = first_frame

    def _read(self, index: int) -> Frame:
        return Frame(index, self.first_frame + index, self._frames[index])

    def ground_truth(self) -> Annotation | None:
        return self._gt


def moving_ellipses(tracks, *, n_frames: int, size=(160, 120), noise: float = 8.0,
                    seed: int = 0, background: int = 120, banded: bool = False) -> ArraySequence:
    """Render ``tracks`` — a list of ``(colour, f(t) -> Ellipse)`` drawn back to front
    (later tracks occlude earlier ones) — on a grey background with Gaussian noise.
    ``banded`` paints the top quarter of each ellipse light and the bottom quarter dark
    (head and legs), giving a grey template some vertical structure."""
    rng = np.random.default_rng(seed)
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w]
    frames, records = [], []
    for t in range(n_frames):
        img = np.full((h, w, 3), float(background))
        for tid, (colour, fn) in enumerate(tracks):
            e = fn(t)
            inside = e.contains(xs, ys)
            img[inside] = colour
            if banded:
                img[inside & (ys < e.cy - e.major / 4)] = (235, 235, 235)
                img[inside & (ys > e.cy + e.major / 4)] = (20, 20, 20)
            records.append(TargetRecord(frame=t, target_id=tid, ellipse=e, box=e.bounding_box(),
                                        source=Source.SYNTHETIC))
        img += rng.normal(0.0, noise, img.shape)
        frames.append(np.clip(np.round(img), 0, 255).astype(np.uint8))
    gt = Annotation(sequence=SequenceInfo("constructed", w, h, 25.0, 0, n_frames),
                    records=tuple(records))
    return ArraySequence(frames, gt)


def two_separated(n_frames: int = 40, seed: int = 0, banded: bool = False) -> ArraySequence:
    """Red target moving right along y = 35, blue moving left along y = 85 (2 px/frame)."""
    red = ((210, 40, 40), lambda t: Ellipse(30 + 2.0 * t, 35, 30, 16, math.pi / 2))
    blue = ((40, 70, 210), lambda t: Ellipse(130 - 2.0 * t, 85, 30, 16, math.pi / 2))
    return moving_ellipses([red, blue], n_frames=n_frames, seed=seed, banded=banded)


def crossing(n_frames: int = 50, seed: int = 0) -> ArraySequence:
    """Red (behind) and blue (in front) crossing on the same row: full occlusion of red
    around frame 25."""
    red = ((210, 40, 40), lambda t: Ellipse(30 + 2.0 * t, 60, 30, 16, math.pi / 2))
    blue = ((40, 70, 210), lambda t: Ellipse(130 - 2.0 * t, 60, 34, 20, math.pi / 2))
    return moving_ellipses([red, blue], n_frames=n_frames, seed=seed)
