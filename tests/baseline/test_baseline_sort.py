"""SORT-style tracker: Kalman algebra, gated Hungarian assignment, lifecycle step by step."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.baseline.sort import Sort, associate, box_to_z, kf_predict, kf_update, z_to_box


def test_kalman_update_and_predict_by_hand():
    # 1-D: x = 0, P = 4, z = 2, R = 4 → K = 0.5, x = 1, P = 2
    x, P = kf_update(np.array([0.0]), np.array([[4.0]]), np.array([2.0]), np.eye(1), np.array([[4.0]]))
    np.testing.assert_allclose(x, [1.0])
    np.testing.assert_allclose(P, [[2.0]])
    F = np.array([[1.0, 1.0], [0.0, 1.0]])
    x, P = kf_predict(np.array([1.0, 2.0]), np.eye(2), F, np.eye(2) * 0.5)
    np.testing.assert_allclose(x, [3.0, 2.0])
    np.testing.assert_allclose(P, [[2.5, 1.0], [1.0, 1.5]])


def test_box_state_round_trip():
    z = box_to_z(np.array([10.0, 20.0, 30.0, 60.0]))
    np.testing.assert_allclose(z, [25.0, 50.0, 1800.0, 0.5])
    np.testing.assert_allclose(z_to_box(z), [10.0, 20.0, 30.0, 60.0])
    np.testing.assert_allclose(z_to_box(np.array([5.0, 6.0, -1.0, 0.5])), [5.0, 6.0, 0.0, 0.0])


def test_associate_is_optimal_not_greedy():
    # greedy would take (0, 0) = 0.9 and leave track 1 unmatched; the optimum is
    # (0, 1) + (1, 0) = 0.6 + 0.8
    iou = np.array([[0.9, 0.6], [0.8, 0.0]])
    m, ut, ud = associate(iou, 0.3)
    assert m.tolist() == [[0, 1], [1, 0]] and ut.size == 0 and ud.size == 0


def test_associate_gates_before_assigning():
    # raw-IoU assignment would pick (0, 1) + (1, 0) (0.58 > 0.35) and then drop both as
    # weaker than 0.3; gating first keeps the one admissible pair
    iou = np.array([[0.35, 0.29], [0.29, 0.0]])
    m, ut, ud = associate(iou, 0.3)
    assert m.tolist() == [[0, 0]] and ut.tolist() == [1] and ud.tolist() == [1]


def test_associate_empty_and_bad_shapes():
    m, ut, ud = associate(np.zeros((0, 3)), 0.3)
    assert m.shape == (0, 2) and ut.size == 0 and ud.tolist() == [0, 1, 2]
    m, ut, ud = associate(np.zeros((2, 0)), 0.3)
    assert ut.tolist() == [0, 1] and ud.size == 0
    with pytest.raises(ValueError, match="Got shape"):
        associate(np.zeros(3), 0.3)


def test_sort_lifecycle_min_hits_and_max_age():
    sort = Sort(max_age=1, min_hits=3, iou_threshold=0.3)
    box = lambda k: np.array([[10.0 + k, 10.0, 20.0, 40.0]])  # noqa: E731 (moves 1 px/frame)
    none = np.zeros((0, 4))

    t = sort.update(box(0))  # frame 1: created, tentative
    assert [(x.track_id, x.hits, x.confirmed, x.reported) for x in t] == [(1, 1, False, False)]
    t = sort.update(box(1))  # frame 2: second hit
    assert [(x.hits, x.hit_streak, x.reported) for x in t] == [(2, 2, False)]
    t = sort.update(box(2))  # frame 3: third consecutive hit → confirmed and reported
    assert [(x.hits, x.confirmed, x.reported) for x in t] == [(3, True, True)]
    t = sort.update(none)  # frame 4: missed once (≤ max_age): alive, not reported
    assert [(x.track_id, x.time_since_update, x.reported) for x in t] == [(1, 1, False)]
    t = sort.update(box(4))  # frame 5: matched again; a confirmed track is reported at once
    assert [(x.track_id, x.hit_streak, x.reported) for x in t] == [(1, 1, True)]
    assert sort.update(none)[0].time_since_update == 1  # frame 6
    assert sort.update(none) == ()  # frame 7: two misses > max_age → deleted
    t = sort.update(box(7))  # frame 8: a new identity, tentative again
    assert [(x.track_id, x.reported) for x in t] == [(2, False)]


def test_sort_keeps_identities_of_two_crossing_free_targets():
    sort = Sort(max_age=1, min_hits=1, iou_threshold=0.3)
    ids = []
    for k in range(10):
        dets = np.array([[10.0 + 2 * k, 10.0, 20.0, 40.0], [100.0 - 2 * k, 80.0, 20.0, 40.0]])
        ids.append([(x.track_id, round(x.box_xywh[1])) for x in sort.update(dets) if x.reported])
    assert all(sorted(i) == [(1, 10), (2, 80)] for i in ids)
    # the filter has learnt the velocity: its prediction leads the last detection
    pred = sort.tracks[0].predict()
    assert pred[0] == pytest.approx(10.0 + 2 * 10, abs=1.0)
