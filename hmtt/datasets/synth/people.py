"""Articulated-looking synthetic people: body geometry, rasterisation and texturing.

A person is drawn upright from a :class:`Pose` (ground-contact point of the feet, height,
width scale, gait phase and leg-swing amplitude) and a :class:`Look` (head, hair, torso and
legs colours plus a texture field fixed to the body). Rasterisation is exact and binary
(OpenCV polygon filling with 1/16-pixel vertex precision, no anti-aliasing), so the
silhouette a frame shows is exactly the ground-truth mask.

Body proportions, as fractions of the height ``h`` measured up from the feet:

* head: ellipse centred at ``0.925 h``, half-axes ``0.06 h`` (across) × ``0.075 h``;
  the upper 35 % of the head is hair;
* torso: hexagon from ``0.46 h`` (hips, half-width ``0.12 h·a``) to ``0.86 h`` (shoulders,
  half-width ``0.12 h·a``, widest ``0.155 h·a`` at ``0.80 h``), ``a`` the width scale;
* legs: two quadrilaterals from the hips (``±0.06 h·a``, at ``0.48 h``) to the feet, width
  ``0.10 h·a`` at the hip and ``0.07 h·a`` at the foot; the feet swing in antiphase by
  ``± amplitude · sin(phase)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["Pose", "Look", "PersonRaster", "PART_HEAD", "PART_HAIR", "PART_TORSO",
           "PART_LEGS", "rasterise", "colourise", "random_look", "head_point"]

PART_HEAD, PART_HAIR, PART_TORSO, PART_LEGS = 1, 2, 3, 4
_SHIFT = 4  # fixed-point bits of vertex coordinates for cv2 filling (1/16 pixel)
_ONE = 1 << _SHIFT


@dataclass(frozen=True, slots=True)
class Pose:
    """Where and how a person stands in one frame.

    Attributes
    ----------
    x, y : float
        Ground-contact point between the feet, pixels (image axes, y down).
    height : float
        Body height in pixels (top of the head to the feet).
    aspect : float
        Width scale (1 = the proportions above); changes the aspect ratio.
    phase : float
        Gait phase in radians.
    swing : float
        Foot swing amplitude in pixels (0 when standing).
    """

    x: float
    y: float
    height: float
    aspect: float = 1.0
    phase: float = 0.0
    swing: float = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class Look:
    """Colours (RGB, 0–255) of the body parts and a texture field fixed to the body.

    ``texture`` is a (64, 32) float32 field of zero-mean values sampled in body
    coordinates (rows: height fraction from the feet, columns: horizontal offset over
    ``[-0.5 h, 0.5 h]``); ``stripes`` the number of horizontal stripes on the torso per
    body height (0: none).
    """

    head: tuple[float, float, float]
    hair: tuple[float, float, float]
    torso: tuple[float, float, float]
    legs: tuple[float, float, float]
    texture: np.ndarray = field(repr=False)
    stripes: float = 0.0
    contrast: float = 0.18

    def palette(self) -> dict[int, tuple[float, float, float]]:
        return {PART_HEAD: self.head, PART_HAIR: self.hair, PART_TORSO: self.torso,
                PART_LEGS: self.legs}


def random_look(rng: np.random.Generator, torso: tuple[float, float, float],
                legs: tuple[float, float, float], *, jitter: float = 12.0,
                stripes: float | None = None) -> Look:
    """A :class:`Look` around the given torso and legs colours (jittered by ``rng``), a
    skin-coloured head, dark hair and a smooth texture field drawn from ``rng``."""
    def jit(c):
        return tuple(float(np.clip(v + rng.uniform(-jitter, jitter), 20.0, 235.0)) for v in c)

    skin = jit((205.0, 160.0, 130.0))
    hair = jit((60.0, 45.0, 35.0))
    small = rng.standard_normal((8, 4)).astype(np.float32)
    tex = cv2.resize(small, (32, 64), interpolation=cv2.INTER_CUBIC)
    tex += 0.35 * rng.standard_normal((64, 32)).astype(np.float32)
    tex = (tex - tex.mean()) / max(float(tex.std()), 1e-6)
    if stripes is None:
        stripes = float(rng.choice([0.0, 0.0, 9.0, 13.0]))
    return Look(head=skin, hair=hair, torso=jit(torso), legs=jit(legs), texture=tex,
                stripes=stripes)


def head_point(pose: Pose) -> tuple[float, float]:
    """Centre of the head ellipse, pixels."""
    return (pose.x, pose.y - 0.925 * pose.height)


@dataclass(frozen=True, slots=True, eq=False)
class PersonRaster:
    """A rasterised person: part labels on a crop placed at ``(x0, y0)`` of the image
    (the crop may extend beyond the image borders).

    Attributes
    ----------
    x0, y0 : int
        Image position of the crop's top-left pixel.
    labels : (h, w) uint8 ndarray
        0 outside the body, else ``PART_HEAD``, ``PART_HAIR``, ``PART_TORSO``, ``PART_LEGS``.
    """

    x0: int
    y0: int
    labels: np.ndarray = field(repr=False)

    @property
    def silhouette(self) -> np.ndarray:
        return self.labels > 0


def _fixed(points: list[tuple[float, float]], x0: int, y0: int) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64) - (x0, y0)
    return np.round(arr * _ONE).astype(np.int32).reshape(-1, 1, 2)


def rasterise(pose: Pose) -> PersonRaster:
    """Exact binary part-label raster of a person (legs, then torso, then head and hair).

    Parameters
    ----------
    pose : Pose

    Returns
    -------
    PersonRaster
        Crop covering the whole body (pixel centres inside the parts).
    """
    h, a, x, y = pose.height, pose.aspect, pose.x, pose.y
    half = 0.2 * h * a + abs(pose.swing) + 0.1 * h + 2
    x0, y0 = int(math.floor(x - half)), int(math.floor(y - h - 2))
    x1, y1 = int(math.ceil(x + half)), int(math.ceil(y + 3))
    lab = np.zeros((y1 - y0, x1 - x0), np.uint8)
    hip_y = y - 0.48 * h
    s = math.sin(pose.phase)
    for side, sign in ((-1.0, 1.0), (1.0, -1.0)):  # left / right leg, in antiphase
        hip_x = x + side * 0.06 * h * a
        foot_x = x + side * 0.04 * h * a + sign * pose.swing * s
        hw, fw = 0.05 * h * a, 0.035 * h * a
        quad = [(hip_x - hw, hip_y), (hip_x + hw, hip_y), (foot_x + fw, y), (foot_x - fw, y)]
        cv2.fillConvexPoly(lab, _fixed(quad, x0, y0), PART_LEGS, cv2.LINE_8, _SHIFT)
    torso = [(x - 0.12 * h * a, y - 0.86 * h), (x + 0.12 * h * a, y - 0.86 * h),
             (x + 0.155 * h * a, y - 0.80 * h), (x + 0.12 * h * a, y - 0.46 * h),
             (x - 0.12 * h * a, y - 0.46 * h), (x - 0.155 * h * a, y - 0.80 * h)]
    cv2.fillConvexPoly(lab, _fixed(torso, x0, y0), PART_TORSO, cv2.LINE_8, _SHIFT)
    hx, hy = head_point(pose)
    centre = (int(round((hx - x0) * _ONE)), int(round((hy - y0) * _ONE)))
    axes = (max(int(round(0.06 * h * _ONE)), 1), max(int(round(0.075 * h * _ONE)), 1))
    cv2.ellipse(lab, centre, axes, 0.0, 0.0, 360.0, PART_HEAD, -1, cv2.LINE_8, _SHIFT)
    # hair: the upper 35 % of the head
    hair_row = hy - 0.075 * h + 0.35 * 0.15 * h - y0
    rows = np.arange(lab.shape[0])[:, None]
    lab[(lab == PART_HEAD) & (rows < hair_row)] = PART_HAIR
    return PersonRaster(x0, y0, lab)


def colourise(raster: PersonRaster, pose: Pose, look: Look) -> np.ndarray:
    """RGB float32 colours of the raster's pixels (0 outside the body).

    Each part has its base colour modulated by the body-fixed texture field
    (``± contrast``), the torso by optional horizontal stripes, and a mild vertical
    shading, so the appearance is consistent from frame to frame and moves with the body.

    Returns
    -------
    (h, w, 3) float32 ndarray
    """
    lab = raster.labels
    hgt, wid = lab.shape
    ys = (np.arange(hgt, dtype=np.float32) + raster.y0)[:, None]
    xs = (np.arange(wid, dtype=np.float32) + raster.x0)[None, :]
    v = (pose.y - ys) / np.float32(pose.height)          # 0 at the feet, 1 at the top
    u = (xs - pose.x) / np.float32(pose.height * max(pose.aspect, 1e-3))
    ti = np.clip((v * 63.0).astype(np.int32), 0, 63)
    tj = np.clip(((u + 0.5) * 31.0).astype(np.int32), 0, 31)
    tex = look.texture[np.broadcast_to(ti, lab.shape), np.broadcast_to(tj, lab.shape)]
    mod = 1.0 + look.contrast * np.tanh(tex)
    if look.stripes:
        stripe = np.where(np.sin(2.0 * np.pi * look.stripes * v) > 0.0, 1.0, 0.82)
        mod = np.where(lab == PART_TORSO, mod * stripe, mod)
    shade = 0.92 + 0.12 * np.clip(v, 0.0, 1.0)
    mod = (mod * shade).astype(np.float32)
    out = np.zeros((hgt, wid, 3), np.float32)
    for part, colour in look.palette().items():
        sel = lab == part
        if sel.any():
            out[sel] = np.asarray(colour, np.float32)[None, :] * mod[sel][:, None]
    return np.clip(out, 0.0, 255.0)
