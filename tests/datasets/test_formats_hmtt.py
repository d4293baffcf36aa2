"""Canonical hmtt XML: lossless, exact floats, deterministic bytes, XSD-checked, located
errors; hmtt.datasets.validate's semantic checks."""

from __future__ import annotations

import math

import pytest

from hmtt.annotations import (Annotation, Event, EventKind, Kind, Provenance, SequenceInfo,
                              Source, Target, TargetRecord)
from hmtt.datasets.formats import detect_format, hmtt_xml, load_annotation, save_annotation
from hmtt.datasets.validate import check_annotation, validate
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import AnnotationError, FormatError
from hmtt.geometry import Box, Ellipse, Polygon


def full_annotation() -> Annotation:
    """Every field of hmtt.annotations used at least once."""
    tri = Polygon(((1.0, 2.0), (5.5, 2.0), (3.0, 7.25)))
    return Annotation(
        sequence=SequenceInfo(name="scene-α", width=384, height=288, fps=25.0, first_frame=0,
                              n_frames=10),
        targets=(Target(1, label="person", attributes=(("colour", "red"),)),
                 Target(2, label="person"),
                 Target(0, Kind.GROUP, label="pair", members=(1, 2))),
        records=(
            TargetRecord(0, 1, ellipse=Ellipse(10.0, 20.0, 30.0, 12.0, 1.2345678901234567),
                         box=Box(4.0, 5.0, 12.0, 30.0), contour=tri, mask_file="masks/0_1.png",
                         occluded=True, occluded_regions=(tri, Polygon(((0, 0), (1, 0), (1, 1)))),
                         parts=(("head", 10.0, 6.0), ("feet", 10.0, 34.0)), keyframe=False,
                         source=Source.INTERPOLATED, confidence=0.1 + 0.2,
                         attributes=(("note", 'quote " & <tag>\nline'),)),
            TargetRecord(0, 2, box=Box(-3.5, 1e-7, 0.0, 2.0), visible=False,
                         source=Source.SYNTHETIC),
            TargetRecord(0, 0, kind=Kind.GROUP, box=Box(0, 0, 40, 40), members=(1, 2)),
            TargetRecord(1, 0, kind=Kind.GROUP, box=Box(0, 0, 40, 40), members=()),
            TargetRecord(3, 1, mask_file="m.png", source=Source.TRACKER, confidence=-0.0),
        ),
        events=(Event(EventKind.GROUPING, 0, targets=(1,), partners=(2,), group=0),
                Event(EventKind.OCCLUDED, 1, targets=(1,), end_frame=3,
                      attributes=(("by", "2"),))),
        provenance=Provenance("hmtt-synth", "0.1.0", (("seed", "7"), ("scenario", "groups"))),
        attributes=(("licence", "CC BY-SA"),),
    )


def test_everything_round_trips_exactly(tmp_path):
    ann = full_annotation()
    p = tmp_path / "gt.xml"
    assert save_annotation(ann, p) == []
    assert detect_format(p) == "hmtt"
    back = load_annotation(p)
    assert back == ann
    r = back.records_at(0, Kind.SINGLE)[0]
    assert r.confidence == 0.1 + 0.2 == 0.30000000000000004  # repr: exact
    assert r.ellipse.angle == 1.2345678901234567
    assert back.records_at(1, Kind.GROUP)[0].members == ()  # empty, not None
    assert back.records_at(0, Kind.GROUP)[0].members == (1, 2)
    assert back.track(1)[-1].confidence == 0.0 and math.copysign(1, back.track(1)[-1].confidence) < 0


def test_output_is_deterministic_and_canonical(tmp_path):
    ann = full_annotation()
    a, b = tmp_path / "a.xml", tmp_path / "b.xml"
    save_annotation(ann, a)
    save_annotation(load_annotation(a), b)
    assert a.read_bytes() == b.read_bytes()
    text = a.read_text(encoding="utf-8")
    assert text.startswith("<?xml version='1.0' encoding='UTF-8'?>\n<hmtt version=\"1\">")
    assert 'confidence="0.30000000000000004"' in text
    assert '<ellipse cx="10.0" cy="20.0" major="30.0" minor="12.0" angle="1.2345678901234567"/>' in text
    assert 'points="1.0,2.0 5.5,2.0 3.0,7.25"' in text


def test_writer_is_atomic_on_failure(tmp_path):
    p = tmp_path / "gt.xml"
    save_annotation(full_annotation(), p)
    before = p.read_bytes()
    bad = full_annotation().replace(attributes=(("ctl", "bell\x07"),))
    with pytest.raises(AnnotationError):
        save_annotation(bad, p)
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["gt.xml"]  # no temporary left


@pytest.mark.parametrize("frame, tid", [(3, 2 ** 31), (2 ** 31, 99), (-(2 ** 31) - 1, 99)])
def test_ids_and_frames_beyond_xs_int_are_refused_before_writing(tmp_path, frame, tid):
    # the schema's xs:int: writing 2**31 gave a file hmtt's own reader rejects
    p = tmp_path / "gt.xml"
    save_annotation(full_annotation(), p)
    before = p.read_bytes()
    rec = TargetRecord(frame=frame, target_id=tid, kind=Kind.SINGLE, box=Box(0, 0, 2, 2))
    big = full_annotation().replace(records=(*full_annotation().records, rec))
    with pytest.raises(AnnotationError, match=r"xs:int") as ei:
        save_annotation(big, p)
    assert str(frame if tid == 99 else tid) in str(ei.value)
    assert p.read_bytes() == before
    # the extreme values themselves are written and read back
    ok = full_annotation().replace(records=(*full_annotation().records, TargetRecord(
        frame=2 ** 31 - 1, target_id=2 ** 31 - 1, kind=Kind.SINGLE, box=Box(0, 0, 2, 2))))
    save_annotation(ok, p)
    assert load_annotation(p).records == ok.records


def _doc(body: str, seq: str = '<sequence name="s" width="10" height="10" fps="25.0" '
                               'first_frame="0" n_frames="5"/>') -> bytes:
    return (f'<?xml version="1.0"?>\n<hmtt version="1">\n{seq}\n{body}\n</hmtt>\n').encode()


GOOD_TARGETS = '<targets>\n<target id="1" kind="single" label=""/>\n</targets>'
REC = '<record target="1" kind="single" source="manual" keyframe="1" visible="1" occluded="0">'


@pytest.mark.parametrize("body, line, element, words", [
    (GOOD_TARGETS + '\n<frames>\n<frame number="0">\n'
     '<record target="1" kind="triple" source="manual" keyframe="1" visible="1" occluded="0">'
     '<box x="0" y="0" w="1" h="1"/></record>\n</frame>\n</frames>\n<events/>',
     9, "record", "schema"),
    (GOOD_TARGETS + f'\n<frames>\n<frame number="0">\n{REC}\n<box x="0" y="0" w="-1" h="1"/>'
     '\n</record>\n</frame>\n</frames>\n<events/>', 10, "box", "w >= 0"),
    (GOOD_TARGETS + f'\n<frames>\n<frame number="0">\n{REC}\n<box x="NaN" y="0" w="1" h="1"/>'
     '\n</record>\n</frame>\n</frames>\n<events/>', 10, "box", "finite"),
    (GOOD_TARGETS + f'\n<frames>\n<frame number="0">\n{REC}\n</record>\n</frame>\n</frames>'
     '\n<events/>', 9, "record", "needs a region"),
    (GOOD_TARGETS + f'\n<frames>\n<frame number="0">\n{REC}\n<contour points="1,2 3"/>'
     '\n</record>\n</frame>\n</frames>\n<events/>', 10, "contour", "schema"),
    ('<targets>\n<target id="1" kind="single" label=""/>\n<target id="1" kind="single" '
     'label=""/>\n</targets>\n<frames/>\n<events/>', 6, "target", "declared twice"),
])
def test_malformed_hmtt_xml_is_located(tmp_path, body, line, element, words):
    p = tmp_path / "bad.xml"
    p.write_bytes(_doc(body))
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "hmtt")
    e = ei.value
    assert (e.path, e.line, e.element) == (str(p), line, element), str(e)
    assert words in str(e)
    problems = validate(p)
    assert problems and problems[0].line == line


def test_validate_reports_every_semantic_problem_with_lines(tmp_path):
    # line 1 <?xml, 2 <hmtt>, 3 <sequence> (see _doc)
    body = ('<targets>\n'                                                     # 4
            '<target id="1" kind="single" label=""/>\n'                       # 5
            '<target id="0" kind="group" label="" members="1 9"/>\n'          # 6
            '</targets>\n<frames>\n<frame number="0">\n'                     # 7 8 9
            f'{REC}<box x="0" y="0" w="1" h="1"/></record>\n'                 # 10
            '<record target="5" kind="single" source="manual" keyframe="1" visible="1" '
            'occluded="0"><box x="0" y="0" w="1" h="1"/></record>\n'          # 11
            '</frame>\n<frame number="7">\n'                                  # 12 13
            f'{REC}<box x="0" y="0" w="1" h="-2"/></record>\n'                # 14
            '</frame>\n</frames>\n<events>\n'                                # 15 16 17
            '<event kind="grouping" frame="0" targets="1" partners="4" group="3"/>\n'  # 18
            '</events>')
    p = tmp_path / "sem.xml"
    p.write_bytes(_doc(body))
    problems = validate(p)
    by_line = {}
    for pr in problems:
        by_line.setdefault(pr.line, []).append(pr.message)
    assert "members [9]" in by_line[6][0]
    assert "undeclared target" in by_line[11][0]
    assert any("outside the sequence range 0..4" in m for m in by_line[13])
    assert any("negative box size" in m for m in by_line[14])
    assert any("targets [4]" in m for m in by_line[18])
    assert any("group 3" in m for m in by_line[18])
    assert len(problems) == 6
    assert all(pr.path == str(p) for pr in problems)
    assert str(problems[0]).startswith(f"{p}:6: <target> ")


def test_valid_file_has_no_problems(tmp_path):
    p = tmp_path / "ok.xml"
    save_annotation(full_annotation(), p)
    assert validate(p) == []


def test_check_annotation_on_the_model():
    ann = Annotation(
        sequence=SequenceInfo(first_frame=1, n_frames=3),
        targets=(Target(4, Kind.GROUP, members=(1, 8)),),
        records=(TargetRecord(1, 1, box=Box(0, 0, 1, 1)), TargetRecord(9, 1, box=Box(0, 0, 1, 1))),
        events=(Event(EventKind.EXITING, 2, targets=(5,)),))
    msgs = [p.message for p in check_annotation(ann, "x")]
    assert any("members [8]" in m for m in msgs)
    assert any("frame 9" in m and "outside" in m for m in msgs)
    assert any("targets [5]" in m for m in msgs)
    assert len(msgs) == 3


def test_schema_is_shipped_and_rejects_wrong_root(tmp_path):
    assert hmtt_xml.schema() is hmtt_xml.schema()
    p = tmp_path / "x.xml"
    p.write_bytes(b"<other/>")
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "hmtt")
    assert ei.value.element == "other"


def test_schema_errors_lists_every_violation_and_read_reports_the_first(tmp_path):
    body = (GOOD_TARGETS + '\n<frames>\n<frame number="0">\n'                       # 4-6 7 8
            '<record target="1" kind="triple" source="manual" keyframe="1" visible="1" '
            'occluded="0"><box x="0" y="0" w="1" h="1"/></record>\n'                  # 9
            '<record target="1" kind="single" source="robot" keyframe="1" visible="1" '
            'occluded="0"><box x="0" y="0" w="1" h="1"/></record>\n'                  # 10
            '</frame>\n</frames>\n<events/>')
    p = tmp_path / "two.xml"
    p.write_bytes(_doc(body))
    errors = hmtt_xml.schema_errors(parse_xml(p))
    assert [(line, element) for _, line, element in errors] == [(9, "record"), (10, "record")]
    assert "triple" in errors[0][0] and "robot" in errors[1][0]
    assert [(pr.line, pr.element) for pr in validate(p)] == [(9, "record"), (10, "record")]
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "hmtt")
    assert (ei.value.line, ei.value.element) == (9, "record") and "triple" in str(ei.value)


def test_format_of_a_utf16_document_is_detected(tmp_path):
    # xmlsafe reads UTF-16 documents; detect_format used to fail on their wide bytes
    ann = full_annotation()
    text = hmtt_xml.to_bytes(ann).decode("utf-8").replace("encoding='UTF-8'", "encoding='UTF-16'")
    assert "encoding='UTF-16'" in text
    p = tmp_path / "wide.xml"
    p.write_bytes(text.encode("utf-16"))  # with a BOM
    assert detect_format(p) == "hmtt"
    assert load_annotation(p) == ann


@pytest.mark.parametrize("codec", ["utf-16-le", "utf-16-be", "utf-32-le", "utf-32-be"])
def test_format_of_a_wide_document_without_bom_is_detected(tmp_path, codec):
    # xmlsafe reads these (XML 1.0 appendix F: the declaration's own bytes tell); detection
    # looked at the raw bytes, found no root element and said "XML root element <None>"
    ann = full_annotation()
    text = hmtt_xml.to_bytes(ann).decode("utf-8").replace("encoding='UTF-8'",
                                                          f"encoding='{codec.upper()}'")
    p = tmp_path / "wide.xml"
    p.write_bytes(text.encode(codec))
    assert detect_format(p) == "hmtt"
    assert load_annotation(p) == ann


def test_format_detection_without_a_root_element_says_so(tmp_path):
    p = tmp_path / "x.xml"
    p.write_bytes(b'<?xml version="1.0"?>\n<!--' + b"x" * (1 << 16) + b"-->\n<hmtt/>")
    with pytest.raises(FormatError) as ei:
        load_annotation(p)
    assert ei.value.path == str(p) and "no XML root element in the first 64 KiB" in str(ei.value)
    assert "<None>" not in str(ei.value)


@pytest.mark.parametrize("head", [b'<?xml version="1.0"?>\n<!-- no end <hmtt version="1">',
                                  b'<?xml version="1.0"?>\n<!DOCTYPE hmtt', b"<?xml version"])
def test_format_detection_ends_on_an_unclosed_comment_or_declaration(tmp_path, head):
    # an unclosed <!-- after the first bytes made the root-tag scan loop forever
    # (found by test_structural_mutations_raise_only_hmtt_errors)
    from hmtt.datasets.formats import _root_tag

    assert _root_tag(head) is None
    p = tmp_path / "x.xml"
    p.write_bytes(head)
    with pytest.raises(FormatError):
        load_annotation(p)
