"""Image segmentation (§5.3.2, eq. 5.13, Algorithm 4): the per-pixel class map.

Every pixel gets one :class:`PixelClass`:

* BCM pixel whose current value is inside the sensor range ``[τ_m, τ_M]`` (all channels):
  foreground ``FGC`` if ``β̂ > τ_β``, else shadow ``S`` if ``α̂ < τ_α1``, else highlight
  ``H`` if ``α̂ > τ_α2``, else background ``BGC``;
* BCM pixel beyond the range (a channel above ``τ_M``: light; else a channel below
  ``τ_m``: dark): dark foreground ``DF`` if dark and ``α̂ < τ_D``, light foreground
  ``LF`` if light and ``α̂ > τ_L``, else background ``BB``;
* BIM pixel: ``FGI`` if ``|I − μ^I| > τ^I``, else ``BGI``;
* unmodelled pixel: frame differencing against the previous frame (Algorithm 4 note):
  ``UNMODELLED_MOVING`` if the intensity changed by more than a threshold, else
  ``UNMODELLED``.

The fused foreground mask is ``FGC ∪ DF ∪ LF ∪ FGI ∪ UNMODELLED_MOVING``; shadows and
highlights are not foreground. All comparisons are against per-pixel constants the
:class:`~hmtt.detection.background.BackgroundModel` precomputed (no square roots, no
division per frame).
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from hmtt.detection.background import BackgroundModel, check_image
from hmtt.detection.classes import PixelClass
from hmtt.errors import SequenceError

__all__ = ["PixelClass", "FOREGROUND_CLASSES", "CLASS_COLOURS", "Segmentation", "segment",
           "colourise"]


FOREGROUND_CLASSES = (PixelClass.FGC, PixelClass.DF, PixelClass.LF, PixelClass.FGI,
                      PixelClass.UNMODELLED_MOVING)

# Fig. 5.15a: FgC magenta, shadow green, highlight red, DF yellow, LF orange, FgI lilac,
# BgI cyan; the other background classes dark, unmodelled pixels blue / white.
CLASS_COLOURS: dict[PixelClass, tuple[int, int, int]] = {
    PixelClass.BGC: (0, 0, 0),
    PixelClass.FGC: (255, 0, 255),
    PixelClass.S: (0, 200, 0),
    PixelClass.H: (255, 0, 0),
    PixelClass.BB: (60, 60, 60),
    PixelClass.DF: (255, 255, 0),
    PixelClass.LF: (255, 140, 0),
    PixelClass.BGI: (0, 200, 200),
    PixelClass.FGI: (200, 160, 255),
    PixelClass.UNMODELLED: (0, 0, 140),
    PixelClass.UNMODELLED_MOVING: (255, 255, 255),
}

_N_CLASSES = len(PixelClass)
_FG_LUT = np.zeros(256, bool)
_FG_LUT[[int(c) for c in FOREGROUND_CLASSES]] = True
_FG_SHADOW_LUT = _FG_LUT.copy()
_FG_SHADOW_LUT[[int(PixelClass.S), int(PixelClass.H)]] = True
_COLOUR_LUT = np.zeros((256, 3), np.uint8)
for _c, _rgb in CLASS_COLOURS.items():
    _COLOUR_LUT[int(_c)] = _rgb


@dataclass(frozen=True, slots=True, eq=False)
class Segmentation:
    """Result of segmenting one frame.

    Attributes
    ----------
    class_map : (H, W) uint8 ndarray of :class:`PixelClass` values, read-only
    foreground : (H, W) bool ndarray, the fused foreground mask, read-only
    """

    class_map: np.ndarray
    foreground: np.ndarray

    def mask(self, *classes: PixelClass) -> np.ndarray:
        """(H, W) bool mask of the pixels of any of ``classes``."""
        lut = np.zeros(256, bool)
        lut[[int(c) for c in classes]] = True
        return lut[self.class_map]

    def counts(self) -> dict[str, int]:
        """Pixels per class name."""
        n = np.bincount(self.class_map.ravel(), minlength=_N_CLASSES)
        return {c.name: int(n[int(c)]) for c in PixelClass}


@dataclass(frozen=True, slots=True, eq=False)
class _Internals:
    planes: np.ndarray  # (3, H, W) float32 RGB
    alpha: np.ndarray  # (H, W) float32
    beta2: np.ndarray  # (H, W) float32
    intensity: np.ndarray  # (H, W) float32


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def segment(image: np.ndarray, model: BackgroundModel, previous: np.ndarray | None = None, *,
            shadows_are_foreground: bool = False) -> Segmentation:
    """Class map and fused foreground mask of one frame (eq. 5.13, Algorithm 4).

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB, the same size as the model
    model : BackgroundModel with thresholds
    previous : (H, W, 3) uint8 RGB, optional
        The previous frame, for frame differencing of unmodelled pixels (without it they
        are all ``UNMODELLED``).
    shadows_are_foreground : bool
        Count S and H pixels as foreground too (off in the thesis).
    """
    seg, _ = _segment(image, model, None if previous is None else _intensity_of(previous, model),
                      model.cfg.frame_diff_threshold, shadows_are_foreground)
    return seg


def _intensity_of(image: np.ndarray, model: BackgroundModel) -> np.ndarray:
    img = check_image(image, model.shape, what="previous frame")
    return img.astype(np.float32).sum(axis=2) / np.float32(3.0)


def _segment(image: np.ndarray, model: BackgroundModel, previous_intensity: np.ndarray | None,
             diff_threshold: float, shadows_are_foreground: bool = False
             ) -> tuple[Segmentation, _Internals]:
    if model.thresholds is None:
        raise SequenceError("background model has no thresholds yet: run "
                            "estimate_thresholds (§5.3.1.1) before segmenting")
    img = check_image(image, model.shape)
    h, w = model.shape
    cfg = model.cfg
    planes = np.empty((3, h, w), np.float32)
    for c in range(3):  # three channel planes, not a loop over pixels
        np.copyto(planes[c], img[..., c], casting="unsafe")
    wts = model.alpha_weights
    alpha = planes[0] * wts[0]  # α = Σ_c w_c I_c   (eq. 5.5, weights precomputed)
    alpha += planes[1] * wts[1]
    alpha += planes[2] * wts[2]
    dev = planes * model.inv_std  # (I_c − α μ_c)/σ_c   (eq. 5.6)
    dev -= alpha[None] * model.mean_over_std
    dev *= dev
    beta2 = dev[0] + dev[1]
    beta2 += dev[2]
    intensity = planes[0] + planes[1]
    intensity += planes[2]
    intensity *= np.float32(1.0 / 3.0)

    mn = np.minimum(np.minimum(img[..., 0], img[..., 1]), img[..., 2])
    mx = np.maximum(np.maximum(img[..., 0], img[..., 1]), img[..., 2])
    light = mx > cfg.sensor_high
    dark = (mn < cfg.sensor_low) & ~light
    inside = ~(light | dark)

    cls = model.base_class.copy()
    np.copyto(cls, np.uint8(PixelClass.BB), where=model.bcm_mask & ~inside)
    np.copyto(cls, np.uint8(PixelClass.S), where=inside & (alpha < model.alpha_low))
    np.copyto(cls, np.uint8(PixelClass.H), where=inside & (alpha > model.alpha_high))
    np.copyto(cls, np.uint8(PixelClass.FGC), where=inside & (beta2 > model.beta2_max))
    np.copyto(cls, np.uint8(PixelClass.DF), where=dark & (alpha < model.alpha_dark))
    np.copyto(cls, np.uint8(PixelClass.LF), where=light & (alpha > model.alpha_light))
    if model.has_bim:
        np.copyto(cls, np.uint8(PixelClass.FGI),
                  where=np.abs(intensity - model.intensity_mean) > model.intensity_tau)
    if model.has_unmodelled and previous_intensity is not None:
        moving = np.abs(intensity - previous_intensity) > diff_threshold
        np.copyto(cls, np.uint8(PixelClass.UNMODELLED_MOVING), where=moving & model.none_mask)
    fg = (_FG_SHADOW_LUT if shadows_are_foreground else _FG_LUT)[cls]
    seg = Segmentation(_readonly(cls), _readonly(fg))
    return seg, _Internals(planes, alpha, beta2, intensity)


def colourise(class_map: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of a class map, coloured per class as in Fig. 5.15a."""
    cm = np.asarray(class_map)
    if cm.ndim != 2 or cm.dtype != np.uint8:
        raise ValueError(f"class_map must be (H, W) uint8. Got {cm.shape} {cm.dtype}.")
    return _COLOUR_LUT[cm]

