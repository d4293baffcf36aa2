"""Blob detection and representation (§5.3.3).

The fused foreground mask is filtered (majority, closing, opening), grouped into
8-connected components, and components smaller than a minimum area are dropped. Each blob
keeps its label, contour, mask, bounding box and the moment-preserving orientable ellipse
``z = (x̄, ȳ, h, w, θ)`` (h, w the full major and minor axes, θ the angle of the major
axis to the image x axis in radians, [0, π)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from hmtt.geometry import Box, Ellipse, Mask, ellipse_from_moments

__all__ = ["Blob", "clean_mask", "extract_blobs", "blob_from_mask"]


def _kernel(size: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


@dataclass(frozen=True, slots=True, eq=False)
class Blob:
    """One connected foreground component.

    Attributes
    ----------
    label : int
        1-based component label in the frame.
    area : int
        Pixels.
    box : Box
        Tight bounding box ``(x, y, w, h)`` in pixels.
    ellipse : Ellipse
        Moment-preserving ellipse (same area-normalised first and second moments).
    mask : Mask
        The component's pixels (a cropped, read-only mask).
    contour : (N, 2) int32 ndarray
        Outer contour ``(x, y)`` in image pixels, read-only (N ≥ 1).
    """

    label: int
    area: int
    box: Box
    ellipse: Ellipse
    mask: Mask = field(repr=False)
    contour: np.ndarray = field(repr=False)

    @property
    def centroid(self) -> tuple[float, float]:
        return (self.ellipse.cx, self.ellipse.cy)

    @property
    def z(self) -> np.ndarray:
        """(5,) float64 observation ``(x, y, h, w, θ)`` of §5.3.3."""
        e = self.ellipse
        return np.array([e.cx, e.cy, e.major, e.minor, e.angle])


def clean_mask(foreground: np.ndarray, *, majority_size: int = 3, closing_size: int = 5,
               opening_size: int = 3, ignore: np.ndarray | None = None) -> np.ndarray:
    """Majority filter, closing, opening of a foreground mask (§5.3.3).

    Parameters
    ----------
    foreground : (H, W) bool ndarray
    majority_size, closing_size, opening_size : int
        Odd sizes of the majority window and the elliptic structuring elements (1 skips).
    ignore : (H, W) bool ndarray, optional
        Non-interesting pixels (§5.3.4), cleared before filtering so they never form blobs.

    Returns
    -------
    (H, W) bool ndarray
    """
    fg = np.asarray(foreground)
    if fg.ndim != 2:
        raise ValueError(f"foreground must be a 2-D mask. Got shape {fg.shape}.")
    # a 0/1 image: the median, dilation and erosion of binary images do not depend on the
    # foreground value, so the bool mask is filtered as its uint8 view without a copy
    src = np.ascontiguousarray(fg, dtype=bool).view(np.uint8)
    m = src
    if ignore is not None:
        m = src.copy()
        np.copyto(m, 0, where=np.asarray(ignore, bool))
    if majority_size > 1:
        m = cv2.medianBlur(m, majority_size)  # binary median = majority vote of the window
    if closing_size > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _kernel(closing_size))
    if opening_size > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _kernel(opening_size))
    if ignore is not None:
        np.copyto(m, 0, where=np.asarray(ignore, bool))
    return m > 0 if m is src else m.view(bool)


def blob_from_mask(mask: Mask | np.ndarray, label: int = 1) -> Blob | None:
    """Blob of one binary region (None when it is empty). Never fails on degenerate shapes:
    a single pixel, a one-pixel line or a contour of fewer than 5 points still gives a
    finite ellipse (each pixel counts as a unit square, +1/12 on the variances)."""
    m = mask if isinstance(mask, Mask) else Mask(0, 0, np.asarray(mask) != 0)
    m = m.cropped()
    if m.bits.size == 0:
        return None
    crop = m.bits.astype(np.uint8)
    mo = cv2.moments(crop, binaryImage=True)
    m00 = mo["m00"]
    if m00 <= 0:
        return None
    cx, cy = mo["m10"] / m00, mo["m01"] / m00
    ellipse = ellipse_from_moments(m00, m.x0 + cx, m.y0 + cy, mo["mu20"] / m00 + 1.0 / 12.0,
                                   mo["mu11"] / m00, mo["mu02"] / m00 + 1.0 / 12.0)
    padded = cv2.copyMakeBorder(crop, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    contours, _ = cv2.findContours(padded, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if contours:
        c = max(contours, key=len).reshape(-1, 2).astype(np.int32) + (m.x0 - 1, m.y0 - 1)
    else:
        c = np.array([[m.x0, m.y0]], np.int32)
    c.setflags(write=False)
    return Blob(label=int(label), area=int(round(m00)), box=m.bounding_box(), ellipse=ellipse,
                mask=m, contour=c)


def extract_blobs(mask: np.ndarray, min_area: int = 1) -> list[Blob]:
    """8-connected components of a mask with at least ``min_area`` pixels, as blobs
    (labels 1..N in order of the components' top-left pixel)."""
    m = np.asarray(mask)
    if m.ndim != 2:
        raise ValueError(f"mask must be 2-D. Got shape {m.shape}.")
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8,
                                                           ltype=cv2.CV_32S)
    blobs: list[Blob] = []
    for lab in range(1, n):  # one iteration per component, not per pixel
        x, y, w, h, area = (int(v) for v in stats[lab])
        if area < min_area:
            continue
        bits = labels[y:y + h, x:x + w] == lab
        b = blob_from_mask(Mask(x, y, bits), label=len(blobs) + 1)
        if b is not None:
            blobs.append(b)
    return blobs
