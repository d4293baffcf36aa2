"""``hmtt-data`` in-process: info (+ --verify), list, synth, demo, usage errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from hmtt.cli.data import _preview_numbers, main
from _shared import file_in_the_way, never

CAVIAR = "caviar_EnterExitCrossingPaths1front"


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def synth():
    """The synthetic-scene generator module."""
    from hmtt.datasets import synth as module

    return module


def _pngs(tmp_path: Path, n: int, first: int = 1) -> Path:
    d = tmp_path / "imgs"
    d.mkdir()
    for i in range(first, first + n):
        img = np.full((6, 10, 3), 20 * i, np.uint8)
        cv2.imwrite(str(d / f"frame_{i:03d}.png"), img)
    return d


@pytest.mark.parametrize("argv", [["--help"], ["synth", "--help"], ["list", "--help"],
                                  ["info", "--help"], ["demo", "--help"]])
def test_help_everywhere(capsys, argv):
    code, out, _ = _run(capsys, argv)
    assert code == 0 and "usage: hmtt-data" in out


@pytest.mark.parametrize("argv", [[], ["info"], ["frobnicate"], ["synth", "groups"],
                                  ["synth", "groups", "--out", "x", "--size", "384"],
                                  ["synth", "groups", "--out", "x", "--frames", "0"],
                                  ["synth", "groups", "--out", "x", "--seed", "-1"],
                                  ["info", "x", "--bogus"]])
def test_usage_errors_exit_2(capsys, argv):
    code, _, _ = _run(capsys, argv)
    assert code == 2


def test_info_json(capsys, tmp_path):
    d = _pngs(tmp_path, 4, first=5)
    code, out, _ = _run(capsys, ["info", str(d), "--json"])
    assert code == 0
    assert json.loads(out) == {"name": "imgs", "frames": 4, "first_frame": 5, "width": 10,
                               "height": 6, "fps": 0.0}


def test_info_text(capsys, tmp_path):
    d = _pngs(tmp_path, 2)
    code, out, _ = _run(capsys, ["info", str(d)])
    assert code == 0 and "frames:      2" in out and "size:        10x6" in out


def test_info_unknown_spec_fails_listing_what_was_tried(capsys, tmp_path):
    code, _, err = _run(capsys, ["info", str(tmp_path / "nowhere"), "--json"])
    assert code == 1 and "Tried" in err and "synth:" in err


def test_info_missing_frame_fails_without_verify(capsys, tmp_path):
    d = _pngs(tmp_path, 3)
    (d / "frame_002.png").unlink()
    code, _, err = _run(capsys, ["info", str(d), "--json"])
    assert code == 1 and "frame_002.png" in err


def test_verify_reports_truncated_and_missing(capsys, tmp_path, shared_data):
    src = shared_data / CAVIAR / "frames"
    if not src.is_dir():
        pytest.skip(f"shared data file missing: {src}")
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(5):
        name = f"EnterExitCrossingPaths1front{i:04d}.jpg"
        shutil.copyfile(src / name, d / name)
    truncated = d / "EnterExitCrossingPaths1front0001.jpg"
    truncated.write_bytes(truncated.read_bytes()[:4000])
    (d / "EnterExitCrossingPaths1front0003.jpg").unlink()
    code, out, err = _run(capsys, ["info", str(d), "--json", "--verify", "--quiet"])
    assert code == 1
    info = json.loads(out)
    assert info["frames"] == 5 and info["verified"] is False
    bad = {b["index"]: b for b in info["bad_frames"]}
    assert sorted(bad) == [1, 3]
    assert bad[1]["file"] == str(truncated) and "truncated JPEG" in bad[1]["error"]
    assert bad[3]["file"].endswith("EnterExitCrossingPaths1front0003.jpg")
    assert "missing" in bad[3]["error"]
    assert "EnterExitCrossingPaths1front0001.jpg" in err


def test_verify_truncated_video(capsys, tmp_path):
    path = tmp_path / "clip.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (32, 24))
    for i in range(20):
        w.write(np.full((24, 32, 3), 10 * i, np.uint8))
    w.release()
    code, out, _ = _run(capsys, ["info", str(path), "--json", "--verify", "-q"])
    assert code == 0 and json.loads(out)["frames"] == 20
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 6 // 10])
    code, out, err = _run(capsys, ["info", str(path), "--json", "--verify", "-q"])
    info = json.loads(out)
    assert code == 1 and info["frames"] < 20
    assert info["bad_frames"][0]["index"] == info["frames"]
    assert "truncated" in info["bad_frames"][0]["error"] and str(path) in err


def test_verify_clean_folder(capsys, tmp_path):
    d = _pngs(tmp_path, 3)
    code, out, _ = _run(capsys, ["info", str(d), "--json", "--verify", "-q"])
    assert code == 0 and json.loads(out)["bad_frames"] == []


def test_info_tud_campus(capsys, shared_data):
    code, out, _ = _run(capsys, ["info", str(shared_data / "tud_campus"), "--json"])
    assert code == 0
    info = json.loads(out)
    assert (info["frames"], info["first_frame"], info["width"], info["height"]) == (71, 1, 640, 480)


def test_preview_numbers():
    assert _preview_numbers(1, 100, 4) == [1, 34, 67, 100]
    assert _preview_numbers(0, 3, 12) == [0, 1, 2]
    assert _preview_numbers(5, 10, 1) == [5]


# ---------------------------------------------------------------------- generator-backed
def test_list(capsys, synth):
    code, out, _ = _run(capsys, ["list", "--json"])
    assert code == 0
    names = [s["name"] for s in json.loads(out)["scenarios"]]
    assert {"pf-crossing", "groups", "conditions"} <= set(names)
    code, text, _ = _run(capsys, ["list"])
    assert code == 0 and all(n in text for n in names)


def test_synth_unknown_scenario(capsys, synth, tmp_path):
    code, _, err = _run(capsys, ["synth", "nope", "--out", str(tmp_path / "o")])
    assert code == 2 and "groups" in err


def test_synth_writes_and_reopens(capsys, synth, tmp_path):
    out_dir = tmp_path / "scene"
    code, out, _ = _run(capsys, ["synth", "groups", "--out", str(out_dir), "--frames", "6",
                                 "--seed", "2", "--quiet", "--json"])
    assert code == 0
    summary = json.loads(out)
    assert summary["frames"] == 6 and (out_dir / "gt.xml").is_file()
    assert len([p for p in (out_dir / "frames").iterdir()]) == 6
    code, out, _ = _run(capsys, ["info", str(out_dir), "--json", "--verify", "-q"])
    assert code == 0
    info = json.loads(out)
    assert (info["frames"], info["width"], info["height"]) == (6, 384, 288)
    assert info["first_frame"] == summary["first_frame"]
    # the written folder reopens as the same scene: lossless frames, same ground truth
    from hmtt.datasets import open_sequence

    folder = open_sequence(out_dir)
    scene = synth.generate("groups", seed=2, n_frames=6)
    np.testing.assert_array_equal(folder[5].image, scene[5].image)
    assert folder.fps == scene.fps
    assert folder.ground_truth().stats() == scene.ground_truth().stats()


def test_synth_bad_size_is_usage_error(capsys, synth, tmp_path):
    code, _, err = _run(capsys, ["synth", "groups", "--out", str(tmp_path / "o"),
                                 "--size", "2x2", "--quiet"])
    assert code == 2 and "size" in err


def test_synth_unwritable_output_fails_with_a_message_not_a_traceback(capsys, synth, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    code, _, err = _run(capsys, ["synth", "groups", "--out", str(blocker / "scene"),
                                 "--frames", "2", "--quiet"])
    assert code == 1
    assert err.startswith("hmtt-data: error: ") and str(blocker) in err
    assert "Traceback" not in err


@pytest.mark.parametrize("command", [["synth", "groups"], ["demo"]])
def test_an_output_folder_that_is_a_file_is_refused_before_the_scene_is_generated(
        capsys, synth, tmp_path, monkeypatch, command):
    # it failed at the first frame written, with a raw "[Errno 20] Not a directory:
    # 'AFILE/frames'"
    monkeypatch.setattr(synth, "generate", never("generated the scene"))
    afile, outs = file_in_the_way(tmp_path)
    for out in outs:
        code, _, err = _run(capsys, [*command, "--out", str(out), "--quiet"])
        assert code == 1, out
        assert err.startswith(f"hmtt-data: error: --out {out}: ") and "not a folder" in err
        assert "Errno" not in err
    assert afile.read_text() == "keep"


def test_demo(capsys, synth, tmp_path):
    out_dir = tmp_path / "demo"
    code, out, _ = _run(capsys, ["demo", "--out", str(out_dir), "--previews", "3", "--quiet",
                                 "--frames", "21", "--json"])
    assert code == 0
    summary = json.loads(out)
    assert summary["frames"] == 21 and summary["scenario"] == "groups"
    assert [Path(p).name for p in summary["previews"]] == [
        "frame_000000.png", "frame_000010.png", "frame_000020.png"]
    assert len(list((out_dir / "frames").iterdir())) == 21
    sheet = cv2.imread(summary["contact_sheet"])
    assert sheet is not None and sheet.shape[0] > 0
    for p in summary["previews"]:
        img = cv2.imread(p)
        assert img is not None and img.shape[:2] == (288, 384)
    assert (out_dir / "gt.xml").is_file()
