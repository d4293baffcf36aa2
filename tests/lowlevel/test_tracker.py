"""The LLT bank (§5.4): gating against χ² quantiles, association, lifecycle step by step."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy.stats import chi2

from hmtt.geometry import Ellipse
from hmtt.lowlevel.config import LowLevelConfig
from hmtt.lowlevel.tracker import (LowLevelTracker, TrackStatus, ellipse_box,
                                   observations_array)


def _walk(k, x0=100.0, y0=80.0, vx=1.0, vy=0.5):
    return np.array([[x0 + vx * k, y0 + vy * k, 60.0, 20.0, math.pi / 2]])


def _settled(n=15):
    tr = LowLevelTracker()
    for k in range(n):
        res = tr.update(_walk(k))
    return tr, res


def _prior_S(tr, snap):
    m = tr.model
    xp = m.A @ snap.state
    Pp = m.A @ snap.covariance @ m.A.T + m.Q
    return xp, m.C @ Pp @ m.C.T + m.R


def test_gate_thresholds_are_chi2_quantiles():
    tr = LowLevelTracker(LowLevelConfig(gate_confidence=0.99, confirm_confidence=0.9))
    assert tr.gate == pytest.approx(chi2.ppf(0.99, 5)) and tr.gate == pytest.approx(15.0863, abs=1e-4)
    assert tr.confirm_gate == pytest.approx(chi2.ppf(0.9, 5))


@pytest.mark.parametrize("d2, inside", [(0.98, True), (1.02, False)])
def test_observation_validated_exactly_inside_the_gate(d2, inside):
    tr, res = _settled()
    snap = res.tracks[0]
    xp, S = _prior_S(tr, snap)
    zhat = xp[[0, 2, 4, 6, 8]]
    direction = np.array([1.0, -0.5, 0.3, 0.2, 0.1])
    L = np.linalg.cholesky(S)
    v = direction / np.linalg.norm(direction) * math.sqrt(d2 * tr.gate)
    z = zhat + L @ v  # (z − ẑ)ᵀ S⁻¹ (z − ẑ) = ‖v‖² = d2 · gate
    out = tr.update(z[None])
    if inside:
        assert out.created == () and out.tracks[0].d2 == pytest.approx(d2 * tr.gate, rel=1e-6)
        assert out.assignment == (snap.track_id,)
    else:
        assert len(out.created) == 1 and out.assignment == out.created
        old = [t for t in out.tracks if t.track_id == snap.track_id][0]
        assert old.observation is None and old.misses == 1


def test_lifecycle_step_by_step():
    cfg = LowLevelConfig()
    tr = LowLevelTracker(cfg)
    confirm_u = (1 + cfg.confirm_margin) * tr.u_inf
    statuses, ratios = [], []
    for k in range(10):
        t = tr.update(_walk(k)).tracks[0]
        assert t.track_id == 1 and t.age == k and t.hits == k + 1
        statuses.append(t.status)
        ratios.append(t.uncertainty_ratio)
    # instantiated tentative; confirmed once u < 1.25 u∞ (with a small MSD)
    first = statuses.index(TrackStatus.CONFIRMED)
    assert all(s is TrackStatus.TENTATIVE for s in statuses[:first])
    assert all(s is TrackStatus.CONFIRMED for s in statuses[first:])
    assert ratios[first] < 1 + cfg.confirm_margin <= ratios[first - 1]
    assert ratios[-1] == pytest.approx(1.0, abs=0.05)  # falls to its asymptotic value
    # an abrupt correction between the confirmation and the gate ellipsoids: back to tentative
    snap = tr.update(_walk(10)).tracks[0]
    xp, S = _prior_S(tr, snap)
    L = np.linalg.cholesky(S)
    d2 = 0.5 * (tr.confirm_gate + tr.gate)
    z = xp[[0, 2, 4, 6, 8]] + L @ (np.array([1.0, 0, 0, 0, 0]) * math.sqrt(d2))
    t = tr.update(z[None]).tracks[0]
    assert t.observation == 0 and t.status is TrackStatus.TENTATIVE and t.d2 == pytest.approx(d2)
    # good observations again: confirmed again
    for k in range(12, 20):
        t = tr.update(_walk(k, x0=100.0 + (z[0] - _walk(11)[0, 0]))).tracks[0]
    assert t.status is TrackStatus.CONFIRMED and tr.n_tracks == 1
    # no observations: zero-gain propagation, uncertainty grows, removal beyond 20 u∞
    last = t
    removed_at = None
    for k in range(20, 40):
        res = tr.update(np.zeros((0, 5)))
        if res.removed:
            removed_at = k
            gone = res.removed[0]
            assert gone.status is TrackStatus.REMOVED and gone.uncertainty > cfg.remove_factor * tr.u_inf
            assert res.tracks == ()
            break
        t = res.tracks[0]
        # propagated with K = 0: x⁻ = A x, constant speed
        assert t.state[0] == pytest.approx(last.state[0] + last.state[1])
        assert t.misses == k - 19 and t.observation is None
        if t.uncertainty >= confirm_u:
            assert t.status is TrackStatus.TENTATIVE
        last = t
    assert removed_at is not None and removed_at - 20 <= 10


def test_abrupt_change_starts_a_second_llt_and_the_first_is_removed():
    tr, _ = _settled()
    ids = set()
    for k in range(15, 30):  # the blob suddenly doubles in height and moves (target enters fully)
        res = tr.update(np.array([[160.0 + k, 60.0, 120.0, 30.0, math.pi / 2]]))
        ids |= {t.track_id for t in res.tracks}
        if k == 15:
            assert res.created == (2,) and {t.track_id for t in res.tracks} == {1, 2}
    assert ids == {1, 2}
    assert [t.track_id for t in res.tracks] == [2] and res.tracks[0].confirmed


def test_nearest_neighbour_association_and_shared_gates():
    tr = LowLevelTracker()
    for k in range(12):
        res = tr.update(np.vstack([_walk(k), _walk(k, x0=140.0)]))
    a, b = (t.track_id for t in res.tracks)
    # three observations: near a, near b, and a fragment close to a
    zs = np.vstack([_walk(12), _walk(12, x0=140.0), _walk(12, x0=103.0)])
    res = tr.update(zs)
    assert res.assignment == (a, b, a) and res.created == ()
    ta = [t for t in res.tracks if t.track_id == a][0]
    assert ta.observation == 0  # filtered with its nearest observation
    # an observation in nobody's gate starts a tentative LLT
    res = tr.update(np.vstack([_walk(13), _walk(13, x0=140.0), [[300.0, 200.0, 40, 15, 1.5]]]))
    assert res.created == (3,) and res.tracks[-1].status is TrackStatus.TENTATIVE


def test_angle_wraps_across_zero_and_pi():
    tr = LowLevelTracker()
    for k in range(12):
        theta = 0.02 if k % 2 else math.pi - 0.02  # a lying blob whose angle flips 0 ↔ π
        res = tr.update(np.array([[100.0, 100.0, 60.0, 20.0, theta]]))
    assert res.created == () and res.tracks[0].track_id == 1
    assert min(res.tracks[0].ellipse.angle, math.pi - res.tracks[0].ellipse.angle) < 0.1


def test_snapshots_are_immutable_and_boxes_moment_matched():
    _, res = _settled()
    t = res.tracks[0]
    with pytest.raises(ValueError):
        t.state[0] = 0.0
    with pytest.raises(AttributeError):
        t.track_id = 5  # type: ignore[misc]
    # the moment ellipse of a 12 × 30 rectangle gives the rectangle back
    e = Ellipse(50.0, 40.0, 4 * math.sqrt(900 / 12), 4 * math.sqrt(144 / 12), math.pi / 2)
    assert ellipse_box(e).xywh == pytest.approx((44.0, 25.0, 12.0, 30.0))


def test_observations_input_forms_and_bad_values():
    z, objs = observations_array([])
    assert z.shape == (0, 5) and objs == []
    z, objs = observations_array(np.ones(5))
    assert z.shape == (1, 5) and objs == [None]
    with pytest.raises(ValueError, match="finite"):
        LowLevelTracker().update(np.array([[np.nan, 0, 1, 1, 0]]))


def test_empty_frames_and_explicit_frame_numbers():
    tr = LowLevelTracker()
    assert tr.update((), frame=7).tracks == ()
    res = tr.update(_walk(0))
    assert res.frame == 8 and res.tracks[0].first_frame == 8
    assert copy.deepcopy(res.tracks[0].state).shape == (9,)


def test_noise_scales_with_the_track_height():
    from hmtt.lowlevel.kalman import asymptotic_uncertainty

    tr = LowLevelTracker(LowLevelConfig(noise_reference_height=60.0))
    assert tr.scale_of(60.0) == 1.0
    assert tr.scale_of(120.0) == pytest.approx(1.05 ** 14)  # 2 quantised to 5 % steps
    assert tr.scale_of(1.0) == pytest.approx(1.05 ** round(math.log(0.5) / math.log(1.05)))
    Q, R, u_inf = tr.noise(2.0)
    m = tr.model
    assert np.allclose(R[:4, :4], 4.0 * m.R[:4, :4]) and R[4, 4] == m.R[4, 4]
    assert np.allclose(Q[:8, :8], 4.0 * m.Q[:8, :8]) and Q[8, 8] == m.Q[8, 8]
    assert u_inf == pytest.approx(asymptotic_uncertainty(m.A, m.C, Q, R))
    fixed = LowLevelTracker(LowLevelConfig(noise_reference_height=0.0))
    assert fixed.scale_of(300.0) == 1.0
    # a tall target settles at its own u∞: ratio → 1
    for k in range(15):
        res = tr.update(np.array([[200.0 + 2 * k, 150.0, 180.0, 60.0, math.pi / 2]]))
    t = res.tracks[0]
    assert t.confirmed and t.uncertainty_ratio == pytest.approx(1.0, abs=0.05)


# --------------------------------------------------------------------------- split blobs

def _person_blobs(k, parts, shape=(200, 300)):
    """Blobs of a 20×60 person walking right 1 px/frame: ``parts`` are (top, bottom) row
    ranges relative to the person's top (0..60) that are foreground."""
    from hmtt.detection.blobs import blob_from_mask

    x0, y0 = 100 + k, 60
    out = []
    for top, bottom in parts:
        m = np.zeros(shape, bool)
        m[y0 + top:y0 + bottom, x0:x0 + 20] = True
        out.append(blob_from_mask(m, label=len(out) + 1))
    return out


def _settled_on_blobs(cfg=None, n=15):
    tr = LowLevelTracker(cfg)
    for k in range(n):
        res = tr.update(_person_blobs(k, [(0, 60)]))
    (t,) = res.tracks
    assert t.confirmed
    return tr, t.track_id


def test_fragments_inside_the_gate_are_merged_into_one_observation():
    # legs lost to shadow at the knees: torso rows 0-36 and feet rows 44-60 (§5.3.3)
    tr, tid = _settled_on_blobs()
    frags = _person_blobs(15, [(0, 36), (44, 60)])
    res = tr.update(frags)
    assert res.created == () and res.assignment == (tid, tid)
    (t,) = res.tracks
    assert t.confirmed and t.observation == 0  # the larger fragment's index
    assert t.blob.area == frags[0].area + frags[1].area == 20 * 52
    # the union's moment ellipse: centre of the 52 rows, not the torso's
    ys = np.r_[np.arange(60, 96), np.arange(104, 120)]  # row indices (pixel centres)
    assert t.blob.ellipse.cy == pytest.approx(ys.mean())
    assert t.state[4] > 50  # the height stays the person's, not the torso's 36
    # without merging (nor coasting over splits), the fragments are in no gate and start
    # new LLTs (thesis behaviour)
    tr, tid = _settled_on_blobs(LowLevelConfig(merge_fragments=False, split_coast_frames=0))
    res = tr.update(_person_blobs(15, [(0, 36), (44, 60)]))
    assert len(res.created) == 2 and res.assignment == res.created


def test_confirmed_llt_coasts_over_a_split_then_keeps_the_largest_fragment():
    cfg = LowLevelConfig(merge_fragments=False, split_coast_frames=2)
    tr, tid = _settled_on_blobs(cfg)
    seen = set()
    for k in range(15, 40):  # from now on only the torso (rows 0-36) is foreground
        res = tr.update(_person_blobs(k, [(0, 36)]))
        seen |= {t.track_id for t in res.tracks}
        (t,) = res.tracks
        assert res.created == () and res.assignment == (tid,)
        if k < 17:  # coasting: the fragment is explained, the LLT propagated with K = 0
            assert t.observation is None and t.misses == k - 14
        elif k == 17:  # the split lasted: the LLT keeps the fragment, re-initialised
            assert t.observation == 0 and t.status is TrackStatus.TENTATIVE
            assert t.state[4] == pytest.approx(res.tracks[0].blob.z[2])
    torso_h = _person_blobs(39, [(0, 36)])[0].z[2]  # moment ellipse axis: 4·sqrt(36²/12)
    assert torso_h == pytest.approx(4 * math.sqrt((36 ** 2 - 1) / 12 + 1 / 12))
    assert seen == {tid} and t.confirmed and t.state[4] == pytest.approx(torso_h, abs=0.5)
    # thesis behaviour (split_coast_frames = 0): the fragment starts a new LLT
    tr, tid = _settled_on_blobs(LowLevelConfig(merge_fragments=False, split_coast_frames=0))
    assert len(tr.update(_person_blobs(15, [(0, 36)])).created) == 1


def test_a_flickering_blob_keeps_one_llt():
    # camouflage: the legs vanish and come back frame after frame (pf-crossing's strips).
    # After re-initialising on a fragment the LLT is tentative; it still explains the next
    # shrink (it was confirmed and has missed at most split_coast_frames frames) instead
    # of a second LLT taking the fragments while the first takes the whole blobs.
    cfg = LowLevelConfig(merge_fragments=False, split_coast_frames=2)
    tr, tid = _settled_on_blobs(cfg)
    pattern = [(0, 36)] * 3 + [(0, 60)] + [(0, 36)] * 3 + [(0, 60)] * 2 + [(0, 36)]
    for k, part in enumerate(pattern, start=15):
        res = tr.update(_person_blobs(k, [part]))
        assert res.created == () and res.assignment == (tid,), k
    # the rule needs the LLT to have been confirmed: a never-confirmed one still spawns
    tr = LowLevelTracker(cfg)
    tr.update(_person_blobs(0, [(0, 60)]))
    assert len(tr.update(_person_blobs(1, [(0, 36)])).created) == 1


def test_a_fragment_claimed_by_another_confirmed_llt_is_not_merged():
    # two people side by side, each with its confirmed LLT: their blobs are never joined
    from hmtt.detection.blobs import blob_from_mask

    def frame(k):
        out = []
        for x0 in (100 + k, 126 + k):
            m = np.zeros((200, 300), bool)
            m[60:120, x0:x0 + 20] = True
            out.append(blob_from_mask(m))
        return out

    tr = LowLevelTracker()
    for k in range(15):
        res = tr.update(frame(k))
    a, b = (t.track_id for t in res.tracks)
    res = tr.update(frame(15))
    assert res.assignment == (a, b) and res.created == ()
    assert all(t.blob.area == 20 * 60 for t in res.tracks)


def test_confirmed_llt_on_a_fragment_keeps_the_blob_grown_back():
    # tracked on the torso (rows 0-36); the legs come back (rows 0-60): the LLT keeps it
    tr = LowLevelTracker()
    for k in range(15):
        res = tr.update(_person_blobs(k, [(0, 36)]))
    (t,) = res.tracks
    tid = t.track_id
    res = tr.update(_person_blobs(15, [(0, 60)]))
    assert res.created == () and res.assignment == (tid,)
    assert res.tracks[0].status is TrackStatus.TENTATIVE  # re-initialised on it
    for k in range(16, 30):
        res = tr.update(_person_blobs(k, [(0, 60)]))
    (t,) = res.tracks
    assert t.track_id == tid and t.confirmed and t.state[4] > 60


def test_a_blob_holding_two_confirmed_llts_starts_a_new_llt():
    # two people meet into one blob: neither LLT takes it (a group, thesis behaviour)
    from hmtt.detection.blobs import blob_from_mask

    def frame(k, together=False):
        out = []
        spans = [(100 + k, 146 + k)] if together else [(100 + k, 120 + k), (126 + k, 146 + k)]
        for a, b in spans:
            m = np.zeros((200, 300), bool)
            m[60:120, a:b] = True
            out.append(blob_from_mask(m))
        return out

    tr = LowLevelTracker()
    for k in range(15):
        res = tr.update(frame(k))
    ids = {t.track_id for t in res.tracks}
    res = tr.update(frame(15, together=True))
    assert len(res.created) == 1 and res.created[0] not in ids


def test_side_by_side_fragments_are_not_merged():
    # a two-person blob (46×60) splits into two 20-px-wide people: not one person's parts
    from hmtt.detection.blobs import blob_from_mask

    def frame(k, spans):
        out = []
        for a, b in spans:
            m = np.zeros((200, 300), bool)
            m[60:120, a + k:b + k] = True
            out.append(blob_from_mask(m))
        return out

    tr = LowLevelTracker(LowLevelConfig(split_coast_frames=0))
    for k in range(15):
        res = tr.update(frame(k, [(100, 146)]))
    (t,) = res.tracks
    assert t.confirmed
    res = tr.update(frame(15, [(100, 120), (126, 146)]))
    assert len(res.created) == 2 and t.track_id not in res.assignment


def test_keep_grown_blob_can_be_switched_off():
    tr = LowLevelTracker(LowLevelConfig(keep_grown_blob=False))
    for k in range(15):
        tr.update(_person_blobs(k, [(0, 36)]))
    res = tr.update(_person_blobs(15, [(0, 60)]))
    assert len(res.created) == 1  # Fig. 5.23: the abrupt change starts a second LLT
