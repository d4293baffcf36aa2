"""Scene regions (§5.3.4, §5.5.7.3): region of interest, security border, non-interesting
areas, read from a TOML file in image pixel coordinates::

    roi = [[x, y], [x, y], [x, y], ...]        # polygon; default: the whole image
    security_border = 10                        # pixels around the ROI
    ignore = [[[x, y], [x, y], [x, y], ...]]    # non-interesting polygons, never blobs

Pixels are segmented in the whole image; non-interesting pixels never form blobs; a blob
becomes an observation only if part of it is inside the ROI or its centroid lies within
the security border around the ROI.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from hmtt._io import atomic_write_text
from hmtt.detection.blobs import Blob
from hmtt.errors import FormatError
from hmtt.geometry import Polygon

__all__ = ["SceneRegions", "RegionMasks", "load_regions", "save_regions"]

_KEYS = {"roi", "security_border", "ignore"}


@dataclass(frozen=True, slots=True)
class SceneRegions:
    """ROI polygon (None: the whole image), security border (pixels) and ignored polygons.

    ``source`` names the file the regions came from (for error messages)."""

    roi: Polygon | None = None
    security_border: int = 0
    ignore: tuple[Polygon, ...] = ()
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.security_border, bool) or not isinstance(self.security_border, int) \
                or self.security_border < 0:
            raise FormatError(f"security_border must be an integer >= 0. Got {self.security_border!r}.",
                              path=self.source, element="security_border")

    def masks(self, width: int, height: int) -> "RegionMasks":
        """Rasterise the regions for a ``width × height`` image, checking they fit in it."""
        self.check_inside(width, height)
        if self.roi is None:
            roi = np.ones((height, width), bool)
        else:
            roi = self.roi.to_mask(width, height).to_full(width, height)
        if self.security_border > 0:
            k = 2 * self.security_border + 1
            se = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
            accept = cv2.dilate(roi.astype(np.uint8), se) > 0
        else:
            accept = roi.copy()
        ignore = np.zeros((height, width), bool)
        for p in self.ignore:
            ignore |= p.to_mask(width, height).to_full(width, height)
        for a in (roi, accept, ignore):
            a.setflags(write=False)
        return RegionMasks(roi=roi, border=accept, ignore=ignore)

    def check_inside(self, width: int, height: int) -> None:
        """Raise :class:`FormatError` naming the polygon and vertex outside the image
        (vertices may lie on the image edge: ``0 <= x <= width``, ``0 <= y <= height``)."""
        polys = ([("roi", self.roi)] if self.roi is not None else []) + \
            [(f"ignore[{i}]", p) for i, p in enumerate(self.ignore)]
        for name, poly in polys:
            for j, (x, y) in enumerate(poly.points):
                if not (0.0 <= x <= width and 0.0 <= y <= height):
                    raise FormatError(f"{name} vertex {j} ({x:g}, {y:g}) is outside the "
                                      f"{width}x{height} image", path=self.source, element=name)


@dataclass(frozen=True, slots=True, eq=False)
class RegionMasks:
    """Rasterised regions: (H, W) bool ``roi``, ``border`` (ROI grown by the security
    border) and ``ignore``."""

    roi: np.ndarray
    border: np.ndarray
    ignore: np.ndarray

    def accepts(self, blob: Blob) -> bool:
        """Whether a blob becomes an observation (§5.3.4): part of it inside the ROI, or
        its centroid inside the security border."""
        h, w = self.roi.shape
        m = blob.mask
        bh, bw = m.bits.shape
        x0, y0 = max(m.x0, 0), max(m.y0, 0)
        x1, y1 = min(m.x0 + bw, w), min(m.y0 + bh, h)
        if x1 > x0 and y1 > y0:
            sub = m.bits[y0 - m.y0:y1 - m.y0, x0 - m.x0:x1 - m.x0]
            if np.any(sub & self.roi[y0:y1, x0:x1]):
                return True
        cx, cy = int(round(blob.ellipse.cx)), int(round(blob.ellipse.cy))
        return 0 <= cx < w and 0 <= cy < h and bool(self.border[cy, cx])


def _polygon(value: object, name: str, path: str) -> Polygon:
    if not isinstance(value, list) or len(value) < 3:
        raise FormatError(f"{name} must be a list of at least 3 [x, y] vertices. Got {value!r}.",
                          path=path, element=name)
    pts = []
    for j, v in enumerate(value):
        if (not isinstance(v, list) or len(v) != 2
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
                or not all(math.isfinite(c) for c in v)):
            raise FormatError(f"{name} vertex {j} must be [x, y] with two finite numbers. Got {v!r}.",
                              path=path, element=name)
        pts.append((float(v[0]), float(v[1])))
    poly = Polygon(tuple(pts))
    if poly.area <= 0:
        raise FormatError(f"{name} has zero area", path=path, element=name)
    return poly


def load_regions(path: str | Path) -> SceneRegions:
    """Read a regions TOML file.

    Raises
    ------
    FormatError
        Missing file, invalid TOML (with its line), unknown keys, malformed polygons.
        Whether polygons fit the image is checked by :meth:`SceneRegions.masks`.
    """
    p = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise FormatError("no such regions file", path=p) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"cannot read regions file: {exc}", path=p) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FormatError(f"not valid TOML: {exc}", path=p,
                          line=getattr(exc, "lineno", None)) from exc
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise FormatError(f"unknown key(s) {unknown}; valid keys are {sorted(_KEYS)}", path=p)
    roi = _polygon(data["roi"], "roi", p) if "roi" in data else None
    ign = data.get("ignore", [])
    if not isinstance(ign, list):
        raise FormatError(f"ignore must be a list of polygons. Got {ign!r}.", path=p, element="ignore")
    ignore = tuple(_polygon(v, f"ignore[{i}]", p) for i, v in enumerate(ign))
    return SceneRegions(roi=roi, security_border=data.get("security_border", 0), ignore=ignore,
                        source=p)


def save_regions(regions: SceneRegions, path: str | Path) -> None:
    """Write regions as TOML (atomically)."""
    def fmt(poly: Polygon) -> str:
        return "[" + ", ".join(f"[{x:g}, {y:g}]" for x, y in poly.points) + "]"
    lines = []
    if regions.roi is not None:
        lines.append(f"roi = {fmt(regions.roi)}")
    lines.append(f"security_border = {regions.security_border}")
    if regions.ignore:
        lines.append("ignore = [" + ", ".join(fmt(p) for p in regions.ignore) + "]")
    atomic_write_text(path, "\n".join(lines) + "\n")
