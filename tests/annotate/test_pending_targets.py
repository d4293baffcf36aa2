"""A target added to a file whose format holds targets only through their records (CVAT,
PETS, MOTChallenge, CAVIAR) is kept in the journal until it gets its first region, so
``add-target`` then ``set-region`` works in every format; an empty MOT file made by init
reopens without --format."""

from __future__ import annotations

import json

import pytest

from hmtt.annotate.store import AnnotationStore, journal_path
from hmtt.annotations import Kind
from hmtt.cli.annotate import main
from hmtt.datasets.formats import load_annotation
from hmtt.errors import AnnotationError

SEQ = "synth:groups:0:64x64:6"
PER_FRAME = ("cvat", "pets", "mot", "caviar")


def _init(tmp_path, fmt, capsys):
    gt = tmp_path / f"gt.{fmt}"  # a suffix that names no format: only --format tells it
    assert main(["init", SEQ, "--out", str(gt), "--format", fmt, "-q"]) == 0
    capsys.readouterr()
    return gt


@pytest.mark.parametrize("fmt", PER_FRAME)
def test_add_target_then_set_region_works_in_every_format(tmp_path, capsys, fmt):
    gt = _init(tmp_path, fmt, capsys)
    assert main(["add-target", str(gt)]) == 0
    out, err = capsys.readouterr()
    assert "entry 2: add-target (-0 +1 targets" in out
    assert "not written" not in err and "could not keep" not in err
    assert "target 0 has no region yet" in err  # said, not silent
    assert main(["set-region", str(gt), "0", "3", "box", "10", "10", "20", "40"]) == 0
    err = capsys.readouterr().err
    # the format's defaults for a first record (MOT's class, CAVIAR's context) are no loss
    assert "could not keep" not in err and "no region yet" not in err
    got = load_annotation(gt, fmt)
    assert [(r.frame, r.target_id, r.box.xywh) for r in got.records] == [(3, 0, (10, 10, 20, 40))]
    # the file alone holds it now: nothing pending is left in the journal
    assert "pending" not in json.loads(journal_path(gt).read_text().splitlines()[-1])


@pytest.mark.parametrize("fmt", ("pets", "mot"))
def test_a_pending_target_is_undone_redone_and_takes_its_id(tmp_path, capsys, fmt):
    gt = _init(tmp_path, fmt, capsys)
    before = gt.read_bytes()
    assert main(["add-target", str(gt), "-q"]) == 0
    assert main(["add-target", str(gt), "-q"]) == 0  # the next free id sees the pending 0
    assert gt.read_bytes() == before  # the file cannot hold them: its bytes are unchanged
    with AnnotationStore(gt) as store:
        assert store.annotation.target_ids() == [0, 1]
    assert main(["undo", str(gt), "-q"]) == 0
    with AnnotationStore(gt) as store:
        assert store.annotation.target_ids() == [0]
    assert main(["redo", str(gt), "-q"]) == 0
    assert main(["set-region", str(gt), "1", "2", "box", "1", "2", "3", "4", "-q"]) == 0
    with AnnotationStore(gt) as store:  # 0 still waits for a region, 1 is in the file
        assert store.annotation.target_ids() == [0, 1]
    assert load_annotation(gt, fmt).target_ids() == [1]
    assert main(["delete-target", str(gt), "0", "-q"]) == 0
    with AnnotationStore(gt) as store:
        assert store.annotation.target_ids() == [1]


def _recovered_after_an_outside_change(tmp_path, capsys, pending=None):
    """A PETS file with one pending target (its journal's list replaced by ``pending``
    when given), then changed by another program: the ids and notes of the next open."""
    gt = _init(tmp_path, "pets", capsys)
    assert main(["add-target", str(gt), "-q"]) == 0
    if pending is not None:
        jp = journal_path(gt)
        lines = jp.read_text().splitlines()
        last = json.loads(lines[-1])
        last["pending"] = pending
        jp.write_text("\n".join(lines[:-1] + [json.dumps(last)]) + "\n")
    gt.write_bytes(gt.read_bytes().replace(b'fname="', b'fname="x'))
    with AnnotationStore(gt) as store:
        return store.annotation.target_ids(), store.recovered


def test_a_pending_target_is_dropped_when_the_file_changes_outside(tmp_path, capsys):
    ids, notes = _recovered_after_an_outside_change(tmp_path, capsys)
    assert ids == [] and any("target 0" in note for note in notes)


def test_an_empty_mot_file_made_by_init_reopens_without_format(tmp_path, capsys):
    gt = _init(tmp_path, "mot", capsys)
    assert gt.read_bytes() == b""
    assert main(["add-target", str(gt), "-q"]) == 0  # the journal knows the format
    with AnnotationStore(gt) as store:
        assert store.format == "mot"


def test_a_file_whose_format_nothing_tells_names_format_in_the_error(tmp_path, capsys):
    gt = tmp_path / "gt.mot"
    gt.write_bytes(b"")
    assert main(["add-target", str(gt)]) == 1
    err = capsys.readouterr().err
    assert str(gt) in err and "--format" in err


@pytest.mark.parametrize("fmt", ("cvat", "mot", "caviar"))
def test_a_new_targets_first_region_warns_of_no_loss(tmp_path, capsys, fmt):
    # one script: no pending target involved; what the format adds to a first record
    # (MOT's class and visibility columns, CAVIAR's context and role, CVAT's label and
    # source) is not something the edit lost
    gt = _init(tmp_path, fmt, capsys)
    script = tmp_path / "s.txt"
    script.write_text("add-target\nset-region 0 3 box 10 10 20 40\n")
    assert main(["apply", str(gt), str(script), "-q"]) == 0
    assert "could not keep" not in capsys.readouterr().err


@pytest.mark.parametrize("pending", [
    [{"id": 1.7}], [{"id": "7"}], [{"id": True}], [{"id": -3}],  # ids: whole, >= 0
    [{"id": 0}, {"id": 0}],                   # one target twice
    [{"id": 0, "label": {"a": 1}}],           # a label is text
    [{"id": 0, "attrs": [[1, 2]]}],           # attributes are text pairs
    [{"id": 0, "attrs": [["a", "b", "c"]]}],
    [{"id": 0, "kind": "group", "members": [42]}],  # a member that is no target
    [{"id": 0, "extra": 1}],                  # a key target_to_json never writes
    "abc", None, {"id": 0}, [[0]], [{}],
])
def test_a_hand_edited_pending_list_is_refused_naming_the_journal(tmp_path, capsys, pending):
    # the journal keeps what target_to_json wrote; anything else was edited by hand and
    # must not become targets silently (1.7 read as target 1, "7" as 7, true as 1, -3 as
    # a negative id add-target refuses, a dict label as its repr; a duplicate failed with
    # "a target id is declared twice", naming neither the journal nor the entry)
    gt = _init(tmp_path, "pets", capsys)
    assert main(["add-target", str(gt), "-q"]) == 0
    jp = journal_path(gt)
    lines = jp.read_text().splitlines()
    last = json.loads(lines[-1])
    last["pending"] = pending
    jp.write_text("\n".join(lines[:-1] + [json.dumps(last)]) + "\n")
    assert main(["set-region", str(gt), "0", "3", "box", "1", "2", "3", "4"]) == 1
    err = capsys.readouterr().err
    assert str(jp) in err and "entry 2" in err and "pending" in err, err


def test_pending_targets_as_the_tool_writes_them_are_read_back(tmp_path, capsys):
    gt = _init(tmp_path, "caviar", capsys)  # CAVIAR: a group can wait for a region too
    script = tmp_path / "s.txt"
    script.write_text("add-target --label a\nadd-target 3\nset-attr k v --target 3\n"
                      "add-target 1 --kind group --members 0,3\n")
    assert main(["apply", str(gt), str(script), "-q"]) == 0
    with AnnotationStore(gt) as store:
        assert [(t.kind.value, t.target_id, t.label, t.members, t.attributes)
                for t in store.annotation.targets] == [
            ("single", 0, "a", (), ()), ("single", 3, "", (), (("k", "v"),)),
            ("group", 1, "", (0, 3), ())]


def test_a_new_label_in_a_cvat_file_is_not_warned_as_unsaved(tmp_path, capsys):
    # the writer adds a new label to the task's label list (cvat.labels): more names than
    # the edit had is no loss, yet add-target --label and relabel warned "could not keep
    # all of this edit (attrs changed ...)" once the file had a label list
    gt = _init(tmp_path, "cvat", capsys)
    script = tmp_path / "s.txt"
    script.write_text("add-target --label bob\nset-region 0 3 box 10 10 20 40\n")
    assert main(["apply", str(gt), str(script), "-q"]) == 0
    for argv in (["add-target", str(gt), "--label", "carol"], ["relabel", str(gt), "0", "dan"],
                 ["set-region", str(gt), "1", "4", "box", "1", "2", "3", "4"]):
        assert main(argv) == 0
        assert "could not keep" not in capsys.readouterr().err, argv
    assert dict(load_annotation(gt, "cvat").attributes)["cvat.labels"].split("\n") == [
        "bob", "carol", "dan"]


def test_a_bad_pending_list_and_an_outside_change_drop_it_with_a_note(tmp_path, capsys):
    # the file changed outside, so the pending targets are dropped anyway; the first open
    # failed on the unreadable list *after* appending its "external" barrier, and the next
    # open then succeeded without a word about the dropped targets
    ids, notes = _recovered_after_an_outside_change(tmp_path, capsys, pending=[{"id": "0"}])
    assert ids == [] and any("waiting for a region" in note for note in notes)


def test_a_journal_format_the_content_contradicts_is_an_error_not_a_conversion(tmp_path, capsys):
    # a journal edited by hand to say "caviar" of a PETS file (both <dataset> XML): the
    # file was read as CAVIAR and the next edit rewrote it as a CAVIAR file
    gt = _init(tmp_path, "pets", capsys)
    assert main(["set-region", str(gt), "0", "3", "box", "1", "2", "3", "4", "-q"]) == 1
    assert main(["add-target", str(gt), "-q"]) == 0
    assert main(["set-region", str(gt), "0", "3", "box", "1", "2", "3", "4", "-q"]) == 0
    jp = journal_path(gt)
    entries = [json.loads(line) for line in jp.read_text().splitlines()]
    for e in entries:
        e["format"] = "caviar"
    jp.write_text("".join(json.dumps(e) + "\n" for e in entries))
    before = gt.read_bytes()
    capsys.readouterr()
    assert main(["set-region", str(gt), "0", "4", "box", "1", "2", "3", "4"]) == 1
    err = capsys.readouterr().err
    assert "caviar" in err and "pets" in err and "--format" in err, err
    assert gt.read_bytes() == before
    # --format settles it
    assert main(["set-region", str(gt), "0", "4", "box", "1", "2", "3", "4", "--format",
                 "pets", "-q"]) == 0
    assert load_annotation(gt, "pets").target_ids() == [0]


def test_interpolate_says_why_a_cvat_gap_after_a_track_end_stays_empty(tmp_path, capsys):
    # a CVAT track ends with an outside marker after its last record (frame 2 -> marker at
    # 3), so a record set later at frame 5 leaves frames 3-4 marked absent: interpolate
    # generated nothing and said only "0 record(s) generated"
    gt = _init(tmp_path, "cvat", capsys)
    for args in (["add-target"], ["set-region", "0", "2", "box", "10", "10", "20", "40"],
                 ["set-region", "0", "5", "box", "40", "10", "20", "40"]):
        assert main([args[0], str(gt), *args[1:], "-q"]) == 0
    capsys.readouterr()
    assert main(["interpolate", str(gt), "0", "--json"]) == 0
    notes = json.loads(capsys.readouterr().out)["notes"]
    assert notes == ["interpolate: 0 record(s) generated",
                     "interpolate: target 0 frames 3-4 left empty: 2 of its frames (from 3) "
                     "are marked absent (clear with: outside 0 3-4 --clear)"]
    assert main(["outside", str(gt), "0", "3-4", "--clear", "-q"]) == 0
    assert main(["interpolate", str(gt), "0", "-q"]) == 0
    got = load_annotation(gt, "cvat")
    assert [(r.frame, r.box.x) for r in got.records] == [(2, 10), (3, 20), (4, 30), (5, 40)]


@pytest.mark.parametrize("fmt", ["cvat", "pets", "mot"])
def test_a_group_does_not_wait_for_a_region_in_a_format_without_groups(tmp_path, capsys, fmt):
    # these formats hold no group records at all, so a group kept "until set-region gives
    # it one" was a promise the next set-region broke (the group dropped, with a warning)
    gt = _init(tmp_path, fmt, capsys)
    for tid in ("0", "1"):
        assert main(["add-target", str(gt), tid, "-q"]) == 0
    before = journal_path(gt).read_text()
    capsys.readouterr()
    assert main(["add-target", str(gt), "--kind", "group", "--members", "0,1"]) == 0
    out, err = capsys.readouterr()
    assert "no change" in out and "nothing journalled" in out
    assert "1 target(s) without any record (group 0): not written" in err
    assert journal_path(gt).read_text() == before
    with AnnotationStore(gt) as store:
        assert [t.key for t in store.annotation.targets] == [(Kind.SINGLE, 0), (Kind.SINGLE, 1)]


def test_a_group_waits_for_a_region_in_caviar(tmp_path, capsys):
    gt = _init(tmp_path, "caviar", capsys)
    for args in (["0"], ["1"], ["--kind", "group", "--members", "0,1"]):
        assert main(["add-target", str(gt), *args, "-q"]) == 0
    with AnnotationStore(gt) as store:
        assert (Kind.GROUP, 0) in [t.key for t in store.annotation.targets]


def test_stats_and_convert_see_the_targets_waiting_for_a_region(tmp_path, capsys):
    gt = _init(tmp_path, "pets", capsys)
    assert main(["add-target", str(gt), "-q"]) == 0
    journal = journal_path(gt).read_bytes()
    capsys.readouterr()
    assert main(["stats", str(gt), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert (stats["targets"], stats["pending"], stats["objects"]) == (1, 1, 0)
    assert journal_path(gt).read_bytes() == journal  # read-only: nothing journalled
    assert main(["convert", str(gt), str(tmp_path / "out.xml"), "-q"]) == 0
    assert load_annotation(tmp_path / "out.xml", "hmtt").target_ids() == [0]  # hmtt XML holds it
    capsys.readouterr()
    assert main(["convert", str(gt), str(tmp_path / "out.txt"), "-q"]) == 0
    assert "1 target(s) without any record (target 0)" in capsys.readouterr().err  # named, not silent
    assert main(["set-region", str(gt), "0", "2", "box", "1", "2", "3", "4", "-q"]) == 0
    assert main(["stats", str(gt), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert (stats["targets"], stats["pending"], stats["objects"]) == (1, 0, 1)


def test_stats_reads_an_empty_mot_file_made_by_init_and_drops_pending_after_an_outside_change(
        tmp_path, capsys):
    gt = _init(tmp_path, "mot", capsys)  # empty and not named .txt: only the journal tells
    assert main(["add-target", str(gt), "-q"]) == 0
    capsys.readouterr()
    assert main(["stats", str(gt), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert (stats["format"], stats["targets"], stats["pending"]) == ("mot", 1, 1)
    gt.write_text("1,5,1,2,3,4,1,1,1\n")  # another program writes the file
    assert main(["stats", str(gt), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert (stats["targets"], stats["pending"]) == (1, 0)  # its own target 5 only


def test_stats_convert_and_review_read_a_file_whose_journal_is_corrupt(tmp_path, capsys):
    # since they read through read_annotation (c5de149) a corrupt journal line refused
    # them ('move the journal away to keep editing (the annotation file itself is
    # intact)', exit 1): read-only commands that had read the intact file before
    gt = tmp_path / "GT.xml"
    assert main(["init", SEQ, "--out", str(gt), "-q"]) == 0
    for argv in (["add-target", str(gt), "1", "-q"],
                 ["set-region", str(gt), "1", "2", "box", "1", "2", "3", "4", "-q"]):
        assert main(argv) == 0
    journal = journal_path(gt)
    lines = journal.read_text().split("\n")
    journal.write_text("\n".join(["{garbage", *lines[1:]]))
    capsys.readouterr()
    assert main(["stats", str(gt), "--json"]) == 0
    out, err = capsys.readouterr()
    assert (json.loads(out)["objects"], json.loads(out)["pending"]) == (1, 0)
    assert f"hmtt-annotate: warning: {journal}, line 1: corrupt journal entry" in err
    assert f"{gt} is read without it" in err
    assert main(["convert", str(gt), str(tmp_path / "out.txt"), "-q"]) == 0
    assert (tmp_path / "out.txt").read_text().startswith("3,1,1,2,3,4")
    assert main(["review", str(gt), "-q"]) == 0
    with pytest.raises(AnnotationError, match="corrupt journal entry"):  # an edit still refuses
        with AnnotationStore(gt):
            pass


def test_masks_reads_a_mot_file_that_only_its_journal_names(tmp_path, capsys):
    gt = _init(tmp_path, "mot", capsys)  # empty: the content alone cannot tell its format
    other = tmp_path / "other.mot"
    other.write_bytes(gt.read_bytes())  # the same bytes, no journal
    assert main(["masks", str(other), "--out", str(tmp_path / "x"), "--size", "64x64",
                 "-q"]) == 1
    assert "cannot tell its format" in capsys.readouterr().err
    assert main(["masks", str(gt), "--out", str(tmp_path / "m"), "--size", "64x64", "-q"]) == 0
    assert json.loads((tmp_path / "m" / "index.json").read_text())["records"] == []


def test_read_only_commands_read_a_file_whose_pending_list_was_edited_by_hand(tmp_path, capsys):
    # as with a corrupt journal line: the edit commands refuse it, stats/convert/review/masks
    # read the intact file without it and say so (stats failed with exit 1)
    gt = _init(tmp_path, "pets", capsys)
    assert main(["add-target", str(gt), "-q"]) == 0
    jp = journal_path(gt)
    lines = jp.read_text().splitlines()
    last = json.loads(lines[-1])
    last["pending"] = [{"id": 1.7}]
    jp.write_text("\n".join(lines[:-1] + [json.dumps(last)]) + "\n")
    capsys.readouterr()
    assert main(["stats", str(gt), "--json"]) == 0
    out, err = capsys.readouterr()
    assert (json.loads(out)["targets"], json.loads(out)["pending"]) == (0, 0)
    assert "bad 'pending' targets" in err and f"{gt} is read without it" in err
    assert main(["set-region", str(gt), "0", "3", "box", "1", "2", "3", "4", "-q"]) == 1
