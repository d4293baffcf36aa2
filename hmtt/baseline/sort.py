"""A SORT-style tracker (Bewley, Ge, Ott, Ramos & Upcroft 2016, "Simple online and realtime
tracking"): one constant-velocity Kalman filter per track on the box state
``(cx, cy, s, r, ċx, ċy, ṡ)`` (centre, area ``s = w·h``, aspect ``r = w/h``), Hungarian
assignment of detections to predicted tracks on IoU, and hit/age rules.

Why ``scipy.optimize.linear_sum_assignment`` and no tracking library: scipy is already a
dependency and its solver is the exact, maintained Hungarian/Jonker–Volgenant assignment
SORT itself uses; the rest of SORT is ~150 lines of Kalman algebra. The libraries that
package it (``sort`` is an unpackaged script; ``motpy``, ``norfair``, ``filterpy`` +
``lap``) would add dependencies, pin their own Kalman conventions and hide the two rules
below that we deliberately state:

* **Gated assignment.** IoUs below ``iou_threshold`` are set to 0 *before* the assignment,
  which maximises the summed IoU over admissible pairs only. (SORT assigns on the raw IoU
  and drops weak pairs afterwards, so two weak pairs can displace a strong one.)
* **Confirmation.** A track is created by a detection (hits = 1) and is *confirmed* once it
  has ``min_hits`` consecutive detections; a confirmed track is reported in every frame it
  is matched. SORT counts the creating detection as zero hits, re-requires ``min_hits``
  after every miss and reports every track during the first ``min_hits`` frames of a
  sequence; all three bias results towards the start of a sequence.

A track not matched for more than ``max_age`` frames is deleted. Call :meth:`Sort.update`
once per frame, also with an empty detection array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from hmtt.geometry import iou_boxes

__all__ = ["kf_predict", "kf_update", "box_to_z", "z_to_box", "associate", "KalmanBoxTrack",
           "SortTrack", "Sort"]

# constant-velocity model on (cx, cy, s, r, vcx, vcy, vs); r has no velocity (SORT)
_F = np.eye(7)
_F[0, 4] = _F[1, 5] = _F[2, 6] = 1.0
_H = np.eye(4, 7)
_R = np.diag([1.0, 1.0, 10.0, 10.0])  # measurement noise (SORT)
_Q = np.diag([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 1e-4])  # process noise (SORT)
_P0 = np.diag([10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4])  # initial covariance (SORT)


def kf_predict(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kalman prediction: ``x⁻ = F x``, ``P⁻ = F P Fᵀ + Q``."""
    return F @ x, F @ P @ F.T + Q


def kf_update(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray,
              R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kalman correction: ``K = P Hᵀ (H P Hᵀ + R)⁻¹``, ``x⁺ = x + K (z − H x)``,
    ``P⁺ = (I − K H) P``."""
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T  # P Hᵀ S⁻¹ (S and P symmetric)
    x = x + K @ (z - H @ x)
    P = (np.eye(len(x)) - K @ H) @ P
    return x, P


def box_to_z(box_xywh: np.ndarray) -> np.ndarray:
    """(x, y, w, h) → measurement (cx, cy, s = w·h, r = w/h)."""
    x, y, w, h = (float(v) for v in box_xywh)
    return np.array([x + w / 2.0, y + h / 2.0, w * h, w / h if h > 0 else 1.0])


def z_to_box(state: np.ndarray) -> np.ndarray:
    """State or measurement (cx, cy, s, r, ...) → box (x, y, w, h); a non-positive area or
    aspect gives a zero-size box at the centre."""
    cx, cy, s, r = (float(v) for v in state[:4])
    if s <= 0 or r <= 0:
        return np.array([cx, cy, 0.0, 0.0])
    w = np.sqrt(s * r)
    h = s / w
    return np.array([cx - w / 2.0, cy - h / 2.0, w, h])


def associate(iou: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Assign detections to tracks maximising the summed IoU over pairs with
    ``IoU ≥ threshold`` (Hungarian method, :func:`scipy.optimize.linear_sum_assignment`).

    Parameters
    ----------
    iou : (T, D) float ndarray, IoU of track t's predicted box and detection d
    threshold : float

    Returns
    -------
    matches : (K, 2) int64 ndarray of (track index, detection index), sorted by track
    unmatched_tracks : (T − K,) int64 ndarray
    unmatched_detections : (D − K,) int64 ndarray
    """
    iou = np.asarray(iou, float)
    if iou.ndim != 2:
        raise ValueError(f"iou must be a (tracks, detections) matrix. Got shape {iou.shape}.")
    n_t, n_d = iou.shape
    matches = np.zeros((0, 2), np.int64)
    if n_t and n_d:
        gain = np.where(iou >= threshold, iou, 0.0)
        rows, cols = linear_sum_assignment(gain, maximize=True)
        keep = gain[rows, cols] > 0
        matches = np.stack([rows[keep], cols[keep]], axis=1).astype(np.int64)
    un_t = np.setdiff1d(np.arange(n_t), matches[:, 0]).astype(np.int64)
    un_d = np.setdiff1d(np.arange(n_d), matches[:, 1]).astype(np.int64)
    return matches, un_t, un_d


class KalmanBoxTrack:
    """One track: a constant-velocity Kalman filter on the box state (SORT's model)."""

    def __init__(self, track_id: int, box_xywh: np.ndarray) -> None:
        self.track_id = track_id
        self.x = np.zeros(7)
        self.x[:4] = box_to_z(box_xywh)
        self.P = _P0.copy()
        self.hits = 1  # detections so far (the creating one included)
        self.hit_streak = 1  # consecutive detections
        self.age = 0  # frames since creation
        self.time_since_update = 0
        self.confirmed = False

    def predict(self) -> np.ndarray:
        if self.x[2] + self.x[6] <= 0:  # the area must stay positive (SORT)
            self.x[6] = 0.0
        self.x, self.P = kf_predict(self.x, self.P, _F, _Q)
        self.age += 1
        if self.time_since_update > 0:
            self.hit_streak = 0
        self.time_since_update += 1
        return z_to_box(self.x)

    def update(self, box_xywh: np.ndarray) -> None:
        self.x, self.P = kf_update(self.x, self.P, box_to_z(box_xywh), _H, _R)
        self.time_since_update = 0
        self.hits += 1
        self.hit_streak += 1

    @property
    def box(self) -> np.ndarray:
        return z_to_box(self.x)


@dataclass(frozen=True, slots=True)
class SortTrack:
    """A track after one frame: ``box_xywh`` (pixels), its counters and whether it is
    reported this frame (``reported`` = confirmed and matched)."""

    track_id: int
    box_xywh: tuple[float, float, float, float]
    hits: int
    hit_streak: int
    age: int
    time_since_update: int
    confirmed: bool
    reported: bool


class Sort:
    """SORT with the gated assignment and confirmation rules of the module docstring.

    Parameters
    ----------
    max_age, min_hits, iou_threshold : see :class:`~hmtt.baseline.config.BaselineConfig`
    first_id : int, the first track id (ids are per instance, never reused)
    """

    def __init__(self, *, max_age: int = 1, min_hits: int = 3, iou_threshold: float = 0.3,
                 first_id: int = 1) -> None:
        self.max_age = max_age
        self.min_hits = min_hits
        self.iou_threshold = iou_threshold
        self._next_id = first_id
        self.tracks: list[KalmanBoxTrack] = []

    def update(self, detections_xywh: np.ndarray) -> tuple[SortTrack, ...]:
        """One frame. ``detections_xywh`` is a (D, 4) array of boxes (x, y, w, h) in pixels,
        possibly empty. Returns every live track (reported or not), by id."""
        dets = np.asarray(detections_xywh, float).reshape(-1, 4)
        predicted = np.array([t.predict() for t in self.tracks]).reshape(-1, 4)
        matches, _, un_d = associate(iou_boxes(predicted, dets), self.iou_threshold)
        for ti, di in matches:
            self.tracks[ti].update(dets[di])
        for di in un_d:
            self.tracks.append(KalmanBoxTrack(self._next_id, dets[di]))
            self._next_id += 1
        self.tracks = [t for t in self.tracks if t.time_since_update <= self.max_age]
        out = []
        for t in self.tracks:
            if t.hit_streak >= self.min_hits:
                t.confirmed = True
            b = t.box
            out.append(SortTrack(t.track_id, (float(b[0]), float(b[1]), float(b[2]), float(b[3])),
                                 t.hits, t.hit_streak, t.age, t.time_since_update, t.confirmed,
                                 t.confirmed and t.time_since_update == 0))
        return tuple(sorted(out, key=lambda s: s.track_id))
