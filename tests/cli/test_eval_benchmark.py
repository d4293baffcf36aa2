"""``hmtt-eval benchmark``: suite parsing, the run × sequence loop, the comparison files,
skip reasons, error rows, and the wins/losses analysis on hand-made rows."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from hmtt.cli.eval import main
from hmtt.cli.eval_benchmark import (METRICS, Row, best_per_metric, load_suite, metric_values,
                                     wins_and_losses)
from hmtt.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]

TINY_SUITE = """
title = "tiny benchmark"
reference = "hmtt-short"

[[sequences]]
name = "folder"
spec = "scene/frames"
gt = "scene/gt.xml"
gt_format = "hmtt"
description = "an image folder whose ground truth is a separate file"

[[sequences]]
name = "groups60"
spec = "synth:groups:0:192x144:60"

[[sequences]]
name = "absent"
spec = "${SHARED_DATA}/caviar_x/frames"
gt = "${SHARED_DATA}/caviar_x/gt.xml"

[[sequences]]
name = "declared"
spec = "synth:groups"
skip = "frames not distributed"

[[trackers]]
name = "baseline"

[[trackers]]
name = "pf"

[[trackers]]
name = "llt-short"
tracker = "llt"
config = { detection = { training_frames = 20, threshold_frames = 10 } }

[[trackers]]
name = "hmtt-default"
tracker = "hmtt"

[[trackers]]
name = "hmtt-short"
tracker = "hmtt"
label = "hierarchical tracker, short training window"
[trackers.config.detection]
training_frames = 20
threshold_frames = 10
"""


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    """One benchmark run of the tiny suite (module-scoped: it is the slow part; 192x144
    frames keep it at ~20 s)."""
    from hmtt.datasets.synth import generate, write_scene

    base = tmp_path_factory.mktemp("bench")
    write_scene(generate("pf-crossing", seed=0, size=(192, 144), n_frames=40), base / "scene")
    (base / "suite.toml").write_text(TINY_SUITE, encoding="utf-8")
    out = base / "out"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["benchmark", "--suite", str(base / "suite.toml"), "--out", str(out),
                   "--shared-data", str(base / "no-shared-data"), "--quiet", "--json",
                   "--no-figures"])
    return {"rc": rc, "out": out, "base": base, "stdout": json.loads(buf.getvalue()),
            "doc": json.loads((out / "comparison.json").read_text("utf-8"))}


def _rows(doc, status=None):
    return {(r["sequence"], r["tracker"]): r for r in doc["rows"]
            if status is None or r["status"] == status}


def test_help(capsys):
    assert main(["benchmark", "--help"]) == 0
    out = capsys.readouterr().out
    assert "usage: hmtt-eval benchmark" in out and "--suite" in out and "--recordings" in out
    assert main(["benchmark", "--suite", "evaluate/suite.toml"]) == 2  # --out is required


def test_files_and_exit_code(bench):
    out = bench["out"]
    assert bench["rc"] == 1  # hmtt-default cannot run on 40/60 frames: error rows
    for name in ("report.html", "comparison.csv", "comparison.json"):
        assert (out / name).is_file()
    rows = _rows(bench["doc"])
    # 2 runnable sequences x 5 trackers; the absent and the declared-skipped ones have no rows
    assert len(rows) == 10
    assert {s for s, _ in rows} == {"folder", "groups60"}
    for (seq, trk), r in rows.items():
        folder = out / "runs" / seq / trk
        assert Path(r["folder"]) == folder
        if r["status"] == "ok":
            for f in ("metrics.json", "metrics.csv", "report.html", "benchmark.json"):
                assert (folder / f).is_file(), (seq, trk, f)
            assert not (folder / "recording.rrd").exists()  # --no-recording is the default
    # the configuration each run used is kept beside it
    cfg = (out / "runs" / "groups60" / "hmtt-short" / "config.toml").read_text("utf-8")
    assert "training_frames = 20" in cfg and "threshold_frames = 10" in cfg
    # a compare report per sequence, of the successful runs
    for seq in ("folder", "groups60"):
        assert (out / "sequences" / seq / "report.html").is_file()
        with open(out / "sequences" / seq / "comparison.csv", newline="") as fh:
            names = [r["run"] for r in csv.DictReader(fh)]
        assert names == ["baseline", "pf", "llt-short", "hmtt-short"]


def test_table_values_are_the_runs_metrics(bench):
    ok = _rows(bench["doc"], "ok")
    assert set(ok) == {(s, t) for s in ("folder", "groups60")
                       for t in ("baseline", "pf", "llt-short", "hmtt-short")}
    for (seq, trk), r in ok.items():
        folder = bench["out"] / "runs" / seq / trk
        m = json.loads((folder / "metrics.json").read_text("utf-8"))
        info = json.loads((folder / "benchmark.json").read_text("utf-8"))
        assert r["MOTA"] == m["MOTA"] and r["IDF1"] == m["IDF1"] and r["HOTA"] == m["HOTA"]
        tr = m["trajectory"]
        assert r["permanently_broken_ids"] == tr["permanently_broken_ids"]
        assert r["temporarily_broken_ids"] == tr["temporarily_broken_ids"]
        assert r["position_error"] == m["position_error"]["overall"]["distance"]["mean"]
        assert r["IDSW"] == m["IDSW"]
        assert r["fps"] == info["fps"] and r["fps"] > 0
        assert m["run"]["tracker"] == trk
    # comparison.csv holds the same numbers as comparison.json
    with open(bench["out"] / "comparison.csv", newline="") as fh:
        csv_rows = {(r["sequence"], r["tracker"]): r for r in csv.DictReader(fh)}
    assert set(csv_rows) == set(_rows(bench["doc"]))
    for key, r in ok.items():
        for m in METRICS:
            want = r[m.key]
            got = csv_rows[key][m.key]
            assert (got == "") if want is None else math.isclose(float(got), want, rel_tol=1e-12)
    # the --json summary on stdout is the same table
    assert {(r["sequence"], r["tracker"]): r["MOTA"] for r in bench["stdout"]["rows"]} == \
        {k: r["MOTA"] for k, r in _rows(bench["doc"]).items()}


def test_benchmark_run_equals_hmtt_eval_run(bench, tmp_path):
    """The benchmark's run of the baseline on the image folder + separate ground truth is
    the run `hmtt-eval run` makes of it: the same scores."""
    base = bench["base"]
    rc = main(["run", str(base / "scene" / "frames"), "--gt", str(base / "scene" / "gt.xml"),
               "--tracker", "baseline", "--out", str(tmp_path / "single"), "--no-recording",
               "--quiet", "--json"])
    assert rc == 0
    single = json.loads((tmp_path / "single" / "metrics.json").read_text("utf-8"))
    ours = json.loads((bench["out"] / "runs" / "folder" / "baseline" / "metrics.json")
                      .read_text("utf-8"))
    single.pop("run")
    ours.pop("run")
    assert ours == single


def test_pf_is_initialised_from_the_suite_ground_truth(bench):
    # an image folder carries no ground truth of its own: pf runs only because the suite's
    # gt file is handed to it (without it: "this sequence has none"), and it tracks people
    r = _rows(bench["doc"])[("folder", "pf")]
    assert r["status"] == "ok", r["message"]
    assert r["hlt_targets"] >= 1 and r["IDF1"] > 0


def test_skip_reasons(bench):
    doc = bench["doc"]
    skipped = {s["sequence"]: s["reason"] for s in doc["skipped"]}
    nowhere = bench["base"] / "no-shared-data"
    assert skipped == {
        "absent": f"frames not found: {nowhere}/caviar_x/frames; ground truth not found: "
                  f"{nowhere}/caviar_x/gt.xml",
        "declared": "frames not distributed"}
    page = (bench["out"] / "report.html").read_text("utf-8")
    assert "Skipped sequences" in page and "frames not distributed" in page
    assert f"{nowhere}/caviar_x/frames" in page


def test_error_rows(bench):
    rows = _rows(bench["doc"])
    for seq in ("folder", "groups60"):
        r = rows[(seq, "hmtt-default")]
        assert r["status"] == "error" and r["MOTA"] is None
        assert r["message"].startswith("SequenceError: ")
        assert "training window" in r["message"]
        tb = (bench["out"] / "runs" / seq / "hmtt-default" / "error.txt").read_text("utf-8")
        assert tb.startswith("Traceback") and "SequenceError" in tb
    assert {(e["sequence"], e["tracker"]) for e in bench["doc"]["errors"]} == {
        ("folder", "hmtt-default"), ("groups60", "hmtt-default")}
    page = (bench["out"] / "report.html").read_text("utf-8")
    assert "Failed runs" in page and "training window" in page
    assert "<script" not in page and "http://" not in page and "https://" not in page
    assert "default-src 'none'" in page


def test_best_and_wins_in_the_outputs(bench):
    doc = bench["doc"]
    ok = [r for r in doc["rows"] if r["status"] == "ok"]
    for seq in ("folder", "groups60"):
        for m in METRICS:
            vals = {r["tracker"]: r[m.key] for r in ok if r["sequence"] == seq
                    and r[m.key] is not None}
            best = (max if m.higher_better else min)(vals.values())
            assert doc["best"][seq][m.key]["value"] == best
            assert doc["best"][seq][m.key]["trackers"] == [t for t, v in vals.items()
                                                           if v == best]
    text = doc["wins_and_losses"]["text"]
    assert [t.split(":")[0] for t in text] == ["folder", "groups60"]
    assert all(t.startswith(f"{s}: hmtt-short ") for t, s in zip(text, ("folder", "groups60")))
    page = (bench["out"] / "report.html").read_text("utf-8")
    assert "Where hmtt-short wins and loses" in page
    assert "hmtt-short against each other tracker" in page
    versus = doc["wins_and_losses"]["sequences"]["groups60"]["versus"]
    assert set(versus) == {"baseline", "pf", "llt-short"}
    for other, d in versus.items():  # every metric both have is in exactly one list
        both = [m.key for m in METRICS if _rows(doc)[("groups60", other)][m.key] is not None
                and _rows(doc)[("groups60", "hmtt-short")][m.key] is not None]
        assert sorted(d["better"] + d["equal"] + d["worse"]) == sorted(both)
    for t in text:
        assert t.replace("'", "&#x27;") in page


def test_resume_reuses_finished_runs(bench, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(bench["out"], out)
    before = (out / "runs" / "folder" / "baseline" / "metrics.json").stat().st_mtime_ns
    rc = main(["benchmark", "--suite", str(bench["base"] / "suite.toml"), "--out", str(out),
               "--trackers", "baseline", "--sequences", "folder", "--resume", "--quiet",
               "--no-figures", "--shared-data", str(tmp_path)])
    assert rc == 0
    doc = json.loads((out / "comparison.json").read_text("utf-8"))
    assert [(r["sequence"], r["tracker"], r["message"]) for r in doc["rows"]] == [
        ("folder", "baseline", "resumed from an earlier run")]
    assert doc["rows"][0]["MOTA"] == _rows(bench["doc"])[("folder", "baseline")]["MOTA"]
    assert (out / "runs" / "folder" / "baseline" / "metrics.json").stat().st_mtime_ns == before
    assert "--resume" in doc["command"]


def test_a_failing_report_leaves_the_previous_comparison(bench, tmp_path, monkeypatch):
    # comparison.csv, comparison.json and the per-sequence comparisons were renamed into
    # place before report.html was rendered, so a report that failed left the new
    # benchmark's tables beside the previous benchmark's report.html
    import shutil

    import hmtt.reports.benchmark

    out = tmp_path / "out"
    shutil.copytree(bench["out"], out)
    names = ["report.html", "comparison.csv", "comparison.json",
             "sequences/folder/report.html", "sequences/folder/comparison.csv"]
    previous = {n: f"previous {n}\n" for n in names}
    for n, text in previous.items():
        (out / n).write_text(text, "utf-8")
    listing = sorted(str(p.relative_to(out)) for p in out.rglob("*"))

    def boom(*a, **k):
        raise RuntimeError("report renderer crashed")

    monkeypatch.setattr(hmtt.reports.benchmark, "render_benchmark_report", boom)
    with pytest.raises(RuntimeError, match="report renderer crashed"):
        main(["benchmark", "--suite", str(bench["base"] / "suite.toml"), "--out", str(out),
              "--trackers", "baseline", "--sequences", "folder", "--resume", "--quiet",
              "--no-figures", "--shared-data", str(tmp_path)])
    assert {n: (out / n).read_text("utf-8") for n in previous} == previous
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == listing  # no temp


def test_unknown_selection_names_are_usage_errors(tmp_path, capsys, monkeypatch):
    # names typed on the command line: exit 2 naming the option (it was exit 1, as for a
    # broken suite file), before any run
    from hmtt.cli import eval_benchmark

    def never(*a, **k):
        raise AssertionError("ran the benchmark")

    monkeypatch.setattr(eval_benchmark, "run_benchmark", never)
    suite = tmp_path / "suite.toml"
    suite.write_text(TINY_SUITE, encoding="utf-8")
    for argv, want in (
            (["--trackers", "nope"], f"--trackers: no tracker named 'nope' in {suite}; the "
             "suite's trackers are baseline, pf, llt-short, hmtt-default, hmtt-short."),
            (["--trackers", "pf", "nope", "nix"], "--trackers: no tracker named 'nope', 'nix'"),
            (["--sequences", "nope"], f"--sequences: no sequence named 'nope' in {suite}; the "
             "suite's sequences are folder, groups60, absent, declared.")):
        rc = main(["benchmark", "--suite", str(suite), "--out", str(tmp_path / "x"), *argv])
        err = capsys.readouterr().err
        assert rc == 2, argv
        assert err.startswith("hmtt-eval: error: ") and want in err, err
    assert not (tmp_path / "x").exists()
    # the suite API keeps its ConfigError
    with pytest.raises(ConfigError, match="no tracker named 'nope'"):
        load_suite(suite).select(trackers=["nope"])


def test_an_output_folder_that_is_a_file_is_refused_before_any_run(tmp_path, capsys,
                                                                   monkeypatch):
    # it failed with a raw "[Errno 17] File exists" / "[Errno 20] Not a directory"
    from hmtt.cli import eval_benchmark

    def never(*a, **k):
        raise AssertionError("ran the benchmark")

    monkeypatch.setattr(eval_benchmark, "run_benchmark", never)
    (tmp_path / "suite.toml").write_text(TINY_SUITE, encoding="utf-8")
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for out in (afile, afile / "sub"):
        rc = main(["benchmark", "--suite", str(tmp_path / "suite.toml"), "--out", str(out),
                   "--quiet"])
        assert rc == 1, out
        err = capsys.readouterr().err
        assert f"error: --out {out}: " in err and "not a folder" in err and "Errno" not in err
    assert afile.read_text() == "keep"


# --------------------------------------------------------------------------- suite parsing

def _suite(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text, encoding="utf-8")
    return p


MIN = '[[sequences]]\nname = "a"\nspec = "synth:groups"\n[[trackers]]\nname = "llt"\n'


def test_suite_paths_and_variables(tmp_path, monkeypatch):
    monkeypatch.delenv("SHARED_DATA", raising=False)
    p = _suite(tmp_path, 'root = "proj"\n[[sequences]]\nname = "r"\nspec = "${SHARED_DATA}/x/f"\n'
                         'gt = "${SHARED_DATA}/x/gt.txt"\nregions = "datasets/r.toml"\n'
                         '[[trackers]]\nname = "b"\ntracker = "baseline"\n')
    s = load_suite(p, shared_data="/data")
    assert s.root == (tmp_path / "proj").resolve()
    seq = s.sequences[0]
    assert seq.spec == "/data/x/f" and seq.gt == Path("/data/x/gt.txt")
    assert seq.regions == (tmp_path / "proj" / "datasets" / "r.toml").resolve()
    assert s.trackers[0].tracker == "baseline" and s.reference == "hmtt"
    # default ${SHARED_DATA}: ROOT/../shared/data, or the environment variable
    assert load_suite(p).shared_data == tmp_path.resolve() / "shared" / "data"
    monkeypatch.setenv("SHARED_DATA", "/env/data")
    assert load_suite(p).sequences[0].spec == "/env/data/x/f"


@pytest.mark.parametrize("text, match", [
    (MIN + "colour = 1\n", r"unknown key\(s\) \['colour'\]"),
    ('[[sequences]]\nname = "a b"\nspec = "synth:groups"\n[[trackers]]\nname = "llt"\n',
     "name 'a b' must be letters"),
    ('[[sequences]]\nname = "a"\n[[trackers]]\nname = "llt"\n', "sequence 'a': missing key 'spec'"),
    (MIN + '[[trackers]]\nname = "llt"\n', r"tracker names must differ; repeated: \['llt'\]"),
    ('[[sequences]]\nname = "a"\nspec = "${NOPE}/x"\n[[trackers]]\nname = "llt"\n',
     r"unknown variable \$\{NOPE\}"),
    ('root = "${NOPE}"\n' + MIN, r"root: unknown variable \$\{NOPE\}"),
    (MIN + '[evaluation]\nthreshold = 2.0\n', "evaluation"),
    ('[[trackers]]\nname = "llt"\n', "at least one \\[\\[sequences\\]\\]"),
    (MIN.replace('name = "llt"', 'name = "llt"\nconfig = 3'), "'config' must be a table"),
    ("x = [", "not valid TOML"),
])
def test_suite_errors(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_suite(_suite(tmp_path, text))


def test_missing_suite_file(tmp_path, capsys):
    assert main(["benchmark", "--suite", str(tmp_path / "none.toml"), "--out",
                 str(tmp_path / "o")]) == 1
    assert "no such suite file" in capsys.readouterr().err


def test_project_suite():
    s = load_suite(ROOT / "evaluate" / "suite.toml", shared_data="/sd")
    assert s.root == ROOT and s.reference == "hmtt" and s.compare_with == ("pf", "baseline")
    assert [t.name for t in s.trackers] == ["hmtt", "shadow-coherence", "no-bin-weighting",
                                            "no-abt-updating", "no-motion-cues",
                                            "combined-removal", "pf", "baseline", "llt"]
    assert dict(s.trackers[1].config["detection"]) == {"shadow_coherence_z": 3.0}
    hl = {t.name: dict(t.config.get("highlevel", {})) for t in s.trackers}
    assert hl["hmtt"] == {} and hl["no-bin-weighting"] == {"bin_weighting": False}
    assert hl["no-abt-updating"] == {"abt_updating": False}
    assert hl["no-motion-cues"] == {"motion_cues": False}
    assert hl["combined-removal"] == {"bin_weighting": False, "abt_updating": False,
                                      "motion_cues": False}
    specs = {q.name: q.spec for q in s.sequences}
    assert specs["synth-groups"] == "synth:groups:0"
    assert specs["synth-pf-crossing"] == "synth:pf-crossing:0"
    assert specs["synth-conditions"] == "synth:conditions:0"
    assert specs["tud-campus"] == "/sd/tud_campus"
    skip = {q.name: q.skip for q in s.sequences if q.skip}
    assert list(skip) == ["caviar-CAVIARDATA1"] and "frames are not there" in skip[
        "caviar-CAVIARDATA1"]  # a stated reason
    # every configuration is one the hierarchical tracker accepts
    from hmtt.config import config_from_dict
    from hmtt.highlevel.config import HighLevelConfig

    for t in s.trackers:
        if t.tracker == "hmtt":
            cfg = config_from_dict(HighLevelConfig, dict(t.config.get("highlevel", {})))
            assert cfg.bin_weighting == ("bin_weighting" not in hl[t.name])


def test_project_suite_inputs_exist(shared_data):
    s = load_suite(ROOT / "evaluate" / "suite.toml", shared_data=shared_data)
    for q in s.sequences:
        if not q.skip:
            assert q.missing() == "", q.name
    caviar = next(q for q in s.sequences if q.name.startswith("caviar-Enter"))
    assert caviar.regions.is_file() and caviar.gt.is_file()


# --------------------------------------------------------------------------- analysis

def _row(seq, trk, **v):
    vals = {m.key: None for m in METRICS}
    vals.update(v)
    return Row(seq, trk, trk, trk, "ok", vals)


def test_metric_values_paths():
    m = {"MOTA": 0.5, "IDF1": 0.25, "HOTA": float("nan"),
         "trajectory": {"permanently_broken_ids": 2, "temporarily_broken_ids": 1},
         "position_error": {"overall": {"distance": {"mean": 3.5, "std": 1.0}}}}
    assert metric_values(m, 12.5) == {"MOTA": 0.5, "IDF1": 0.25, "HOTA": None,
                                      "permanently_broken_ids": 2, "temporarily_broken_ids": 1,
                                      "position_error": 3.5, "fps": 12.5}


def test_best_and_wins_and_losses_hand_computed():
    rows = [
        _row("s", "hmtt", MOTA=0.5, IDF1=0.8, HOTA=0.6, permanently_broken_ids=0,
             position_error=2.0, fps=10.0),
        _row("s", "pf", MOTA=0.7, IDF1=0.6, HOTA=0.6, permanently_broken_ids=1,
             position_error=1.5, fps=20.0),
        _row("s", "baseline", MOTA=0.1, IDF1=0.2, HOTA=0.3, permanently_broken_ids=0,
             position_error=5.0, fps=100.0),
        Row("s", "broken", "broken", "hmtt", "error", message="boom"),
        _row("t", "pf", MOTA=0.2),
    ]
    best = best_per_metric(rows)
    assert best["s"]["MOTA"] == {"value": 0.7, "trackers": ["pf"]}
    assert best["s"]["HOTA"] == {"value": 0.6, "trackers": ["hmtt", "pf"]}
    assert best["s"]["permanently_broken_ids"] == {"value": 0, "trackers": ["hmtt", "baseline"]}
    assert best["s"]["position_error"] == {"value": 1.5, "trackers": ["pf"]}
    assert best["s"]["fps"] == {"value": 100.0, "trackers": ["baseline"]}
    assert "temporarily_broken_ids" not in best["s"]  # no values at all
    wl = wins_and_losses(rows, "hmtt")
    s = wl["sequences"]["s"]
    assert [(w["metric"], w["runner_up"], w["runner_up_value"], w["tie"]) for w in s["wins"]] == [
        ("IDF1", "pf", 0.6, False), ("HOTA", "pf", 0.6, True),
        ("permanently_broken_ids", "baseline", 0, True)]
    assert [(lo["metric"], lo["best"], lo["best_value"]) for lo in s["losses"]] == [
        ("MOTA", ["pf"], 0.7), ("position_error", ["pf"], 1.5), ("fps", ["baseline"], 100.0)]
    assert s["versus"]["pf"] == {"better": ["IDF1", "permanently_broken_ids"],
                                 "equal": ["HOTA"], "worse": ["MOTA", "position_error", "fps"]}
    assert s["versus"]["baseline"] == {"better": ["MOTA", "IDF1", "HOTA", "position_error"],
                                       "equal": ["permanently_broken_ids"], "worse": ["fps"]}
    assert "t" not in wl["sequences"]  # the reference did not run there
    assert wl["text"] == [
        "s: hmtt best in IDF1 (0.8 vs pf 0.6); tied best in HOTA (0.6, with pf), perm. broken "
        "IDs (0, with baseline); behind in MOTA (0.5 vs pf 0.7), position error (px) (2 vs pf "
        "1.5), frames/s (10 vs baseline 100)."]


def test_failed_rerun_leaves_no_stale_results(bench, tmp_path):
    """Running again into a folder: a run that now fails (bad config key) keeps none of
    the earlier run's files; an unknown registry name is an error row too."""
    import shutil

    out = tmp_path / "out"
    shutil.copytree(bench["out"], out)
    base = bench["base"]
    suite = _suite(tmp_path, f'''
[[sequences]]
name = "folder"
spec = "{base / 'scene' / 'frames'}"
gt = "{base / 'scene' / 'gt.xml'}"
[[trackers]]
name = "baseline"
config = {{ no_such_key = 1 }}
[[trackers]]
name = "ghost"
''')
    assert (out / "runs" / "folder" / "baseline" / "metrics.json").is_file()
    assert main(["benchmark", "--suite", str(suite), "--out", str(out), "--quiet"]) == 1
    doc = json.loads((out / "comparison.json").read_text("utf-8"))
    rows = _rows(doc)
    assert rows[("folder", "baseline")]["status"] == "error"
    assert "no_such_key" in rows[("folder", "baseline")]["message"]
    assert rows[("folder", "ghost")]["message"].startswith(
        "ConfigError: unknown tracker 'ghost'; valid trackers are baseline, hmtt, ")
    folder = out / "runs" / "folder" / "baseline"
    assert sorted(p.name for p in folder.iterdir()) == ["config.toml", "error.txt"]
    assert doc["wins_and_losses"]["text"] == []  # the reference (hmtt) has no run
    # no successful run of the sequence: the earlier per-sequence comparison is removed
    assert not (out / "sequences" / "folder" / "report.html").exists()
    assert not (out / "sequences" / "folder" / "comparison.csv").exists()


def test_wins_and_losses_against_chosen_rivals():
    rows = [
        _row("s", "hmtt", MOTA=0.5, IDF1=0.8, HOTA=0.6, permanently_broken_ids=0,
             position_error=2.0, fps=10.0),
        _row("s", "pf", MOTA=0.7, IDF1=0.9, HOTA=0.9, permanently_broken_ids=0,
             position_error=1.0, fps=200.0),
        _row("s", "baseline", MOTA=0.1, IDF1=0.2, HOTA=0.3, permanently_broken_ids=0,
             position_error=5.0, fps=100.0),
    ]
    wl = wins_and_losses(rows, "hmtt", ["baseline"])
    s = wl["sequences"]["s"]
    assert [(w["metric"], w["tie"]) for w in s["wins"]] == [
        ("MOTA", False), ("IDF1", False), ("HOTA", False), ("permanently_broken_ids", True),
        ("position_error", False)]
    assert [(lo["metric"], lo["best"]) for lo in s["losses"]] == [("fps", ["baseline"])]
    assert set(s["versus"]) == {"pf", "baseline"}  # head to head with every tracker
    assert s["versus"]["pf"]["worse"] == ["MOTA", "IDF1", "HOTA", "position_error", "fps"]
    assert wl["text"][0].startswith("s: hmtt best in MOTA (0.5 vs baseline 0.1), IDF1 ")
    assert wl["compared_with"] == ["baseline"]


def test_compare_with_must_name_trackers(tmp_path):
    with pytest.raises(ConfigError, match="no tracker named 'pff'"):
        load_suite(_suite(tmp_path, 'compare_with = ["pff"]\n' + MIN))


def test_benchmark_opens_sequences_leniently_with_skip_corrupt(tmp_path):
    from _shared import write_video
    from hmtt.cli.eval_benchmark import SuiteSequence, _open
    from hmtt.errors import FrameReadError

    video = tmp_path / "clip.avi"
    write_video(video, 20, cut=0.6)  # the container still says 20
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,1,1,5,5,1,-1,-1,-1\n")
    entry = SuiteSequence(name="v", spec=str(video), gt=gt, gt_format="mot", regions=None,
                          skip="", description="")
    with pytest.raises(FrameReadError, match="truncated"):
        _open(entry)
    with pytest.warns(Warning, match="truncated"):
        seq, _ = _open(entry, skip_corrupt=True)
    assert 0 < seq.n_frames < 20
