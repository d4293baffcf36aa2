"""Parameters of the detection level (§5.3): background model, thresholds, segmentation,
blobs. One frozen dataclass, loadable from TOML with :func:`hmtt.config.load_config`.

Where the thesis gives no number the default is marked *(default)* in the comment and was
chosen on the synthetic scenes and CAVIAR (see ``docs/detection.md``).
"""

from __future__ import annotations

import math

from dataclasses import dataclass

__all__ = ["DetectionConfig"]


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class DetectionConfig:
    """Detection-level parameters. Grey levels are 8-bit (0..255)."""

    # --- background model training, §5.3.1, eq. 5.2
    training_frames: int = 50  # T, frames of the training window (§5.3.1; 50 in Fig. 5.9)
    motion_kappa: float = 2.5  # κ_σ of eq. 5.2: keep |I − median| < max(κ_σ σ, ε) (default)
    motion_epsilon: float = 6.0  # ε of eq. 5.2, grey levels: floor of the motion-filter band (default)
    motion_max_iterations: int = 20  # iterations of the median/σ filter before giving up on convergence (default)
    min_valid_fraction: float = 0.5  # pixels with fewer kept samples are unmodelled (§5.3.1; default 50 %)
    sensor_low: float = 15.0  # τ_m, lower end of the sensor dynamic range (default)
    sensor_high: float = 240.0  # τ_M, upper end of the sensor dynamic range (default)
    sigma_floor: float = 1.0  # floor of the per-channel std σ^c_a, grey levels (default)
    brightness_floor: float = 0.01  # floor of a_a, the RMS brightness distortion (default)
    chroma_floor: float = 0.5  # floor of b_a, the RMS chromaticity distortion, σ units (default)

    # --- automatic thresholds, §5.3.1.1, eqs. 5.9-5.12
    threshold_frames: int = 20  # T_θ, frames whose normalised distortions fill the histograms (default)
    detection_rate: float = 0.999  # r, share of background samples inside the thresholds (default)
    threshold_min: float = 2.5  # floor of |τ_α1|, τ_α2, τ_β in normalised units (default; noise-free scenes)
    kappa_dark: float = 2.0  # κ_D of eq. 5.11: τ_D = κ_D τ_α1 (default)
    kappa_light: float = 2.0  # κ_L of eq. 5.11: τ_L = κ_L τ_α2 (default)
    kappa_intensity: float = 3.0  # κ^I of eq. 5.12: τ^I_a = max(κ^I σ^I_a, ε) (default)
    intensity_epsilon: float = 10.0  # ε of eq. 5.12, grey levels (default)

    shadow_min_brightness: float = 0.3  # α below which a darker pixel is foreground, not shadow (Horprasert et al. 1999's τ_αlo; 0 = eq. 5.13 as printed; default)
    shadow_coherence_z: float = 0.0  # S pixels whose window's mean β̂ exceeds the background's by this many standard errors are foreground (extension, §7.2; default 0 = off, eq. 5.13 as printed; 3 recommended for dark clothes)
    shadow_coherence_window: int = 9  # side of that window, pixels, odd (default)

    # --- unmodelled pixels, Algorithm 4 footnote
    frame_diff_threshold: float = 20.0  # |I_t − I_{t−1}| (intensity) above which an unmodelled pixel moves (default)

    # --- background updating, §5.3.4
    update_window: int = 50  # frames of segmentation results per model update; 0 disables updating (default)
    update_background_stride: int = 1  # one background sample of the window every this many frames (default)
    update_stride: int = 4  # shadow/highlight samples of the window every this many frames (they serve slow global changes; default)
    update_min_fraction: float = 0.8  # share of the window a pixel must be background to be re-estimated (default)

    # --- blobs, §5.3.3
    majority_size: int = 3  # side of the majority (median) filter, odd, 1 disables (default)
    closing_size: int = 11  # side of the elliptic closing element, odd, 1 disables (default: joins body parts split by camouflage)
    opening_size: int = 3  # side of the elliptic opening element, odd, 1 disables (default)
    min_blob_area: int = 120  # minimum-area filter, pixels (default; chosen on CAVIAR 384×288 and TUD 640×480)
    shadows_are_foreground: bool = False  # §5.3.2: shadows and highlights are not foreground

    def __post_init__(self) -> None:
        _check(self.training_frames >= 3, f"training_frames must be >= 3. Got {self.training_frames}.")
        _check(self.motion_kappa > 0, f"motion_kappa must be > 0. Got {self.motion_kappa}.")
        _check(self.motion_epsilon >= 0, f"motion_epsilon must be >= 0. Got {self.motion_epsilon}.")
        _check(self.motion_max_iterations >= 1,
               f"motion_max_iterations must be >= 1. Got {self.motion_max_iterations}.")
        _check(0.0 < self.min_valid_fraction <= 1.0,
               f"min_valid_fraction must be in (0, 1]. Got {self.min_valid_fraction}.")
        _check(0.0 <= self.sensor_low < self.sensor_high <= 255.0,
               f"need 0 <= sensor_low < sensor_high <= 255. Got {self.sensor_low}, {self.sensor_high}.")
        for name in ("sigma_floor", "brightness_floor", "chroma_floor"):
            _check(getattr(self, name) > 0, f"{name} must be > 0. Got {getattr(self, name)}.")
        _check(self.threshold_frames >= 1, f"threshold_frames must be >= 1. Got {self.threshold_frames}.")
        _check(0.5 < self.detection_rate < 1.0,
               f"detection_rate must be in (0.5, 1). Got {self.detection_rate}.")
        _check(self.threshold_min >= 0, f"threshold_min must be >= 0. Got {self.threshold_min}.")
        for name in ("kappa_dark", "kappa_light", "kappa_intensity"):
            _check(getattr(self, name) > 0, f"{name} must be > 0. Got {getattr(self, name)}.")
        _check(self.intensity_epsilon >= 0,
               f"intensity_epsilon must be >= 0. Got {self.intensity_epsilon}.")
        _check(0.0 <= self.shadow_min_brightness < 1.0,
               f"shadow_min_brightness must be in [0, 1). Got {self.shadow_min_brightness}.")
        _check(math.isfinite(self.shadow_coherence_z) and self.shadow_coherence_z >= 0,
               f"shadow_coherence_z must be a finite number >= 0. Got {self.shadow_coherence_z}.")
        _check(self.shadow_coherence_window >= 1 and self.shadow_coherence_window % 2 == 1,
               f"shadow_coherence_window must be an odd integer >= 1. Got {self.shadow_coherence_window}.")
        _check(self.frame_diff_threshold > 0,
               f"frame_diff_threshold must be > 0. Got {self.frame_diff_threshold}.")
        _check(self.update_window >= 0, f"update_window must be >= 0. Got {self.update_window}.")
        _check(self.update_background_stride >= 1,
               f"update_background_stride must be >= 1. Got {self.update_background_stride}.")
        _check(self.update_stride >= 1, f"update_stride must be >= 1. Got {self.update_stride}.")
        _check(0.0 < self.update_min_fraction <= 1.0,
               f"update_min_fraction must be in (0, 1]. Got {self.update_min_fraction}.")
        for name in ("majority_size", "closing_size", "opening_size"):
            v = getattr(self, name)
            _check(1 <= v <= 255 and v % 2 == 1,
                   f"{name} must be an odd integer in 1..255 (pixels). Got {v}.")
        _check(self.min_blob_area >= 1, f"min_blob_area must be >= 1. Got {self.min_blob_area}.")
