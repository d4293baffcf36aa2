"""Region geometry: ellipses, axis-aligned boxes, polygons and binary masks.

Conventions (used by every module of hmtt):

* Image coordinates in pixels, floats: ``x`` to the right, ``y`` down; the centre of the
  top-left pixel is ``(0, 0)``. A box ``(x, y, w, h)`` covers ``[x, x + w) × [y, y + h)``.
* An :class:`Ellipse` is ``(cx, cy, major, minor, angle)``: centre, the *full* lengths of
  its major and minor axes (diameters, like ``cv2.fitEllipse``), and the angle in
  **radians** of the major axis to the image x axis, measured from +x towards +y (so an
  upright person has ``angle ≈ π/2``). This is the thesis's blob representation
  ``z = (x, y, h, w, θ)`` of §5.3.3 with ``h = major``, ``w = minor``.
* All value types are frozen; masks hold read-only arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "polygon_mask",
    "ellipse_mask",
    "box_mask",
    "mask_ellipse",
    "Box",
    "Ellipse",
    "Polygon",
    "Mask",
    "Point",
    "iou_box",
    "iou_boxes",
    "iou_ellipse",
    "iou_ellipses",
    "iou_mask",
    "ellipse_from_moments",
    "ellipse_from_mask",
]

Point = tuple[float, float]


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{name} needs finite values. Got {values}.")


@dataclass(frozen=True, slots=True)
class Box:
    """Axis-aligned box, top-left corner ``(x, y)`` and size ``(w, h)`` in pixels."""

    x: float
    y: float
    w: float
    h: float

    def __post_init__(self) -> None:
        for n in ("x", "y", "w", "h"):
            object.__setattr__(self, n, float(getattr(self, n)))
        _finite("Box", self.x, self.y, self.w, self.h)
        if self.w < 0 or self.h < 0:
            raise ValueError(f"Box needs w >= 0 and h >= 0. Got w={self.w}, h={self.h}.")

    @classmethod
    def from_xyxy(cls, x1: float, y1: float, x2: float, y2: float) -> "Box":
        """Box from its corners ``(x1, y1)`` (top-left) and ``(x2, y2)`` (bottom-right)."""
        return cls(float(x1), float(y1), float(x2) - float(x1), float(y2) - float(y1))

    @classmethod
    def from_centre(cls, xc: float, yc: float, w: float, h: float) -> "Box":
        """Box from its centre and size (the CAVIAR and PETS convention)."""
        return cls(float(xc) - float(w) / 2.0, float(yc) - float(h) / 2.0, float(w), float(h))

    @property
    def xyxy(self) -> tuple[float, float, float, float]:
        return (self.x, self.y, self.x + self.w, self.y + self.h)

    @property
    def xywh(self) -> tuple[float, float, float, float]:
        return (self.x, self.y, self.w, self.h)

    @property
    def centre(self) -> Point:
        return (self.x + self.w / 2.0, self.y + self.h / 2.0)

    @property
    def area(self) -> float:
        return self.w * self.h

    def contains(self, x: float, y: float) -> bool:
        """Whether the point ``(x, y)`` lies in the box, edges included."""
        return self.x <= x <= self.x + self.w and self.y <= y <= self.y + self.h

    def to_polygon(self) -> "Polygon":
        x1, y1, x2, y2 = self.xyxy
        return Polygon(((x1, y1), (x2, y1), (x2, y2), (x1, y2)))

    def to_ellipse(self) -> "Ellipse":
        """The axis-aligned ellipse inscribed in the box."""
        cx, cy = self.centre
        if self.h >= self.w:
            return Ellipse(cx, cy, self.h, self.w, math.pi / 2.0)
        return Ellipse(cx, cy, self.w, self.h, 0.0)

    def clip(self, width: int, height: int) -> "Box":
        """The part of the box inside a ``width × height`` image (possibly empty)."""
        x1, y1, x2, y2 = self.xyxy
        x1, x2 = min(max(x1, 0.0), width), min(max(x2, 0.0), width)
        y1, y2 = min(max(y1, 0.0), height), min(max(y2, 0.0), height)
        return Box.from_xyxy(x1, y1, max(x1, x2), max(y1, y2))


@dataclass(frozen=True, slots=True)
class Ellipse:
    """Oriented ellipse: centre, full axis lengths (major ≥ minor), angle in radians."""

    cx: float
    cy: float
    major: float
    minor: float
    angle: float = 0.0

    def __post_init__(self) -> None:
        for n in ("cx", "cy", "major", "minor", "angle"):
            object.__setattr__(self, n, float(getattr(self, n)))
        _finite("Ellipse", self.cx, self.cy, self.major, self.minor, self.angle)
        if self.minor < 0 or self.major < self.minor:
            raise ValueError("Ellipse needs major >= minor >= 0. "
                             f"Got major={self.major}, minor={self.minor}.")

    @classmethod
    def make(cls, cx: float, cy: float, a: float, b: float, angle: float) -> "Ellipse":
        """Ellipse from axes in any order: swaps them (and turns the angle by π/2) if needed,
        and normalises the angle to ``[0, π)``."""
        a, b = abs(float(a)), abs(float(b))
        if b > a:
            a, b, angle = b, a, angle + math.pi / 2.0
        return cls(float(cx), float(cy), a, b, float(angle) % math.pi)

    @property
    def centre(self) -> Point:
        return (self.cx, self.cy)

    @property
    def area(self) -> float:
        return math.pi * self.major * self.minor / 4.0

    def scaled(self, factor: float) -> "Ellipse":
        """Same centre and angle, both axes multiplied by ``factor``."""
        return Ellipse(self.cx, self.cy, self.major * factor, self.minor * factor, self.angle)

    def bounding_box(self) -> Box:
        """Tight axis-aligned bounding box of the ellipse."""
        a, b = self.major / 2.0, self.minor / 2.0
        c, s = math.cos(self.angle), math.sin(self.angle)
        hw = math.sqrt((a * c) ** 2 + (b * s) ** 2)
        hh = math.sqrt((a * s) ** 2 + (b * c) ** 2)
        return Box(self.cx - hw, self.cy - hh, 2 * hw, 2 * hh)

    def to_polygon(self, n: int = 64) -> "Polygon":
        """Polygon of ``n`` vertices on the ellipse (counter-clockwise in image axes)."""
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        a, b = self.major / 2.0, self.minor / 2.0
        c, s = math.cos(self.angle), math.sin(self.angle)
        xs = self.cx + a * np.cos(t) * c - b * np.sin(t) * s
        ys = self.cy + a * np.cos(t) * s + b * np.sin(t) * c
        return Polygon(tuple(zip(xs.tolist(), ys.tolist())))

    def covariance(self) -> np.ndarray:
        """(2, 2) second-moment matrix of the filled ellipse (pixels²)."""
        a, b = self.major / 2.0, self.minor / 2.0
        c, s = math.cos(self.angle), math.sin(self.angle)
        rot = np.array([[c, -s], [s, c]])
        return rot @ np.diag([a * a / 4.0, b * b / 4.0]) @ rot.T

    def contains(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Boolean array: which points ``(xs, ys)`` lie inside the ellipse (any shape)."""
        return self.normalised_radius2(xs, ys) <= 1.0

    def normalised_radius2(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Squared normalised radius ``‖x‖²`` (1 on the boundary) of points, for kernels."""
        a, b = max(self.major / 2.0, 1e-9), max(self.minor / 2.0, 1e-9)
        c, s = math.cos(self.angle), math.sin(self.angle)
        dx, dy = np.asarray(xs, float) - self.cx, np.asarray(ys, float) - self.cy
        u = dx * c + dy * s
        v = -dx * s + dy * c
        return (u / a) ** 2 + (v / b) ** 2

    def to_mask(self, width: int, height: int) -> "Mask":
        """Pixels of a ``width × height`` image whose centres lie inside the ellipse."""
        bb = self.bounding_box().clip(width, height)
        x0, y0 = int(math.floor(bb.x)), int(math.floor(bb.y))
        x1, y1 = int(math.ceil(bb.x + bb.w)), int(math.ceil(bb.y + bb.h))
        if x1 <= x0 or y1 <= y0:
            return Mask.empty()
        ys, xs = np.mgrid[y0:y1, x0:x1]
        return Mask(x0, y0, self.contains(xs, ys)).cropped()


@dataclass(frozen=True, slots=True)
class Polygon:
    """Simple polygon: a tuple of ``(x, y)`` vertices in pixels (closed implicitly)."""

    points: tuple[Point, ...]

    def __post_init__(self) -> None:
        pts = tuple((float(x), float(y)) for x, y in self.points)
        for p in pts:
            _finite("Polygon", *p)
        if pts:  # its bounding box must be a Box too (a width past the float range is none)
            xs, ys = [x for x, _ in pts], [y for _, y in pts]
            if not (math.isfinite(max(xs) - min(xs)) and math.isfinite(max(ys) - min(ys))):
                raise ValueError(f"Polygon needs a finite extent. Got x {min(xs)}..{max(xs)}, "
                                 f"y {min(ys)}..{max(ys)}.")
        object.__setattr__(self, "points", pts)

    @classmethod
    def from_array(cls, arr: np.ndarray) -> "Polygon":
        """Polygon from an ``(N, 2)`` array."""
        arr = np.asarray(arr, dtype=float).reshape(-1, 2)
        return cls(tuple(map(tuple, arr.tolist())))

    def as_array(self) -> np.ndarray:
        """``(N, 2)`` float64 array of vertices."""
        return np.asarray(self.points, dtype=float).reshape(-1, 2)

    @property
    def area(self) -> float:
        """Absolute area by the shoelace formula."""
        p = self.as_array()
        if len(p) < 3:
            return 0.0
        x, y = p[:, 0], p[:, 1]
        return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)

    def bounding_box(self) -> Box:
        p = self.as_array()
        if len(p) == 0:
            return Box(0.0, 0.0, 0.0, 0.0)
        return Box.from_xyxy(p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max())

    def to_mask(self, width: int, height: int) -> "Mask":
        """Rasterise (pixel centres inside, OpenCV fill rule) into a ``width × height`` image."""
        import cv2

        p = self.as_array()
        if len(p) < 3:
            return Mask.empty()
        full = np.zeros((height, width), np.uint8)
        pts = np.round(p * 16.0).astype(np.int32).reshape(-1, 1, 2)
        cv2.fillPoly(full, [pts], 1, lineType=cv2.LINE_8, shift=4)
        return Mask(0, 0, full.astype(bool)).cropped()

    def contains(self, x: float, y: float) -> bool:
        """Whether the point lies inside (or on) the polygon."""
        import cv2

        p = self.as_array().astype(np.float32).reshape(-1, 1, 2)
        if len(p) < 3:
            return False
        return cv2.pointPolygonTest(p, (float(x), float(y)), False) >= 0


def _readonly(a: np.ndarray) -> np.ndarray:
    # a view, so that freezing it never freezes the caller's own array
    a = np.ascontiguousarray(a, dtype=bool).view()
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True, eq=False)
class Mask:
    """Binary mask stored as a crop: ``bits`` (H, W) bool placed with its top-left pixel at
    ``(x0, y0)`` of the image. Read-only."""

    x0: int
    y0: int
    bits: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        b = np.asarray(self.bits)
        if b.ndim != 2:
            raise ValueError(f"Mask bits must be 2-D. Got shape {b.shape}.")
        object.__setattr__(self, "x0", int(self.x0))
        object.__setattr__(self, "y0", int(self.y0))
        object.__setattr__(self, "bits", _readonly(b))

    @classmethod
    def empty(cls) -> "Mask":
        return cls(0, 0, np.zeros((0, 0), bool))

    @classmethod
    def from_full(cls, full: np.ndarray) -> "Mask":
        """Mask from a full-image (H, W) array (non-zero = inside), cropped to its content."""
        return cls(0, 0, np.asarray(full) != 0).cropped()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mask):
            return NotImplemented
        a, b = self.cropped(), other.cropped()
        return a.x0 == b.x0 and a.y0 == b.y0 and a.bits.shape == b.bits.shape and bool(
            np.array_equal(a.bits, b.bits))

    def __hash__(self) -> int:
        c = self.cropped()
        return hash((c.x0, c.y0, c.bits.shape, c.bits.tobytes()))

    @property
    def area(self) -> int:
        return int(self.bits.sum())

    def cropped(self) -> "Mask":
        """The same mask cropped to the bounding box of its set pixels."""
        if self.bits.size == 0 or not self.bits.any():
            return Mask(0, 0, np.zeros((0, 0), bool)) if self.bits.size else self
        rows = np.flatnonzero(self.bits.any(axis=1))
        cols = np.flatnonzero(self.bits.any(axis=0))
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        if r0 == 0 and c0 == 0 and r1 == self.bits.shape[0] and c1 == self.bits.shape[1]:
            return self
        return Mask(self.x0 + c0, self.y0 + r0, self.bits[r0:r1, c0:c1])

    def to_full(self, width: int, height: int) -> np.ndarray:
        """(height, width) bool array of the whole image (parts outside it are dropped)."""
        return self.window(0, 0, width, height)

    def window(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """(y1 − y0, x1 − x0) bool array: the mask's pixels in the image window
        ``[x0, x1) × [y0, y1)`` (parts outside the window are dropped)."""
        out = np.zeros((max(y1 - y0, 0), max(x1 - x0, 0)), bool)
        h, w = self.bits.shape
        xa, ya = max(self.x0, x0), max(self.y0, y0)
        xb, yb = min(self.x0 + w, x1), min(self.y0 + h, y1)
        if xb > xa and yb > ya:
            out[ya - y0:yb - y0, xa - x0:xb - x0] = self.bits[ya - self.y0:yb - self.y0,
                                                              xa - self.x0:xb - self.x0]
        return out

    def clipped(self, width: int, height: int) -> "Mask":
        """The part of the mask inside a ``width × height`` image, placed where it is (its
        array is the mask's array cut to the image; empty when wholly outside)."""
        h, w = self.bits.shape
        xa, ya = max(self.x0, 0), max(self.y0, 0)
        xb, yb = min(self.x0 + w, width), min(self.y0 + h, height)
        if xb <= xa or yb <= ya:
            return Mask.empty()
        return Mask(xa, ya, self.window(xa, ya, xb, yb))

    def bounding_box(self) -> Box:
        c = self.cropped()
        return Box(float(c.x0), float(c.y0), float(c.bits.shape[1]), float(c.bits.shape[0]))

    def union(self, other: "Mask") -> "Mask":
        return _combine(self, other, np.logical_or)

    def intersection(self, other: "Mask") -> "Mask":
        return _combine(self, other, np.logical_and)

    def difference(self, other: "Mask") -> "Mask":
        return _combine(self, other, lambda a, b: a & ~b)


def _combine(a: Mask, b: Mask, op) -> Mask:
    if a.bits.size == 0 and b.bits.size == 0:
        return Mask.empty()
    boxes = [m for m in (a, b) if m.bits.size]
    x0 = min(m.x0 for m in boxes)
    y0 = min(m.y0 for m in boxes)
    x1 = max(m.x0 + m.bits.shape[1] for m in boxes)
    y1 = max(m.y0 + m.bits.shape[0] for m in boxes)
    def place(m: Mask) -> np.ndarray:
        out = np.zeros((y1 - y0, x1 - x0), bool)
        if m.bits.size:
            out[m.y0 - y0:m.y0 - y0 + m.bits.shape[0], m.x0 - x0:m.x0 - x0 + m.bits.shape[1]] = m.bits
        return out
    return Mask(x0, y0, op(place(a), place(b))).cropped()


# --------------------------------------------------------------------------- overlaps

def iou_boxes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of boxes.

    Parameters
    ----------
    a : (N, 4) array_like, boxes ``(x, y, w, h)`` in pixels
    b : (M, 4) array_like, boxes ``(x, y, w, h)`` in pixels

    Returns
    -------
    (N, M) float64 ndarray; 0 where the union is empty.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    ax1, ay1 = a[:, 0:1], a[:, 1:2]
    ax2, ay2 = ax1 + a[:, 2:3], ay1 + a[:, 3:4]
    bx1, by1 = b[:, 0], b[:, 1]
    bx2, by2 = bx1 + b[:, 2], by1 + b[:, 3]
    iw = np.clip(np.minimum(ax2, bx2) - np.maximum(ax1, bx1), 0.0, None)
    ih = np.clip(np.minimum(ay2, by2) - np.maximum(ay1, by1), 0.0, None)
    inter = iw * ih
    # areas from the same corner differences as the intersection (as TrackEval and
    # motmetrics do): ``w * h`` differs from ``((x + w) - x) * h`` by an ulp with decimal
    # coordinates, enough to make identical boxes' IoU differ from 1 and to flip a match
    # at an IoU of exactly the threshold
    union = (ax2 - ax1) * (ay2 - ay1) + (bx2 - bx1) * (by2 - by1) - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return out


def iou_box(a: Box, b: Box) -> float:
    """IoU of two boxes."""
    return float(iou_boxes(np.array([a.xywh]), np.array([b.xywh]))[0, 0])


def iou_ellipse(a: Ellipse, b: Ellipse, *, n: int = 128) -> float:
    """IoU of two ellipses from the exact intersection of ``n``-gon approximations
    (relative error below 1e-3 for n = 128)."""
    import cv2

    if a.area <= 0 or b.area <= 0:
        return 0.0
    pa = a.to_polygon(n).as_array().astype(np.float32)
    pb = b.to_polygon(n).as_array().astype(np.float32)
    inter, _ = cv2.intersectConvexConvex(pa, pb)
    area_a = Polygon.from_array(pa).area
    area_b = Polygon.from_array(pb).area
    union = area_a + area_b - inter
    return float(inter / union) if union > 0 else 0.0


def iou_ellipses(a: Sequence[Ellipse], b: Sequence[Ellipse], *, n: int = 128) -> np.ndarray:
    """(len(a), len(b)) pairwise ellipse IoU; pairs whose bounding boxes miss are 0."""
    out = np.zeros((len(a), len(b)))
    if not len(a) or not len(b):
        return out
    bb = iou_boxes([e.bounding_box().xywh for e in a], [e.bounding_box().xywh for e in b])
    for i, j in zip(*np.nonzero(bb > 0)):
        out[i, j] = iou_ellipse(a[i], b[j], n=n)
    return out


def iou_mask(a: Mask, b: Mask) -> float:
    """IoU of two binary masks (0 when both are empty)."""
    inter = a.intersection(b).area
    union = a.area + b.area - inter
    return inter / union if union else 0.0


def ellipse_from_moments(m00: float, mx: float, my: float, cxx: float, cxy: float,
                         cyy: float) -> Ellipse:
    """Moment-preserving ellipse (§5.3.3): an ellipse with the same area-normalised first
    and second central moments. ``cxx, cxy, cyy`` are the central second moments divided by
    ``m00`` (variances in pixels²). Full axes are ``4 sqrt(λ)`` of the covariance."""
    if m00 <= 0:
        raise ValueError(f"ellipse_from_moments needs a positive area. Got m00={m00}.")
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
    l1, l2 = tr / 2.0 + disc, max(tr / 2.0 - disc, 0.0)
    angle = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
    return Ellipse.make(mx, my, 4.0 * math.sqrt(max(l1, 0.0)), 4.0 * math.sqrt(l2), angle)


def ellipse_from_mask(mask: Mask | np.ndarray) -> Ellipse | None:
    """Moment-preserving ellipse of a binary mask (None when it is empty). A mask given as
    an array is read in image coordinates."""
    m = mask if isinstance(mask, Mask) else Mask(0, 0, np.asarray(mask) != 0)
    ys, xs = np.nonzero(m.bits)
    if len(xs) == 0:
        return None
    xs = xs + m.x0
    ys = ys + m.y0
    mx, my = xs.mean(), ys.mean()
    dx, dy = xs - mx, ys - my
    # + 1/12: a pixel is a unit square, not a point (keeps 1-pixel-wide blobs non-degenerate)
    return ellipse_from_moments(float(len(xs)), float(mx), float(my),
                                float((dx * dx).mean() + 1 / 12), float((dx * dy).mean()),
                                float((dy * dy).mean() + 1 / 12))


def points_array(points: Iterable[Point]) -> np.ndarray:
    """``(N, 2)`` float array from an iterable of points."""
    return np.asarray(list(points), dtype=float).reshape(-1, 2)


# --------------------------------------------------------------------------- unit-square grid
# Regions sampled with one convention for every shape (annotation masks, evaluation): mask
# pixel ``(i, j)`` is the unit square ``[i, i+1) × [j, j+1)`` of image coordinates, as a box
# ``(x, y, w, h)`` covers ``[x, x+w) × [y, y+h)``, and lies inside a region when its centre
# ``(i + ½, j + ½)`` does. A box with integer corners gives exactly ``w × h`` pixels whose
# bounding box is the box itself, a 10×10 square polygon 100 pixels (OpenCV's scanline fill,
# :meth:`Polygon.to_mask`, takes both boundaries: 121), and the moment ellipse of a mask is
# centred where its bounding box is. (The tracker's own masks, :meth:`Ellipse.to_mask` and
# :func:`ellipse_from_mask`, count pixel ``i`` at coordinate ``i``.)

def polygon_mask(poly: Polygon) -> Mask:
    """The pixels whose centres lie inside ``poly`` (even-odd rule, half-open on both
    axes: a centre on a left or top edge is inside, on a right or bottom edge outside)."""
    p = poly.as_array()
    if len(p) < 3:
        return Mask.empty()
    q = np.roll(p, -1, axis=0)
    lo_y, hi_y = np.minimum(p[:, 1], q[:, 1]), np.maximum(p[:, 1], q[:, 1])
    j0 = int(math.ceil(p[:, 1].min() - 0.5))
    j1 = int(math.ceil(p[:, 1].max() - 0.5))  # rows j0 .. j1 - 1
    i0 = int(math.ceil(p[:, 0].min() - 0.5))
    i1 = int(math.ceil(p[:, 0].max() - 0.5))
    if j1 <= j0 or i1 <= i0:
        return Mask.empty()
    yc = np.arange(j0, j1, dtype=float)[:, None] + 0.5  # (R, 1) row centres
    cross = (lo_y[None, :] <= yc) & (yc < hi_y[None, :])  # (R, E); horizontal edges never
    r, e = np.nonzero(cross)
    t = (yc[r, 0] - p[e, 1]) / (q[e, 1] - p[e, 1])
    x = p[e, 0] + t * (q[e, 0] - p[e, 0])
    # a crossing at x toggles every column whose centre is at or right of it
    col = np.clip(np.ceil(x - 0.5).astype(np.int64) - i0, 0, i1 - i0)
    toggle = np.zeros((j1 - j0, i1 - i0 + 1), np.int32)
    np.add.at(toggle, (r, col), 1)
    bits = (np.cumsum(toggle, axis=1)[:, :-1] & 1).astype(bool)
    return Mask(i0, j0, bits).cropped()


def ellipse_mask(ellipse: Ellipse) -> Mask:
    """The pixels whose centres lie inside the ellipse (boundary included)."""
    bb = ellipse.bounding_box()
    i0, j0 = int(math.floor(bb.x)), int(math.floor(bb.y))
    i1, j1 = int(math.ceil(bb.x + bb.w)) + 1, int(math.ceil(bb.y + bb.h)) + 1
    ys, xs = np.mgrid[j0:j1, i0:i1]
    return Mask(i0, j0, ellipse.contains(xs + 0.5, ys + 0.5)).cropped()


def box_mask(box: Box) -> Mask:
    """The pixels whose centres lie in ``[x, x + w) × [y, y + h)``."""
    i0, j0 = int(math.ceil(box.x - 0.5)), int(math.ceil(box.y - 0.5))
    i1, j1 = int(math.ceil(box.x + box.w - 0.5)), int(math.ceil(box.y + box.h - 0.5))
    if i1 <= i0 or j1 <= j0:
        return Mask.empty()
    return Mask(i0, j0, np.ones((j1 - j0, i1 - i0), bool))


def mask_ellipse(mask: Mask) -> Ellipse | None:
    """The moment-preserving ellipse (§5.3.3) of a mask's pixels taken as unit squares:
    :func:`hmtt.geometry.ellipse_from_mask` (which counts pixel ``i`` at coordinate ``i``)
    moved by half a pixel to the squares' centres. None for an empty mask."""
    e = ellipse_from_mask(mask)
    if e is None:
        return None
    return Ellipse(e.cx + 0.5, e.cy + 0.5, e.major, e.minor, e.angle)
