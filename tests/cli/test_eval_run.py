"""hmtt-eval run / demo / compare: report inputs from the CLEAR matching, output files,
comparison of run folders, clear failures."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from hmtt.annotations import Annotation, Source, TargetRecord
from hmtt.cli import eval_run
from hmtt.errors import HmttError
from hmtt.geometry import Box


def _case() -> tuple[Annotation, Annotation]:
    gt = [TargetRecord(f, 1, box=Box(0, 0, 10, 10)) for f in range(6)]
    gt += [TargetRecord(f, 2, box=Box(50, 0, 10, 10)) for f in range(3)]
    pr = [TargetRecord(f, 7, box=Box(1, 0, 10, 10), source=Source.TRACKER) for f in range(3)]
    pr += [TargetRecord(f, 8, box=Box(0, 2, 10, 10), source=Source.TRACKER) for f in (4, 5)]
    pr += [TargetRecord(1, 9, box=Box(200, 200, 10, 10), source=Source.TRACKER)]
    pr += [TargetRecord(f, 5, box=Box(50, 0, 10, 10), source=Source.TRACKER) for f in range(3)]
    return Annotation(records=gt), Annotation(records=pr)


def _matching():
    from hmtt.evaluate import EvalConfig, build_frames
    from hmtt.evaluate.clear import clear_native

    gt, pred = _case()
    fd = build_frames(gt, pred, EvalConfig())
    return fd, clear_native(fd, EvalConfig())


def test_identity_tracks_from_clear_matching():
    fd, clear = _matching()
    tracks = eval_run.identity_tracks(fd, clear)
    assert [t.target_id for t in tracks] == [1, 2]
    assert tracks[0].frames.tolist() == [0, 1, 2, 3, 4, 5]
    assert tracks[0].result_ids.tolist() == [7, 7, 7, -1, 8, 8]
    assert tracks[0].switch_frames() == [4]
    assert tracks[1].result_ids.tolist() == [5, 5, 5]


def test_frame_count_series():
    fd, clear = _matching()
    frames, s = eval_run.frame_count_series(fd, clear)
    assert frames.tolist() == [0, 1, 2, 3, 4, 5]
    assert s["ground truth"].tolist() == [2, 2, 2, 1, 1, 1]
    assert s["result"].tolist() == [2, 3, 2, 0, 1, 1]
    assert s["matches"].tolist() == [2, 2, 2, 0, 1, 1]
    assert s["false positives"].tolist() == [0, 1, 0, 0, 0, 0]
    assert s["misses"].tolist() == [0, 0, 0, 1, 0, 0]
    assert s["identity switches"].tolist() == [0, 0, 0, 0, 1, 0]


def test_matched_errors_are_result_minus_truth():
    fd, clear = _matching()
    errs = {e.target_id: e for e in eval_run.matched_errors(fd, clear)}
    e1 = errs[1]
    assert e1.frames.tolist() == [0, 1, 2, 4, 5]
    assert e1.values["x"].tolist() == [1, 1, 1, 0, 0]  # id 7 is 1 px right
    assert e1.values["y"].tolist() == [0, 0, 0, 2, 2]  # id 8 is 2 px lower
    assert e1.values["major"].tolist() == [0] * 5 and e1.values["minor"].tolist() == [0] * 5
    assert errs[2].values["x"].tolist() == [0, 0, 0]


def _write_run(folder, metrics):
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(metrics), "utf-8")
    return folder


def test_compare_runs(tmp_path):
    a = _write_run(tmp_path / "normal", {"MOTA": 0.8, "IDF1": 0.7, "IDSW": 3,
                                         "trajectory": {"permanently_broken": 1},
                                         "run": {"tracker": "hmtt"}})
    b = _write_run(tmp_path / "no_bins", {"MOTA": 0.5, "IDF1": 0.75, "IDSW": 5,
                                          "trajectory": {"permanently_broken": 2}})
    info = eval_run.compare_runs([a, b], tmp_path / "cmp")
    assert [r["name"] for r in info["runs"]] == ["normal", "no_bins"]
    html = (tmp_path / "cmp" / "report.html").read_text("utf-8")
    assert '<td class="l">normal</td><td class="best">0.8000</td><td>0.7000</td>' in html
    assert '<td class="l">no_bins</td><td>0.5000</td><td class="best">0.7500</td>' in html
    rows = list(csv.reader((tmp_path / "cmp" / "comparison.csv").read_text("utf-8").splitlines()))
    assert rows[0] == ["run", "IDF1", "IDSW", "MOTA", "trajectory.permanently_broken"]
    assert rows[1] == ["normal", "0.7", "3", "0.8", "1"]
    assert rows[2] == ["no_bins", "0.75", "5", "0.5", "2"]


def test_compare_bad_input(tmp_path):
    with pytest.raises(HmttError, match="no metrics.json"):
        eval_run.compare_runs([tmp_path], tmp_path / "o")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metrics.json").write_text("{nope", "utf-8")
    with pytest.raises(HmttError, match="not valid JSON"):
        eval_run.compare_runs([bad], tmp_path / "o")
    a = _write_run(tmp_path / "x" / "r", {"MOTA": 1.0})
    b = _write_run(tmp_path / "y" / "r", {"MOTA": 0.5})
    with pytest.raises(HmttError, match="run names must differ"):
        eval_run.compare_runs([a, b], tmp_path / "o")
    with pytest.raises(HmttError, match="2 names for 1 run"):
        eval_run.compare_runs([a], tmp_path / "o", names=["p", "q"])
    eval_run.compare_runs([a, b], tmp_path / "o", names=["p", "q"])


def test_unknown_tracker_names_the_available_ones():
    names = ", ".join(eval_run.available_trackers()) or "none (no tracker is installed yet)"
    with pytest.raises(HmttError, match=re.escape(
            f"unknown tracker 'no-such-tracker'; available trackers: {names}.")):
        eval_run._run_tracker("no-such-tracker", None, quiet=True)
