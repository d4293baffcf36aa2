"""hmtt-eval run / demo / compare: report inputs from the CLEAR matching, output files,
comparison of run folders, clear failures."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from hmtt.annotations import Annotation, Source, TargetRecord
from hmtt.cli import eval_run
from hmtt.errors import HmttError
from hmtt.geometry import Box
from _shared import file_in_the_way, never


def _case() -> tuple[Annotation, Annotation]:
    gt = [TargetRecord(f, 1, box=Box(0, 0, 10, 10)) for f in range(6)]
    gt += [TargetRecord(f, 2, box=Box(50, 0, 10, 10)) for f in range(3)]
    pr = [TargetRecord(f, 7, box=Box(1, 0, 10, 10), source=Source.TRACKER) for f in range(3)]
    pr += [TargetRecord(f, 8, box=Box(0, 2, 10, 10), source=Source.TRACKER) for f in (4, 5)]
    pr += [TargetRecord(1, 9, box=Box(200, 200, 10, 10), source=Source.TRACKER)]
    pr += [TargetRecord(f, 5, box=Box(50, 0, 10, 10), source=Source.TRACKER) for f in range(3)]
    return Annotation(records=gt), Annotation(records=pr)


def _scores():
    from hmtt.evaluate import score

    return score(*_case())


def test_identity_tracks_from_clear_matching():
    tracks = eval_run.identity_tracks(_scores())
    assert [t.target_id for t in tracks] == [1, 2]
    assert tracks[0].frames.tolist() == [0, 1, 2, 3, 4, 5]
    assert tracks[0].result_ids.tolist() == [7, 7, 7, -1, 8, 8]
    assert tracks[0].switch_frames() == [4]
    assert tracks[1].result_ids.tolist() == [5, 5, 5]


def test_frame_count_series():
    frames, s = eval_run.frame_count_series(_scores())
    assert frames.tolist() == [0, 1, 2, 3, 4, 5]
    assert s["ground truth"].tolist() == [2, 2, 2, 1, 1, 1]
    assert s["result"].tolist() == [2, 3, 2, 0, 1, 1]
    assert s["matches"].tolist() == [2, 2, 2, 0, 1, 1]
    assert s["false positives"].tolist() == [0, 1, 0, 0, 0, 0]
    assert s["misses"].tolist() == [0, 0, 0, 1, 0, 0]
    assert s["identity switches"].tolist() == [0, 0, 0, 0, 1, 0]


def test_target_errors_are_result_minus_truth():
    errs = {e.target_id: e for e in eval_run.target_errors(_scores())}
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
    (bad / "metrics.json").write_text('{"MOTA": "x"}', "utf-8")
    with pytest.raises(HmttError, match="MOTA must be a number or null. Got 'x'"):
        eval_run.compare_runs([bad], tmp_path / "o")
    a = _write_run(tmp_path / "x" / "r", {"MOTA": 1.0})
    b = _write_run(tmp_path / "y" / "r", {"MOTA": 0.5})
    with pytest.raises(HmttError, match="run names must differ"):
        eval_run.compare_runs([a, b], tmp_path / "o")
    with pytest.raises(HmttError, match="2 names for 1 run"):
        eval_run.compare_runs([a], tmp_path / "o", names=["p", "q"])
    eval_run.compare_runs([a, b], tmp_path / "o", names=["p", "q"])


def test_a_failing_comparison_csv_leaves_the_previous_comparison(tmp_path, monkeypatch):
    # report.html was renamed into place before comparison.csv was built, so a CSV step
    # that failed left a new report beside the previous comparison's comparison.csv
    a = _write_run(tmp_path / "a", {"MOTA": 0.8})
    b = _write_run(tmp_path / "b", {"MOTA": 0.5})
    out = tmp_path / "cmp"
    out.mkdir()
    previous = {n: f"previous {n}\n" for n in ("report.html", "comparison.csv")}
    for n, text in previous.items():
        (out / n).write_text(text, "utf-8")

    def boom(*a, **k):
        raise RuntimeError("csv writer crashed")

    monkeypatch.setattr(eval_run.csv, "writer", boom)
    with pytest.raises(RuntimeError, match="csv writer crashed"):
        eval_run.compare_runs([a, b], out)
    assert {n: (out / n).read_text("utf-8") for n in previous} == previous
    assert sorted(p.name for p in out.iterdir()) == sorted(previous)  # no temporary file


def test_tracker_names_come_from_the_pipeline_registry(monkeypatch):
    from hmtt import pipeline

    assert eval_run.DEFAULT_TRACKER == "hmtt"
    assert eval_run.available_trackers() == sorted(pipeline.TRACKERS)
    monkeypatch.setattr(pipeline, "TRACKERS", {})
    assert eval_run.available_trackers() == []
    with pytest.raises(HmttError, match=re.escape(
            "unknown tracker 'hmtt'; available trackers: none (no tracker is installed yet).")):
        eval_run._check_tracker("hmtt")


def test_unknown_tracker_names_the_available_ones():
    names = ", ".join(eval_run.available_trackers()) or "none (no tracker is installed yet)"
    with pytest.raises(HmttError, match=re.escape(
            f"unknown tracker 'no-such-tracker'; available trackers: {names}.")):
        eval_run._run_tracker("no-such-tracker", None, quiet=True, keep_layers=False)


# --------------------------------------------------------------------------- end to end

def _mot_folder(tmp_path, n: int = 12):
    """A MOTChallenge folder (img1/ + gt/gt.txt) and a results file: target 1 walks right,
    target 2 stands; the result swaps identity of target 1 at frame 7 and misses frame 5."""
    import cv2

    root = tmp_path / "seq"
    (root / "img1").mkdir(parents=True)
    (root / "gt").mkdir()
    gt_lines, pred_lines = [], []
    for f in range(1, n + 1):
        img = np.full((60, 80, 3), 90, np.uint8)
        x1 = 2 + 3 * f
        cv2.rectangle(img, (x1, 10), (x1 + 10, 30), (20, 200, 20), -1)
        cv2.imwrite(str(root / "img1" / f"{f:06d}.jpg"), img)
        gt_lines.append(f"{f},1,{x1},10,10,20,1,1,1")
        gt_lines.append(f"{f},2,60,30,10,20,1,1,1")
        if f != 5:
            pred_lines.append(f"{f},{11 if f < 7 else 12},{x1 + 1},10,10,20,0.9,-1,-1,-1")
        pred_lines.append(f"{f},20,60,31,10,20,0.8,-1,-1,-1")
    (root / "gt" / "gt.txt").write_text("\n".join(gt_lines) + "\n", "utf-8")
    pred = tmp_path / "pred.txt"
    pred.write_text("\n".join(pred_lines) + "\n", "utf-8")
    return root, pred


def _eval_main(argv):
    from hmtt.cli.eval import main

    return main(argv)


def test_run_with_pred_writes_every_output(tmp_path, capsys):
    from hmtt.reports.recording import read_recording_index

    seq, pred = _mot_folder(tmp_path)
    out = tmp_path / "out"
    rc = _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(out), "--quiet",
                     "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    info = json.loads(captured.out)
    assert set(info["files"]) == {"metrics.json", "metrics.csv", "report.html", "recording.rrd"}
    assert set(info["seconds"]) == {"score", "metrics", "report", "recording"}
    m = json.loads((out / "metrics.json").read_text("utf-8"))
    # 24 gt records; 1 miss (frame 5), 1 switch (11 → 12 at frame 7), no false positive
    assert (m["FN"], m["FP"], m["IDSW"]) == (1, 0, 1)
    assert m["MOTA"] == pytest.approx(1 - 2 / 24)
    assert info["metrics"]["MOTA"] == pytest.approx(m["MOTA"])
    assert m["run"]["tracker"] == "pred.txt" and m["run"]["frames"] == 12
    shas = {i["label"]: i["sha256"] for i in m["run"]["inputs"]}
    import hashlib

    assert shas["results"] == hashlib.sha256(pred.read_bytes()).hexdigest()
    assert shas["sequence"] is not None and len(shas["sequence"]) == 64
    rows = list(csv.reader((out / "metrics.csv").read_text("utf-8").splitlines()))
    assert rows[0] == ["scope", "target", "frame", "measure", "value"]
    assert ["summary", "", "", "IDSW", "1"] in rows
    assert ["frame", "", "5", "misses", "1"] in rows
    assert ["frame", "", "7", "switches", "1"] in rows
    html = (out / "report.html").read_text("utf-8")
    assert '<table id="summary-table">' in html and "Table 6.4" in html and "Table 6.6" in html
    assert "<td class=\"l\">1</td><td class=\"l\">7</td>" in html  # the switch of target 1
    idx = read_recording_index(out / "recording.rrd")
    assert idx["image"] == (12, 1, 12)
    assert idx["gt/targets"] == (12, 1, 12) and idx["result/targets"] == (12, 1, 12)
    assert "errors/x/1" in idx and "errors/y/2" in idx
    # the same inputs give byte-identical metrics and report (no timestamps)
    again = tmp_path / "again"
    assert _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(again), "-q",
                       "--no-recording"]) == 0
    for name in ("metrics.json", "metrics.csv", "report.html"):
        assert (again / name).read_bytes() == (out / name).read_bytes(), name


def test_run_failures_are_clear(tmp_path, capsys):
    seq, pred = _mot_folder(tmp_path, n=3)
    out = tmp_path / "o"
    # no tracker installed under that name: a usage error naming the available ones
    assert _eval_main(["run", str(seq), "--tracker", "nope", "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "unknown tracker 'nope'; available trackers:" in err
    # --tracker and --pred are exclusive; --out is required: usage errors
    assert _eval_main(["run", str(seq), "--tracker", "x", "--pred", str(pred),
                       "--out", str(out)]) == 2
    assert _eval_main(["run", str(seq), "--pred", str(pred)]) == 2
    assert _eval_main(["demo", "--frames", "0", "--out", str(out)]) == 2
    capsys.readouterr()
    # a folder without ground truth and no --gt
    (tmp_path / "bare" / "img1").mkdir(parents=True)
    for f in (1, 2):
        import shutil

        shutil.copy(seq / "img1" / f"{f:06d}.jpg", tmp_path / "bare" / "img1" / f"{f:06d}.jpg")
    assert _eval_main(["run", str(tmp_path / "bare"), "--pred", str(pred), "--out", str(out),
                       "-q"]) == 1
    assert "carries no ground truth; pass --gt" in capsys.readouterr().err
    assert not out.exists()


def test_an_output_folder_that_cannot_be_made_fails_before_the_run(tmp_path, capsys,
                                                                    monkeypatch):
    import hmtt.datasets

    def never(*a, **k):  # the sequence must not even be opened, nor the tracker run
        raise AssertionError("opened the sequence")

    monkeypatch.setattr(hmtt.datasets, "open_sequence", never)
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for argv in (["run", "synth:groups:0", "--out", str(afile)],
                 ["run", "synth:groups:0", "--out", str(afile / "sub")],
                 ["demo", "--out", str(afile / "sub")]):
        assert _eval_main([*argv, "-q", "--no-recording"]) == 1, argv
        err = capsys.readouterr().err
        assert f"--out {argv[-1]}: " in err and "not a folder" in err and "Errno" not in err
    assert afile.read_text() == "keep"


def test_compare_into_a_file_is_refused_before_the_runs_are_read(tmp_path, capsys,
                                                                  monkeypatch):
    # it failed with a raw "[Errno 17] File exists" / "[Errno 20] Not a directory"
    run = _write_run(tmp_path / "a", {"MOTA": 0.8})

    monkeypatch.setattr(eval_run, "compare_runs", never("read the runs"))
    afile, outs = file_in_the_way(tmp_path)
    for out in outs:
        assert _eval_main(["compare", str(run), "--out", str(out), "-q"]) == 1, out
        err = capsys.readouterr().err
        assert f"error: --out {out}: " in err and "not a folder" in err and "Errno" not in err
    assert afile.read_text() == "keep"
    # scene regions for a tracker that would ignore them: refused before the run
    regions = tmp_path / "regions.toml"
    regions.write_text("roi = [[0, 0], [100, 0], [100, 100], [0, 100]]\n")
    assert _eval_main(["run", "synth:groups:0", "--tracker", "baseline", "--regions",
                       str(regions), "--out", str(tmp_path / "o"), "-q"]) == 1
    assert "tracker 'baseline' does not use scene regions" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_compare_command(tmp_path, capsys):
    a = _write_run(tmp_path / "a", {"MOTA": 0.8})
    b = _write_run(tmp_path / "b", {"MOTA": 0.9})
    assert _eval_main(["compare", str(a), str(b), "--out", str(tmp_path / "c"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in info["runs"]] == ["a", "b"]
    assert (tmp_path / "c" / "report.html").is_file()
    assert _eval_main(["compare", str(tmp_path / "missing"), "--out", str(tmp_path / "c")]) == 1
    # options that do not fit the folders are usage errors (exit 2), as for argparse's own
    capsys.readouterr()
    assert _eval_main(["compare", str(a), str(b), "--names", "x", "--out",
                       str(tmp_path / "d")]) == 2
    assert "--names gives 1 names for 2 run folders" in capsys.readouterr().err
    assert _eval_main(["compare", str(a), str(b), "--names", "x", "x", "--out",
                       str(tmp_path / "d")]) == 2
    assert "run names must differ" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_compare_refuses_a_run_folder_and_draws_dollar_names(tmp_path, capsys):
    a = _write_run(tmp_path / "a", {"MOTA": 0.8})
    b = _write_run(tmp_path / "b", {"MOTA": 0.9})
    before = (a / "metrics.json").read_bytes()
    assert _eval_main(["compare", str(a), str(b), "--out", str(a)]) == 2
    assert "is an `hmtt-eval run` folder" in capsys.readouterr().err
    assert not (a / "report.html").exists() and (a / "metrics.json").read_bytes() == before
    # matplotlib would read "$...$" as mathematics (and fail on this one): drawn as typed
    assert _eval_main(["compare", str(a), str(b), "--out", str(tmp_path / "c"),
                       "--names", r"cost $\badcmd{$", "b"]) == 0, capsys.readouterr().err
    assert "cost $" in (tmp_path / "c" / "report.html").read_text("utf-8")


def test_run_into_an_earlier_run_folder(tmp_path, capsys, monkeypatch):
    seq, pred = _mot_folder(tmp_path, n=4)
    out = seq / "eval"  # inside the sequence folder: its own files are not an input
    assert _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(out), "-q"]) == 0
    first = json.loads((out / "metrics.json").read_text("utf-8"))
    assert (out / "recording.rrd").is_file()
    assert _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(out), "-q",
                       "--no-recording"]) == 0
    second = json.loads((out / "metrics.json").read_text("utf-8"))
    assert second["run"]["inputs"] == first["run"]["inputs"]  # same sequence checksum
    assert not (out / "recording.rrd").exists()  # no earlier recording beside these results
    # rerun disabled: refused before any work, the earlier results left as they were
    (out / "metrics.json").write_text("{}", "utf-8")  # stands for an earlier run's results
    before = (out / "metrics.json").read_bytes()
    monkeypatch.setenv("RERUN", "off")
    capsys.readouterr()
    assert _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(out), "-q"]) == 1
    assert "rerun logging is disabled" in capsys.readouterr().err
    assert (out / "metrics.json").read_bytes() == before


def test_a_failing_report_leaves_the_previous_runs_files(tmp_path, capsys, monkeypatch):
    # metrics.json and metrics.csv were renamed into place before report.html was rendered,
    # so a report that failed left new metrics beside the previous run's report
    import hmtt.reports.html

    seq, pred = _mot_folder(tmp_path, n=4)
    out = tmp_path / "out"
    out.mkdir()
    previous = {n: f"previous {n}\n" for n in ("metrics.json", "metrics.csv", "report.html")}
    for n, text in previous.items():
        (out / n).write_text(text, "utf-8")

    def boom(*a, **k):
        raise RuntimeError("report renderer crashed")

    monkeypatch.setattr(hmtt.reports.html, "render_report", boom)
    with pytest.raises(RuntimeError, match="report renderer crashed"):
        _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(out), "-q",
                    "--no-recording"])
    assert {n: (out / n).read_text("utf-8") for n in previous} == previous
    assert sorted(p.name for p in out.iterdir()) == sorted(previous)  # no temporary file


def test_run_lists_renumbering_and_refuses_records_beyond_the_sequence(tmp_path, capsys):
    import shutil

    seq, pred = _mot_folder(tmp_path, n=4)
    # frames numbered from 100; MOTChallenge files start at 1: renumbered, and listed
    shifted = tmp_path / "shifted"
    shifted.mkdir()
    for f in range(1, 5):
        shutil.copy(seq / "img1" / f"{f:06d}.jpg", shifted / f"{f + 99:06d}.jpg")
    out = tmp_path / "o"
    assert _eval_main(["run", str(shifted), "--pred", str(pred), "--gt", str(seq / "gt" / "gt.txt"),
                       "--out", str(out), "-q", "--no-recording"]) == 0
    assert "renumbered by +99" in capsys.readouterr().err
    m = json.loads((out / "metrics.json").read_text("utf-8"))
    assert sum("renumbered by +99" in w for w in m["run"]["warnings"]) == 2  # gt and result
    assert "renumbered by +99" in (out / "report.html").read_text("utf-8")
    gt_file = seq / "gt" / "gt.txt"
    beyond = tmp_path / "beyond.txt"
    beyond.write_text(gt_file.read_text("utf-8") + "9,1,10,10,10,20,1,1,1\n", "utf-8")
    assert _eval_main(["run", str(seq), "--pred", str(pred), "--gt", str(beyond),
                       "--out", str(tmp_path / "b"), "-q", "--no-recording"]) == 1
    err = capsys.readouterr().err
    assert "1 record(s) outside the frames of" in err and "(1..4; first: frame 9" in err


def _trackable_folder(tmp_path):
    """90 frames of a static noisy background (the detection level trains on the first 70)
    and one red person-sized box walking right from frame 73, with its ground truth."""
    import cv2

    root = tmp_path / "trk"
    (root / "img1").mkdir(parents=True)
    (root / "gt").mkdir()
    rng = np.random.default_rng(0)
    bg = rng.integers(60, 120, (60, 80, 3), dtype=np.uint8)
    lines = []
    for f in range(1, 91):
        img = bg.copy()
        if f > 72:
            x = 5 + (f - 72) * 2
            img[15:40, x:x + 10] = (230, 40, 40)
            lines.append(f"{f},1,{x},15,10,25,1,1,1")
        img = np.clip(img + rng.integers(-3, 4, img.shape), 0, 255).astype(np.uint8)
        cv2.imwrite(str(root / "img1" / f"{f:06d}.png"), img)
    (root / "gt" / "gt.txt").write_text("\n".join(lines) + "\n", "utf-8")
    return root


@pytest.mark.skipif("llt" not in eval_run.available_trackers(),
                    reason="the llt tracker is not registered in hmtt.pipeline")
def test_run_a_registered_tracker(tmp_path, capsys):
    from hmtt.reports.recording import read_recording_index

    seq = _trackable_folder(tmp_path)
    out = tmp_path / "out"
    assert _eval_main(["run", str(seq), "--tracker", "llt", "--out", str(out), "-q",
                       "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["tracker"] == "llt" and "track" in info["seconds"]
    m = json.loads((out / "metrics.json").read_text("utf-8"))
    assert m["run"]["tracker"] == "llt"
    assert m["run"]["parameters"]["tracker.frames"] == "90"
    # a real tracker on an easy scene: a tolerance band, not exact values
    assert m["IDF1"] > 0.5 and m["FP"] + m["FN"] < 9  # 18 ground-truth records
    idx = read_recording_index(out / "recording.rrd")
    assert idx["image"] == (90, 1, 90) and idx["result/targets"] == (90, 1, 90)
    # the tracker's internals: blobs and the class map with its annotation context
    assert idx["result/blobs"] == (90, 1, 90)
    assert idx["result/segmentation"][0] >= 2 and idx["result/segmentation"][2] == 90


def test_run_takes_the_trackers_config(tmp_path, capsys):
    # 12 frames are shorter than the default training window (50 + 20): an error that
    # names the config table; with a config lowering them the run goes through
    out = tmp_path / "out"
    spec = "synth:groups:0:160x120:12"
    assert _eval_main(["run", spec, "--tracker", "llt", "--out", str(out), "-q",
                       "--no-recording"]) == 1
    assert "[detection] table of the config" in capsys.readouterr().err
    cfg = tmp_path / "short.toml"
    cfg.write_text("[detection]\ntraining_frames = 5\nthreshold_frames = 3\n")
    assert _eval_main(["run", spec, "--tracker", "llt", "--config", str(cfg), "--out",
                       str(out), "-q", "--no-recording"]) == 0
    m = json.loads((out / "metrics.json").read_text("utf-8"))
    assert m["run"]["parameters"]["tracker.frames"] == "12"
    assert any(i["label"] == "tracker config" for i in m["run"]["inputs"])
    assert _eval_main(["run", spec, "--pred", str(out / "metrics.json"), "--config", str(cfg),
                       "--out", str(out), "-q"]) == 2  # nothing to configure
    assert "nothing is run" in capsys.readouterr().err
    # a format for a file not given was ignored (the sequence's own truth, the tracker run)
    for opt, fmt in (("--gt-format", "mot"), ("--pred-format", "hmtt")):
        assert _eval_main(["run", spec, opt, fmt, "--out", str(tmp_path / "o2"), "-q"]) == 2
        assert f"{opt} names the format of --" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()


def test_hmtt_run_outputs_are_byte_identical(tmp_path):
    # the hmtt tracker's summary carries timings (training_seconds, stage_seconds,
    # tracking_fps, motion_fps): they must stay out of metrics.json and report.html
    cfg = tmp_path / "short.toml"
    cfg.write_text("[detection]\ntraining_frames = 5\nthreshold_frames = 3\n")
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert _eval_main(["run", "synth:groups:0:160x120:20", "--config", str(cfg), "--out",
                           str(out), "-q", "--no-recording"]) == 0
    for name in ("metrics.json", "metrics.csv", "report.html"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    params = json.loads((outs[0] / "metrics.json").read_text("utf-8"))["run"]["parameters"]
    assert "tracker.hlt_targets" in params
    assert not [k for k in params if k.endswith(("seconds", "fps"))]


@pytest.mark.skipif(not Path("/usr/bin/chromium").exists(),
                    reason="headless check needs /usr/bin/chromium (apt-get install chromium)")
def test_run_report_opens_in_headless_chromium(tmp_path, capsys):
    import subprocess
    import tempfile

    seq, pred = _mot_folder(tmp_path, n=6)
    out = tmp_path / "out"
    assert _eval_main(["run", str(seq), "--pred", str(pred), "--out", str(out), "-q",
                       "--no-recording"]) == 0
    capsys.readouterr()
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            ["/usr/bin/chromium", "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--no-first-run", f"--user-data-dir={profile}", "--enable-logging=stderr",
             "--v=0", "--dump-dom", (out / "report.html").as_uri()],
            capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln] == []
    assert '<table id="summary-table">' in proc.stdout
    assert not (out / "recording.rrd").exists()


@pytest.mark.parametrize("cmd", ["run", "demo", "compare"])
def test_subcommand_help(cmd, capsys):
    assert _eval_main([cmd, "--help"]) == 0
    assert "usage:" in capsys.readouterr().out
