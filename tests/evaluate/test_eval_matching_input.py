"""Similarity kinds, the assignment, configuration checks and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.annotations import Annotation, Kind, SequenceInfo, TargetRecord
from hmtt.errors import EvaluationError
from hmtt.evaluate import EvalConfig, EvaluationWarning, MatchKind, build_frames, score
from hmtt.evaluate.matching import assign, similarity_matrix
from hmtt.geometry import Box, Ellipse, Polygon


def rec(frame, tid, box=(0, 0, 10, 40), **kw):
    return TargetRecord(frame, tid, box=Box(*box) if box is not None else None, **kw)


def ann(records, **seq):
    return Annotation(SequenceInfo(**seq), records=tuple(records))


def test_similarity_kinds_hand_computed():
    a = [rec(1, 1, (0, 0, 10, 40))]
    b = [rec(1, 2, (6, 0, 10, 40)), rec(1, 3, (0, 0, 10, 40))]
    iou = similarity_matrix(a, b, EvalConfig(match=MatchKind.BOX_IOU))
    np.testing.assert_allclose(iou, [[160 / 640, 1.0]])
    cd = similarity_matrix(a, b, EvalConfig(match=MatchKind.CENTRE_DISTANCE))
    np.testing.assert_allclose(cd, [[1 - 6 / 20, 1.0]])  # size sqrt(10 * 40) = 20
    mask = similarity_matrix(a, b, EvalConfig(match=MatchKind.MASK_OVERLAP))
    assert mask[0, 1] == pytest.approx(1.0)
    assert mask[0, 0] == pytest.approx(160 / 640, abs=0.05)  # pixel rasterisation
    e = [TargetRecord(1, 1, ellipse=Ellipse(50, 50, 40, 20, 0.0))]
    f = [TargetRecord(1, 2, ellipse=Ellipse(50, 50, 40, 20, 0.0)),
         TargetRecord(1, 3, ellipse=Ellipse(50, 50, 20, 20, 0.0))]
    ell = similarity_matrix(e, f, EvalConfig(match=MatchKind.ELLIPSE_OVERLAP))
    np.testing.assert_allclose(ell, [[1.0, 0.5]], atol=2e-3)  # circle inside: area ratio 1/2
    poly = [TargetRecord(1, 4, contour=Polygon(((0, 0), (10, 0), (10, 40), (0, 40))))]
    assert similarity_matrix(a, poly, EvalConfig(match=MatchKind.MASK_OVERLAP))[0, 0] == pytest.approx(1.0)


def test_assign_maximises_pairs_then_minimises_distance():
    d = np.array([[0.1, 0.4], [np.nan, 0.45]])
    r, c = assign(d)  # (0,0)+(1,1) = 2 pairs beats the single cheapest (0,0)
    assert list(zip(r.tolist(), c.tolist())) == [(0, 0), (1, 1)]
    r, c = assign(np.full((2, 2), np.nan))
    assert len(r) == 0


def test_config_rejects_bad_values():
    for kw in ({"threshold": 0.0}, {"threshold": float("nan")}, {"alphas": ()},
               {"alphas": (0.5, 0.4)}, {"min_break_frames": 0}, {"event_window": -1},
               {"track_max_matched_ratio": 1.0}, {"match": "nope"}):
        with pytest.raises(ValueError):
            EvalConfig(**kw)


def test_groups_are_scored_in_their_own_namespace():
    gt = ann([rec(1, 0), rec(1, 0, (100, 0, 20, 40), kind=Kind.GROUP)])
    pred = ann([rec(1, 5, (100, 0, 20, 40), kind=Kind.GROUP)])
    with pytest.warns(EvaluationWarning, match="no records"):
        assert score(gt, pred).clear.FN == 1  # the single target is missed
    s = score(gt, pred, EvalConfig(kind=Kind.GROUP))
    assert (s.clear.TP, s.clear.FN, s.clear.FP) == (1, 0, 0)


# --------------------------------------------------------------------------- bad input

def test_empty_ground_truth_is_an_error():
    with pytest.raises(EvaluationError, match="no records"):
        score(ann([]), ann([rec(1, 1)]))


def test_empty_result_warns_and_scores_all_misses():
    with pytest.warns(EvaluationWarning, match="no records"):
        s = score(ann([rec(1, 1), rec(2, 1)]), ann([]))
    assert (s.clear.FN, s.clear.TP, s.summary()["HOTA"]) == (2, 0, 0.0)
    assert s.warnings and "no records" in s.warnings[0]


def test_different_image_size_is_an_error():
    with pytest.raises(EvaluationError, match="1280x960"):
        score(ann([rec(1, 1)], width=640, height=480), ann([rec(1, 1)], width=1280, height=960))


def test_result_outside_the_sequence_is_an_error():
    gt = ann([rec(1, 1)], first_frame=1, n_frames=10)
    with pytest.raises(EvaluationError, match="outside"):
        score(gt, ann([rec(1, 1), rec(11, 1)]))


def test_disjoint_frame_ranges_are_an_error():
    with pytest.raises(EvaluationError, match="do not overlap"):
        score(ann([rec(f, 1) for f in range(1, 5)]), ann([rec(f, 1) for f in range(10, 15)]))


def test_groups_in_disjoint_frames_of_overlapping_files_are_scored():
    # CAVIAR: the annotated group walks in frames 0-23, the tracker's group tracker is a
    # false one during a crossing in frames 254-306. The files overlap (the people), so it
    # is a (bad) result for this sequence, not another sequence's: scored, not refused
    people = [rec(f, 1) for f in range(0, 40)]
    gt = ann(people + [rec(f, 0, (0, 0, 30, 40), kind=Kind.GROUP) for f in range(0, 5)])
    pred = ann(people + [rec(f, 9, (0, 0, 30, 40), kind=Kind.GROUP) for f in range(30, 33)])
    s = score(gt, pred, EvalConfig(kind=Kind.GROUP))
    assert (s.clear.TP, s.clear.FN, s.clear.FP) == (0, 5, 3)
    with pytest.raises(EvaluationError, match="do not overlap"):  # files that do not overlap
        score(gt, ann([rec(f, 9, kind=Kind.GROUP) for f in range(50, 53)]),
              EvalConfig(kind=Kind.GROUP))


def test_different_but_overlapping_frame_ranges_are_scored():
    s = score(ann([rec(f, 1) for f in range(1, 6)]), ann([rec(f, 1) for f in range(3, 9)]))
    assert (s.clear.TP, s.clear.FN, s.clear.FP) == (3, 2, 3)


def test_negative_ids_are_an_error():
    with pytest.raises(EvaluationError, match="id -1"):
        score(ann([rec(1, 1)]), ann([rec(1, -1)]))


def test_zero_area_warns():
    with pytest.warns(EvaluationWarning, match="zero area"):
        s = score(ann([rec(1, 1)]), ann([rec(1, 1, (0, 0, 0, 40))]))
    assert s.clear.TP == 0


def test_result_for_a_bigger_image_warns():
    gt = ann([rec(1, 1)], width=64, height=48)
    with pytest.warns(EvaluationWarning, match="different image size"):
        score(gt, ann([rec(1, 1, (500, 400, 10, 40)), rec(1, 2, (600, 400, 10, 40)), rec(1, 3)]))


def test_nan_and_negative_sizes_cannot_reach_scoring():
    # the shared geometry types reject them at construction (loaders report file and line)
    with pytest.raises(ValueError):
        Box(0, 0, float("nan"), 4)
    with pytest.raises(ValueError):
        Box(0, 0, -1, 4)


def test_mask_file_only_records_need_geometry_for_mask_overlap():
    gt = ann([TargetRecord(1, 1, mask_file="m.png")])
    with pytest.raises(EvaluationError, match="mask"):
        build_frames(gt, ann([rec(1, 1)]), EvalConfig(match=MatchKind.MASK_OVERLAP))


def test_a_region_covering_no_pixel_centre_warns_with_mask_overlap():
    # a sliver at the image border (area 0.5 px², as synth:groups:0 has at frame 65): its
    # mask is empty, so it cannot match even itself; the score must say why
    sliver = TargetRecord(1, 1, box=Box(0, 243, 2, 6),
                          contour=Polygon(((0, 243), (0, 248), (1, 248), (0, 247))))
    gt = ann([sliver, rec(1, 2, (20, 0, 10, 40))])
    with pytest.warns(EvaluationWarning, match="covers no pixel centre") as caught:
        s = score(gt, gt, EvalConfig(match=MatchKind.MASK_OVERLAP))
    assert sorted(str(w.message).split(":")[0] for w in caught) == ["ground truth", "result"]
    assert (s.clear.TP, s.clear.FN) == (1, 1)
