"""The classes of the segmentation map M_t (eq. 5.13), shared by the background model and
the segmentation."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["PixelClass"]


class PixelClass(IntEnum):
    """Classes of the segmentation map M_t (eq. 5.13)."""

    BGC = 0  # background under the colour model
    FGC = 1  # foreground: different chromaticity
    S = 2  # shadow: same chromaticity, darker
    H = 3  # highlight: same chromaticity, brighter
    BB = 4  # background beyond the sensor range
    DF = 5  # dark foreground (beyond the range, much darker)
    LF = 6  # light foreground (beyond the range, much brighter)
    BGI = 7  # background under the intensity model
    FGI = 8  # foreground under the intensity model
    UNMODELLED = 9  # no model, no motion by frame differencing
    UNMODELLED_MOVING = 10  # no model, moving by frame differencing
