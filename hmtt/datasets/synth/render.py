"""Frame composition: background, cast shadows and highlights, people back to front,
illumination, sensor noise and the clock overlay.

Every function is a pure function of the :class:`~hmtt.datasets.synth.scenarios.ScenePlan`,
the frame index and (for noise) a generator seeded from ``(seed, index)``, so any frame
renders the same whatever was rendered before it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from hmtt.datasets.synth.events import PersonGeom
from hmtt.datasets.synth.people import Pose, PersonRaster, colourise, rasterise
from hmtt.datasets.synth.scenarios import FPS, ScenePlan
from hmtt.geometry import Mask, ellipse_from_mask

__all__ = ["Layer", "BACKGROUND", "PERSON", "SHADOW", "HIGHLIGHT", "OVERLAY", "layers_at",
           "geometry", "effects", "render_frame", "clean_background", "class_map"]

BACKGROUND, PERSON, SHADOW, HIGHLIGHT, OVERLAY = 0, 1, 2, 3, 4
_SHIFT = 4


@dataclass(frozen=True, slots=True, eq=False)
class Layer:
    """One person drawn in one frame: id, pose and raster (crop may exceed the image)."""

    pid: int
    pose: Pose
    raster: PersonRaster = field(repr=False)


def layers_at(plan: ScenePlan, t: int) -> list[Layer]:
    """People drawn in frame ``t``, far to near (depth = feet row; ties by id), only those
    with at least one silhouette pixel inside the image."""
    out = []
    for p in plan.people:
        if not p.active[t]:
            continue
        pose = p.pose(t)
        r = rasterise(pose)
        sil = r.silhouette
        full = Mask(r.x0, r.y0, sil).to_full(plan.width, plan.height) if sil.any() else None
        if full is None or not full.any():
            continue
        out.append(Layer(p.pid, pose, r))
    out.sort(key=lambda layer: (layer.pose.y, layer.pid))
    return out


def _clip(raster: PersonRaster, W: int, H: int) -> tuple[Mask, bool]:
    """The silhouette clipped to the image, and whether nothing was clipped."""
    sil = raster.silhouette
    m = Mask(raster.x0, raster.y0, sil).cropped()
    x1, y1 = m.x0 + m.bits.shape[1], m.y0 + m.bits.shape[0]
    inside = m.x0 >= 0 and m.y0 >= 0 and x1 <= W and y1 <= H
    if inside:
        return m, True
    return Mask.from_full(m.to_full(W, H)), False


def geometry(plan: ScenePlan, layers: list[Layer]) -> dict[int, PersonGeom]:
    """Per-person full and visible masks, full ellipse, inside flag and occluders."""
    W, H = plan.width, plan.height
    clipped = [_clip(layer.raster, W, H) for layer in layers]
    out: dict[int, PersonGeom] = {}
    for k, layer in enumerate(layers):
        full, inside = clipped[k]
        visible = full
        occluders = []
        for k2 in range(k + 1, len(layers)):  # nearer people
            nearer = clipped[k2][0]
            if full.intersection(nearer).area:
                occluders.append(layers[k2].pid)
                visible = visible.difference(nearer)
        out[layer.pid] = PersonGeom(full, visible, ellipse_from_mask(full), inside,
                                    tuple(sorted(occluders)))
    return out


def _ground_ellipse(mask: np.ndarray, cx: float, cy: float, ax: float, ay: float) -> None:
    one = 1 << _SHIFT
    cv2.ellipse(mask, (int(round(cx * one)), int(round(cy * one))),
                (max(int(round(ax * one)), 1), max(int(round(ay * one)), 1)),
                0.0, 0.0, 360.0, 1, -1, cv2.LINE_8, _SHIFT)


def effects(plan: ScenePlan, layers: list[Layer]) -> tuple[np.ndarray, np.ndarray]:
    """Cast shadows (to the right of the feet) and highlights (to the left).

    Returns
    -------
    factor : (H, W) float32 ndarray
        Brightness factor on the background (1 elsewhere; same chromaticity).
    classes : (H, W) uint8 ndarray
        ``SHADOW``/``HIGHLIGHT`` where they fall (a shadow over a highlight is a shadow),
        ``BACKGROUND`` elsewhere; people are not drawn here.
    """
    W, H = plan.width, plan.height
    factor = np.ones((H, W), np.float32)
    classes = np.zeros((H, W), np.uint8)
    if plan.shadow_factor is None and plan.highlight_factor is None:
        return factor, classes
    hi = np.zeros((H, W), np.uint8)
    sh = np.zeros((H, W), np.uint8)
    for layer in layers:
        p = layer.pose
        if plan.highlight_factor is not None:
            _ground_ellipse(hi, p.x - 0.30 * p.height, p.y - 0.01 * p.height,
                            0.22 * p.height, 0.035 * p.height)
        if plan.shadow_factor is not None:
            _ground_ellipse(sh, p.x + 0.32 * p.height, p.y - 0.01 * p.height,
                            0.30 * p.height, 0.045 * p.height)
    if plan.highlight_factor is not None:
        factor[hi.astype(bool)] *= plan.highlight_factor
        classes[hi.astype(bool)] = HIGHLIGHT
    if plan.shadow_factor is not None:
        factor[sh.astype(bool)] *= plan.shadow_factor
        classes[sh.astype(bool)] = SHADOW
    return factor, classes


def _gain(plan: ScenePlan, t: int) -> float:
    return 1.0 if plan.gain is None else float(plan.gain[t])


def clean_background(plan: ScenePlan, t: int) -> np.ndarray:
    """(H, W, 3) float32: the background with the frame's illumination, no people,
    shadows, highlights, noise or overlay."""
    return plan.background * np.float32(_gain(plan, t))


def _draw_clock(img: np.ndarray, plan: ScenePlan, t: int) -> None:
    box = plan.clock
    x0, y0, x1, y1 = (int(v) for v in box.xyxy)
    img[y0:y1, x0:x1] = 0
    secs, ff = divmod(t, int(FPS))
    mins, secs = divmod(secs, 60)
    hours, mins = divmod(mins, 60)
    text = f"{12 + hours:02d}:{mins:02d}:{secs:02d}.{ff:02d}"
    font = cv2.FONT_HERSHEY_SIMPLEX
    (tw, th), _ = cv2.getTextSize(text, font, 1.0, 1)
    scale = min(0.9 * (x1 - x0) / tw, 0.7 * (y1 - y0) / th)
    thick = max(int(round(scale * 1.5)), 1)
    (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
    org = (x0 + (x1 - x0 - tw) // 2, y0 + (y1 - y0 + th) // 2)
    cv2.putText(img, text, org, font, scale, (255, 255, 255), thick, cv2.LINE_8)


def render_frame(plan: ScenePlan, t: int, seed: int, layers: list[Layer] | None = None
                 ) -> np.ndarray:
    """Render frame ``t`` as (H, W, 3) uint8 RGB.

    Order: background × shadow/highlight factors, people far to near (exact binary
    silhouettes), × global illumination gain, + Gaussian sensor noise (generator seeded
    from ``(seed, t)``), rounding, then the clock overlay (noise-free, like a digital
    overlay).
    """
    if layers is None:
        layers = layers_at(plan, t)
    if plan.shadow_factor is None and plan.highlight_factor is None:
        img = plan.background.copy()
    else:
        factor, _ = effects(plan, layers)
        img = plan.background * factor[..., None]
    W, H = plan.width, plan.height
    people = {p.pid: p for p in plan.people}
    for layer in layers:
        r = layer.raster
        col = colourise(r, layer.pose, people[layer.pid].look)
        h, w = r.labels.shape
        xa, ya = max(r.x0, 0), max(r.y0, 0)
        xb, yb = min(r.x0 + w, W), min(r.y0 + h, H)
        if xb <= xa or yb <= ya:
            continue
        sub = (slice(ya - r.y0, yb - r.y0), slice(xa - r.x0, xb - r.x0))
        sil = r.labels[sub] > 0
        region = img[ya:yb, xa:xb]
        region[sil] = col[sub][sil]
    gain = _gain(plan, t)
    if gain != 1.0:
        img *= np.float32(gain)
    if plan.noise_sigma > 0:
        rng = np.random.default_rng([seed, t])
        noise = rng.standard_normal((H, W, 3), dtype=np.float32)
        noise *= np.float32(plan.noise_sigma)
        img += noise
    np.rint(img, out=img)
    np.clip(img, 0, 255, out=img)
    out = img.astype(np.uint8)
    if plan.clock is not None:
        _draw_clock(out, plan, t)
    return out


def class_map(plan: ScenePlan, t: int, layers: list[Layer] | None = None) -> np.ndarray:
    """(H, W) uint8 per-pixel truth: ``BACKGROUND``, ``PERSON``, ``SHADOW``,
    ``HIGHLIGHT`` and ``OVERLAY`` (the clock)."""
    if layers is None:
        layers = layers_at(plan, t)
    _, classes = effects(plan, layers)
    W, H = plan.width, plan.height
    for layer in layers:
        r = layer.raster
        classes[Mask(r.x0, r.y0, r.silhouette).to_full(W, H)] = PERSON
    if plan.clock is not None:
        x0, y0, x1, y1 = (int(v) for v in plan.clock.xyxy)
        classes[y0:y1, x0:x1] = OVERLAY
    return classes
