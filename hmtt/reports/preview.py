"""Preview rendering: a frame with its annotations drawn, contact sheets, PNG output.

OpenCV drawing only (no matplotlib). Images are RGB ``(H, W, 3) uint8`` throughout.
Colours are one per id, shared with the rerun recordings (:func:`id_colour`: golden-ratio
hues; groups a darker palette), so a target looks the same in every report.

What :func:`draw_annotations` draws for each record, in this order:

* occluded regions hatched with diagonal lines in the target's colour (and outlined);
* the contour polygon, the ellipse and the box (groups: box only, thicker, labelled
  ``G<id>`` with their members);
* head (filled disc) and feet (cross) marks;
* the id label at the top-left corner of the box (``?`` suffix when not visible at all);

and the frame's events as text lines in the bottom-left corner.
"""

from __future__ import annotations

import math
import os
from typing import Iterable, Mapping, Sequence

import cv2
import numpy as np

from hmtt._io import atomic_write_bytes
from hmtt.annotations import Event, Kind, TargetRecord
from hmtt.reports.recording import id_colour

__all__ = ["crop_strip", "draw_annotations", "contact_sheet", "write_png", "event_text",
           "active_events", "hatch_polygon", "id_colour"]

_SHIFT = 4
_ONE = 1 << _SHIFT
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _check_image(image: np.ndarray, what: str = "image") -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"{what} must be an (H, W, 3) uint8 RGB array. "
                         f"Got shape {img.shape} dtype {img.dtype}.")
    return img


def _fx(points: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(points, float) * _ONE).astype(np.int32).reshape(-1, 1, 2)


_SAFE_COORD = float(1 << 26)  # |coordinate| * 16 (fixed point) stays within int32


def _near_image(point, width: int, height: int) -> bool:
    return -_MARGIN <= point[0] <= width + _MARGIN and -_MARGIN <= point[1] <= height + _MARGIN


# Drawing coordinates are clipped to the image plus this margin (pixels): OpenCV takes
# int32 fixed-point coordinates, and a diverged track (a box at 1e10) must not crash a
# preview. The margin is wider than any stroke, so the clip's own edges are never visible.
_MARGIN = 32


def _clip_polygon(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """(K, 2) the polygon ``points`` (N, 2) clipped to the image plus :data:`_MARGIN`
    (Sutherland–Hodgman against a rectangle): the same visible pixels, bounded coordinates."""
    pts = [tuple(p) for p in np.asarray(points, float).reshape(-1, 2)]
    lo_x, lo_y, hi_x, hi_y = -_MARGIN, -_MARGIN, width + _MARGIN, height + _MARGIN
    for axis, bound, keep_below in ((0, lo_x, False), (0, hi_x, True), (1, lo_y, False),
                                    (1, hi_y, True)):
        if not pts:
            break
        inside = (lambda p: p[axis] <= bound) if keep_below else (lambda p: p[axis] >= bound)
        out = []
        for i, cur in enumerate(pts):
            prev = pts[i - 1]
            if inside(cur) != inside(prev):
                t = (bound - prev[axis]) / (cur[axis] - prev[axis])
                out.append((prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])))
            if inside(cur):
                out.append(cur)
        pts = out
    return np.asarray(pts, float).reshape(-1, 2)


def _rectangle(img: np.ndarray, box, colour, thickness: int) -> None:
    """The outline of ``box`` (pixels ``round(x)`` .. ``round(x + w) - 1``), its corners
    clamped to the image plus :data:`_MARGIN` (exact for an axis-aligned rectangle: the
    visible part does not change)."""
    H, W = img.shape[:2]

    def clamp(v: float, size: int) -> int:
        return int(min(max(v, -_MARGIN), size + _MARGIN))

    x0, y0 = clamp(round(box.x), W), clamp(round(box.y), H)
    x1, y1 = clamp(round(box.x + box.w) - 1, W), clamp(round(box.y + box.h) - 1, H)
    cv2.rectangle(img, (x0, y0), (x1, y1), colour, thickness, cv2.LINE_8)


def hatch_polygon(image: np.ndarray, points: np.ndarray, colour: tuple[int, int, int], *,
                  spacing: int = 6, thickness: int = 1) -> None:
    """Hatch (in place) the inside of a polygon with 45° lines ``spacing`` pixels apart.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray, modified in place
    points : (N, 2) array_like, polygon vertices in pixels
    colour : RGB of the lines
    """
    H, W = image.shape[:2]
    pts = _clip_polygon(points, W, H)
    if len(pts) < 3:
        return
    x0 = max(int(math.floor(pts[:, 0].min())) - 1, 0)
    y0 = max(int(math.floor(pts[:, 1].min())) - 1, 0)
    x1 = min(int(math.ceil(pts[:, 0].max())) + 2, W)
    y1 = min(int(math.ceil(pts[:, 1].max())) + 2, H)
    if x1 <= x0 or y1 <= y0:
        return
    inside = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillPoly(inside, [_fx(pts - (x0, y0))], 1, cv2.LINE_8, _SHIFT)
    # the polygon's own boundary pixels count as inside (thin regions still get lines)
    cv2.polylines(inside, [_fx(pts - (x0, y0))], True, 1, 1, cv2.LINE_8, _SHIFT)
    ys, xs = np.mgrid[y0:y1, x0:x1]
    lines = ((xs + ys) % max(int(spacing), 2)) < max(int(thickness), 1)
    sel = lines & inside.astype(bool)
    image[y0:y1, x0:x1][sel] = colour


def event_text(event: Event) -> str:
    """One line describing an event, e.g. ``grouping 1,2`` or ``occluded 2 by 1``."""
    s = f"{event.kind.value} {','.join(map(str, event.targets))}".rstrip()
    if event.partners:
        joiner = " by " if event.kind.value in ("occluded", "occlusion_end") else " with "
        s += joiner + ",".join(map(str, event.partners))
    if event.group is not None:
        s += f" G{event.group}"
    return s


def active_events(events: Iterable[Event], frame: int) -> list[Event]:
    """Events in progress at ``frame``: instants at that frame and intervals covering it."""
    out = []
    for e in events:
        end = e.frame if e.end_frame is None else e.end_frame
        if e.frame <= frame <= end:
            out.append(e)
    return out


def _label(img: np.ndarray, text: str, x: float, y: float, colour, scale: float,
           thick: int) -> None:
    (tw, th), base = cv2.getTextSize(text, _FONT, scale, thick)
    H, W = img.shape[:2]
    x = int(min(max(x, 0), max(W - tw - 2, 0)))
    y = int(min(max(y - th - base - 2, 0), max(H - th - base - 2, 0)))
    cv2.rectangle(img, (x, y), (x + tw + 2, y + th + base + 2), colour, -1)
    lum = 0.299 * colour[0] + 0.587 * colour[1] + 0.114 * colour[2]
    ink = (0, 0, 0) if lum > 128 else (255, 255, 255)
    cv2.putText(img, text, (x + 1, y + th + 1), _FONT, scale, ink, thick, cv2.LINE_AA)


def draw_annotations(image_rgb: np.ndarray, records: Sequence[TargetRecord],
                     events: Sequence[Event] = (), *,
                     id_colours: Mapping[tuple[Kind, int] | int, tuple[int, int, int]] | None = None,
                     contours: bool = True, ellipses: bool = True, boxes: bool = True,
                     parts: bool = True, labels: bool = True, hatch_spacing: int | None = None,
                     title: str | None = None) -> np.ndarray:
    """Draw annotation records (and a frame's events) on a copy of an image.

    Parameters
    ----------
    image_rgb : (H, W, 3) uint8 ndarray
        The frame, RGB.
    records : sequence of TargetRecord
        Records of this frame (single targets and groups).
    events : sequence of Event
        Events to list as text (e.g. :func:`active_events` of the frame).
    id_colours : mapping, optional
        RGB colour per ``(kind, id)`` or per single-target id; others get
        :func:`id_colour`.
    contours, ellipses, boxes, parts, labels : bool
        Which layers to draw.
    hatch_spacing : int, optional
        Distance between hatch lines in pixels (default scales with the image: 6 at 288
        rows).
    title : str, optional
        A line of text at the top-left (e.g. the frame number).

    Returns
    -------
    (H, W, 3) uint8 ndarray
        A new image; the input is not modified.
    """
    img = _check_image(image_rgb).copy()
    H, W = img.shape[:2]
    k = max(H, 1) / 288.0
    thick = max(int(round(k)), 1)
    scale = 0.38 * max(k, 0.6)
    spacing = hatch_spacing if hatch_spacing is not None else max(int(round(6 * k)), 3)
    colours = dict(id_colours or {})

    def colour_of(r: TargetRecord) -> tuple[int, int, int]:
        c = colours.get((r.kind, r.target_id))
        if c is None and r.kind == Kind.SINGLE:
            c = colours.get(r.target_id)
        return tuple(int(v) for v in (c if c is not None else id_colour(r.target_id, r.kind)))

    ordered = sorted(records, key=lambda r: (r.kind == Kind.SINGLE, r.target_id))
    for r in ordered:  # groups first (underneath), then single targets
        col = colour_of(r)
        for poly in r.occluded_regions:
            pts = _clip_polygon(poly.as_array(), W, H)
            hatch_polygon(img, pts, col, spacing=spacing, thickness=thick)
            if len(pts) >= 2:
                cv2.polylines(img, [_fx(pts)], True, col, 1, cv2.LINE_8, _SHIFT)
        if r.kind == Kind.GROUP:
            if r.box is not None or r.ellipse is not None or r.contour is not None:
                b = r.region_box()
                _rectangle(img, b, col, thick + 1)
                if labels:
                    mem = "" if not r.members else ":" + ",".join(map(str, r.members))
                    text = f"G{r.target_id}{mem}"
                    tw = cv2.getTextSize(text, _FONT, scale, 1)[0][0]
                    _label(img, text, b.x + b.w - tw - 2, b.y, col, scale, 1)
            continue
        if contours and r.contour is not None and len(r.contour.points) >= 2:
            pts = _clip_polygon(r.contour.as_array(), W, H)
            if len(pts) >= 2:
                cv2.polylines(img, [_fx(pts)], True, col, thick, cv2.LINE_8, _SHIFT)
        if ellipses and r.ellipse is not None:
            e = r.ellipse
            reach = max(abs(e.cx), abs(e.cy)) + e.major
            if reach < _SAFE_COORD:
                cv2.ellipse(img, (int(round(e.cx * _ONE)), int(round(e.cy * _ONE))),
                            (int(round(e.major / 2 * _ONE)), int(round(e.minor / 2 * _ONE))),
                            math.degrees(e.angle), 0.0, 360.0, col, thick, cv2.LINE_AA, _SHIFT)
            else:  # too far for OpenCV's fixed point: its outline as a clipped polygon
                pts = _clip_polygon(e.to_polygon(720).as_array(), W, H)
                if len(pts) >= 2:
                    cv2.polylines(img, [_fx(pts)], True, col, thick, cv2.LINE_AA, _SHIFT)
        box = r.box
        if box is None and r.mask_file is None:
            box = r.region_box()
        if boxes and box is not None:
            _rectangle(img, box, col, thick)
        if parts:
            head, feet = r.head, r.feet
            rad = max(int(round(2 * k)), 2)
            # marks entirely outside the image are not drawn (and would overflow OpenCV)
            head = head if head is not None and _near_image(head, W, H) else None
            feet = feet if feet is not None and _near_image(feet, W, H) else None
            if head is not None:
                cv2.circle(img, (int(round(head[0])), int(round(head[1]))), rad, col, -1,
                           cv2.LINE_8)
                cv2.circle(img, (int(round(head[0])), int(round(head[1]))), rad, (0, 0, 0), 1,
                           cv2.LINE_8)
            if feet is not None:
                fx, fy = int(round(feet[0])), int(round(feet[1]))
                d = rad + 1
                cv2.line(img, (fx - d, fy - d), (fx + d, fy + d), col, thick, cv2.LINE_8)
                cv2.line(img, (fx - d, fy + d), (fx + d, fy - d), col, thick, cv2.LINE_8)
        if labels and box is not None:
            _label(img, f"{r.target_id}" + ("" if r.visible else "?"), box.x, box.y, col,
                   scale, 1)
    lines = [event_text(e) for e in events]
    if lines:
        (_, th), base = cv2.getTextSize("Ag", _FONT, scale, 1)
        step = th + base + 3
        y = H - 4 - step * len(lines)
        width = max(cv2.getTextSize(s, _FONT, scale, 1)[0][0] for s in lines) + 8
        y0 = max(y - 2, 0)
        region = img[y0:H, 0:min(width, W)]
        region[:] = (region.astype(np.uint16) * 2 // 5).astype(np.uint8)  # darken
        for i, s in enumerate(lines):
            cv2.putText(img, s, (4, y + (i + 1) * step - base), _FONT, scale, (255, 255, 255),
                        1, cv2.LINE_AA)
    if title:
        _label(img, title, 2, 2 + 20 * k, (255, 255, 255), scale, 1)
    return img


def contact_sheet(images: Sequence[np.ndarray], cols: int | None = None, *,
                  labels: Sequence[str] | None = None, cell_width: int | None = None,
                  gap: int = 4, background: tuple[int, int, int] = (32, 32, 32)) -> np.ndarray:
    """Tile images into one sheet, row by row.

    Parameters
    ----------
    images : sequence of (H, W, 3) uint8 ndarrays
        RGB tiles (resized to the first one's size, or to ``cell_width`` wide keeping
        its aspect ratio).
    cols : int, optional
        Tiles per row (default: ``ceil(sqrt(n))``).
    labels : sequence of str, optional
        A caption per tile (top-left).
    gap : int
        Pixels between tiles and around the sheet.

    Returns
    -------
    (rows·h + (rows+1)·gap, cols·w + (cols+1)·gap, 3) uint8 ndarray
    """
    if not len(images):
        raise ValueError("contact_sheet needs at least one image. Got 0.")
    n = len(images)
    if cols is None:
        cols = int(math.ceil(math.sqrt(n)))
    if cols < 1:
        raise ValueError(f"cols must be >= 1. Got {cols}.")
    if labels is not None and len(labels) != n:
        raise ValueError(f"labels must have one entry per image ({n}). Got {len(labels)}.")
    if gap < 0:
        raise ValueError(f"gap must be >= 0. Got {gap}.")
    first = _check_image(images[0], "images[0]")
    h, w = first.shape[:2]
    if cell_width is not None:
        if cell_width < 1:
            raise ValueError(f"cell_width must be >= 1. Got {cell_width}.")
        h, w = max(int(round(h * cell_width / w)), 1), int(cell_width)
    rows = int(math.ceil(n / cols))
    sheet = np.empty((rows * h + (rows + 1) * gap, cols * w + (cols + 1) * gap, 3), np.uint8)
    sheet[:] = background
    scale = 0.4 * max(h / 288.0, 0.6)
    for i, im in enumerate(images):
        im = _check_image(im, f"images[{i}]")
        if im.shape[:2] != (h, w):
            im = cv2.resize(im, (w, h), interpolation=cv2.INTER_AREA)
        r, c = divmod(i, cols)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        sheet[y:y + h, x:x + w] = im
        if labels is not None and labels[i]:
            tile = sheet[y:y + h, x:x + w]
            _label(tile, str(labels[i]), 2, 2 + 20 * h / 288.0, (255, 255, 255), scale, 1)
    return sheet


def crop_strip(images: Sequence[np.ndarray], boxes: Sequence, *, labels: Sequence[str] | None = None,
               height: int = 120, margin: float = 0.2, cols: int = 12) -> np.ndarray:
    """A per-target strip: the target's crop from each image, side by side.

    Parameters
    ----------
    images : sequence of (H, W, 3) uint8 RGB frames (usually with the annotations drawn)
    boxes : sequence of :class:`~hmtt.geometry.Box`, the target's box in each image
    labels : a caption per crop (e.g. the frame number)
    height : every crop is resized to this height, keeping its aspect ratio, then padded to
        the widest crop
    margin : context around the box, as a share of its size
    cols : crops per row

    Returns
    -------
    (H', W', 3) uint8 sheet of crops (a crop whose box misses the image is left blank).
    """
    if not len(images):
        raise ValueError("crop_strip needs at least one image. Got 0.")
    if len(boxes) != len(images):
        raise ValueError(f"crop_strip needs one box per image ({len(images)}). Got {len(boxes)}.")
    if height < 8 or margin < 0 or cols < 1:
        raise ValueError(f"need height >= 8, margin >= 0, cols >= 1. Got {height}, {margin}, {cols}.")
    crops = []
    for i, (im, b) in enumerate(zip(images, boxes)):
        im = _check_image(im, f"images[{i}]")
        H, W = im.shape[:2]
        mx, my = margin * b.w, margin * b.h
        x0, y0 = max(int(math.floor(b.x - mx)), 0), max(int(math.floor(b.y - my)), 0)
        x1, y1 = min(int(math.ceil(b.x + b.w + mx)), W), min(int(math.ceil(b.y + b.h + my)), H)
        if x1 - x0 < 1 or y1 - y0 < 1:
            crops.append(np.zeros((height, max(height // 2, 1), 3), np.uint8))
            continue
        c = im[y0:y1, x0:x1]
        w = max(int(round(c.shape[1] * height / c.shape[0])), 1)
        crops.append(cv2.resize(c, (w, height), interpolation=cv2.INTER_AREA))
    width = max(c.shape[1] for c in crops)
    padded = []
    for c in crops:
        tile = np.full((height, width, 3), 32, np.uint8)
        off = (width - c.shape[1]) // 2
        tile[:, off:off + c.shape[1]] = c
        padded.append(tile)
    return contact_sheet(padded, min(cols, len(padded)), labels=labels)


def write_png(path: str | os.PathLike[str], image_rgb: np.ndarray) -> None:
    """Write an RGB image (or an (H, W) grey one) as a lossless PNG, atomically."""
    img = np.asarray(image_rgb)
    if img.ndim == 2 and img.dtype == np.uint8:
        data = img
    else:
        data = np.ascontiguousarray(_check_image(img)[..., ::-1])
    ok, buf = cv2.imencode(".png", data, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:
        raise OSError(f"{os.fspath(path)}: PNG encoding failed")
    atomic_write_bytes(path, buf.tobytes())
