"""Scores: JSON object, tables for metrics.csv, identity timeline, config TOML, real data."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from _shared import require
from hmtt.annotations import Annotation, SequenceInfo, TargetRecord
from hmtt.config import config_from_dict, config_to_dict, dumps_toml
from hmtt.evaluate import SUMMARY_KEYS, EvalConfig, MatchKind, score
from hmtt.evaluate._cases import random_case
from hmtt.geometry import Box, Ellipse


def _small():
    gt = Annotation(SequenceInfo(), records=tuple(
        TargetRecord(f, 1, box=Box(0, 0, 10, 20)) for f in range(1, 6)))
    pred = Annotation(SequenceInfo(), records=tuple(
        TargetRecord(f, 7 if f < 4 else 8, box=Box(1, 0, 10, 20)) for f in range(2, 6)))
    return gt, pred


def test_json_object_is_strict_json_with_all_sections():
    s = score(*_small())
    d = s.to_json_dict()
    text = json.dumps(d, allow_nan=False)  # NaN would raise
    assert set(SUMMARY_KEYS) <= set(d)
    for k in ("position_error", "size_error", "trajectory", "events", "hota_curves"):
        assert k in d
    assert len(d["hota_curves"]["HOTA"]) == 19
    assert json.loads(text)["FN"] == 1
    assert d["MOTP"] == pytest.approx(180 / 220)  # IoU of a 1-pixel shift of a 10x20 box


def test_per_target_per_frame_rows_and_identity_timeline():
    s = score(*_small())
    (row,) = s.per_target_rows()
    assert (row["target"], row["frames"], row["matched_frames"], row["result_ids"]) == (1, 5, 4, "7 8")
    assert row["abs_error_x_mean"] == pytest.approx(1.0)
    frames = s.per_frame_rows()
    assert [f["frame"] for f in frames] == [1, 2, 3, 4, 5]
    assert [f["misses"] for f in frames] == [1, 0, 0, 0, 0]
    assert [f["switches"] for f in frames] == [0, 0, 0, 1, 0]
    ((tid, fr, ids),) = s.identity_timeline()
    assert tid == 1 and fr.tolist() == [1, 2, 3, 4, 5] and ids.tolist() == [-1, 7, 7, 8, 8]


def test_config_round_trips_through_toml():
    c = EvalConfig(threshold=0.4, match=MatchKind.CENTRE_DISTANCE, event_window=10)
    back = config_from_dict(EvalConfig, tomllib.loads(dumps_toml(config_to_dict(c))))
    assert back == c


def test_ellipse_overlap_scoring_end_to_end():
    gt = Annotation(records=tuple(TargetRecord(f, 1, ellipse=Ellipse(50, 50, 40, 20, 0.3))
                                  for f in range(1, 4)))
    pred = Annotation(records=tuple(TargetRecord(f, 2, ellipse=Ellipse(52, 50, 40, 20, 0.3))
                                    for f in range(1, 4)))
    s = score(gt, pred, EvalConfig(match=MatchKind.ELLIPSE_OVERLAP))
    assert s.clear.TP == 3 and s.clear.IDSW == 0
    assert 0.85 < s.clear.MOTP < 0.95
    err = s.to_json_dict()["position_error"]["overall"]
    assert err["x"]["mean"] == pytest.approx(2.0) and err["y"]["mean"] == pytest.approx(0.0)


def test_perfect_result_scores_perfectly_on_caviar(shared_data):
    from hmtt.datasets.formats import load_annotation

    gt = load_annotation(require(shared_data / "caviar_EnterExitCrossingPaths1front" / "feecp1gt.xml"))
    d = score(gt, gt).to_json_dict()
    assert (d["MOTA"], d["HOTA"], d["IDF1"], d["IDSW"], d["FP"], d["FN"]) == (1.0, 1.0, 1.0, 0, 0, 0)
    t = d["trajectory"]
    assert (t["targets"], t["hlt_groups"], t["temporarily_broken_ids"],
            t["permanently_broken_ids"]) == (4, 1, 0, 0)
    assert d["position_error"]["overall"]["x"]["mean"] == 0.0


def test_random_case_results_are_deterministic():
    a = score(*random_case(5, n_frames=50, n_targets=4)).to_json_dict()
    b = score(*random_case(5, n_frames=50, n_targets=4)).to_json_dict()
    assert a == b
    assert np.isfinite(a["HOTA"])


def test_results_numbered_from_another_first_frame_are_aligned_with_a_warning():
    # a CAVIAR-style ground truth (first image = frame 0) and a MOTChallenge-style result of
    # the same boxes (first image = frame 1): frame k of one is frame k + 1 of the other
    from hmtt.evaluate import EvaluationWarning

    boxes = {k: Box(10 + 5 * k, 20, 30, 60) for k in range(6)}
    gt = Annotation(SequenceInfo(first_frame=0, n_frames=6), records=tuple(
        TargetRecord(k, 1, box=b) for k, b in boxes.items()))
    pred = Annotation(SequenceInfo(first_frame=1), records=tuple(
        TargetRecord(k + 1, 4, box=b) for k, b in boxes.items()))
    with pytest.warns(EvaluationWarning, match="renumbered by -1"):
        s = score(gt, pred)
    assert (s.clear.TP, s.clear.FP, s.clear.FN, s.clear.MOTA) == (6, 0, 0, 1.0)
    assert [row["frame"] for row in s.per_frame_rows()] == [0, 1, 2, 3, 4, 5]
    assert any("renumbered" in w for w in s.warnings)
