"""The built-in scenarios: trajectories, looks, backgrounds and scene effects.

Every scenario is a function ``(rng, width, height, n_frames) -> ScenePlan``. Trajectories
are fixed by the scenario (so the story and its events hold for every seed); the seed
changes colours, textures, gait phases, the background texture and the sensor noise.
All lengths are fractions of the image size, so a 768×576 scene is the 384×288 one at
twice the resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from hmtt.geometry import Box, Polygon
from hmtt.datasets.synth.people import Look, Pose, colourise, rasterise, random_look

__all__ = ["PersonTrack", "ScenePlan", "SCENARIOS", "BUILDERS", "DEFAULT_FRAMES"]

FPS = 25.0


@dataclass(frozen=True, eq=False)
class PersonTrack:
    """One person's per-frame state; arrays have shape (n_frames,), lengths in pixels.

    ``active[t]`` is False where the person is not in the scene yet (before its first
    waypoint)."""

    pid: int
    look: Look
    x: np.ndarray
    y: np.ndarray
    height: np.ndarray
    aspect: np.ndarray
    phase: np.ndarray
    swing: np.ndarray
    active: np.ndarray
    label: str = "person"

    def pose(self, t: int) -> Pose:
        return Pose(float(self.x[t]), float(self.y[t]), float(self.height[t]),
                    float(self.aspect[t]), float(self.phase[t]), float(self.swing[t]))


@dataclass(frozen=True, eq=False)
class ScenePlan:
    """Everything a scene needs to render any frame and its ground truth."""

    scenario: str
    width: int
    height: int
    n_frames: int
    people: tuple[PersonTrack, ...]
    background: np.ndarray = field(repr=False)  # (H, W, 3) float32, 0-255
    noise_sigma: float = 3.0  # sensor noise std, grey levels
    gain: np.ndarray | None = field(default=None, repr=False)  # (n_frames,) illumination
    shadow_factor: float | None = None  # brightness of cast shadows (same chromaticity)
    highlight_factor: float | None = None  # brightness of highlights
    clock: Box | None = None  # the clock overlay box (top-left)
    roi: Polygon | None = None

    def __post_init__(self) -> None:
        # frames must stay a pure function of (plan, index): freeze the shared arrays
        for arr in (self.background, self.gain):
            if arr is not None:
                arr.setflags(write=False)
        for p in self.people:
            for arr in (p.x, p.y, p.height, p.aspect, p.phase, p.swing, p.active,
                        p.look.texture):
                arr.setflags(write=False)


def _gait(x: np.ndarray, y: np.ndarray, h: np.ndarray, phase0: float) -> tuple[np.ndarray, np.ndarray]:
    """Gait phase advancing with the distance walked (one cycle per 0.75 h) and a swing
    amplitude growing with speed (0.13 h at 1.2 % of h per frame and faster)."""
    ds = np.hypot(np.diff(x, prepend=x[0]), np.diff(y, prepend=y[0]))
    phase = phase0 + np.cumsum(2.0 * np.pi * ds / (0.75 * h))
    swing = 0.13 * h * np.clip(ds / (0.012 * h), 0.0, 1.0)
    return phase, swing


def _waypoints(points: list[tuple[float, float, float]], n: int, W: int, H: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Piecewise-linear track through ``(frame, x/W, y/H)`` waypoints; inactive before the
    first waypoint frame, standing still at the last waypoint after its frame (every
    scenario ends its off-screen tracks outside the image)."""
    ts = np.array([p[0] for p in points], float)
    t = np.arange(n, dtype=float)
    x = np.interp(t, ts, [p[1] * W for p in points])
    y = np.interp(t, ts, [p[2] * H for p in points])
    active = t >= ts[0]
    return x, y, active


def _perspective(y: np.ndarray, H: int) -> np.ndarray:
    """Body height from the feet row: 0.10 H at the top of the image, 0.40 H at its foot."""
    return H * (0.10 + 0.30 * y / H)


def _track(pid: int, look: Look, rng: np.random.Generator, points, n, W, H,
           aspect: float = 1.0) -> PersonTrack:
    x, y, active = _waypoints(points, n, W, H)
    h = _perspective(y, H)
    phase, swing = _gait(x, y, h, float(rng.uniform(0, 2 * np.pi)))
    return PersonTrack(pid, look, x, y, h, np.full(n, aspect), phase, swing, active)


def _smooth_noise(rng: np.random.Generator, W: int, H: int, cells: int, amp: float) -> np.ndarray:
    small = rng.standard_normal((cells, max(int(cells * W / H), 1))).astype(np.float32)
    return amp * cv2.resize(small, (W, H), interpolation=cv2.INTER_CUBIC)


def _surveillance_background(rng: np.random.Generator, W: int, H: int) -> np.ndarray:
    """A shop-front corridor: wall with windows and a door above, tiled floor below.
    Values stay within [25, 185] so highlights (×1.35) never saturate."""
    img = np.zeros((H, W, 3), np.float32)
    horizon = int(0.38 * H)
    wall = np.array([150.0, 140.0, 120.0]) + rng.uniform(-10, 10, 3)
    floor = np.array([120.0, 118.0, 112.0]) + rng.uniform(-10, 10, 3)
    img[:horizon] = wall
    img[horizon:] = floor
    # windows and a door
    for k in range(4):
        x0 = int((0.05 + 0.24 * k) * W)
        col = np.array([70.0, 85.0, 100.0]) + rng.uniform(-15, 15, 3)
        if k == 2:  # door
            img[int(0.10 * H):horizon, x0:x0 + int(0.10 * W)] = col * 0.7
        else:
            img[int(0.06 * H):int(0.28 * H), x0:x0 + int(0.16 * W)] = col
    img[horizon - max(H // 96, 1):horizon + max(H // 96, 1)] = wall * 0.6  # skirting
    # floor tiles: rows spaced by perspective, columns converging
    rows = horizon + (H - horizon) * np.linspace(0, 1, 9) ** 1.6
    lw = max(H // 288, 1)
    tile = np.zeros((H, W), np.uint8)
    for r in rows[1:]:
        cv2.line(tile, (0, int(r)), (W, int(r)), 1, lw)
    for k in range(-6, 17):
        xb = k * W / 10.0
        xt = W / 2 + (xb - W / 2) * 0.35
        cv2.line(tile, (int(xt), horizon), (int(xb), H), 1, lw)
    img[tile.astype(bool)] *= 0.8
    img += _smooth_noise(rng, W, H, 12, 6.0)[..., None]
    img += 2.0 * rng.standard_normal((H, W, 1)).astype(np.float32)
    return np.clip(img, 25.0, 185.0)


# ------------------------------------------------------------------------------- pf-crossing
def _pf_crossing(rng: np.random.Generator, W: int, H: int, n: int) -> ScenePlan:
    """§6.2: two targets, non-linear dynamics, size and aspect change, two strips with the
    targets' colour distributions, strong noise, crossing with a complete occlusion."""
    t = np.arange(n, dtype=float)
    tc = 150.0
    # target 1: the near one, big, sinusoidal speed changes, breathing size and aspect
    x1 = W * (0.5 - 0.32 * np.cos(np.pi * t / 300.0) + 0.04 * np.sin(2 * np.pi * (t - tc) / 50.0))
    h1 = H * 0.55 * (1.0 + 0.12 * np.sin(2 * np.pi * t / 130.0))
    a1 = 1.0 + 0.2 * np.sin(2 * np.pi * t / 75.0 + 1.0)
    y1 = H * (0.92 + 0.03 * np.sin(2 * np.pi * (t - tc) / 97.0))
    # target 2: the far one (a different plane), crossing behind target 1's torso at tc
    h2 = 0.28 * h1 * (1.0 + 0.15 * np.sin(2 * np.pi * (t - tc) / 110.0))
    a2 = 1.0 + 0.25 * np.sin(2 * np.pi * (t - tc) / 60.0)
    torso_mid = y1 - 0.66 * h1
    y2 = torso_mid + 0.52 * h2 + H * 0.25 * ((t - tc) / 150.0) ** 2
    x2 = W * (0.5 + 0.34 * np.cos(np.pi * t / 300.0) + 0.03 * np.sin(2 * np.pi * (t - tc) / 40.0))
    looks = [random_look(rng, (200.0, 60.0, 50.0), (50.0, 60.0, 140.0), stripes=0.0),
             random_look(rng, (60.0, 170.0, 70.0), (150.0, 120.0, 60.0), stripes=0.0)]
    people = []
    for pid, (x, y, h, a, look) in enumerate(((x1, y1, h1, a1, looks[0]),
                                              (x2, y2, h2, a2, looks[1])), start=1):
        phase, swing = _gait(x, y, h, float(rng.uniform(0, 2 * np.pi)))
        people.append(PersonTrack(pid, look, x, y, h, a, phase, swing, np.ones(n, bool),
                                  label="target"))
    # background: grey clutter plus two vertical strips whose pixels are drawn from the
    # targets' own rendered colour distributions
    bg = np.full((H, W, 3), 110.0, np.float32)
    bg += _smooth_noise(rng, W, H, 10, 18.0)[..., None]
    n_blobs = 40
    for _ in range(n_blobs):
        cx, cy = rng.uniform(0, W), rng.uniform(0, H)
        ax, ay = rng.uniform(0.01, 0.05) * W, rng.uniform(0.01, 0.05) * H
        grey = float(rng.uniform(60, 170))
        cv2.ellipse(bg, (int(cx), int(cy)), (int(ax) + 1, int(ay) + 1), float(rng.uniform(0, 180)),
                    0, 360, (grey, grey, grey), -1)
    cell = max(int(round(H / 72)), 1)
    for k, (x_lo, x_hi) in enumerate(((0.26, 0.34), (0.66, 0.74))):
        look = looks[k]
        ref = Pose(0.0, 0.0, 100.0, 1.0, 0.0, 0.0)
        rast = rasterise(ref)
        cols = colourise(rast, ref, look)[rast.silhouette]
        xa, xb = int(x_lo * W), int(x_hi * W)
        ny, nx = -(-H // cell), -(-(xb - xa) // cell)
        pick = cols[rng.integers(0, len(cols), size=(ny, nx))]
        block = np.repeat(np.repeat(pick, cell, axis=0), cell, axis=1)[:H, :xb - xa]
        bg[:, xa:xb] = block
    return ScenePlan("pf-crossing", W, H, n, tuple(people), np.clip(bg, 0, 255),
                     noise_sigma=20.0)


# ------------------------------------------------------------------------------- groups
def _groups(rng: np.random.Generator, W: int, H: int, n: int) -> ScenePlan:
    """Six people: 1 and 2 enter apart and meet; 3 and 4 enter together and split (3
    exits); 5 enters and joins 1 and 2 (a group of three) which later dissolves; 6 exits
    before 1 enters through the same border."""
    L = random_look
    looks = {1: L(rng, (190.0, 50.0, 50.0), (40.0, 40.0, 60.0)),
             2: L(rng, (50.0, 90.0, 190.0), (90.0, 80.0, 70.0)),
             3: L(rng, (220.0, 200.0, 60.0), (50.0, 50.0, 50.0)),
             4: L(rng, (60.0, 160.0, 80.0), (110.0, 90.0, 150.0)),
             5: L(rng, (170.0, 80.0, 170.0), (60.0, 60.0, 90.0)),
             6: L(rng, (230.0, 130.0, 40.0), (70.0, 110.0, 120.0))}
    # side-by-side offset: 0.26 body heights (torsos overlap: one blob), in fractions of W
    def side(y: float) -> float:
        return 0.26 * (0.10 + 0.30 * y) * H / W

    of, ob = side(0.87), side(0.555)
    paths = {
        # left half: 6 is there from the start and exits through the left border
        6: [(0, 0.20, 0.62), (45, -0.10, 0.60)],
        # 1 enters from the left border, 2 from the bottom border, apart; they meet at
        # frame 130 and walk together
        1: [(60, -0.08, 0.86), (130, 0.30, 0.86), (240, 0.30, 0.86), (300, 0.06, 0.70)],
        2: [(70, 0.30 + of, 1.40), (130, 0.30 + of, 0.88), (240, 0.30 + of, 0.88),
            (300, 0.55, 0.95)],
        # 5 enters from the left and joins them (a group of three at ~frame 190); the
        # three part ways at frame 240 (5 leaves through the left border)
        5: [(140, -0.08, 0.85), (190, 0.30 - of, 0.85), (240, 0.30 - of, 0.85),
            (300, -0.10, 0.92)],
        # right half: 3 and 4 enter together from the right border at the back, walk
        # together, split at frame 150; 3 exits through the right border
        3: [(0, 1.06, 0.55), (80, 0.72, 0.55), (150, 0.72, 0.55), (215, 1.08, 0.55)],
        4: [(0, 1.06 + ob, 0.56), (80, 0.72 + ob, 0.56), (150, 0.72 + ob, 0.56),
            (230, 0.80, 0.76), (300, 0.82, 0.76)],
    }
    people = tuple(_track(pid, looks[pid], rng, paths[pid], n, W, H) for pid in sorted(paths))
    return ScenePlan("groups", W, H, n, people, _surveillance_background(rng, W, H),
                     noise_sigma=3.0)


# ------------------------------------------------------------------------------- conditions
def _conditions(rng: np.random.Generator, W: int, H: int, n: int) -> ScenePlan:
    """Shadows and highlights beside the targets, a global illumination change, a
    camouflage stretch and a clock overlay masked out by the ROI."""
    looks = {1: random_look(rng, (160.0, 70.0, 60.0), (60.0, 60.0, 80.0), stripes=0.0),
             2: random_look(rng, (60.0, 120.0, 170.0), (120.0, 100.0, 80.0)),
             3: random_look(rng, (200.0, 190.0, 80.0), (50.0, 70.0, 60.0))}
    paths = {1: [(0, -0.08, 0.80), (300, 1.08, 0.80)],
             2: [(30, 1.08, 0.95), (260, -0.10, 0.93)],
             3: [(60, 0.30, 0.50), (160, 0.70, 0.52), (300, 0.95, 0.58)]}
    people = tuple(_track(pid, looks[pid], rng, paths[pid], n, W, H) for pid in sorted(paths))
    bg = _surveillance_background(rng, W, H)
    # camouflage: a panel painted in target 1's torso colour, across its torso's path
    y_feet, h = 0.80 * H, float(_perspective(np.array([0.80 * H]), H)[0])
    ya, yb = int(y_feet - 0.95 * h), int(y_feet - 0.35 * h)
    xa, xb = int(0.58 * W), int(0.78 * W)
    torso = np.asarray(looks[1].torso, np.float32)
    panel = torso[None, None, :] * (1.0 + 0.08 * rng.standard_normal((yb - ya, xb - xa, 1))
                                    .astype(np.float32))
    bg[ya:yb, xa:xb] = np.clip(panel, 25.0, 185.0)
    gain = np.ones(n, np.float32)
    t = np.arange(n)
    ramp = (t >= 120) & (t < 160)
    gain[ramp] = 1.0 - 0.3 * (t[ramp] - 120) / 40.0
    gain[t >= 160] = 0.7
    clock = Box(0, 0, math.ceil(0.36 * W), math.ceil(0.075 * H))
    cw, ch = clock.w + math.ceil(0.01 * W), clock.h + math.ceil(0.01 * H)
    roi = Polygon(((cw, 0), (W, 0), (W, H), (0, H), (0, ch), (cw, ch)))
    return ScenePlan("conditions", W, H, n, people, bg, noise_sigma=3.0, gain=gain,
                     shadow_factor=0.55, highlight_factor=1.35, clock=clock, roi=roi)


SCENARIOS: dict[str, str] = {
    "pf-crossing": "thesis §6.2: two targets with non-linear dynamics, changing size and "
                   "aspect ratio, background strips with their colour distributions, strong "
                   "sensor noise, crossing with a complete occlusion (300 frames)",
    "groups": "six people: two enter apart and meet, a pair enters together and splits, a "
              "group of three forms and dissolves, one exits and others enter through the "
              "image border (300 frames)",
    "conditions": "cast shadows and highlights beside the targets, a global illumination "
                  "change, a camouflage stretch, a clock overlay outside the ROI (300 frames)",
}

BUILDERS: dict[str, Callable[[np.random.Generator, int, int, int], ScenePlan]] = {
    "pf-crossing": _pf_crossing,
    "groups": _groups,
    "conditions": _conditions,
}

DEFAULT_FRAMES: dict[str, int] = {"pf-crossing": 300, "groups": 300, "conditions": 300}
