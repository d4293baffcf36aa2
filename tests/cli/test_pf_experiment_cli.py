"""``hmtt-eval pf-experiment``: what is refused before the experiment runs (the runs and the
report are tested in tests/pf/test_pf_report.py)."""

from __future__ import annotations

from hmtt.cli.pf_experiment import main
from _shared import file_in_the_way, never


def test_an_output_folder_that_is_a_file_is_refused_before_the_experiment(tmp_path, capsys,
                                                                          monkeypatch):
    # it failed only after every run, with a raw "[Errno 17] File exists" (or "[Errno 20]
    # Not a directory" for a folder under a file)
    import hmtt.pf.experiment

    monkeypatch.setattr(hmtt.pf.experiment, "run_experiment", never("ran the experiment"))
    afile, outs = file_in_the_way(tmp_path)
    for out in outs:
        assert main(["--out", str(out), "--seeds", "0", "--frames", "3", "--quiet"]) == 1, out
        err = capsys.readouterr().err
        assert err.startswith(f"hmtt-eval pf-experiment: error: --out {out}: ")
        assert "not a folder" in err and "Errno" not in err
    assert afile.read_text() == "keep"


def test_an_unknown_scenario_is_a_usage_error_naming_the_known_ones(tmp_path, capsys):
    # it exited 1, from inside the first run
    assert main(["--out", str(tmp_path / "o"), "--scenario", "nope", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--scenario" in err and "'nope'" in err and "pf-crossing" in err
    assert not (tmp_path / "o").exists()
