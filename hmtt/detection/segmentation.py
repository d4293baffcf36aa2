"""Image segmentation (§5.3.2, eq. 5.13, Algorithm 4): the per-pixel class map.

Every pixel gets one :class:`PixelClass`:

* BCM pixel whose current value is inside the sensor range ``[τ_m, τ_M]`` (all channels):
  foreground ``FGC`` if ``β̂ > τ_β``, else shadow ``S`` if ``α̂ < τ_α1``, else highlight
  ``H`` if ``α̂ > τ_α2``, else background ``BGC``; a pixel darker than
  ``α < shadow_min_brightness`` is ``FGC`` rather than ``S`` (Horprasert et al. 1999's
  lower brightness bound, which eq. 5.13 omits; 0 turns it off);
* BCM pixel beyond the range (a channel above ``τ_M``: light; else a channel below
  ``τ_m``: dark): dark foreground ``DF`` if dark and ``α̂ < τ_D``, light foreground
  ``LF`` if light and ``α̂ > τ_L``, else background ``BB``;
* BIM pixel: ``FGI`` if ``|I − μ^I| > τ^I``, else ``BGI``;
* unmodelled pixel: frame differencing against the previous frame (Algorithm 4 note):
  ``UNMODELLED_MOVING`` if the intensity changed by more than a threshold, else
  ``UNMODELLED``.

Shadow coherence (an extension; the thesis names shadow and camouflage errors among its
open problems, §7.2): a cast shadow only scales the light, so the chromaticity distortion
β̂ of its pixels follows the background's own noise. Dark clothes over a lighter floor of
similar hue pass the per-pixel shadow rule too, but their β̂ runs higher, pixel after
pixel. An ``S`` pixel becomes ``FGC`` when the mean β̂ of the ``n`` ``S`` pixels in the
``shadow_coherence_window`` around it exceeds the background's mean β̂ (measured with the
thresholds, §5.3.1.1) by ``shadow_coherence_z`` standard errors, ``μ + z σ / √n``. A
lone pixel (``n = 1``) thus needs β̂ above ``μ + z σ``, about τ_β: the per-pixel rule.
The standard error assumes independent pixels; neighbouring pixels' noise is not (blur,
compression), so more true shadow windows pass the limit than z says (measured: 2.3 %
of `conditions`' cast-shadow pixels, docs/detection.md).

The fused foreground mask is ``FGC ∪ DF ∪ LF ∪ FGI ∪ UNMODELLED_MOVING``; shadows and
highlights are not foreground. All comparisons are against per-pixel constants the
:class:`~hmtt.detection.background.BackgroundModel` precomputed (no square roots, no
division per frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hmtt.detection.background import BackgroundModel, check_image
from hmtt.detection.classes import PixelClass
from hmtt.errors import SequenceError

__all__ = ["PixelClass", "FOREGROUND_CLASSES", "CLASS_COLOURS", "Segmentation", "segment",
           "colourise", "Workspace"]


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


class Workspace:
    """Preallocated per-frame buffers of one image size (allocation dominates the cost of
    whole-image numpy operations at these sizes). The segmentation writes into them, so
    the internals of a frame are valid until the next call with the same workspace;
    the intensity plane is double-buffered so the previous frame's survives one call."""

    def __init__(self, shape: tuple[int, int]) -> None:
        h, w = shape
        self.shape = (h, w)
        f = np.float32
        self.planes = np.empty((3, h, w), f)
        self.u = np.empty((3, h, w), f)
        self.alpha = np.empty((h, w), f)
        self.beta2 = np.empty((h, w), f)
        self.tmp = np.empty((h, w), f)
        self.tmp2 = np.empty((h, w), f)
        self._intensity = [np.empty((h, w), f), np.empty((h, w), f)]
        self._flip = 0
        self.b1 = np.empty((h, w), bool)
        self.b2 = np.empty((h, w), bool)
        self.light = np.empty((h, w), bool)
        self.dark = np.empty((h, w), bool)
        self.inside = np.empty((h, w), bool)

    def next_intensity(self) -> np.ndarray:
        self._flip ^= 1
        return self._intensity[self._flip]


_TILE_PIXELS = 1 << 16  # pixels per row tile (bounds the working set at large sizes; measured: 7.1 vs 8.3 ms at 768×576)


def _segment(image: np.ndarray, model: BackgroundModel, previous_intensity: np.ndarray | None,
             diff_threshold: float, shadows_are_foreground: bool = False,
             ws: Workspace | None = None) -> tuple[Segmentation, _Internals]:
    if model.thresholds is None:
        raise SequenceError("background model has no thresholds yet: run "
                            "estimate_thresholds (§5.3.1.1) before segmenting")
    img = check_image(image, model.shape)
    if ws is None or ws.shape != model.shape:
        ws = Workspace(model.shape)
    h, w = model.shape
    intensity = ws.next_intensity()
    cls = model.base_class.copy()
    step = max(1, _TILE_PIXELS // max(w, 1))
    for r0 in range(0, h, step):  # row tiles (a few dozen per frame), not a loop over pixels
        _segment_rows(slice(r0, min(r0 + step, h)), img, model, ws, intensity, cls,
                      previous_intensity, diff_threshold)
    _coherent_shadows(cls, model, ws)
    lut = _FG_SHADOW_LUT if shadows_are_foreground else _FG_LUT
    fg = cv2.LUT(cls, lut.view(np.uint8)).view(bool)  # the table lookup lut[cls], fast
    seg = Segmentation(_readonly(cls), _readonly(fg))
    return seg, _Internals(ws.planes, ws.alpha, ws.beta2, intensity)


def _coherent_shadows(cls: np.ndarray, model: BackgroundModel, ws: Workspace) -> None:
    """Shadow coherence (module docstring): ``S`` pixels whose window's mean β̂ is too high
    for a cast shadow become ``FGC``, in place. Uses ``ws.beta2`` of the whole frame."""
    cfg, th = model.cfg, model.thresholds
    if cfg.shadow_coherence_z <= 0:
        return
    if th.beta_std <= 0:
        raise SequenceError("shadow_coherence_z > 0 needs the background's β̂ statistics "
                            "(Thresholds.beta_mean, beta_std), which these thresholds lack: "
                            "estimate them with estimate_thresholds on background frames, "
                            "or set shadow_coherence_z = 0")
    s = ws.b1
    np.equal(cls, np.uint8(PixelClass.S), out=s)
    if not s.any():
        return
    k = (cfg.shadow_coherence_window, cfg.shadow_coherence_window)
    bh = ws.tmp
    np.maximum(ws.beta2, 0.0, out=bh)  # β² = ‖u‖² − α²D can round below 0
    np.sqrt(bh, out=bh)
    bh *= model.inv_b  # β̂ = β / b
    np.multiply(bh, s, out=bh)
    num = cv2.boxFilter(bh, -1, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    den = cv2.boxFilter(s.view(np.uint8), cv2.CV_32F, k, normalize=False,
                        borderType=cv2.BORDER_CONSTANT)  # n, the S pixels of the window
    # mean of n samples > μ + z σ / √n   ⇔   Σ β̂ > n μ + z σ √n
    lim = ws.tmp2
    np.sqrt(den, out=lim)
    lim *= np.float32(cfg.shadow_coherence_z * th.beta_std)
    den *= np.float32(th.beta_mean)
    lim += den
    np.greater(num, lim, out=ws.b2)
    ws.b2 &= s
    np.copyto(cls, np.uint8(PixelClass.FGC), where=ws.b2)


def _segment_rows(sl: slice, img: np.ndarray, model: BackgroundModel, ws: Workspace,
                  intensity_full: np.ndarray, cls_full: np.ndarray,
                  previous_intensity: np.ndarray | None, diff_threshold: float) -> None:
    """Eq. 5.13 on the rows ``sl`` (every array below is a view of those rows)."""
    cfg = model.cfg
    planes, u = ws.planes[:, sl], ws.u[:, sl]
    alpha, beta2, tmp = ws.alpha[sl], ws.beta2[sl], ws.tmp[sl]
    intensity, cls = intensity_full[sl], cls_full[sl]
    np.copyto(planes, img[sl].transpose(2, 0, 1), casting="unsafe")  # (3, h, W) float32
    # u_c = I_c / σ_c;  α = Σ_c u_c m_c / D with m = μ/σ, D = ‖m‖²   (eq. 5.5)
    np.multiply(planes, model.inv_std[:, sl], out=u)
    mw = model.mean_over_std_scaled[:, sl]
    np.multiply(u[0], mw[0], out=alpha)
    np.multiply(u[1], mw[1], out=tmp)
    alpha += tmp
    np.multiply(u[2], mw[2], out=tmp)
    alpha += tmp
    # β² = ‖u − α m‖² = ‖u‖² − α² D  (Pythagoras: α m is u's projection on m)   (eq. 5.6)
    np.multiply(u[0], u[0], out=beta2)
    np.multiply(u[1], u[1], out=tmp)
    beta2 += tmp
    np.multiply(u[2], u[2], out=tmp)
    beta2 += tmp
    np.multiply(alpha, alpha, out=tmp)
    tmp *= model.chroma_norm2[sl]
    beta2 -= tmp
    np.add(planes[0], planes[1], out=intensity)
    intensity += planes[2]
    intensity *= np.float32(1.0 / 3.0)

    light, dark, inside = ws.light[sl], ws.dark[sl], ws.inside[sl]
    b1, b2 = ws.b1[sl], ws.b2[sl]
    np.maximum(planes[0], planes[1], out=tmp)
    np.maximum(tmp, planes[2], out=tmp)
    np.greater(tmp, cfg.sensor_high, out=light)
    np.minimum(planes[0], planes[1], out=tmp)
    np.minimum(tmp, planes[2], out=tmp)
    np.less(tmp, cfg.sensor_low, out=dark)
    dark &= ~light
    np.logical_or(light, dark, out=inside)
    np.logical_not(inside, out=inside)

    np.logical_and(model.bcm_mask[sl], ~inside, out=b1)
    np.copyto(cls, np.uint8(PixelClass.BB), where=b1)
    # thresholds are ±inf outside the BCM, so these rules only fire on BCM pixels
    np.less(alpha, model.alpha_low[sl], out=b1)
    b1 &= inside
    np.copyto(cls, np.uint8(PixelClass.S), where=b1)
    np.greater(alpha, model.alpha_high[sl], out=b1)
    b1 &= inside
    np.copyto(cls, np.uint8(PixelClass.H), where=b1)
    np.greater(beta2, model.beta2_max[sl], out=b1)
    if cfg.shadow_min_brightness > 0:
        # Horprasert et al.'s lower bound: a cast shadow keeps some of the light; a pixel
        # much darker than that is foreground of the same hue (dark clothes on grey).
        np.less(alpha, model.alpha_shadow_min[sl], out=b2)
        b1 |= b2
    b1 &= inside
    np.copyto(cls, np.uint8(PixelClass.FGC), where=b1)
    np.less(alpha, model.alpha_dark[sl], out=b1)
    b1 &= dark
    np.copyto(cls, np.uint8(PixelClass.DF), where=b1)
    np.greater(alpha, model.alpha_light[sl], out=b1)
    b1 &= light
    np.copyto(cls, np.uint8(PixelClass.LF), where=b1)
    if model.has_bim:
        np.subtract(intensity, model.intensity_mean[sl], out=tmp)
        np.abs(tmp, out=tmp)
        np.greater(tmp, model.intensity_tau[sl], out=b1)
        np.copyto(cls, np.uint8(PixelClass.FGI), where=b1)
    if model.has_unmodelled and previous_intensity is not None:
        np.subtract(intensity, previous_intensity[sl], out=tmp)
        np.abs(tmp, out=tmp)
        np.greater(tmp, diff_threshold, out=b1)
        b1 &= model.none_mask[sl]
        np.copyto(cls, np.uint8(PixelClass.UNMODELLED_MOVING), where=b1)


def colourise(class_map: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of a class map, coloured per class as in Fig. 5.15a."""
    cm = np.asarray(class_map)
    if cm.ndim != 2 or cm.dtype != np.uint8:
        raise ValueError(f"class_map must be (H, W) uint8. Got {cm.shape} {cm.dtype}.")
    return _COLOUR_LUT[cm]

