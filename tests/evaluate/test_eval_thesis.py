"""Hand-computed tiny cases for every thesis measure (Tables 6.4-6.6, Senior, Zhao & Nevatia)."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.annotations import Annotation, Event, Kind, SequenceInfo, Target, TargetRecord, attrs
from hmtt.evaluate import EvalConfig, EvaluationWarning, Extent, score
from hmtt.evaluate.thesis import broken_ids, identity_runs
from hmtt.geometry import Box, Polygon


def rec(frame, tid, box=(0, 0, 10, 20), kind=Kind.SINGLE, **kw):
    return TargetRecord(frame, tid, kind, box=Box(*box), **kw)


def ann(records, events=(), targets=()):
    return Annotation(SequenceInfo(width=640, height=480), targets=tuple(targets),
                      records=tuple(records), events=tuple(events))


def gt_one(frames=range(1, 11), tid=1, box=(0, 0, 10, 20)):
    return ann([rec(f, tid, box) for f in frames])


def pred_ids(ids_by_frame, box=(0, 0, 10, 20)):
    """``{frame: result id}`` covering ground-truth target 1 exactly."""
    return ann([rec(f, i, box) for f, i in ids_by_frame.items()])


def traj(s):
    return s.to_json_dict()["trajectory"]


# --------------------------------------------------------------------------- broken IDs

def test_switch_for_three_frames_and_back_is_one_temporarily_broken_id():
    ids = {f: 7 for f in range(1, 11)}
    ids.update({5: 8, 6: 8, 7: 8})
    t = traj(score(gt_one(), pred_ids(ids)))
    assert t["temporarily_broken_ids"] == 1
    assert t["permanently_broken_ids"] == 0
    assert t["per_target"][0]["result_ids"] == [7, 8, 7]
    assert t["id_broken_rate"] == 1.0  # 1 break / 1 target
    assert score(gt_one(), pred_ids(ids)).clear.IDSW == 2  # 7→8 and 8→7 in CLEAR's sense


def test_handover_never_restored_is_permanently_broken():
    ids = {f: (7 if f <= 5 else 8) for f in range(1, 11)}
    t = traj(score(gt_one(), pred_ids(ids)))
    assert (t["temporarily_broken_ids"], t["permanently_broken_ids"]) == (0, 1)


def test_one_frame_handover_is_a_blip_not_a_broken_id():
    ids = {f: 7 for f in range(1, 11)}
    ids[5] = 8
    t = traj(score(gt_one(), pred_ids(ids)))
    assert (t["temporarily_broken_ids"], t["permanently_broken_ids"], t["id_blips"]) == (0, 0, 1)
    assert t["per_target"][0]["result_ids"] == [7]


def test_broken_id_run_logic():
    assert broken_ids([(7, 3), (8, 2), (9, 4)]) == (0, 2)  # A→B→C: two permanent hand-overs
    assert broken_ids([(7, 3), (8, 2), (9, 2), (7, 4)]) == (1, 0)  # A B C A: one episode
    assert broken_ids([(7, 3), (8, 2), (7, 2), (8, 4)]) == (1, 1)  # back once, then lost to 8
    assert broken_ids([]) == (0, 0)
    runs, blips = identity_runs(np.array([7, 7, 8, 7, 7, 9, 9]), 2)
    assert runs == [(7, 4), (9, 2)] and blips == 1
    assert identity_runs(np.array([7, 8, 7]), 1) == ([(7, 1), (8, 1), (7, 1)], 0)


# --------------------------------------------------------------------------- FP / FN tracks, lag

def test_false_positive_and_false_negative_tracks():
    gt = ann([rec(f, 1) for f in range(1, 6)] + [rec(f, 2, (300, 300, 10, 20)) for f in range(1, 6)])
    pred = ann([rec(f, 7) for f in range(1, 6)] + [rec(f, 9, (100, 100, 10, 20)) for f in range(2, 5)])
    t = traj(score(gt, pred))
    assert t["false_positive_tracks"] == 1  # id 9 never matched
    assert t["false_negative_tracks"] == 1  # target 2 never matched
    assert t["false_positive_track_rate"] == 0.5 and t["false_negative_track_rate"] == 0.5
    assert t["targets"] == 2 and t["hlt_targets"] == 2


def test_detection_lag_and_track_incompleteness():
    gt = gt_one(range(1, 11))
    # result track 7 starts at frame 4 and outlives the target by two frames (11, 12)
    pred = pred_ids({f: 7 for f in range(4, 13)})
    t = traj(score(gt, pred))
    row = t["per_target"][0]
    assert row["detection_lag"] == 3 and t["detection_lag_mean"] == 3.0
    # Senior et al.: (missing 3 + false 2) / common 7
    assert (row["track_tp_frames"], row["track_missing_frames"], row["track_false_frames"]) == (7, 3, 2)
    assert row["track_incompleteness"] == pytest.approx(5 / 7)
    assert t["detection_rate"] == pytest.approx(0.7)
    assert t["false_alarms_per_frame"] == pytest.approx(2 / 12)


def test_llt_and_hlt_counts():
    targets = [Target(50, attributes=attrs({"level": "llt"})),
               Target(51, attributes=attrs({"level": "llt"}))]
    pred = ann([rec(f, 7) for f in range(1, 11)]
               + [rec(f, 50, (200, 0, 10, 20)) for f in range(1, 3)]
               + [rec(f, 51, (0, 0, 10, 20)) for f in range(3, 5)]  # an LLT over the target
               + [rec(f, 3, (0, 0, 30, 30), kind=Kind.GROUP) for f in range(1, 4)],
               targets=targets)
    s = score(gt_one(), pred)
    t = traj(s)
    assert (t["llt"], t["hlt_targets"], t["hlt_groups"]) == (2, 1, 1)
    assert s.clear.FP == 0  # low-level tracks are not scored
    assert traj(score(gt_one(), pred_ids({1: 7})))["llt"] is None  # result without LLTs


# --------------------------------------------------------------------------- Table 6.4

def test_position_and_size_error_statistics():
    gt = gt_one(range(1, 3))  # box (0,0,10,20): centre (5,10), major 20, minor 10
    pred = ann([rec(1, 7, (2, -1, 12, 20)), rec(2, 7, (0, 0, 10, 20))])  # centre (8,9), minor 12
    s = score(gt, pred)
    j = s.to_json_dict()
    pe, se = j["position_error"]["overall"], j["size_error"]["overall"]
    assert pe["x"] == {"mean": 1.5, "std": 1.5, "n": 2}
    assert pe["y"] == {"mean": 0.5, "std": 0.5, "n": 2}
    assert se["major"] == {"mean": 0.0, "std": 0.0, "n": 2}
    assert se["minor"] == {"mean": 1.0, "std": 1.0, "n": 2}
    assert pe["distance"]["mean"] == pytest.approx(np.sqrt(10) / 2)
    assert se["area"]["mean"] == pytest.approx(20.0)  # |240 - 200| / 2
    series = s.thesis.errors[0]
    assert series.frames.tolist() == [1, 2]
    assert series.values["x"].tolist() == [3.0, 0.0]  # signed: result − ground truth
    assert series.values["y"].tolist() == [-1.0, 0.0]
    assert j["position_error"]["per_target"]["1"]["x"]["mean"] == 1.5


def test_visible_extent_uses_the_unoccluded_part():
    lower_half = Polygon(((-1, 10), (11, 10), (11, 21), (-1, 21)))
    gt = ann([rec(1, 1, (0, 0, 10, 20), occluded=True, occluded_regions=(lower_half,)),
              rec(2, 1, (0, 0, 10, 20), visible=False)])
    pred = ann([rec(1, 7, (0, 0, 10, 20)), rec(2, 7, (0, 0, 10, 20))])
    full = score(gt, pred).to_json_dict()
    assert full["position_error"]["overall"]["y"]["mean"] == 0.0
    vis = score(gt, pred, EvalConfig(extent=Extent.VISIBLE)).to_json_dict()
    y = vis["position_error"]["overall"]["y"]
    assert y["n"] == 1  # the frame where it is not visible has no visible-part error
    # visible part is the top half: centre y ≈ 5 (so |error| ≈ 5), height ≈ 10 of 20
    assert y["mean"] == pytest.approx(5.0, abs=1.0)
    assert vis["size_error"]["overall"]["major"]["mean"] == pytest.approx(10.0, abs=1.5)


# --------------------------------------------------------------------------- Table 6.5

def test_events_matched_by_kind_and_mapping_with_offsets():
    gt = ann([rec(f, 1) for f in range(1, 41)] + [rec(f, 2, (100, 0, 10, 20)) for f in range(1, 41)],
             events=[Event("entering", 5, (1,)), Event("grouping", 20, (1, 2), partners=(2,)),
                     Event("exiting", 38, (2,))])
    pred = ann([rec(f, 7) for f in range(1, 41)] + [rec(f, 8, (100, 0, 10, 20)) for f in range(1, 41)],
               events=[Event("entering", 7, (7,)), Event("grouping", 22, (8, 7), partners=(8,)),
                       Event("exiting", 30, (7,)),  # wrong target: spurious, and 2's exit missed
                       Event("entering", 9, (9,))])  # unknown id: spurious
    with pytest.warns(EvaluationWarning, match="ids without any track"):
        ev = score(gt, pred).to_json_dict()["events"]
    assert (ev["annotated"], ev["computed"], ev["matched"], ev["missed"], ev["spurious"]) == (3, 4, 2, 1, 2)
    matched = [p for p in ev["pairs"] if p["gt_frame"] is not None and p["result_frame"] is not None]
    assert [(p["kind"], p["offset"]) for p in matched] == [("entering", 2), ("grouping", 2)]
    assert matched[1]["partners_match"] is True
    assert ev["mean_offset"] == 2.0
    assert ev["per_kind"]["exiting"] == {"annotated": 1, "computed": 1, "matched": 0, "missed": 1,
                                         "spurious": 1, "mean_offset": None, "mean_abs_offset": None}


def test_event_outside_window_is_not_paired():
    gt = ann([rec(f, 1) for f in range(1, 101)], events=[Event("entering", 5, (1,))])
    pred = ann([rec(f, 7) for f in range(1, 101)], events=[Event("entering", 90, (7,))])
    ev = score(gt, pred, EvalConfig(event_window=20)).to_json_dict()["events"]
    assert (ev["matched"], ev["missed"], ev["spurious"]) == (0, 1, 1)
    ev = score(gt, pred, EvalConfig(event_window=100)).to_json_dict()["events"]
    assert ev["matched"] == 1 and ev["mean_abs_offset"] == 85.0
