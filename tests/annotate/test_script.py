"""The edit-command language: parsing, errors naming the line, canonical text, applying."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hmtt.annotate import edits
from hmtt.annotate.script import (COMMANDS, EditContext, apply_commands, parse_line,
                                  parse_script)
from hmtt.annotations import EventKind, Kind
from hmtt.errors import AnnotationError, FormatError
from hmtt.geometry import Box, Ellipse, Polygon

SCRIPT = """\
# repair session
swap 1 2 6          # id switch at 6
set-region 1 12 ellipse 50 60 40 20 90
set-region 2 12 box 10 20 30 40
occlude 1 3-4 --region "0,0 5,0 5,5" --region '1,1 2,1 2,2'
set-part 1 12 head 50 42.5

event add exiting 9 --targets 1 --attr reason=door
relabel 2 "a child"
"""


def test_parse_and_apply(small):
    cmds = parse_script(SCRIPT, source="fix.txt")
    assert [c.name for c in cmds] == ["swap", "set-region", "set-region", "occlude", "set-part",
                                      "event add", "relabel"]
    assert [c.line for c in cmds] == [2, 3, 4, 5, 6, 8, 9]
    out = apply_commands(small, cmds, EditContext())
    ref = edits.swap(small, 1, 2, 6)
    ref = edits.set_region(ref, 1, 12, ellipse=Ellipse(50, 60, 40, 20, math.pi / 2))
    ref = edits.set_region(ref, 2, 12, box=Box(10, 20, 30, 40))
    ref = edits.set_occluded(ref, 1, (3, 4), regions=[Polygon(((0, 0), (5, 0), (5, 5))),
                                                      Polygon(((1, 1), (2, 1), (2, 2)))])
    ref = edits.set_part(ref, 1, 12, "head", 50, 42.5)
    from hmtt.annotations import Event
    ref = edits.add_event(ref, Event(EventKind.EXITING, 9, (1,), attributes=(("reason", "door"),)))
    ref = edits.relabel(ref, 2, "a child")
    assert out == ref


def test_canonical_text_reparses_to_the_same_command():
    for line in SCRIPT.splitlines():
        c = parse_line(line)
        if c is None:
            continue
        again = parse_line(c.text())
        assert again.values == c.values and again.text() == c.text()
    assert parse_line("swap 1 2 6   # x").text() == "swap 1 2 6"
    assert parse_line("relabel 2 'a child'").text() == "relabel 2 'a child'"


@pytest.mark.parametrize("line, message", [
    ("frobnicate 1", "unknown command 'frobnicate'"),
    ("swap 1 2", "missing FRAME"),
    ("swap 1 two 3", "swap: b: expected an integer. Got 'two'"),
    ("swap 1 2 3 4", "unexpected word"),
    ("swap 1 2 3 --til 5", "unknown option --til"),
    ("set-region 1 3 box 1 2 3", "box needs 4 values"),
    ("set-region 1 3 box 1 2 0 3", "w > 0"),
    ("set-region 1 3 circle 1 2 3", "expected one of ellipse, box, polygon, mask"),
    ("set-region 1 3 polygon 1,2 3,4", "at least 3 points"),
    ("delete 1 9-3", "ends before it starts"),
    ("event add party 3", "unknown event kind 'party'"),
    ("event remove", "select the event"),
    ("occlude 1 3 --region", "needs a value"),
    ("relabel 1 'unclosed", "cannot split the line"),
])
def test_parse_errors_name_the_line(line, message):
    with pytest.raises(FormatError) as info:
        parse_script("# header\n\n" + line + "\n", source="edits.txt")
    assert str(info.value).startswith("edits.txt, line 3: ")
    assert message in str(info.value)


def test_apply_error_names_line_and_command(small):
    cmds = parse_script("swap 1 2 3\nmerge 1 2\n", source="s.txt")
    with pytest.raises(AnnotationError, match=r"s.txt, line 2 \(merge 1 2\): cannot merge "
                                              r"target 2 into 1: both have records"):
        apply_commands(small, cmds, EditContext())


def test_frame_ranges():
    from hmtt.annotate.script import parse_frames

    assert parse_frames("12") == (12, 12)
    assert parse_frames("12-20") == parse_frames("12:20") == (12, 20)
    for bad in ("-3", "a-b", "5-", "3:1"):
        with pytest.raises(AnnotationError):
            parse_frames(bad)


def test_mask_png_relative_to_base_dir(small, tmp_path):
    img = np.zeros((150, 200), np.uint8)
    img[30:36, 20:24] = 255
    cv2.imwrite(str(tmp_path / "m1.png"), img)
    out = apply_commands(small, parse_script("set-region 1 3 mask m1.png"),
                         EditContext(base_dir=tmp_path))
    r = out.records_at(3, Kind.SINGLE)[0]
    assert r.box == Box(20, 30, 4, 6) and r.mask_file == "m1.png"
    crop = np.full((6, 4), 255, np.uint8)
    cv2.imwrite(str(tmp_path / "crop.png"), crop)
    out = apply_commands(small, parse_script("set-region 1 3 mask crop.png 20 30"),
                         EditContext(base_dir=tmp_path))
    assert out.records_at(3, Kind.SINGLE)[0].box == Box(20, 30, 4, 6)
    with pytest.raises(AnnotationError, match="mask file not found"):
        apply_commands(small, parse_script("set-region 1 3 mask nope.png"),
                       EditContext(base_dir=tmp_path))


def test_event_edit_and_group_kind(small):
    out = apply_commands(small, parse_script(
        "event edit grouping --frame 4 --set-frame 5 --set-end 7 --set-attr who=me\n"
        "relabel 0 crowd --kind group\n"), EditContext())
    e = [e for e in out.events if e.kind == EventKind.GROUPING][0]
    assert (e.frame, e.end_frame, e.attributes) == (5, 7, (("who", "me"),))
    assert out.target(0, Kind.GROUP).label == "crowd"


def test_every_command_has_help_and_usage():
    for name, spec in COMMANDS.items():
        assert spec.help and spec.usage().startswith(name)
        for a in spec.args:
            assert a.help, (name, a.name)
