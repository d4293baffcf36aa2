"""The §6.2 report: thesis numbers quoted verbatim, self-contained HTML, the CLI."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _pf_scenes import crossing  # noqa: E402

from hmtt.pf import PFConfig
from hmtt.pf.experiment import ExperimentConfig, run_experiment
from hmtt.reports import pf_report

THESIS = Path(__file__).resolve().parents[3] / "shared" / "seed" / "thesis.txt"


def test_thesis_lines_are_verbatim_quotes():
    if not THESIS.is_file():
        pytest.skip(f"thesis text not available at {THESIS}")
    text = re.sub(r"\s+", " ", THESIS.read_text(encoding="utf-8"))
    for line in (pf_report.THESIS_TABLE_6_1_LINES + pf_report.THESIS_TABLE_6_2_LINES
                 + pf_report.THESIS_TABLE_6_3_LINES + tuple(pf_report.THESIS_QUOTES.values())):
        assert line in text, line


def test_thesis_tables_parsed():
    th = pf_report.thesis_tables()
    assert th["table_6_1"][0] == [49.5101, 50.4899] and len(th["table_6_1"]) == 6
    assert th["table_6_2"]["without"][1] == [3.8864, 0.1182]
    assert th["table_6_2"]["with"][5] == [0.1233, 0.0840]
    assert th["table_6_2"]["mean_star"] == {"without": [0.1216, 0.1177], "with": [0.0851, 0.0963]}
    assert th["table_6_3"]["mean"] == [40.1, 28.2] and th["table_6_3"]["rows"][5] == [45.5, 29.0]


@pytest.fixture(scope="module")
def small_result():
    cfg = ExperimentConfig(seeds=(3,), n_frames=20, n_samples=40, base=PFConfig())
    return run_experiment(cfg, scene_factory=lambda name, seed, n: crossing(n, seed=seed))


def test_write_report_self_contained(small_result, tmp_path):
    paths = pf_report.write_report(small_result, tmp_path / "out")
    assert {"report", "results", "fig_6_2", "samples", "errors"} <= set(paths)
    page = paths["report"].read_text(encoding="utf-8")
    assert "Table 6.1" in page and "Table 6.2" in page and "Table 6.3" in page and "Fig. 6.2" in page
    assert "seeds <b>3</b>" in page
    assert "49.5101" in page and "3.8864" in page and "45.5" in page  # thesis numbers beside ours
    assert page.count("data:image/png;base64,") == 3
    assert "http://" not in page and "https://" not in page and "<script" not in page
    data = json.loads(paths["results"].read_text(encoding="utf-8"))
    assert data["config"]["seeds"] == [3]
    assert paths["fig_6_2"].read_bytes()[:4] == b"\x89PNG"


def test_json_clean_replaces_nan():
    assert pf_report.json_clean({"a": [float("nan"), 1.0], 2: float("inf")}) == {"a": [None, 1.0], "2": None}


def test_cli_runs_and_writes(tmp_path, capsys):
    pytest.importorskip("hmtt.datasets.synth")
    from hmtt.cli.pf_experiment import main

    assert main(["--out", str(tmp_path / "r"), "--seeds", "0", "--frames", "4",
                 "--conditions", "full", "--quiet", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["config"]["n_frames"] == 4 and "table_6_3" in out["tables"]
    assert (tmp_path / "r" / "pf_report.html").is_file()
    assert main(["--help"]) == 0
    assert main([]) == 2
    # bad option values are usage errors (exit 2), before anything runs
    for bad in (["--frames", "1"], ["--seeds", "-1"], ["--samples", "0"], ["--samples", "1"],
                ["--seeds", "0", "0"], ["--conditions", "full", "full"]):
        assert main(["--out", str(tmp_path / "bad"), "--quiet", *bad]) == 2, bad
    assert not (tmp_path / "bad").exists()


def test_cli_config_file_is_merged_and_reported(tmp_path, capsys):
    pytest.importorskip("hmtt.datasets.synth")
    from hmtt.cli.pf_experiment import main

    cfg = tmp_path / "base.toml"
    cfg.write_text("n_samples = 30\n", encoding="utf-8")
    args = ["--out", str(tmp_path / "r"), "--seeds", "0", "--frames", "3", "--conditions",
            "full", "--quiet", "--json", "--config", str(cfg)]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)["config"]
    # the file's N applies (no --samples); the experiment's own base values are kept
    assert out["n_samples"] == 30 and out["base"]["n_samples"] == 30
    assert out["base"]["histogram_parts"] == 3 and out["base"]["sigma_position"] == 2.0
    saved = json.loads((tmp_path / "r" / "results.json").read_text(encoding="utf-8"))["config"]
    assert saved["base"] == out["base"] and saved["n_samples"] == 30
    # --samples, when given, wins over the file
    assert main(args + ["--samples", "20"]) == 0
    out = json.loads(capsys.readouterr().out)["config"]
    assert out["n_samples"] == 20 and out["base"]["n_samples"] == 20
    assert out["base"]["histogram_parts"] == 3


def test_wired_as_hmtt_eval_subcommand(tmp_path, capsys):
    from hmtt.cli.eval import main

    assert main(["pf-experiment", "--out", str(tmp_path / "r"), "--seeds", "0", "--frames",
                 "4", "--conditions", "full", "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["config"]["n_frames"] == 4
    assert main(["pf-experiment", "--help"]) == 0


def test_a_failing_report_leaves_the_previous_reports_files(small_result, tmp_path,
                                                            monkeypatch):
    # the PNG figures and results.json were renamed into place before pf_report.html was
    # rendered, so a report that failed left new figures beside the previous run's report
    out = tmp_path / "out"
    out.mkdir()
    previous = {n: f"previous {n}\n" for n in ("fig_6_2.png", "samples.png", "errors.png",
                                               "results.json", "pf_report.html")}
    for n, text in previous.items():
        (out / n).write_text(text, "utf-8")

    def boom(*a, **k):
        raise RuntimeError("report renderer crashed")

    monkeypatch.setattr(pf_report, "render_html", boom)
    with pytest.raises(RuntimeError, match="report renderer crashed"):
        pf_report.write_report(small_result, out)
    assert {n: (out / n).read_text("utf-8") for n in previous} == previous
    assert sorted(p.name for p in out.iterdir()) == sorted(previous)  # no temporary file
