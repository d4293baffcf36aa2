"""The one interface every frame source implements.

A :class:`Sequence` has a name, a frame count, a frame size, a frame rate and an explicit
first frame number (CAVIAR starts at 0, MOTChallenge at 1). Frames decode lazily: iterate
to stream them, or index by position (``seq[i]``) or by dataset frame number
(``seq.frame(number)``) for random access. A sequence may carry its ground truth.
"""

from __future__ import annotations

import abc
from typing import Iterator

from hmtt.annotations import Annotation, SequenceInfo
from hmtt.errors import SequenceError
from hmtt.frame import Frame

__all__ = ["Sequence"]


class Sequence(abc.ABC):
    """Abstract frame source. Subclasses implement :meth:`_read` (by 0-based index) and set
    ``name``, ``n_frames``, ``width``, ``height``, ``fps`` and ``first_frame``."""

    name: str
    n_frames: int
    width: int
    height: int
    fps: float
    first_frame: int

    @abc.abstractmethod
    def _read(self, index: int) -> Frame:
        """Decode the frame at 0-based ``index`` (already bounds-checked)."""

    def ground_truth(self) -> Annotation | None:
        """The sequence's own ground truth when its folder carries one, else None."""
        return None

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return self.n_frames

    def __getitem__(self, index: int) -> Frame:
        if not isinstance(index, int):
            raise TypeError(f"sequence indices are ints. Got {type(index).__name__}.")
        if index < 0:
            index += self.n_frames
        if not 0 <= index < self.n_frames:
            raise SequenceError(f"{self.name}: frame index {index} out of range "
                                f"0..{self.n_frames - 1}.")
        return self._read(index)

    def frame(self, number: int) -> Frame:
        """Random access by the dataset's frame number."""
        index = number - self.first_frame
        if not 0 <= index < self.n_frames:
            raise SequenceError(f"{self.name}: frame number {number} out of range "
                                f"{self.first_frame}..{self.first_frame + self.n_frames - 1}.")
        return self._read(index)

    def __iter__(self) -> Iterator[Frame]:
        for i in range(self.n_frames):
            yield self._read(i)

    def iter_range(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Stream frames with 0-based indices ``start <= i < stop``."""
        stop = self.n_frames if stop is None else min(stop, self.n_frames)
        for i in range(max(start, 0), stop):
            yield self._read(i)

    @property
    def last_frame(self) -> int:
        return self.first_frame + self.n_frames - 1

    def info(self) -> SequenceInfo:
        return SequenceInfo(name=self.name, width=self.width, height=self.height, fps=self.fps,
                            first_frame=self.first_frame, n_frames=self.n_frames)

    def info_dict(self) -> dict:
        """The ``hmtt-data info --json`` object."""
        return {"name": self.name, "frames": self.n_frames, "first_frame": self.first_frame,
                "width": self.width, "height": self.height, "fps": self.fps}

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, frames={self.n_frames}, "
                f"first_frame={self.first_frame}, size={self.width}x{self.height}, fps={self.fps})")
