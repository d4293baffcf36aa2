"""The bank of low-level Kalman trackers (§5.4, Fig. 5.17).

Per frame, :meth:`LowLevelTracker.update`:

1. **observation validation** (§5.4.2): every LLT predicts its state (eq. 5.27) and its
   innovation covariance ``S`` (eq. 5.28); an observation is inside a tracker's gate when
   its Mahalanobis squared distance (eq. 5.29) is below ``χ²₅⁻¹(gate_confidence)``;
2. **data association** (§5.4.3): each observation goes to the nearest tracker (in d²)
   whose gate holds it; a tracker that receives several is filtered with its nearest one
   (the others are explained by it and start no track);
3. **filtering**: associated trackers are corrected (eqs. D.8–D.12), the others are
   propagated with a zero Kalman gain;
4. **track management** (§5.4.4) with the track uncertainty ``u = sqrt(det S)`` against
   its asymptotic value ``u∞`` (discrete Riccati equation) and the observation's d²:
   an observation in no gate starts a *tentative* LLT; an associated LLT is *confirmed*
   when ``u < (1 + p) u∞`` and ``d² < χ²₅⁻¹(confirm_confidence)``, and falls back to
   tentative when either fails; an LLT without observation keeps its status while
   ``u < (1 + p) u∞`` (a confirmed one becomes tentative beyond it) and is removed when
   ``u > remove_factor · u∞``.

Split blobs (extensions, §5.3.3 "target fragmentation due to camouflage", §5.4.2 "several
observations might correspond to the same target"; switched off by ``merge_fragments =
False`` and ``split_coast_frames = 0``): (a) blob fragments whose centroids lie in the box
of an LLT's predicted ellipse (an LLT that has been confirmed) are joined into one
observation (union of their masks) when the union is inside its gate and nearer than each
fragment; (b) a confirmed LLT (or a once-confirmed one that has missed at most
``split_coast_frames`` frames) whose blob shrank to fragments outside its gate coasts
``split_coast_frames`` frames, the fragments explained by it (no new LLTs), then keeps the
largest one (re-initialised, tentative until it settles); (c) a confirmed LLT whose blob
grew back around its prediction (the legs reappear) keeps the grown blob, unless another
confirmed LLT's centre lies in it (people meeting start a new LLT, as in the thesis).

Noise scale (an extension, ``noise_reference_height``): the position and size noises of
eqs. 5.24–5.25 are given for a blob of a reference height and scale with the track's
height, so that a 200-pixel person jitters as much *relative to its size* as a 60-pixel
one; ``u∞`` is then that of the track's own Q and R. With ``noise_reference_height = 0``
the noises are fixed in pixels as in the thesis.

It must be called once per frame, also with no observations. It returns immutable
:class:`LowLevelTrack` snapshots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from scipy.stats import chi2

from hmtt.geometry import Box, Ellipse
from hmtt.lowlevel.config import LowLevelConfig
from hmtt.lowlevel.kalman import (OBS_DIM, OBSERVED, STATE_DIM, asymptotic_uncertainty,
                                  model_matrices, predict, update)

__all__ = ["TrackStatus", "LowLevelTrack", "LowLevelResult", "LowLevelTracker",
           "state_ellipse", "ellipse_box", "observations_array"]


class TrackStatus(StrEnum):
    """Life-cycle state of an LLT (§5.4.4)."""

    TENTATIVE = "tentative"
    CONFIRMED = "confirmed"
    REMOVED = "removed"


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


def state_ellipse(state: np.ndarray) -> Ellipse:
    """Ellipse ``(x, y, h, w, θ)`` of a state vector (axes kept non-negative)."""
    s = np.asarray(state, float)
    return Ellipse.make(s[0], s[2], max(s[4], 0.0), max(s[6], 0.0), s[8])


def ellipse_box(e: Ellipse) -> Box:
    """Moment-matched box of an ellipse: the axis-aligned rectangle with the same centre
    and the same x and y variances (``w = sqrt(12 Σxx)``, ``h = sqrt(12 Σyy)``). For the
    moment ellipse of a rectangular blob this gives the rectangle back."""
    cov = e.covariance()
    return Box.from_centre(e.cx, e.cy, math.sqrt(12.0 * cov[0, 0]), math.sqrt(12.0 * cov[1, 1]))


def observations_array(observations: Any) -> tuple[np.ndarray, list[Any]]:
    """(N, 5) float64 array of observations given as an array or as objects with ``.z``
    (blobs); also returns the objects (None for array rows)."""
    if isinstance(observations, np.ndarray):
        z = np.asarray(observations, float).reshape(-1, OBS_DIM)
        return z, [None] * len(z)
    objs = list(observations)
    if not objs:
        return np.zeros((0, OBS_DIM)), []
    rows = [np.asarray(getattr(o, "z", o), float).reshape(OBS_DIM) for o in objs]
    return np.stack(rows), [o if hasattr(o, "z") else None for o in objs]


@dataclass(frozen=True, slots=True, eq=False)
class LowLevelTrack:
    """Snapshot of one LLT after a frame.

    Attributes
    ----------
    track_id : int
        Unique within the tracker (1, 2, ...; never reused).
    status : TrackStatus
    state : (9,) float64, ``(x, ẋ, y, ẏ, h, ḣ, w, ẇ, θ)`` (pixels, pixels/frame, radians)
    covariance : (9, 9) float64
    ellipse : Ellipse of the state; box : the ellipse's bounding box
    observation : int or None, index of the associated observation in this frame
    blob : the associated observation object (a Blob when blobs were given), or None
    age : frames since creation (0 in its first frame)
    hits : associated observations so far; misses : consecutive frames without one
    uncertainty : u = sqrt(det S) of this frame's prediction; uncertainty_ratio : u / u∞
    d2 : Mahalanobis squared distance of the associated observation, or None
    first_frame : frame number where it was created
    """

    track_id: int
    status: TrackStatus
    state: np.ndarray = field(repr=False)
    covariance: np.ndarray = field(repr=False)
    ellipse: Ellipse
    box: Box
    observation: int | None
    blob: Any = field(repr=False)
    age: int
    hits: int
    misses: int
    uncertainty: float
    uncertainty_ratio: float
    d2: float | None
    first_frame: int

    @property
    def confirmed(self) -> bool:
        return self.status is TrackStatus.CONFIRMED

    @property
    def z(self) -> np.ndarray:
        """(5,) expected observation ``C x``."""
        return self.state[list(OBSERVED)].copy()


@dataclass(frozen=True, slots=True, eq=False)
class LowLevelResult:
    """Output of one :meth:`LowLevelTracker.update`.

    ``tracks``: the live LLTs (tentative and confirmed) in id order; ``removed``: the LLTs
    removed in this frame (status REMOVED, last state); ``assignment``: per observation, the
    id of the LLT it was associated with (or that it created); ``created``: ids of the new
    LLTs.
    """

    frame: int
    tracks: tuple[LowLevelTrack, ...]
    removed: tuple[LowLevelTrack, ...]
    assignment: tuple[int, ...]
    created: tuple[int, ...]

    @property
    def confirmed(self) -> tuple[LowLevelTrack, ...]:
        return tuple(t for t in self.tracks if t.confirmed)


@dataclass(slots=True)
class _Track:
    track_id: int
    x: np.ndarray
    P: np.ndarray
    status: TrackStatus
    first_frame: int
    age: int = 0
    hits: int = 1
    misses: int = 0
    u_inf: float = 1.0  # asymptotic uncertainty at the track's current noise scale
    split_frames: int = 0  # consecutive frames coasted over a split blob (§5.4.4 extension)
    ever_confirmed: bool = False  # confirmed at least once


def _replace_obs(s: "LowLevelTrack", obs: int) -> "LowLevelTrack":
    """The snapshot with ``observation`` mapped back to the caller's index."""
    from dataclasses import replace
    return replace(s, observation=obs)


def _wrap_half_pi(a: np.ndarray) -> np.ndarray:
    """Angle differences of axis orientations (mod π) into [−π/2, π/2)."""
    return (a + np.pi / 2.0) % np.pi - np.pi / 2.0


class LowLevelTracker:
    """Bank of Kalman filters with χ² gating, nearest-neighbour association and track
    management (§5.4).

    Parameters
    ----------
    config : LowLevelConfig
    """

    def __init__(self, config: LowLevelConfig | None = None) -> None:
        self.config = cfg = config or LowLevelConfig()
        self.model = model_matrices(cfg)
        m = self.model
        self.u_inf = asymptotic_uncertainty(m.A, m.C, m.Q, m.R)
        self.gate = float(chi2.ppf(cfg.gate_confidence, OBS_DIM))
        self.confirm_gate = float(chi2.ppf(cfg.confirm_confidence, OBS_DIM))
        self.P0 = self._initial_covariance(1.0)
        self.P0.setflags(write=False)
        self._noise_cache: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}
        self._tracks: list[_Track] = []
        self._next_id = 1
        self._frame = -1

    @property
    def n_tracks(self) -> int:
        return len(self._tracks)

    def uncertainty_of(self, P_prior: np.ndarray, scale: float = 1.0) -> float:
        """``u = sqrt(det(C P⁻ Cᵀ + R))`` of a prior covariance (R at a noise scale)."""
        m = self.model
        R = self.noise(scale)[1]
        return float(np.sqrt(np.linalg.det(m.C @ P_prior @ m.C.T + R)))

    def _initial_covariance(self, k: float) -> np.ndarray:
        cfg = self.config
        p0 = np.zeros((STATE_DIM, STATE_DIM))
        r = np.diag(self.model.R).copy()
        r[:4] *= k * k
        p0[list(OBSERVED), list(OBSERVED)] = r  # the first observation's own uncertainty
        p0[1, 1] = p0[3, 3] = (k * cfg.init_speed_std) ** 2
        p0[5, 5] = p0[7, 7] = (k * cfg.init_size_rate_std) ** 2
        return p0

    def scale_of(self, height: float) -> float:
        """Noise scale of a track of blob height ``height`` (pixels): ``height / h_ref``
        quantised to steps of 5 % and bounded (1 when the reference height is 0)."""
        cfg = self.config
        if cfg.noise_reference_height <= 0:
            return 1.0
        k = min(max(height / cfg.noise_reference_height, cfg.min_noise_scale), cfg.max_noise_scale)
        return float(1.05 ** round(math.log(k) / math.log(1.05)))

    def noise(self, scale: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``Q``, ``R`` and ``u∞`` at a noise scale: the position and size noises of eqs.
        5.24–5.25 multiplied by ``scale`` (θ's are not), ``u∞`` from the Riccati equation
        for those matrices (cached)."""
        key = round(math.log(scale) / math.log(1.05)) if scale > 0 else 0
        hit = self._noise_cache.get(key)
        if hit is None:
            m = self.model
            sq = np.ones(STATE_DIM)
            sq[:8] = scale
            Q = m.Q * np.outer(sq, sq)
            sr = np.ones(OBS_DIM)
            sr[:4] = scale
            R = m.R * np.outer(sr, sr)
            hit = (Q, R, asymptotic_uncertainty(m.A, m.C, Q, R))
            self._noise_cache[key] = hit
        return hit

    def drop(self, track_ids: Iterable[int]) -> None:
        """Remove these LLTs from the bank now (a top-down decision, e.g. a ghost handed
        back to the background); unknown ids are ignored."""
        ids = set(track_ids)
        self._tracks = [t for t in self._tracks if t.track_id not in ids]

    def update(self, observations: Any = (), frame: int | None = None, *,
               not_validated: Mapping[int, Iterable[int]] | None = None) -> LowLevelResult:
        """Process one frame's observations.

        Parameters
        ----------
        observations : (N, 5) array_like or sequence of objects with ``.z`` (Blob)
            ``(x, y, h, w, θ)`` per observation (pixels, radians).
        frame : int, optional
            The frame number (default: one more than the previous call, starting at 0).
        not_validated : mapping of observation index to LLT ids, optional
            Top-down pathway (§5.5.9.1, Algorithm 6): the high level says observation ``j``
            must not be validated for these LLTs even inside their gates.
        """
        cfg, m = self.config, self.model
        self._frame = self._frame + 1 if frame is None else int(frame)
        z, objs = observations_array(observations)
        if not np.isfinite(z).all():
            raise ValueError(f"frame {self._frame}: observations must be finite. Got {z.tolist()}.")
        n_obs, n_trk = len(z), len(self._tracks)

        # 1. prediction and gates (eqs. 5.26–5.29), batched over the trackers
        if n_trk:
            X = np.stack([t.x for t in self._tracks])  # (T, 9)
            P = np.stack([t.P for t in self._tracks])  # (T, 9, 9)
            noises = [self.noise(self.scale_of(t.x[4])) for t in self._tracks]
            Qs = np.stack([q for q, _, _ in noises])
            Rs = np.stack([r for _, r, _ in noises])
            u_inf = np.array([ui for _, _, ui in noises])
            Xp = X @ m.A.T
            Pp = m.A @ P @ m.A.T + Qs
            S = m.C @ Pp @ m.C.T + Rs  # (T, 5, 5)
            u = np.sqrt(np.linalg.det(S))
            zhat = Xp[:, list(OBSERVED)]
            y = z[None, :, :] - zhat[:, None, :]  # (T, N, 5)
            y[..., 4] = _wrap_half_pi(y[..., 4])
            Sinv = np.linalg.inv(S)
            d2 = np.einsum("tni,tij,tnj->tn", y, Sinv, y)
            groups = None
            if cfg.merge_fragments and n_obs >= 2:
                merged = self._merge_fragments(Xp, zhat, Sinv, z, objs, d2)
                if merged is not None:
                    z, objs, groups = merged
                    n_obs = len(z)
                    y = z[None, :, :] - zhat[:, None, :]
                    y[..., 4] = _wrap_half_pi(y[..., 4])
                    d2 = np.einsum("tni,tij,tnj->tn", y, Sinv, y)
        else:
            groups = None
            Xp = np.zeros((0, STATE_DIM))
            Pp = np.zeros((0, STATE_DIM, STATE_DIM))
            u = np.zeros(0)
            u_inf = np.zeros(0)
            Rs = np.zeros((0, OBS_DIM, OBS_DIM))
            y = np.zeros((0, n_obs, OBS_DIM))
            d2 = np.zeros((0, n_obs))

        # 2. nearest-neighbour association inside the gates (§5.4.3)
        inside = d2 < self.gate
        refused = np.zeros((n_trk, n_obs), bool)
        if not_validated and n_trk:
            row = {t.track_id: i for i, t in enumerate(self._tracks)}
            new_index = (None if groups is None else
                         {j0: jj for jj, g in enumerate(groups) for j0 in g})  # merged fragments
            for j, ids in not_validated.items():
                if new_index is not None:
                    j = new_index.get(j, -1)
                for tid in ids:
                    if tid in row and 0 <= j < n_obs:
                        inside[row[tid], j] = False
                        refused[row[tid], j] = True
        owner = np.full(n_obs, -1)
        if n_trk and n_obs:
            masked = np.where(inside, d2, np.inf)
            best = np.argmin(masked, axis=0)
            has = np.isfinite(masked[best, np.arange(n_obs)])
            owner[has] = best[has]
        chosen = np.full(n_trk, -1)
        for j in np.argsort(d2[owner, np.arange(n_obs)] if n_trk else np.zeros(n_obs)):
            i = owner[j]
            if i >= 0 and chosen[i] < 0:
                chosen[i] = j  # the tracker's nearest observation
        adopt = (self._split_fragments(Xp, z, objs, owner, chosen, refused)
                 if cfg.split_coast_frames else {})

        # 3. filtering and 4. management
        live: list[_Track] = []
        snaps: list[LowLevelTrack] = []
        removed: list[LowLevelTrack] = []
        assignment = [-1] * n_obs
        for i, t in enumerate(self._tracks):
            t.age += 1
            j = int(chosen[i])
            ui = float(u[i])
            t.u_inf = float(u_inf[i])
            confirm_u = (1.0 + cfg.confirm_margin) * t.u_inf
            if i in adopt and adopt[i] >= 0:
                # §5.4.4 extension: the split lasted; the LLT keeps its largest fragment,
                # re-initialised on it (speed kept), tentative until it settles again
                j = adopt[i]
                k = self.scale_of(z[j, 2])
                x0 = t.x.copy()
                x0[list(OBSERVED)] = z[j]
                x0[[5, 7]] = 0.0
                t.x, t.P = x0, self._initial_covariance(k)
                t.u_inf = self.noise(k)[2]
                t.hits += 1
                t.misses = 0
                t.split_frames = 0
                t.status = TrackStatus.TENTATIVE
                snaps.append(self._snapshot(t, self.uncertainty_of(t.P, k), j, objs[j], None))
                live.append(t)
            elif j >= 0:
                zj = Xp[i, list(OBSERVED)] + y[i, j]  # angle unwrapped next to the prediction
                t.x, t.P = update(Xp[i], Pp[i], zj, m.C, Rs[i])
                t.split_frames = 0
                t.hits += 1
                t.misses = 0
                dj = float(d2[i, j])
                good = ui < confirm_u and dj < self.confirm_gate
                t.status = TrackStatus.CONFIRMED if good else TrackStatus.TENTATIVE
                t.ever_confirmed |= good
                snaps.append(self._snapshot(t, ui, j, objs[j], dj))
                live.append(t)
            else:
                t.x, t.P = Xp[i], Pp[i]  # zero Kalman gain: propagation only
                t.misses += 1
                t.split_frames = t.split_frames + 1 if i in adopt else 0
                dj = None
                if ui > cfg.remove_factor * t.u_inf:
                    t.status = TrackStatus.REMOVED
                    removed.append(self._snapshot(t, ui, None, None, None))
                    continue
                if t.status is TrackStatus.CONFIRMED and ui >= confirm_u:
                    t.status = TrackStatus.TENTATIVE
                snaps.append(self._snapshot(t, ui, None, None, None))
                live.append(t)
        for j in range(n_obs):
            if owner[j] >= 0:
                assignment[j] = self._tracks[owner[j]].track_id
        created = []
        for j in range(n_obs):
            if owner[j] >= 0:
                continue
            x0 = np.zeros(STATE_DIM)
            x0[list(OBSERVED)] = z[j]
            x0[8] = z[j, 4]
            k = self.scale_of(z[j, 2])
            p0 = self._initial_covariance(k)
            t = _Track(self._next_id, x0, p0, TrackStatus.TENTATIVE, self._frame)
            t.u_inf = self.noise(k)[2]
            self._next_id += 1
            u0 = self.uncertainty_of(p0, k)
            snaps.append(self._snapshot(t, u0, j, objs[j], 0.0))
            live.append(t)
            assignment[j] = t.track_id
            created.append(t.track_id)
        self._tracks = live
        order = np.argsort([s.track_id for s in snaps], kind="stable")
        snaps = [snaps[k] for k in order]
        if groups is not None:  # back to the caller's observations: fragments share the id
            full = [-1] * sum(len(g) for g in groups)
            for jj, g in enumerate(groups):
                for j0 in g:
                    full[j0] = assignment[jj]
            assignment = full
            snaps = [s if s.observation is None else _replace_obs(s, groups[s.observation][0])
                     for s in snaps]
        return LowLevelResult(self._frame, tuple(snaps), tuple(removed),
                              tuple(assignment), tuple(created))

    def _merge_fragments(self, Xp: np.ndarray, zhat: np.ndarray, Sinv: np.ndarray,
                         z: np.ndarray, objs: list, d2: np.ndarray):
        """Fragments of one target as one observation (extension of §5.4.2–5.4.3).

        Camouflage splits a person's blob (§5.3.3: "target fragmentation"), e.g. legs
        classed as shadow leave the torso and the feet as two blobs, and "several
        observations might correspond to the same target" (§5.4.2). For each LLT that has
        been confirmed, the blobs (with masks) whose centroid lies in the box of its
        predicted ellipse, whose nearest gate is not another confirmed LLT's, and which lie
        above or below the largest of them (columns overlapping by half their width), are
        joined (union of their masks, moment ellipse of the union); the union replaces
        them when it is inside the LLT's gate and nearer than each fragment alone.

        Returns None (nothing merged) or ``(z, objs, groups)``: the new observations and,
        per new observation, the indices of the caller's observations it stands for
        (largest first).
        """
        from hmtt.detection.blobs import blob_from_mask  # detection is the level below
        from hmtt.geometry import Mask

        n_obs = len(z)
        masks = [getattr(o, "mask", None) for o in objs]
        if not all(isinstance(mk, Mask) for mk in masks):
            return None
        conf = np.array([t.ever_confirmed for t in self._tracks])
        inside = d2 < self.gate
        nearest = np.where(inside, d2, np.inf).argmin(axis=0)
        has_gate = inside.any(axis=0)
        cands = []
        for i in np.flatnonzero(conf):
            box = state_ellipse(Xp[i]).bounding_box()
            x0, y0, bw, bh = box.xywh
            frag = [j for j in range(n_obs)
                    if x0 <= z[j, 0] <= x0 + bw and y0 <= z[j, 1] <= y0 + bh
                    and not (has_gate[j] and nearest[j] != i and conf[nearest[j]]
                             and self._tracks[nearest[j]].status is TrackStatus.CONFIRMED)]
            if len(frag) < 2:
                continue
            # parts of one upright person lie one above the other: keep the fragments
            # whose columns overlap the largest one's by at least half their width (people
            # side by side, a group splitting, are never joined)
            frag.sort(key=lambda j: -masks[j].area)
            bx0, _, bw0, _ = masks[frag[0]].bounding_box().xywh
            frag = [frag[0]] + [j for j in frag[1:] if self._column_overlap(
                masks[j].bounding_box().xywh, bx0, bw0) >= 0.5]
            if len(frag) < 2:
                continue
            union = masks[frag[0]]
            for j in frag[1:]:
                union = union.union(masks[j])
            blob = blob_from_mask(union, label=getattr(objs[frag[0]], "label", 1))
            if blob is None:
                continue
            yu = blob.z - zhat[i]
            yu[4] = _wrap_half_pi(yu[4])
            du = float(yu @ Sinv[i] @ yu)
            if du < self.gate and du < float(d2[i, frag].min()):
                cands.append((du, frag, blob))
        if not cands:
            return None
        used: set[int] = set()
        merged = []
        for du, frag, blob in sorted(cands, key=lambda c: c[0]):
            if used.isdisjoint(frag):
                used.update(frag)
                merged.append((frag, blob))
        groups = [g for g, _ in merged] + [[j] for j in range(n_obs) if j not in used]
        new_objs = [b for _, b in merged] + [objs[j] for j in range(n_obs) if j not in used]
        new_z = np.stack([np.asarray(o.z, float) for o in new_objs[:len(merged)]]
                         + [z[j] for j in range(n_obs) if j not in used])
        return new_z, new_objs, groups

    @staticmethod
    def _column_overlap(xywh: tuple, x0: float, w0: float) -> float:
        """Share of a box's width ``xywh`` inside the columns ``[x0, x0 + w0)``."""
        x, _, w, _ = xywh
        return max(0.0, min(x + w, x0 + w0) - max(x, x0)) / max(w, 1e-9)

    def _split_fragments(self, Xp: np.ndarray, z: np.ndarray, objs: list, owner: np.ndarray,
                         chosen: np.ndarray, refused: np.ndarray) -> dict[int, int]:
        """Confirmed LLTs over a split blob (§5.4.4 extension, ``split_coast_frames``).

        An LLT that is confirmed (or already coasting over a split, or was confirmed before
        and has missed at most ``split_coast_frames`` frames: re-initialised on a fragment,
        it is tentative while its blob flickers between part and whole) and has no observation
        in its gate, while observations in nobody's gate lie with their centroid in the
        box of its predicted ellipse and have at most ``split_max_fraction`` of its
        predicted ellipse area ``h·w`` (parts of the target; an observation just outside
        the gate and a blob that grows still start a new LLT, as in Fig. 5.23): those
        observations are explained by it (they start no LLT, ``owner`` is set) while it
        coasts ``split_coast_frames`` frames; then it keeps the largest of them.
        Observations the high level refused for the LLT (``refused``, (T, N) bool) are
        left out. Returns ``{tracker row: observation to keep, or -1 (coast)}``.
        """
        cfg = self.config
        out: dict[int, int] = {}
        for i, t in enumerate(self._tracks):
            if chosen[i] >= 0 or not (t.status is TrackStatus.CONFIRMED or t.split_frames > 0
                                       or (t.ever_confirmed and t.misses <= cfg.split_coast_frames)):
                continue
            box = state_ellipse(Xp[i]).bounding_box()
            x0, y0, bw, bh = box.xywh
            frag = [j for j in range(len(z)) if owner[j] < 0 and not refused[i, j]
                    and x0 <= z[j, 0] <= x0 + bw and y0 <= z[j, 1] <= y0 + bh
                    and z[j, 2] * z[j, 3] <= cfg.split_max_fraction * max(Xp[i, 4] * Xp[i, 6], 0.0)]
            if not frag:
                j = self._grown_blob(i, Xp, z, objs, owner, refused) if cfg.keep_grown_blob else -1
                if j >= 0:  # the target regained the rest of its blob: keep it at once
                    owner[j] = i
                    out[i] = j
                continue
            owner[frag] = i
            if t.split_frames < cfg.split_coast_frames:
                out[i] = -1
            else:
                area = [getattr(objs[j], "area", None) or z[j, 2] * z[j, 3] for j in frag]
                out[i] = frag[int(np.argmax(area))]
        return out

    def _grown_blob(self, i: int, Xp: np.ndarray, z: np.ndarray, objs: list,
                    owner: np.ndarray, refused: np.ndarray) -> int:
        """An observation in nobody's gate that is the LLT's target grown back (a fragment
        that regains the rest of the person), or -1: it is larger than the prediction, its
        box holds at least 80 % of the predicted box, and no other confirmed LLT's
        predicted centre lies in its box (that would be a group forming, left to the
        thesis behaviour and the high level)."""
        pbox = ellipse_box(state_ellipse(Xp[i]))  # moment-matched: a rectangle's own box
        px, py, pw, ph = pbox.xywh
        parea = max(Xp[i, 4] * Xp[i, 6], 0.0)
        best, best_area = -1, 0.0
        for j in range(len(z)):
            if owner[j] >= 0 or refused[i, j] or z[j, 2] * z[j, 3] <= parea:
                continue
            box = getattr(objs[j], "box", None) or Ellipse.make(*z[j]).bounding_box()
            bx, by, bw, bh = box.xywh
            ix = max(0.0, min(px + pw, bx + bw) - max(px, bx))
            iy = max(0.0, min(py + ph, by + bh) - max(py, by))
            if ix * iy < 0.8 * pw * ph:
                continue
            if any(k != i and t.ever_confirmed and bx <= Xp[k, 0] <= bx + bw
                   and by <= Xp[k, 2] <= by + bh for k, t in enumerate(self._tracks)):
                continue
            if z[j, 2] * z[j, 3] > best_area:
                best, best_area = j, z[j, 2] * z[j, 3]
        return best

    def _snapshot(self, t: _Track, u: float, obs: int | None, blob: Any,
                  d2: float | None) -> LowLevelTrack:
        e = state_ellipse(t.x)
        return LowLevelTrack(track_id=t.track_id, status=t.status, state=_ro(t.x),
                             covariance=_ro(t.P), ellipse=e, box=e.bounding_box(),
                             observation=obs, blob=blob, age=t.age, hits=t.hits,
                             misses=t.misses, uncertainty=u, uncertainty_ratio=u / t.u_inf,
                             d2=d2, first_frame=t.first_frame)
