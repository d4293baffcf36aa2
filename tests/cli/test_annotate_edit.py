"""hmtt-annotate editing subcommands, run in-process on a tiny image folder."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from hmtt.annotations import EventKind, Kind, Source
from hmtt.cli.annotate import build_parser, main
from hmtt.datasets.formats import load_annotation
from hmtt.geometry import Box, Ellipse

MINE = ["init", "add-target", "set-region", "delete", "delete-target", "relabel", "renumber",
        "merge", "split", "swap", "occlude", "visible", "set-part", "remove-part", "event",
        "set-attr", "unset-attr", "keyframe", "accept", "outside", "interpolate", "propagate",
        "apply", "undo", "redo", "log", "masks", "review"]


def centre(i):
    return 30.0 + 3.0 * i, 40.0


@pytest.fixture
def seq_dir(tmp_path):
    """12 frames, 160x80: a red upright 16x40 ellipse moving +3 px/frame on grey noise."""
    d = tmp_path / "frames"
    d.mkdir()
    ys, xs = np.mgrid[0:80, 0:160]
    for i in range(12):
        img = np.random.default_rng([3, i]).integers(90, 130, (80, 160, 3)).astype(np.uint8)
        img[Ellipse(*centre(i), 40, 16, math.pi / 2).contains(xs, ys)] = (40, 30, 200)  # BGR red
        cv2.imwrite(str(d / f"{i:04d}.png"), img)
    return d


@pytest.fixture
def gt(tmp_path, seq_dir):
    path = tmp_path / "GT.xml"
    assert main(["init", str(seq_dir), "--out", str(path), "-q"]) == 0
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_help_for_every_subcommand(capsys):
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(MINE) <= set(sub.choices)
    for name in MINE:
        assert main([name, "--help"]) == 0
        assert "usage: hmtt-annotate " + name in capsys.readouterr().out
    for action in ("add", "edit", "remove"):
        assert main(["event", action, "--help"]) == 0
        assert f"usage: hmtt-annotate event {action}" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["init", "{seq}", "--out", "{tmp}/new.xml", "--format", "nope"],
    ["init", "{seq}", "--out", "{tmp}/new.xml", "--from", "{gt}", "--from-format", "nope"],
    ["add-target", "{gt}", "9", "--format", "nope"],
    ["log", "{gt}", "--format", "nope"],
    ["masks", "{gt}", "--out", "{tmp}/m", "--format", "nope"],
    ["review", "{gt}", "--format", "nope"],
    ["render", "{gt}", "--from", "nope", "--sequence", "{seq}", "--out", "{tmp}/r"],
])
def test_an_unknown_format_is_a_usage_error_naming_its_option(capsys, gt, seq_dir, tmp_path,
                                                              argv):
    # it was exit 1 with "unknown ground-truth format 'nope'", once the command ran
    before = gt.read_bytes()
    argv = [a.format(seq=seq_dir, gt=gt, tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    option = argv[argv.index("nope") - 1]
    assert f"argument {option}: invalid choice: 'nope'" in capsys.readouterr().err
    assert gt.read_bytes() == before and not (tmp_path / "new.xml").exists()


def test_init_records_sequence_and_refuses_overwrite(capsys, gt, seq_dir):
    ann = load_annotation(gt)
    assert (ann.sequence.width, ann.sequence.height, ann.sequence.n_frames) == (160, 80, 12)
    assert dict(ann.attributes)["sequence"] == str(seq_dir.resolve())
    code, _, err = run(capsys, "init", seq_dir, "--out", gt)
    assert code == 1 and "exists; use --force" in err
    code, out, _ = run(capsys, "init", seq_dir, "--out", gt, "--force", "--json")
    assert code == 0 and json.loads(out)["frames"] == 12


def test_edit_session_undo_redo_log(capsys, gt, tmp_path):
    assert run(capsys, "add-target", gt, "1", "--label", "red")[0] == 0
    assert run(capsys, "add-target", gt, "2")[0] == 0
    cx, cy = centre(0)
    assert run(capsys, "set-region", gt, 1, 0, "box", cx - 8, cy - 20, 16, 40)[0] == 0
    assert run(capsys, "set-region", gt, 1, 10, "ellipse", 60, 40, 40, 16, 90)[0] == 0
    assert run(capsys, "set-region", gt, 2, 3, "polygon", "10,10", "30,10", "30,30")[0] == 0
    code, out, _ = run(capsys, "interpolate", gt, 1, "--json")
    assert code == 0 and json.loads(out)["notes"] == ["interpolate: 9 record(s) generated"]
    ann = load_annotation(gt)
    r5 = ann.records_at(5, Kind.SINGLE)[0]
    assert r5.source is Source.INTERPOLATED and not r5.keyframe
    assert r5.ellipse.cx == pytest.approx(30 + 0.5 * 30) and r5.box.x == pytest.approx(22 + 0.5 * 30)
    assert run(capsys, "occlude", gt, 1, "4-5", "--region", "0,0 40,0 40,40")[0] == 0
    assert run(capsys, "set-part", gt, 1, 0, "head", 30, 22)[0] == 0
    assert run(capsys, "event", "add", gt, "entering", 0, "--targets", 1)[0] == 0
    assert run(capsys, "event", "edit", gt, "entering", "--frame", 0, "--set-end", 3)[0] == 0
    assert run(capsys, "set-attr", gt, "annotator", "me")[0] == 0
    assert run(capsys, "swap", gt, 1, 2, 3, "--until", 3)[0] == 0
    ann = load_annotation(gt)
    assert ann.records_at(3, Kind.SINGLE)[0].contour is not None       # 1 got 2's polygon...
    assert ann.records_at(3, Kind.SINGLE)[1].contour is None           # ...and 2 got 1's box
    assert ann.events[0].end_frame == 3 and dict(ann.attributes)["annotator"] == "me"
    assert ann.track(1)[4].occluded and ann.track(1)[0].head == (30.0, 22.0)
    # undo the swap and the attribute, redo one
    assert run(capsys, "undo", gt, "-n", 2)[0] == 0
    assert "annotator" not in dict(load_annotation(gt).attributes)
    assert run(capsys, "redo", gt)[0] == 0
    assert dict(load_annotation(gt).attributes)["annotator"] == "me"
    code, out, _ = run(capsys, "log", gt)
    assert code == 0 and "swap 1 2 3 --until 3" in out and "(undone)" in out
    code, out, _ = run(capsys, "log", gt, "--script")
    assert out.splitlines()[0] == "add-target 1 --label red" and "swap" not in out
    code, out, _ = run(capsys, "log", gt, "--events", "--json")
    assert json.loads(out)["events"][0]["kind"] == "entering"
    code, out, _ = run(capsys, "log", gt, "--json")
    assert json.loads(out)["redoable"] == [13]
    # the replayed script gives the same annotation
    script = tmp_path / "replay.txt"
    script.write_text(run(capsys, "log", gt, "--script")[1])
    other = tmp_path / "other.xml"
    assert main(["init", str(tmp_path / "frames"), "--out", str(other), "-q"]) == 0
    assert run(capsys, "apply", other, script)[0] == 0
    a, b = load_annotation(gt), load_annotation(other)
    assert a.records == b.records and a.events == b.events and a.targets == b.targets


def test_identity_edits_and_errors(capsys, gt):
    main(["add-target", str(gt), "1", "-q"])
    for f in range(6):
        main(["set-region", str(gt), "1", str(f), "box", str(3 * f + 5), "5", "10", "20", "-q"])
    assert run(capsys, "split", gt, 1, 3, "--new", 5)[0] == 0
    assert load_annotation(gt).target_ids() == [1, 5]
    code, _, err = run(capsys, "merge", gt, 1, 5)
    assert code == 0
    assert run(capsys, "renumber", gt, 1, 4)[0] == 0
    assert run(capsys, "relabel", gt, 4, "walker")[0] == 0
    assert run(capsys, "delete", gt, 4, "2-3")[0] == 0
    code, out, _ = run(capsys, "review", gt, "--json")
    issues = json.loads(out)["issues"]
    assert [(i["check"], i["frame"], i["end_frame"]) for i in issues] == [("unmarked-gap", 2, 3)]
    assert run(capsys, "outside", gt, 4, "2-3")[0] == 0
    assert json.loads(run(capsys, "review", gt, "--json")[1])["issues"] == []
    assert run(capsys, "keyframe", gt, 4, "0-1", "off")[0] == 0
    assert [r.keyframe for r in load_annotation(gt).track(4)] == [False, False, True, True]
    # errors: exit 1 with the message; usage errors exit 2
    code, _, err = run(capsys, "swap", gt, 4, 9, 0)
    assert code == 1 and "no target 9" in err
    code, _, err = run(capsys, "set-region", gt, 4, 0, "box", 1, 2, 3)
    assert code == 1 and "box needs 4 values" in err
    assert run(capsys, "swap", gt)[0] == 2
    code, _, err = run(capsys, "delete-target", gt, 4)
    assert code == 0 and load_annotation(gt).target_ids() == []


def test_apply_script_all_or_nothing(capsys, gt, tmp_path):
    good = tmp_path / "good.txt"
    good.write_text("# two people\nadd-target 1\nadd-target 2 --label b\n"
                    "set-region 1 0 box 1 2 10 20\nset-region 1 4 box 9 2 10 20\n"
                    "interpolate 1 --easing smooth\n")
    code, out, _ = run(capsys, "apply", gt, good, "--dry-run")
    assert code == 0 and "dry run" in out and load_annotation(gt).records == ()
    code, out, _ = run(capsys, "apply", gt, good)
    assert code == 0 and "entry 2: # apply" in out
    assert len(load_annotation(gt).track(1)) == 5
    bad = tmp_path / "bad.txt"
    bad.write_text("relabel 1 x\nmerge 1 2 --prefer nobody\n")
    code, _, err = run(capsys, "apply", gt, bad)
    assert code == 1 and f"{bad}, line 2: merge: prefer: expected one of keep, other" in err
    bad.write_text("relabel 1 x\nsplit 2 3\n")
    code, _, err = run(capsys, "apply", gt, bad)
    assert code == 1 and "line 2 (split 2 3)" in err
    assert load_annotation(gt).target(1).label == ""                 # nothing of it was kept
    assert run(capsys, "undo", gt)[0] == 0 and load_annotation(gt).records == ()


def test_apply_from_stdin(capsys, gt, monkeypatch):
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO("add-target 4 --label x\n"))
    code, out, _ = run(capsys, "apply", gt, "-", "--json")
    assert code == 0 and json.loads(out)["command"] == "# apply <stdin>\nadd-target 4 --label x"
    assert load_annotation(gt).target(4).label == "x"


def test_lock_conflict(capsys, gt):
    from hmtt.annotate.store import FileLock

    lock = FileLock(gt)
    lock.acquire()
    try:
        code, _, err = run(capsys, "add-target", gt, 1)
        assert code == 1 and "is being edited by process" in err
    finally:
        lock.release()
    assert run(capsys, "add-target", gt, 1)[0] == 0


def test_propagate_accept_masks(capsys, gt, tmp_path):
    cx, cy = centre(0)
    main(["add-target", str(gt), "1", "-q"])
    main(["set-region", str(gt), "1", "0", "ellipse", str(cx), str(cy), "40", "16", "90", "-q"])
    code, out, _ = run(capsys, "propagate", gt, 1, 0, 8, "--json", "-q")
    assert code == 0
    assert json.loads(out)["notes"] == ["propagate 1: 8 frame(s) (1-8), stopped: 8 frames done"]
    ann = load_annotation(gt)
    for r in ann.track(1)[1:]:
        assert r.source is Source.TRACKER and r.centre[0] == pytest.approx(centre(r.frame)[0], abs=1.5)
    review = json.loads(run(capsys, "review", gt, "--json")[1])["issues"]
    assert [(i["check"], i["frame"], i["end_frame"]) for i in review] == [("unreviewed", 1, 8)]
    assert run(capsys, "accept", gt, 1, "1-8")[0] == 0
    assert {r.source for r in load_annotation(gt).track(1)} == {Source.MANUAL}
    # a mask PNG region beside the annotation file
    img = np.zeros((80, 160), np.uint8)
    img[10:20, 100:104] = 255
    cv2.imwrite(str(tmp_path / "m.png"), img)
    assert run(capsys, "set-region", gt, 1, 11, "mask", "m.png")[0] == 0
    assert load_annotation(gt).records_at(11)[0].box == Box(100, 10, 4, 10)
    out_dir = tmp_path / "masks"
    code, out, _ = run(capsys, "masks", gt, "--out", out_dir, "--frames", "11", "--json")
    assert code == 0 and json.loads(out)["files"] == 2
    m = cv2.imread(str(out_dir / "full/t0001/000011.png"), cv2.IMREAD_UNCHANGED)
    assert (m > 0).sum() == 40


def test_init_from_file_and_tracker_errors(capsys, tmp_path, seq_dir):
    from hmtt.annotations import Annotation, SequenceInfo, TargetRecord
    from hmtt.datasets.formats import save_annotation

    src = tmp_path / "src.xml"
    save_annotation(Annotation(SequenceInfo("x"), records=(
        TargetRecord(2, 1, box=Box(1, 2, 3, 4)), TargetRecord(5, 1, box=Box(4, 2, 3, 4)))), src)
    out = tmp_path / "from.xml"
    code, text, _ = run(capsys, "init", seq_dir, "--out", out, "--from", src, "--json")
    assert code == 0 and json.loads(text)["gt_objects"] == 2
    ann = load_annotation(out)
    assert ann.sequence.n_frames == 12 and [r.frame for r in ann.track(1)] == [2, 5]
    save_annotation(Annotation(SequenceInfo("x"), records=(
        TargetRecord(40, 1, box=Box(1, 2, 3, 4)),)), src)
    code, _, err = run(capsys, "init", seq_dir, "--out", tmp_path / "bad.xml", "--from", src)
    assert code == 1 and "1 record(s) lie outside the sequence's frames 0..11" in err
    code, _, err = run(capsys, "init", seq_dir, "--out", tmp_path / "t.xml", "--from-tracker",
                       "nosuch")
    assert code == 2 and "--from-tracker: unknown tracker 'nosuch'; available trackers:" in err
    code, _, err = run(capsys, "init", seq_dir, "--out", tmp_path / "t.xml", "--from", src,
                       "--from-tracker", "hmtt")
    assert code == 1 and "give one of" in err


def test_remaining_edit_subcommands(capsys, gt):
    main(["add-target", str(gt), "1", "-q"])
    main(["add-target", str(gt), "2", "-q"])
    for f in (0, 1):
        main(["set-region", str(gt), "1", str(f), "box", "10", "10", "10", "20", "-q"])
        main(["set-region", str(gt), "2", str(f), "box", "60", "10", "10", "20", "-q"])
    assert run(capsys, "set-part", gt, 1, 0, "feet", 15, 30)[0] == 0
    assert run(capsys, "remove-part", gt, 1, 0, "feet")[0] == 0
    assert load_annotation(gt).records_at(0)[0].parts == ()
    assert run(capsys, "occlude", gt, 2, "0-1", "--hidden")[0] == 0
    assert [r.visible for r in load_annotation(gt).track(2)] == [False, False]
    assert run(capsys, "visible", gt, 2, "1")[0] == 0
    assert [(r.visible, r.occluded) for r in load_annotation(gt).track(2)] == [
        (False, True), (True, False)]
    assert run(capsys, "event", "add", gt, "grouping", 1, "--targets", "1,2")[0] == 0
    assert run(capsys, "event", "add", gt, "exiting", 1, "--targets", "2")[0] == 0
    code, _, err = run(capsys, "event", "remove", gt, "--frame", 1)
    assert code == 1 and "2 events match frame=1 (#0, #1)" in err
    assert run(capsys, "event", "remove", gt, "exiting")[0] == 0
    assert [e.kind for e in load_annotation(gt).events] == [EventKind.GROUPING]
    assert run(capsys, "event", "remove", gt, "--index", 0)[0] == 0
    assert load_annotation(gt).events == ()
    assert run(capsys, "set-attr", gt, "pose", "walk", "--target", 1, "--frames", "0-1")[0] == 0
    assert run(capsys, "unset-attr", gt, "pose", "--target", 1, "--frames", "0")[0] == 0
    assert [r.attribute("pose") for r in load_annotation(gt).track(1)] == [None, "walk"]
    # identical boxes are an error-level finding: --strict exits 1
    main(["set-region", str(gt), "2", "1", "box", "10", "10", "10", "20", "-q"])
    code, out, _ = run(capsys, "review", gt, "--strict")
    assert code == 1 and "identical-boxes" in out and "targets 1 and 2" in out
    assert run(capsys, "review", gt)[0] == 0
    # a smaller image size puts target 2's box of frame 0 outside it
    code, out, _ = run(capsys, "review", gt, "--size", "50x50", "--json")
    assert ("outside-image", 0, [2]) in [(i["check"], i["frame"], i["targets"])
                                          for i in json.loads(out)["issues"]]
    assert run(capsys, "review", gt, "--size", "0x5")[0] == 1


def test_init_from_tracker(capsys, tmp_path, seq_dir, monkeypatch):
    """``--from-tracker`` runs a tracker of hmtt.pipeline.TRACKERS (here a stand-in module
    following its contract) and marks the result as tracker-made records to review."""
    import sys
    import types

    from hmtt.annotations import Annotation, TargetRecord

    class Out:
        def __init__(self, seq):
            self.result = Annotation(seq.info(), records=tuple(
                TargetRecord(f, 7, box=Box(3 * f, 20, 16, 40), source=Source.MANUAL)
                for f in range(seq.n_frames)))

    fake = types.ModuleType("hmtt.pipeline")
    fake.TRACKERS = {"fake": object()}
    fake.get_tracker = lambda name: (lambda seq, quiet: Out(seq))
    import hmtt

    monkeypatch.setitem(sys.modules, "hmtt.pipeline", fake)
    monkeypatch.setattr(hmtt, "pipeline", fake, raising=False)
    out = tmp_path / "trk.xml"
    code, _, err = run(capsys, "init", seq_dir, "--out", out, "--from-tracker", "fake")
    assert code == 0, err
    ann = load_annotation(out)
    assert len(ann.track(7)) == 12 and {r.source for r in ann.records} == {Source.TRACKER}
    code, text, _ = run(capsys, "review", out, "--json")
    assert [(i["check"], i["frame"], i["end_frame"]) for i in json.loads(text)["issues"]] == [
        ("unreviewed", 0, 11)]
    code, _, err = run(capsys, "init", seq_dir, "--out", tmp_path / "x.xml", "--from-tracker", "hmtt")
    assert code == 2 and "available trackers: fake" in err


def test_bad_steps_and_a_non_utf8_script(capsys, gt, tmp_path):
    code, _, err = run(capsys, "undo", gt, "-n", "0")
    assert code == 2 and "expected an integer >= 1. Got '0'" in err
    script = tmp_path / "bad.txt"
    script.write_bytes(b"relabel 1 x\n\xff\xfe\n")
    before = gt.read_bytes()
    code, _, err = run(capsys, "apply", gt, script)
    assert code == 1 and f"{script}, line 2" in err and "not UTF-8" in err
    assert gt.read_bytes() == before


def test_an_outside_change_is_noted_when_the_next_command_opens_the_file(capsys, gt):
    gt.write_bytes(gt.read_bytes().replace(b'version="1"', b'version="1" ', 1))
    code, _, err = run(capsys, "relabel", gt, "1", "x")
    assert "note: " in err and "changed outside the tool: undo stops here" in err


def test_a_mask_crop_is_exported_where_it_was_placed(capsys, gt, tmp_path):
    crop = np.full((20, 10), 255, np.uint8)  # 10 wide, 20 high
    cv2.imwrite(str(tmp_path / "crop.png"), crop)
    assert run(capsys, "add-target", gt, 7)[0] == 0
    assert run(capsys, "set-region", gt, 7, 11, "mask", "crop.png", 45, 55)[0] == 0
    r = load_annotation(gt).records_at(11)[0]
    assert r.box == Box(45, 55, 10, 20) and r.attribute("mask.origin") == "45,55"
    assert (r.ellipse.cx, r.ellipse.cy) == pytest.approx((50, 65))
    assert run(capsys, "masks", gt, "--out", tmp_path / "im", "--targets", 7)[0] == 0
    m = cv2.imread(str(tmp_path / "im/full/t0007/000011.png"), cv2.IMREAD_UNCHANGED)
    want = np.zeros((80, 160), np.uint8)
    want[55:75, 45:55] = 255
    assert np.array_equal(m, want)            # not at the top-left corner of the image
    # undo and redo carry the origin with the record
    assert run(capsys, "undo", gt)[0] == 0 and run(capsys, "redo", gt)[0] == 0
    assert load_annotation(gt).records_at(11)[0].attribute("mask.origin") == "45,55"


def test_masks_of_people_and_groups_with_the_same_id(capsys, gt, tmp_path):
    for argv in (["add-target", gt, 1], ["add-target", gt, 2],
                 ["add-target", gt, 1, "--kind", "group", "--members", "1,2"],
                 ["set-region", gt, 1, 3, "box", 10, 10, 10, 20],
                 ["set-region", gt, 2, 3, "box", 30, 10, 10, 20],
                 ["set-region", gt, 1, 3, "box", 10, 10, 30, 20, "--kind", "group"]):
        assert run(capsys, *argv)[0] == 0

    def exported(*extra):
        out = tmp_path / "m"
        code, text, _ = run(capsys, "masks", gt, "--out", out, "--json", *extra)
        assert code == 0
        index = json.loads((out / "index.json").read_text())
        return sorted((r["kind"], r["target"]) for r in index["records"])

    assert exported() == [("group", 1), ("single", 1), ("single", 2)]
    assert exported("--targets", "1,2") == [("single", 1), ("single", 2)]   # people only
    assert exported("--targets", "1", "--kind", "group") == [("group", 1)]
    assert exported("--kind", "single") == [("single", 1), ("single", 2)]


def test_region_values_are_checked(capsys, gt):
    assert run(capsys, "add-target", gt, 1)[0] == 0
    for axes in (("-40", "20"), ("40", "0")):
        code, _, err = run(capsys, "set-region", gt, 1, 3, "ellipse", 100, 60, *axes, 0)
        assert code == 1 and "ellipse needs MAJOR > 0 and MINOR > 0" in err
    assert load_annotation(gt).records == ()
    # ids are people or groups, never "single 1"
    code, _, err = run(capsys, "propagate", gt, 1, 3, 5)
    assert code == 1 and "frame 3: target 1 has no record to propagate from" in err


@pytest.mark.parametrize("name, fmt", [("X.caviar.xml", "caviar"), ("X.txt", "mot"),
                                       ("X.pets.xml", "pets"), ("X.cvat.xml", "cvat")])
def test_init_says_when_the_format_cannot_keep_the_sequence(capsys, tmp_path, seq_dir, name,
                                                            fmt):
    out = tmp_path / name
    code, _, err = run(capsys, "init", seq_dir, "--out", out)
    assert code == 0
    assert (f"the {fmt} format cannot keep the sequence '{seq_dir.resolve()}': propagate on "
            f"{out} will need --sequence {seq_dir.resolve()}") in err
    code, _, err = run(capsys, "propagate", out, 1, 3, 5)
    assert code == 1
    assert (f"{out}: no sequence recorded: the {fmt} format cannot keep the sequence given to "
            "init; pass --sequence SEQUENCE") in err


def test_an_hmtt_file_without_a_sequence_says_so(capsys, gt):
    assert run(capsys, "unset-attr", gt, "sequence")[0] == 0
    code, _, err = run(capsys, "propagate", gt, 1, 3, 5)
    assert code == 1 and "no sequence recorded: it has no 'sequence' attribute" in err
    code, _, err = run(capsys, "init", gt.parent / "frames", "--out", gt, "--force")
    assert code == 0 and "cannot keep the sequence" not in err


def test_an_unknown_option_shows_the_subcommand_usage(capsys, gt):
    code, _, err = run(capsys, "set-region", gt, 1, 100, "box", 1, 2, 3, 4, "--bogus")
    assert code == 2
    assert err.startswith("usage: hmtt-annotate set-region ")
    assert "hmtt-annotate set-region: error: unrecognized arguments: --bogus" in err
    code, _, err = run(capsys, "event", "add", gt, "grouping", 3, "--bogus")
    assert code == 2 and err.startswith("usage: hmtt-annotate event add ")


def test_a_propagation_that_proposes_nothing_is_not_journalled(capsys, gt):
    from hmtt.annotate.store import journal_path

    cx, cy = centre(0)
    assert run(capsys, "add-target", gt, 1)[0] == 0
    assert run(capsys, "set-region", gt, 1, 0, "ellipse", cx, cy, 40, 16, 90)[0] == 0
    assert run(capsys, "set-region", gt, 1, 1, "ellipse", cx + 3, cy, 40, 16, 90)[0] == 0
    n = len(journal_path(gt).read_text().splitlines())
    code, out, _ = run(capsys, "propagate", gt, 1, 0, 5)
    assert code == 0
    assert "propagate 1: 0 frame(s), stopped: keyframe at frame 1" in out
    assert f"{gt}: no change (propagate 1 0 5); nothing journalled" in out
    code, out, _ = run(capsys, "propagate", gt, 1, 0, 5, "--json")
    assert json.loads(out)["entry"] is None and json.loads(out)["changes"] == "no change"
    assert len(journal_path(gt).read_text().splitlines()) == n


def test_masks_of_a_file_without_image_size_names_the_size_option(capsys, tmp_path):
    # a MOTChallenge (or CAVIAR, PETS) file gives no image size: the error said "give the
    # width and height", naming neither the file nor the option that does it
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,10,10,20,40,1,-1,-1,-1\n")
    code, _, err = run(capsys, "masks", gt, "--out", tmp_path / "m")
    assert code == 1 and f"{gt}: the file gives no image size; pass --size WxH" in err
    assert not (tmp_path / "m").exists()
    assert run(capsys, "masks", gt, "--out", tmp_path / "m", "--size", "64x64")[0] == 0
    assert len(list((tmp_path / "m").rglob("*.png"))) == 2


def test_masks_into_a_file_are_refused_before_any_mask_is_built(capsys, gt, tmp_path,
                                                                 monkeypatch):
    # it failed at the first PNG written, with a raw "[Errno 20] Not a directory"
    import hmtt.annotate.masks

    def never(*a, **k):
        raise AssertionError("built a mask")

    monkeypatch.setattr(hmtt.annotate.masks, "record_masks", never)
    assert run(capsys, "add-target", gt, 1)[0] == 0
    assert run(capsys, "set-region", gt, 1, 3, "box", 10, 10, 10, 20)[0] == 0
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for out in (afile, afile / "sub"):
        code, _, err = run(capsys, "masks", gt, "--out", out)
        assert code == 1, out
        assert f"error: --out {out}: " in err and "not a folder" in err and "Errno" not in err
    assert afile.read_text() == "keep"


def test_masks_removes_an_earlier_exports_masks_the_new_index_does_not_list(capsys, gt,
                                                                            tmp_path):
    # they stayed behind while the new index.json listed only the current files
    for argv in (["add-target", gt, 1], ["add-target", gt, 2],
                 ["set-region", gt, 1, 3, "box", 10, 10, 10, 20],
                 ["set-region", gt, 1, 4, "box", 12, 10, 10, 20],
                 ["set-region", gt, 2, 3, "box", 30, 10, 10, 20]):
        assert run(capsys, *argv)[0] == 0
    out = tmp_path / "m"
    mine = out / "full" / "t0001" / "notes.txt"
    code, text, err = run(capsys, "masks", gt, "--out", out)
    assert code == 0 and "removed" not in err
    assert text == f"{out}: 6 mask PNGs (3 records, full and visible sets)\n"
    mine.write_text("keep")
    code, text, err = run(capsys, "masks", gt, "--out", out, "--frames", "3")
    assert code == 0
    assert text == f"{out}: 4 mask PNGs (2 records, full and visible sets)\n"
    assert (f"hmtt-annotate masks: note: {out}: removed 2 mask PNG(s) of an earlier export "
            "that this one does not list") in err
    index = json.loads((out / "index.json").read_text())
    listed = sorted(e[w] for e in index["records"] for w in ("full", "visible"))
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*.png")) == listed
    assert mine.read_text() == "keep"
    code, text, err = run(capsys, "masks", gt, "--out", out, "--targets", "2", "--json", "-q")
    assert code == 0 and err == "" and json.loads(text)["removed"] == 2
    code, text, err = run(capsys, "masks", gt, "--out", out, "--targets", "2", "--json")
    assert code == 0 and "removed" not in json.loads(text) and "removed" not in err
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*.png")) == [
        "full/t0002/000003.png", "visible/t0002/000003.png"]
    assert mine.read_text() == "keep"


def test_masks_keeps_an_exported_png_the_annotation_reads_its_region_from(capsys, gt):
    # an earlier export's PNG, touched up and set as a record's region, was removed as
    # stale by an export that did not select that record: the annotation's own input gone,
    # the next export failed with 'mask file not found'
    for argv in (["add-target", gt, 1], ["set-region", gt, 1, 3, "box", 10, 10, 10, 20],
                 ["set-region", gt, 1, 4, "box", 12, 10, 10, 20]):
        assert run(capsys, *argv)[0] == 0
    out = gt.parent / "m"
    assert run(capsys, "masks", gt, "--out", out, "-q")[0] == 0
    source = out / "full" / "t0001" / "000004.png"
    assert run(capsys, "set-region", gt, 1, 4, "mask", "m/full/t0001/000004.png")[0] == 0
    data = source.read_bytes()
    code, _, err = run(capsys, "masks", gt, "--out", out, "--frames", "3")
    assert code == 0
    assert "removed 1 mask PNG(s)" in err  # visible/t0001/000004.png only
    assert source.read_bytes() == data and not (out / "visible/t0001/000004.png").exists()
    assert run(capsys, "masks", gt, "--out", out, "-q")[0] == 0  # its region still readable
