"""``hmtt-track`` in-process: outputs, frame numbering, class maps, registry, bad input."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from hmtt.cli import track
from _shared import write_previous


def _folder(tmp_path, n=40, first=5, h=60, w=80):
    """Image folder img0005.png ... with a red square moving 1 px per frame."""
    rng = np.random.default_rng(0)
    base = rng.uniform(60, 180, (h, w, 3))
    d = tmp_path / "frames"
    d.mkdir()
    for t in range(n):
        f = base + rng.normal(0, 2.0, (h, w, 3))
        x = 5 + t
        f[20:40, x:x + 10] = (220, 30, 30)
        img = np.clip(f, 0, 255).astype(np.uint8)
        cv2.imwrite(str(d / f"img{first + t:04d}.png"), img[..., ::-1])
    return d


def _config(tmp_path):
    p = tmp_path / "cfg.toml"
    p.write_text("[detection]\ntraining_frames = 20\nthreshold_frames = 5\nmin_blob_area = 20\n")
    return p


def test_llt_writes_mot_and_xml_with_the_right_frame_numbers(tmp_path, capsys):
    seq = _folder(tmp_path)
    out = tmp_path / "out"
    rc = track.main([str(seq), "--out", str(out), "--config", str(_config(tmp_path)),
                     "--tracker", "llt", "--quiet", "--json", "--save-maps"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["tracker"] == "llt" and summary["frames"] == 40
    assert summary["llts_confirmed"] >= 1
    assert summary["ghosts_handed_back"] == []  # a clean folder scene: no ghost
    rows = [line.split(",") for line in (out / "tracks.txt").read_text().splitlines()]
    assert rows and len(rows[0]) == 10
    frames = sorted({int(r[0]) for r in rows})
    assert frames[0] >= 1 and frames[-1] <= 40  # MOT numbering: the first image is frame 1
    from hmtt.datasets.formats import load_annotation

    ann = load_annotation(out / "tracks.xml")
    assert ann.sequence.first_frame == 5
    xml_frames = sorted({r.frame for r in ann.records})
    assert xml_frames == [f + 4 for f in frames]  # the sequence's own numbers (img0005 = 5)
    rec = ann.records_at(30)[0]
    # the box circumscribes the moment ellipse of the 10 × 20 square: 2/sqrt(3) larger
    assert rec.box.w == pytest.approx(11.5, abs=1.5) and rec.box.h == pytest.approx(23.1, abs=2)
    assert rec.box.centre[0] == pytest.approx(5 + 25 + 4.5, abs=1.5)
    assert rec.box.centre[1] == pytest.approx(29.5, abs=1.5)
    maps = sorted((out / "classmaps").glob("classmap_*.png"))
    assert len(maps) == 40 and maps[0].name == "classmap_000005.png"
    cm = cv2.imread(str(maps[25]))[..., ::-1]
    magenta = np.all(cm == (255, 0, 255), axis=2)  # FgC pixels on the square
    assert magenta[20:40, 30:40].mean() > 0.8


def test_unknown_tracker_lists_the_valid_ones(tmp_path, capsys):
    rc = track.main([str(_folder(tmp_path)), "--out", str(tmp_path / "o"), "--tracker", "nope"])
    assert rc == 2  # a usage error, as an unknown name is in hmtt-eval benchmark
    err = capsys.readouterr().err
    # the option named, the names listed as text (it printed a Python list, exit 1)
    assert "--tracker: unknown tracker 'nope'; available trackers: baseline, hmtt, llt, pf." in err
    assert not (tmp_path / "o").exists()


def test_short_sequence_and_bad_regions_fail_clearly(tmp_path, capsys):
    seq = _folder(tmp_path, n=30)
    rc = track.main([str(seq), "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "30 frames, shorter than the detection level's training window" in err
    reg = tmp_path / "r.toml"
    reg.write_text("roi = [[0, 0], [500, 0], [500, 50]]\n")
    rc = track.main([str(seq), "--out", str(tmp_path / "o"), "--quiet", "--regions", str(reg),
                     "--config", str(_config(tmp_path))])
    assert rc == 1
    assert "outside the 80x60 image" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[detection]\ntraining_frames = 1\n")
    assert track.main([str(seq), "--out", str(tmp_path / "o"), "--config", str(bad)]) == 1
    assert "training_frames" in capsys.readouterr().err


def test_help_and_usage():
    assert track.main(["--help"]) == 0
    assert track.main([]) == 2


def test_trackers_come_from_the_pipeline_registry(capsys):
    from hmtt.pipeline import TRACKERS

    assert track.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in TRACKERS:
        assert f"  {name} " in out


def test_hmtt_is_the_default_and_writes_tracks_groups_and_events(tmp_path, capsys):
    """End to end: the full hierarchical tracker on a short synthetic scene (people entering,
    3 and 4 entering together as a group): tracks.txt in MOT numbering, tracks.xml with the
    HLT records (mode, interaction bits, scene status) and the event stream."""
    from hmtt.annotations import EventKind
    from hmtt.datasets.formats import load_annotation

    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[detection]\ntraining_frames = 20\nthreshold_frames = 5\n")
    out = tmp_path / "out"
    rc = track.main(["synth:groups:0:384x288:90", "--out", str(out), "--config", str(cfg),
                     "--quiet", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["tracker"] == "hmtt" and summary["frames"] == 90
    assert 1 <= summary["hlt_targets"] <= 6
    rows = [line.split(",") for line in (out / "tracks.txt").read_text().splitlines()]
    assert rows and {len(r) for r in rows} == {10}
    assert min(int(r[0]) for r in rows) >= 1 and max(int(r[0]) for r in rows) <= 90
    ann = load_annotation(out / "tracks.xml")
    hlt = [r for r in ann.records if dict(r.attributes).get("mode") in ("mbt", "abt", "group")]
    assert hlt, "no high-level records in tracks.xml"
    a = dict(hlt[0].attributes)
    assert {"mode", "scene", "interaction", "updating", "llts"} <= set(a)
    # the low-level tracks are in tracks.xml as targets marked level=llt (--help,
    # docs/tracking.md), and tracks.txt leaves them out
    llt = {t.target_id for t in ann.targets if dict(t.attributes).get("level") == "llt"}
    assert summary["llts_confirmed"] >= 1 and len(llt) == summary["llts_confirmed"]
    assert any(r.target_id in llt for r in ann.records)
    assert not llt & {int(r[1]) for r in rows}
    kinds = {e.kind for e in ann.events}
    # person 6 exits through the left border and people enter from the right (synthetic.md)
    assert EventKind.ENTERING in kinds and EventKind.EXITING in kinds
    assert all(e.frame <= 89 for e in ann.events)


def test_the_summary_lists_the_ghosts_handed_back(tmp_path, capsys):
    # pf-crossing: target 1 sways through the training window, its ghost (LLT 23) is
    # handed back to the background at frame 67 (docs/detection.md); the same in both stages
    for tracker in ("llt", "hmtt"):
        rc = track.main(["synth:pf-crossing:0:384x288:90", "--out", str(tmp_path / tracker),
                         "--tracker", tracker, "--quiet", "--json"])
        assert rc == 0
        assert json.loads(capsys.readouterr().out)["ghosts_handed_back"] == [[67, 23]]


def test_missing_frame_fails_unless_skip_corrupt(tmp_path, capsys):
    seq = _folder(tmp_path)
    (seq / "img0017.png").unlink()
    out = tmp_path / "out"
    args = [str(seq), "--out", str(out), "--config", str(_config(tmp_path)), "--tracker", "llt",
            "--quiet"]
    assert track.main(args) == 1
    err = capsys.readouterr().err
    assert "img0017.png" in err and "--skip-corrupt" in err
    assert not out.exists()  # failed before writing anything
    assert track.main(args + ["--skip-corrupt", "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["frames"] == 40  # frame numbers kept
    # the substitution is reported as the command's warning, not a Python one
    assert "hmtt-track: warning: " in cap.err and "img0017.png" in cap.err
    assert "Warning:" not in cap.err


def test_output_problems_fail_before_the_run(tmp_path, capsys, monkeypatch):
    import hmtt.datasets

    def never(*a, **k):  # the sequence must not even be opened
        raise AssertionError("opened the sequence")

    monkeypatch.setattr(hmtt.datasets, "open_sequence", never)
    out = tmp_path / "out"
    assert track.main(["synth:groups:0", "--out", str(out), "--tracker", "baseline",
                       "--save-maps", "--quiet"]) == 1
    assert "produces no class maps" in capsys.readouterr().err and not out.exists()
    # a tracker that does not use scene regions: refused, not run on the whole image
    regions = tmp_path / "regions.toml"
    regions.write_text("roi = [[0, 0], [100, 0], [100, 100], [0, 100]]\n")
    for name in ("pf", "baseline"):
        assert track.main(["synth:groups:0", "--out", str(out), "--tracker", name,
                           "--regions", str(regions), "--quiet"]) == 1
        assert (f"tracker {name!r} does not use scene regions; drop --regions"
                in capsys.readouterr().err) and not out.exists()
    afile = tmp_path / "afile"
    afile.write_text("keep")
    assert track.main(["synth:groups:0", "--out", str(afile), "--quiet"]) == 1
    assert "not a folder" in capsys.readouterr().err and afile.read_text() == "keep"
    # a folder under a file, for --out or --save-maps: caught before the run, not by mkdir
    # after it (a raw "[Errno 20] Not a directory")
    for extra in (["--out", str(afile / "sub")],
                  ["--out", str(tmp_path / "o2"), "--save-maps", str(afile / "maps")]):
        assert track.main(["synth:groups:0", "--quiet", *extra]) == 1
        err = capsys.readouterr().err
        assert f"{afile} is not a folder" in err and "Errno" not in err
    assert track.main(["synth:groups:0", "--out", str(tmp_path / "o2"), "--quiet",
                       "--save-maps", str(afile)]) == 1
    assert "--save-maps" in capsys.readouterr().err and afile.read_text() == "keep"
    (out / "tracks.xml").mkdir(parents=True)
    assert track.main(["synth:groups:0", "--out", str(out), "--quiet"]) == 1
    assert "is a folder" in capsys.readouterr().err and not (out / "tracks.txt").exists()
    # the default OUT/classmaps a file: it was not checked, so the run wrote tracks.txt and
    # tracks.xml and then failed with a raw '[Errno 17] File exists'
    o3 = tmp_path / "o3"
    o3.mkdir()
    (o3 / "classmaps").write_text("keep")
    assert track.main(["synth:groups:0", "--out", str(o3), "--quiet", "--save-maps"]) == 1
    err = capsys.readouterr().err
    assert f"--save-maps {o3 / 'classmaps'}: exists and is not a folder" in err
    assert sorted(p.name for p in o3.iterdir()) == ["classmaps"]


def test_a_failing_writer_leaves_the_previous_pair_of_outputs(tmp_path, monkeypatch):
    # tracks.txt was written (renamed into place) before tracks.xml was serialised, so an
    # XML writer error left a new tracks.txt beside the previous run's tracks.xml
    from hmtt.datasets.formats import hmtt_xml

    seq = _folder(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "tracks.txt").write_text("previous txt\n")
    (out / "tracks.xml").write_text("previous xml\n")

    def boom(ann):
        raise RuntimeError("serialiser crashed")

    monkeypatch.setattr(hmtt_xml, "to_bytes", boom)
    with pytest.raises(RuntimeError, match="serialiser crashed"):
        track.main([str(seq), "--out", str(out), "--config", str(_config(tmp_path)),
                    "--tracker", "llt", "--quiet"])
    assert (out / "tracks.txt").read_text() == "previous txt\n"
    assert (out / "tracks.xml").read_text() == "previous xml\n"
    assert sorted(p.name for p in out.iterdir()) == ["tracks.txt", "tracks.xml"]  # no temp


def test_a_failing_class_map_leaves_the_previous_outputs(tmp_path, monkeypatch):
    # tracks.txt and tracks.xml were renamed into place before the class maps were encoded,
    # so a class map that failed left new tracks beside the previous run's class maps
    import hmtt.detection.segmentation

    seq = _folder(tmp_path)
    out = tmp_path / "out"
    previous = write_previous(out, ("tracks.txt", "tracks.xml", "classmaps/classmap_000005.png"))

    def boom(*a, **k):
        raise RuntimeError("colouring crashed")

    monkeypatch.setattr(hmtt.detection.segmentation, "colourise", boom)
    with pytest.raises(RuntimeError, match="colouring crashed"):
        track.main([str(seq), "--out", str(out), "--config", str(_config(tmp_path)),
                    "--tracker", "llt", "--quiet", "--save-maps"])
    assert {n: (out / n).read_bytes() for n in previous} == previous
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == [
        "classmaps", "classmaps/classmap_000005.png", "tracks.txt", "tracks.xml"]  # no temp


def test_save_maps_removes_the_class_maps_of_an_earlier_longer_run_and_nothing_else(
        tmp_path, capsys):
    # an earlier, longer run's classmap_NNNNNN.png past this run's end stayed in DIR and
    # looked like part of this run
    seq = _folder(tmp_path, n=30)  # frames 5 ... 34
    maps = tmp_path / "maps"
    maps.mkdir()
    stale = ["classmap_000035.png", "classmap_000040.png", "classmap_000004.png"]
    other = ["classmap_35.png", "classmap_000041.PNG", "classmap_000042.png.bak",
             "xclassmap_000043.png", "classmap_+00044.png", "notes.txt"]
    for name in stale + other:
        (maps / name).write_bytes(b"earlier run")
    (maps / "classmap_000050.png").mkdir()  # a folder, not a class map file
    (maps / "classmap_000020.png").write_bytes(b"earlier run")  # within this run: replaced
    argv = [str(seq), "--out", str(tmp_path / "out"), "--config", str(_config(tmp_path)),
            "--tracker", "llt", "--save-maps", str(maps), "--json"]
    assert track.main(argv) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert summary["class_map_files"] == 30 and summary["class_map_files_removed"] == 3
    assert (f"hmtt-track: note: {maps}: removed 3 class map(s) of an earlier run that this "
            "run did not write") in cap.err
    written = [f"classmap_{n:06d}.png" for n in range(5, 35)]
    assert sorted(p.name for p in maps.iterdir()) == sorted(
        written + other + ["classmap_000050.png"])
    assert all((maps / n).read_bytes() == b"earlier run" for n in other)
    assert (maps / "classmap_000020.png").read_bytes() != b"earlier run"
    # nothing stale: nothing said, the summary as before
    assert track.main(argv) == 0
    cap = capsys.readouterr()
    assert "class_map_files_removed" not in json.loads(cap.out) and "removed" not in cap.err
    # --quiet: removed, counted in --json, not said
    (maps / "classmap_000035.png").write_bytes(b"earlier run")
    assert track.main(argv + ["--quiet"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["class_map_files_removed"] == 1 and "removed" not in cap.err
    assert not (maps / "classmap_000035.png").exists()


def test_class_map_names():
    assert track.class_map_name(7) == "classmap_000007.png"
    assert track.class_map_name(1234567) == "classmap_1234567.png"
    for name in ("classmap_000007.png", "classmap_1234567.png"):
        assert track.is_class_map_name(name)
    for name in ("classmap_7.png", "classmap_+00007.png", "classmap_00_007.png",
                 "classmap_000007.PNG", "classmap_.png", "classmap_0000007.png", "notes.txt"):
        assert not track.is_class_map_name(name), name
