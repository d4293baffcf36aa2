"""The frame type every level consumes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Frame"]


@dataclass(frozen=True, slots=True, eq=False)
class Frame:
    """One decoded image of a sequence.

    Attributes
    ----------
    index : int
        0-based position in the sequence.
    number : int
        The dataset's own frame number (``first_frame + index``), the one ground truth uses.
    image : (H, W, 3) uint8 ndarray
        RGB pixels (not OpenCV's BGR), read-only.
    source : str or None
        The file it was decoded from (None for generated frames).
    """

    index: int
    number: int
    image: np.ndarray = field(repr=False)
    source: str | None = None

    def __post_init__(self) -> None:
        img = np.asarray(self.image)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise ValueError(f"Frame image must be (H, W, 3) uint8 RGB. Got {img.shape} {img.dtype}.")
        if img.flags.writeable:
            img = img.view()
            img.setflags(write=False)
        object.__setattr__(self, "image", img)

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])
