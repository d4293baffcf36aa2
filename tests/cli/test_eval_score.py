"""``hmtt-eval score`` in-process: JSON keys and TUD-Campus values, readable output, errors."""

from __future__ import annotations

import json

import pytest

from _shared import require
from hmtt.cli.eval import main

KEYS = "MOTA MOTP IDF1 IDP IDR HOTA DetA AssA LocA IDSW FP FN MT PT ML Frag".split()


def _tud(shared_data):
    base = shared_data / "tud_campus"
    return (require(base / "motmetrics" / "gt.txt"), require(base / "motmetrics" / "test.txt"),
            json.loads(require(base / "expected_metrics.json").read_text()))


def test_score_json_reproduces_tud_campus(shared_data, capsys):
    gt, pred, expected = _tud(shared_data)
    assert main(["score", "--gt", str(gt), "--pred", str(pred), "--gt-format", "mot",
                 "--pred-format", "mot", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in KEYS + ["position_error", "size_error", "trajectory", "events"]:
        assert k in d, k
    te = expected["trackeval_values_from_trackeval_1.3.0"]["values"]
    te = {**te, "FP": te["CLR_FP"], "FN": te["CLR_FN"]}
    for k in KEYS:
        assert d[k] == pytest.approx(te[k], abs=1e-6), k
    assert d["MOTP"] == pytest.approx(1 - expected["upstream_expected_py_motmetrics"]["values"]["motp"],
                                      abs=1e-6)
    assert d["trajectory"]["targets"] == 8


def test_score_with_sequence_and_backend(shared_data, capsys):
    gt, pred, _ = _tud(shared_data)
    seq = require(shared_data / "tud_campus" / "frames")
    assert main(["score", "--gt", str(gt), "--pred", str(pred), "--sequence", str(seq),
                 "--backend", "motmetrics", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["IDSW"] == 7 and d["FN"] == 150


def test_score_readable_table(shared_data, capsys):
    gt, pred, _ = _tud(shared_data)
    assert main(["score", "--gt", str(gt), "--pred", str(pred)]) == 0
    out = capsys.readouterr().out
    assert "MOTA          0.5265" in out
    assert "Table 6.6: trajectory measures" in out and "Table 6.4" in out


def test_score_errors_and_usage(tmp_path, shared_data, capsys):
    gt, pred, _ = _tud(shared_data)
    assert main(["score", "--gt", str(gt)]) == 2  # --pred missing
    assert main(["score", "--help"]) == 0
    assert main(["score", "--gt", str(gt), "--pred", str(tmp_path / "missing.txt")]) == 1
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    assert main(["score", "--gt", str(empty), "--pred", str(pred), "--gt-format", "mot"]) == 1
    assert "error" in capsys.readouterr().err
    assert main(["score", "--gt", str(gt), "--pred", str(pred), "--iou", "1.5"]) == 2  # a usage error
    assert "threshold" in capsys.readouterr().err
    # a result for a longer sequence than the frames given
    late = tmp_path / "late.txt"
    late.write_text("500,1,10,10,20,40,-1,-1,-1,-1\n")
    seq = require(shared_data / "tud_campus" / "frames")
    assert main(["score", "--gt", str(gt), "--pred", str(late), "--pred-format", "mot",
                 "--sequence", str(seq)]) == 1
    assert "outside" in capsys.readouterr().err


def test_score_mot_against_a_zero_based_sequence(tmp_path, capsys):
    # ground truth written by hmtt-data synth (frames 0..7) and the same boxes in
    # MOTChallenge numbering (frames 1..8), with and without --sequence
    from hmtt.cli.annotate import main as annotate
    from hmtt.cli.data import main as data

    scene = tmp_path / "scene"
    assert data(["synth", "groups", "--out", str(scene), "--frames", "8", "--quiet"]) == 0
    mot = tmp_path / "gt.txt"
    assert annotate(["convert", str(scene / "gt.xml"), str(mot), "--quiet"]) == 0
    assert mot.read_text().startswith("1,")
    capsys.readouterr()
    for extra in ([], ["--sequence", str(scene)]):
        assert main(["score", "--gt", str(scene / "gt.xml"), "--pred", str(mot), "--json",
                     *extra]) == 0
        captured = capsys.readouterr()
        d = json.loads(captured.out)
        assert (d["MOTA"], d["FP"], d["FN"], d["IDSW"]) == (1.0, 0, 0, 0), extra
        assert "renumbered by -1" in captured.err
    assert main(["score", "--gt", str(mot), "--pred", str(scene / "gt.xml"), "--json",
                 "--sequence", str(scene)]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["MOTA"] == 1.0
    assert f"ground truth {mot} numbers its first frame 1" in captured.err


def test_every_subcommand_is_registered(capsys):
    # the subcommand modules are all built: none may silently drop out of the parser
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for sub in ("score", "run", "demo", "compare"):
        assert f"    {sub} " in out, sub


@pytest.mark.parametrize("option", ["--gt-format", "--pred-format"])
@pytest.mark.parametrize("command", ["score", "run"])
def test_an_unknown_format_is_a_usage_error_naming_its_option(tmp_path, capsys, command,
                                                              option):
    # it was exit 1 with "unknown ground-truth format 'nope'" for the results file too,
    # raised only when the file was loaded
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,10,10,20,40,1,-1,-1,-1\n")
    argv = (["score"] if command == "score" else ["run", "synth:groups:0", "--out",
                                                   str(tmp_path / "o")])
    argv += ["--gt", str(gt), "--pred", str(gt), option, "nope", "-q"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"argument {option}: invalid choice: 'nope'" in err and "'mot'" in err
    assert not (tmp_path / "o").exists()
