"""Parity of hmtt's CLEAR / identity / HOTA with py-motmetrics 1.4.0 and TrackEval 1.3.0.

* TUD-Campus (motmetrics' own gt/test pair): every value of ``expected_metrics.json``
  within 1e-6 (CLEAR / identity as motmetrics, HOTA as TrackEval).
* Random seeded cases: HOTA (all per-α curves) and IDF1/IDP/IDR against TrackEval's metric
  classes driven directly on the preprocessed data dict; CLEAR against motmetrics'
  accumulator fed independently; the two hmtt CLEAR engines against each other.
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from _shared import require
from hmtt.evaluate._cases import case_arrays
from hmtt.evaluate.clear import clear_motmetrics, clear_native
from hmtt.evaluate.config import ClearBackend, EvalConfig
from hmtt.evaluate.hota import hota
from hmtt.evaluate.matching import build_frames

from _eval_helpers import from_arrays, read_mot

TOL = 1e-6


def _tud(shared_data):
    base = shared_data / "tud_campus"
    gt = read_mot(require(base / "motmetrics" / "gt.txt"))
    pred = read_mot(require(base / "motmetrics" / "test.txt"))
    expected = json.loads(require(base / "expected_metrics.json").read_text())
    return gt, pred, expected


@pytest.mark.parametrize("backend", [ClearBackend.NATIVE, ClearBackend.MOTMETRICS])
def test_tud_campus_clear_identity_as_motmetrics(shared_data, backend):
    gt, pred, expected = _tud(shared_data)
    mm_vals = expected["upstream_expected_py_motmetrics"]["values"]
    cfg = EvalConfig(backend=backend)
    fd = build_frames(gt, pred, cfg)
    r = (clear_native if backend == ClearBackend.NATIVE else clear_motmetrics)(fd, cfg)
    assert r.IDF1 == pytest.approx(mm_vals["idf1"], abs=TOL)
    assert r.IDP == pytest.approx(mm_vals["idp"], abs=TOL)
    assert r.IDR == pytest.approx(mm_vals["idr"], abs=TOL)
    assert r.recall == pytest.approx(mm_vals["recall"], abs=TOL)
    assert r.precision == pytest.approx(mm_vals["precision"], abs=TOL)
    assert r.MOTA == pytest.approx(mm_vals["mota"], abs=TOL)
    # motmetrics' motp is the mean distance 1 - IoU; ours is the MOTChallenge mean IoU
    assert 1.0 - r.MOTP == pytest.approx(mm_vals["motp"], abs=TOL)
    assert (r.n_gt_ids, r.MT, r.PT, r.ML) == (8, 1, 6, 1)
    assert (r.FP, r.FN, r.IDSW, r.Frag) == (13, 150, 7, 7)


def test_tud_campus_hota_as_trackeval(shared_data):
    gt, pred, expected = _tud(shared_data)
    te = expected["trackeval_values_from_trackeval_1.3.0"]["values"]
    cfg = EvalConfig()
    fd = build_frames(gt, pred, cfg)
    h = hota(fd, cfg.alphas)
    for name in ("HOTA", "DetA", "AssA", "LocA"):
        assert h.mean(name) == pytest.approx(te[name], abs=TOL), name
    r = clear_native(fd, cfg)
    assert r.MOTP == pytest.approx(te["MOTP"], abs=TOL)
    assert (r.TP, r.IDTP, r.IDFN, r.IDFP) == (te["CLR_TP"], te["IDTP"], te["IDFN"], te["IDFP"])


# --------------------------------------------------------------------------- oracles

def _trackeval_data(gt: np.ndarray, pred: np.ndarray):
    """TrackEval's preprocessed data dict, built independently of hmtt's matching."""
    from trackeval.datasets._base_dataset import _BaseDataset

    frames = np.arange(1, int(max(gt[:, 0].max(), pred[:, 0].max() if len(pred) else 1)) + 1)
    gmap = {v: i for i, v in enumerate(np.unique(gt[:, 1]))}
    pmap = {v: i for i, v in enumerate(np.unique(pred[:, 1]))} if len(pred) else {}
    data = {"gt_ids": [], "tracker_ids": [], "similarity_scores": []}
    for f in frames:
        g = gt[gt[:, 0] == f]
        p = pred[pred[:, 0] == f]
        data["gt_ids"].append(np.array([gmap[v] for v in g[:, 1]], int))
        data["tracker_ids"].append(np.array([pmap[v] for v in p[:, 1]], int))
        data["similarity_scores"].append(
            _BaseDataset._calculate_box_ious(g[:, 2:6], p[:, 2:6], box_format="xywh"))
    data.update(num_timesteps=len(frames), num_gt_ids=len(gmap), num_tracker_ids=len(pmap),
                num_gt_dets=len(gt), num_tracker_dets=len(pred))
    return data


def _trackeval_metrics(data):
    te = pytest.importorskip("trackeval")
    with contextlib.redirect_stdout(io.StringIO()):
        h = te.metrics.HOTA().eval_sequence(data)
        i = te.metrics.Identity({"THRESHOLD": 0.5, "PRINT_CONFIG": False}).eval_sequence(data)
        c = te.metrics.CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False}).eval_sequence(data)
    return h, i, c


def _motmetrics_summary(gt: np.ndarray, pred: np.ndarray):
    """py-motmetrics fed frame by frame with 1 - IoU distances (NaN above 0.5)."""
    import motmetrics as mm
    from trackeval.datasets._base_dataset import _BaseDataset

    acc = mm.MOTAccumulator(auto_id=False)
    frames = np.union1d(gt[:, 0], pred[:, 0])
    for f in frames:
        g = gt[gt[:, 0] == f]
        p = pred[pred[:, 0] == f]
        iou = _BaseDataset._calculate_box_ious(g[:, 2:6], p[:, 2:6], box_format="xywh")
        d = np.where(1 - iou <= 0.5, 1 - iou, np.nan)
        acc.update(g[:, 1].astype(int).tolist(), p[:, 1].astype(int).tolist(), d,
                   frameid=int(f))
    mh = mm.metrics.create()
    s = mh.compute(acc, metrics=["mota", "motp", "idf1", "idp", "idr", "num_switches",
                                 "num_false_positives", "num_misses", "mostly_tracked",
                                 "partially_tracked", "mostly_lost", "num_fragmentations"],
                   name="x")
    return s.loc["x"]


SEEDS = list(range(12))


@pytest.mark.parametrize("seed", SEEDS)
def test_random_cases_against_trackeval_and_motmetrics(seed):
    pytest.importorskip("trackeval")
    rng = np.random.default_rng(seed)
    gt, pred = case_arrays(rng, n_frames=int(rng.integers(20, 80)),
                           n_targets=int(rng.integers(2, 9)), noise=float(rng.uniform(0.02, 0.2)),
                           p_drop=float(rng.uniform(0, 0.3)))
    cfg = EvalConfig()
    fd = build_frames(from_arrays(gt[:, 0], gt[:, 1], gt[:, 2:]),
                      from_arrays(pred[:, 0], pred[:, 1], pred[:, 2:]), cfg)
    h = hota(fd, cfg.alphas)
    r = clear_native(fd, cfg)
    te_h, te_i, te_c = _trackeval_metrics(_trackeval_data(gt, pred))
    for name in ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA", "OWTA"):
        np.testing.assert_allclose(getattr(h, name), te_h[name], atol=TOL, rtol=0, err_msg=name)
    np.testing.assert_array_equal(h.TP, te_h["HOTA_TP"])
    assert (r.IDTP, r.IDFN, r.IDFP) == (te_i["IDTP"], te_i["IDFN"], te_i["IDFP"])
    assert r.IDF1 == pytest.approx(te_i["IDF1"], abs=TOL)
    # TrackEval's CLEAR matches the same number of pairs on these seeds; its IDSW, MT and Frag
    # follow other conventions (docs/evaluation.md), so those are checked against motmetrics
    assert (r.TP, r.FP) == (te_c["CLR_TP"], te_c["CLR_FP"])
    mm_row = _motmetrics_summary(gt, pred)
    assert r.MOTA == pytest.approx(mm_row["mota"], abs=TOL)
    assert 1 - r.MOTP == pytest.approx(mm_row["motp"], abs=TOL)
    assert r.IDF1 == pytest.approx(mm_row["idf1"], abs=TOL)
    assert (r.IDSW, r.FP, r.FN) == (mm_row["num_switches"], mm_row["num_false_positives"],
                                    mm_row["num_misses"])
    assert (r.MT, r.PT, r.ML, r.Frag) == (mm_row["mostly_tracked"], mm_row["partially_tracked"],
                                          mm_row["mostly_lost"], mm_row["num_fragmentations"])


def test_box_iou_is_trackevals_to_the_bit():
    pytest.importorskip("trackeval")
    from trackeval.datasets._base_dataset import _BaseDataset

    from hmtt.geometry import iou_boxes

    rng = np.random.default_rng(7)
    a = np.round(rng.uniform(0, 60, (200, 4)), int(rng.integers(1, 3)))
    b = np.concatenate((a[:50], np.round(rng.uniform(0, 60, (150, 4)), 2)))
    np.testing.assert_array_equal(iou_boxes(a, b),
                                  _BaseDataset._calculate_box_ious(a, b, box_format="xywh"))


def test_exact_half_box_matches_at_the_threshold_as_the_references():
    # IoU exactly 0.5 with decimal coordinates: TrackEval and motmetrics match the pair
    gt = np.array([[1, 1, 12.6, 58.7, 11.2, 2.4]])
    pred = np.array([[1, 7, 12.6, 58.7, 5.6, 2.4]])
    fd = build_frames(from_arrays(gt[:, 0], gt[:, 1], gt[:, 2:]),
                      from_arrays(pred[:, 0], pred[:, 1], pred[:, 2:]), EvalConfig())
    r = clear_native(fd, EvalConfig())
    te_h, te_i, te_c = _trackeval_metrics(_trackeval_data(gt, pred))
    assert (r.TP, r.IDTP) == (te_c["CLR_TP"], te_i["IDTP"]) == (1, 1)
    assert hota(fd, EvalConfig().alphas).HOTA == pytest.approx(te_h["HOTA"], abs=TOL)


@pytest.mark.parametrize("backend", [ClearBackend.NATIVE, ClearBackend.MOTMETRICS])
def test_tied_assignment_breaks_as_motmetrics(backend):
    # frame 6: result 2 keeps target 2 (step 1); target 4 ties between results 5 and 1
    # (both at distance 1/3). motmetrics solves the whole frame's matrix with the step-1
    # row and column forbidden and picks result 5; solving only the free sub-matrix picked
    # result 5, which then switched at frame 14 (IDSW 1 against motmetrics' 0). Rows are
    # in (frame, id) order, the order hmtt reads records in: fed in another order,
    # motmetrics' own tie-break changes (docs/evaluation.md)
    gt = np.array([[3, 2, 10, 4, 2, 2], [6, 2, 10, 0, 6, 2], [6, 4, 10, 0, 4, 2],
                   [14, 4, 0, 2, 6, 2]], float)
    pred = np.array([[3, 2, 10, 4, 2, 2], [6, 1, 10, 0, 6, 2], [6, 2, 10, 0, 6, 2],
                     [6, 5, 10, 0, 6, 2], [14, 5, 1, 2, 6, 2]], float)
    cfg = EvalConfig(backend=backend)
    fd = build_frames(from_arrays(gt[:, 0], gt[:, 1], gt[:, 2:]),
                      from_arrays(pred[:, 0], pred[:, 1], pred[:, 2:]), cfg)
    r = (clear_native if backend == ClearBackend.NATIVE else clear_motmetrics)(fd, cfg)
    mm_row = _motmetrics_summary(gt, pred)
    assert (r.IDSW, r.FP, r.FN) == (mm_row["num_switches"], mm_row["num_false_positives"],
                                    mm_row["num_misses"]) == (0, 1, 0)
    assert r.MOTA == pytest.approx(mm_row["mota"], abs=TOL)


@pytest.mark.parametrize("seed", [100, 101, 102])
def test_native_and_motmetrics_backends_agree(seed):
    rng = np.random.default_rng(seed)
    gt, pred = case_arrays(rng, n_frames=40, n_targets=5, p_drop=0.2)
    cfg = EvalConfig()
    fd = build_frames(from_arrays(gt[:, 0], gt[:, 1], gt[:, 2:]),
                      from_arrays(pred[:, 0], pred[:, 1], pred[:, 2:]), cfg)
    a, b = clear_native(fd, cfg), clear_motmetrics(fd, cfg)
    for k in ("n_gt", "n_pred", "TP", "FN", "FP", "IDSW", "MT", "PT", "ML", "Frag", "IDTP",
              "IDFN", "IDFP"):
        assert getattr(a, k) == getattr(b, k), k
    assert a.motp_sum == pytest.approx(b.motp_sum, abs=1e-9)
    np.testing.assert_array_equal(a.gt_tracked, b.gt_tracked)
    np.testing.assert_array_equal(a.pred_matched, b.pred_matched)


def test_hota_empty_result_and_no_overlap():
    gt = from_arrays([1, 2], [1, 1], [(0, 0, 10, 10), (1, 0, 10, 10)])
    far = from_arrays([1, 2], [5, 5], [(100, 100, 10, 10), (101, 100, 10, 10)])
    cfg = EvalConfig()
    h = hota(build_frames(gt, far, cfg), cfg.alphas)
    assert h.mean("HOTA") == 0.0 and h.mean("DetA") == 0.0
    assert h.FN.tolist() == [2.0] * 19 and h.FP.tolist() == [2.0] * 19


@pytest.mark.parametrize("match", ["centre-distance", "ellipse-overlap"])
def test_hota_matches_trackeval_for_other_similarities(match):
    """HOTA only reads the similarity matrices: drive TrackEval with ours."""
    pytest.importorskip("trackeval")
    rng = np.random.default_rng(7)
    gt, pred = case_arrays(rng, n_frames=30, n_targets=4)
    cfg = EvalConfig(match=match)
    fd = build_frames(from_arrays(gt[:, 0], gt[:, 1], gt[:, 2:]),
                      from_arrays(pred[:, 0], pred[:, 1], pred[:, 2:]), cfg)
    data = {"gt_ids": [fd.gt_ids_at(t) for t in range(fd.n_frames)],
            "tracker_ids": [fd.pred_ids_at(t) for t in range(fd.n_frames)],
            "similarity_scores": list(fd.sims), "num_timesteps": fd.n_frames,
            "num_gt_ids": len(fd.gt_labels), "num_tracker_ids": len(fd.pred_labels),
            "num_gt_dets": len(fd.gt_index), "num_tracker_dets": len(fd.pred_index)}
    te_h, te_i, _ = _trackeval_metrics(data)
    h = hota(fd, cfg.alphas)
    for name in ("HOTA", "DetA", "AssA", "LocA", "AssRe", "AssPr"):
        np.testing.assert_allclose(getattr(h, name), te_h[name], atol=TOL, rtol=0, err_msg=name)
    r = clear_native(fd, cfg)
    assert (r.IDTP, r.IDFN, r.IDFP) == (te_i["IDTP"], te_i["IDFN"], te_i["IDFP"])
