"""hmtt-annotate stats / convert / validate, in-process through main()."""

from __future__ import annotations

import json
import re

import pytest

from hmtt.cli.annotate import main
from _shared import require

FEECP = "caviar_EnterExitCrossingPaths1front/feecp1gt.xml"


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _count_cvml(text: str) -> dict:
    """Independent count by regular expressions over the raw CVML text."""
    frames, objects, groups = [], [], []
    for number, chunk in re.findall(r'<frame number="(\d+)"\s*>(.*?)</frame>', text, re.S):
        o = re.findall(r'<object id="(\d+)"', chunk)
        g = re.findall(r'<group id="(\d+)"', chunk)
        if o or g:
            frames.append(int(number))
        objects += o
        groups += g
    return {"frames": len(frames), "first_frame": min(frames) if frames else None,
            "last_frame": max(frames) if frames else None, "targets": len(set(objects)),
            "groups": len(set(groups)), "objects": len(objects), "group_records": len(groups),
            "events": 0}


@pytest.mark.parametrize("sub", ["stats", "convert", "validate"])
def test_help(capsys, sub):
    code, out, _ = _run(capsys, sub, "--help")
    assert code == 0 and "--from" in out and "--json" in out


@pytest.mark.slow
def test_stats_match_an_independent_count_on_all_caviar_files(shared_data, capsys):
    files = sorted((shared_data / "caviar_CAVIARDATA1_gt").glob("*/*.xml"))
    assert len(files) == 30
    for path in files + [require(shared_data / FEECP)]:
        code, out, _ = _run(capsys, "stats", str(path), "--json")
        assert code == 0
        got = json.loads(out)
        assert got["format"] == "caviar"
        expected = _count_cvml(path.read_text(encoding="utf-8"))
        assert {k: got[k] for k in expected} == expected, path


def test_stats_feecp_and_tud_hand_values(shared_data, capsys):
    code, out, _ = _run(capsys, "stats", str(require(shared_data / FEECP)), "--json")
    got = json.loads(out)
    # ids 0..3, group 0 = {0, 1} in frames 0-23, frames 27-93 empty
    assert (got["targets"], got["groups"], got["group_records"], got["first_frame"],
            got["last_frame"]) == (4, 1, 24, 0, 382)
    code, out, _ = _run(capsys, "stats", str(require(shared_data / "tud_campus/gt/gt.txt")),
                        "--json", "--from", "mot")
    got = json.loads(out)
    assert (got["objects"], got["targets"], got["frames"], got["first_frame"],
            got["last_frame"], got["groups"]) == (359, 8, 71, 1, 71, 0)
    code, out, _ = _run(capsys, "stats", str(require(shared_data / "tud_campus/gt/gt.txt")))
    assert code == 0 and "objects" in out and "359" in out


def test_convert_warns_about_what_is_dropped(shared_data, tmp_path, capsys):
    src = require(shared_data / FEECP)
    out_txt = tmp_path / "gt.txt"
    code, out, err = _run(capsys, "convert", str(src), str(out_txt))
    assert code == 0 and out_txt.exists()
    assert "warning" in err and "24 group records" in err and "caviar -> mot" in err
    assert len(out_txt.read_text().splitlines()) == 535
    # lossless to hmtt XML: no warning
    h = tmp_path / "gt.xml"
    code, out, err = _run(capsys, "convert", str(src), str(h), "--json")
    assert code == 0 and err == ""
    info = json.loads(out)
    assert info["lossless"] and info["to"] == "hmtt" and info["from"] == "caviar"
    # and back to CAVIAR, explicitly
    c = tmp_path / "back.xml"
    code, _, err = _run(capsys, "convert", str(h), str(c), "--to", "caviar", "-q")
    assert code == 0 and err == ""
    code, out, _ = _run(capsys, "stats", str(c), "--json")
    assert json.loads(out)["objects"] == 535


def test_convert_errors(tmp_path, capsys):
    src = tmp_path / "a.txt"
    src.write_text("1,1,0,0,1,1\n")
    code, _, err = _run(capsys, "convert", str(src), str(tmp_path / "out.dat"))
    assert code == 1 and "out.dat" in err and "format" in err
    code, _, _ = _run(capsys, "convert", str(src), str(tmp_path / "o.xml"), "--to", "nope")
    assert code == 2
    code, _, err = _run(capsys, "stats", str(tmp_path / "missing.xml"))
    assert code == 1 and "missing.xml" in err


def test_an_unknown_format_names_the_option_stats_and_convert_take(tmp_path, capsys):
    # they said 'give it with --format', an option stats and convert refuse (exit 2)
    src = tmp_path / "x.dat"
    src.write_text("")  # an empty MOT file: no content to tell its format by
    for argv in (["stats", str(src)], ["convert", str(src), str(tmp_path / "y.xml")]):
        code, _, err = _run(capsys, *argv)
        assert code == 1 and f"{src}: cannot tell its format" in err, argv
        assert "give it with --from (one of " in err and "--format" not in err, argv
        assert _run(capsys, *argv, "--from", "mot")[0] == 0, argv
    code, _, err = _run(capsys, "review", str(src))
    assert code == 1 and "give it with --format (one of " in err  # review's option


def test_validate_exit_codes_and_messages(tmp_path, capsys):
    good = tmp_path / "ok.txt"
    good.write_text("1,1,0,0,1,1\n2,1,1,0,1,1\n")
    code, out, _ = _run(capsys, "validate", str(good))
    assert code == 0 and "valid" in out
    bad = tmp_path / "bad.xml"
    bad.write_bytes(b'<?xml version="1.0"?>\n<hmtt version="1">\n'
                    b'<sequence name="" width="0" height="0" fps="0.0" first_frame="0" n_frames="2"/>\n'
                    b'<targets/>\n<frames>\n<frame number="5">\n'
                    b'<record target="3" kind="single" source="manual" keyframe="1" visible="1" '
                    b'occluded="0"><box x="0" y="0" w="-1" h="1"/></record>\n'
                    b'</frame>\n</frames>\n<events/>\n</hmtt>\n')
    code, out, err = _run(capsys, "validate", str(bad))
    assert code == 1
    assert f"{bad}:7: <record>" in err and "undeclared" in err
    assert f"{bad}:6: <frame>" in err and "outside the sequence range 0..1" in err
    assert "negative box size" in err and "INVALID (3 problems)" in err
    code, out, _ = _run(capsys, "validate", str(bad), "--json")
    got = json.loads(out)
    assert code == 1 and got["valid"] is False and len(got["problems"]) == 3
    assert {p["line"] for p in got["problems"]} == {6, 7}


def test_unsafe_xml_is_refused(tmp_path, capsys):
    p = tmp_path / "x.xml"
    p.write_bytes(b'<!DOCTYPE d [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n<dataset name="&e;"/>')
    code, _, err = _run(capsys, "stats", str(p), "--from", "caviar")
    assert code == 1 and "entity" in err and "root:" not in err
    code, out, err = _run(capsys, "validate", str(p))
    assert code == 1 and "entity" in err


FORMATS_AND_NAMES = {"hmtt": "a.xml", "caviar": "a.caviar.xml", "pets": "a.pets.xml",
                     "mot": "a.txt", "cvat": "a.cvat.xml"}


@pytest.mark.parametrize("src", sorted(FORMATS_AND_NAMES))
@pytest.mark.parametrize("dst", sorted(FORMATS_AND_NAMES))
def test_convert_every_pair_keeps_single_target_boxes(tmp_path, capsys, src, dst):
    from hmtt.annotations import Annotation, Kind, SequenceInfo, Target, TargetRecord
    from hmtt.datasets.formats import load_annotation, save_annotation
    from hmtt.geometry import Box

    ann = Annotation(sequence=SequenceInfo(name="pair", first_frame=1, n_frames=4),
                     targets=(Target(1, label="person"), Target(2, label="person"),
                              Target(0, Kind.GROUP, members=(1, 2))),
                     records=(TargetRecord(1, 1, box=Box(10, 20, 30, 40)),
                              TargetRecord(2, 1, box=Box(12, 20, 30, 40)),
                              TargetRecord(2, 2, box=Box(50.5, 20, 30, 41)),
                              TargetRecord(2, 0, kind=Kind.GROUP, box=Box(10, 20, 71, 41))))
    a = tmp_path / ("in-" + FORMATS_AND_NAMES[src])
    save_annotation(ann, a, src)
    b = tmp_path / ("out-" + FORMATS_AND_NAMES[dst])
    code, _, err = _run(capsys, "convert", str(a), str(b))
    assert code == 0, err
    assert ("group" in err) == (dst in ("pets", "mot", "cvat") and src in ("hmtt", "caviar"))
    back = load_annotation(b)
    boxes = sorted(r.box.xywh for r in back.records if r.kind == Kind.SINGLE)
    assert boxes == [(10, 20, 30, 40), (12, 20, 30, 40), (50.5, 20, 30, 41)]
    code, _, err = _run(capsys, "validate", str(b))
    assert code == 0, err


def test_render_a_mot_file_on_a_zero_based_folder_draws_on_the_right_frames(tmp_path, capsys):
    # A MOTChallenge file numbers the first image 1; a synth folder numbers it 0. The box of
    # MOT frame k + 1 must be drawn on image k (it used to land one image late).
    import cv2
    import numpy as np

    from hmtt.cli.data import main as data

    scene = tmp_path / "scene"
    assert data(["synth", "groups", "--out", str(scene), "--frames", "3", "--quiet"]) == 0
    mot = tmp_path / "one_box.txt"
    mot.write_text("1,5,200,150,40,30,1,1,1\n")  # a single box on the first image only
    out = tmp_path / "p"
    code, _, err = _run(capsys, "render", str(mot), "--sequence", str(scene), "--out",
                        str(out), "--quiet")
    assert code == 0 and "renumbered by -1" in err
    frames = sorted((scene / "frames").iterdir())
    changed = []
    for k in range(3):
        drawn = cv2.imread(str(out / f"frame_{k:06d}.png"))
        raw = cv2.imread(str(frames[k]))
        changed.append(int(np.any(drawn != raw, axis=2)[145:185, 195:245].sum()))
    assert changed[0] > 50 and changed[1] == 0 and changed[2] == 0, changed


def test_convert_does_not_create_a_missing_output_folder(tmp_path, capsys):
    src = tmp_path / "a.txt"
    src.write_text("1,1,0,0,1,1\n")
    for name in ("x.xml", "x.txt", "x.caviar.xml"):
        out = tmp_path / "nonexist" / name
        code, _, err = _run(capsys, "convert", str(src), str(out))
        assert code == 1
        assert f"cannot write {out}: the folder {tmp_path / 'nonexist'} does not exist" in err
        assert not (tmp_path / "nonexist").exists()


def test_render_frames_and_strip_errors(tmp_path, capsys):
    from hmtt.cli.data import main as data

    scene = tmp_path / "scene"
    assert data(["synth", "groups", "--out", str(scene), "--frames", "4", "--quiet"]) == 0
    mot = tmp_path / "one_box.txt"
    mot.write_text("1,5,200,150,40,30,1,-1,-1\n2,5,201,150,40,30,1,-1,-1\n")
    out = tmp_path / "p"
    # FIRST-LAST as every other hmtt-annotate command takes it, and FIRST:LAST
    for frames in ("1-2", "1:2"):
        code, text, err = _run(capsys, "render", str(mot), "--sequence", str(scene), "--out",
                               str(out), "--frames", frames, "--json", "-q")
        assert code == 0, err
        assert (json.loads(text)["first"], json.loads(text)["last"]) == (1, 2)
    code, _, err = _run(capsys, "render", str(mot), "--sequence", str(scene), "--out", str(out),
                        "--strip", "99", "-q")
    assert code == 1 and f"{mot}: --strip 99: no target 99 (known target ids: 5)" in err
    code, _, err = _run(capsys, "render", str(mot), "--sequence", str(scene), "--out", str(out),
                        "--frames", "3-3", "--strip", "5", "-q")
    assert code == 1 and f"{mot}: target 5 has no record in frames 3:3" in err


def test_render_into_a_file_is_refused_before_anything_is_read(tmp_path, capsys, monkeypatch):
    # it failed after reading the annotation and the sequence with a raw "[Errno 17] File
    # exists"
    import hmtt.datasets
    import hmtt.datasets.formats

    def never(*a, **k):
        raise AssertionError("read an input")

    monkeypatch.setattr(hmtt.datasets.formats, "load_annotation", never)
    monkeypatch.setattr(hmtt.datasets, "open_sequence", never)
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for out in (afile, afile / "sub"):
        code, _, err = _run(capsys, "render", str(tmp_path / "gt.xml"), "--sequence",
                            "synth:groups:0:64x64:2", "--out", str(out), "-q")
        assert code == 1, out
        assert f"error: --out {out}: " in err and "not a folder" in err and "Errno" not in err
    assert afile.read_text() == "keep"


def test_render_leaves_a_tracks_xml_low_level_tracks_out_unless_asked(tmp_path, capsys):
    # hmtt-track's tracks.xml holds its LLTs as targets marked level=llt (with_low_level):
    # other views of the tracked people, which render drew as more people
    from hmtt.annotations import Annotation, SequenceInfo, Target, TargetRecord
    from hmtt.datasets.formats import save_annotation
    from hmtt.geometry import Box
    from hmtt.pipeline import LLT_ID_OFFSET, with_low_level

    info = SequenceInfo("s", 64, 64, 25.0, 0, 2)
    hlt = Annotation(info, targets=(Target(1),),
                     records=(TargetRecord(0, 1, box=Box(4, 4, 12, 20)),))
    llt = Annotation(info, targets=(Target(LLT_ID_OFFSET + 1),),
                     records=(TargetRecord(0, LLT_ID_OFFSET + 1, box=Box(36, 30, 12, 20)),))
    tracks, people = tmp_path / "tracks.xml", tmp_path / "people.xml"
    save_annotation(with_low_level(hlt, llt), tracks, format="hmtt")
    save_annotation(hlt, people, format="hmtt")

    def png(path, *extra):
        out = tmp_path / f"p{len(list(tmp_path.iterdir()))}"
        code, _, err = _run(capsys, "render", str(path), "--sequence", "synth:groups:0:64x64:2",
                            "--frames", "0", "--out", str(out), *extra)
        assert code == 0, err
        return (out / "frame_000000.png").read_bytes(), err

    want, _ = png(people)
    got, err = png(tracks)
    assert got == want
    assert "1 low-level track(s) (targets marked level=llt) left out" in err
    assert "--low-level" in err
    drawn, err = png(tracks, "--low-level")
    assert drawn != want and "left out" not in err
    _, err = png(tracks, "-q")
    assert err == ""
