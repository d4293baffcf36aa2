"""CAVIAR CVML: the real CAVIARDATA1 files and feecp1gt.xml parse, keep everything through
hmtt XML, and malformed CVML fails with file/line/element."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hmtt.annotations import Annotation, Kind, Target, TargetRecord
from hmtt.datasets.formats import caviar, detect_format, hmtt_xml, load_annotation, save_annotation
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import FormatError
from hmtt.geometry import Box, Ellipse
from _shared import require

FEECP = "caviar_EnterExitCrossingPaths1front/feecp1gt.xml"


def _caviar_files(shared: Path) -> list[Path]:
    files = sorted((shared / "caviar_CAVIARDATA1_gt").glob("*/*.xml"))
    if len(files) != 30:
        pytest.skip(f"expected the 30 CAVIARDATA1 files, found {len(files)}")
    return files + [require(shared / FEECP)]


# An independent reading of CVML by regular expressions (no lxml, no hmtt code): every
# object/group of every frame as a canonical dict of all its content.
_FRAME_RE = re.compile(r'<frame number="(\d+)"\s*>(.*?)</frame>', re.S)
_ENTITY_RE = re.compile(r'<(object|group) id="(\d+)"\s*>(.*?)</\1>', re.S)
_ATTR_RE = re.compile(r'(\w+)="([^"]*)"')
_TEXT_RE = {tag: re.compile(rf"<{tag}>\s*([^<]*?)\s*</{tag}>")
            for tag in ("orientation", "members", "appearance")}
_BOX_RE = re.compile(r"<box\s([^>]*)/>")
_HYP_RE = re.compile(r"<hypothesis\s([^>]*)>(.*?)</hypothesis>", re.S)
_HYP_FIELD_RE = re.compile(r"<(movement|role|context|situation)([^>]*)>\s*([^<]*?)\s*</\1>")
_BODY_RE = re.compile(r"<body>(.*?)</body>", re.S)
_HEAD_RE = re.compile(r"<head\s([^>]*)/>")
_PAIR_RE = {c: re.compile(rf"<{c}>(.*?)</{c}>", re.S) for c in ("shoulders", "hands", "feet")}
_SIDE_RE = re.compile(r"<(left|right)\s([^>]*)/>")


def _first_text(tag: str, inner: str) -> str | None:
    m = _TEXT_RE[tag].search(inner)
    return m.group(1) if m else None


def _regex_entities(text: str) -> dict[tuple[int, str, int], dict]:
    out = {}
    for fnum, body in _FRAME_RE.findall(text):
        for kind, eid, inner in _ENTITY_RE.findall(body):
            d: dict = {"orientation": _first_text("orientation", inner)}
            d["box"] = {k: float(v) for k, v in _ATTR_RE.findall(_BOX_RE.search(inner).group(1))}
            d["members"] = _first_text("members", inner)
            d["appearance"] = _first_text("appearance", inner)
            hyps = []
            for hattrs, hbody in _HYP_RE.findall(inner):
                h = {"attrs": dict(_ATTR_RE.findall(hattrs)), "movement": None, "role": None,
                     "context": None, "situation": None}
                for f, fattrs, ftext in _HYP_FIELD_RE.findall(hbody):
                    if h[f] is None:  # the first one of each, as a search would find
                        h[f] = (dict(_ATTR_RE.findall(fattrs)), ftext)
                hyps.append(h)
            d["hypotheses"] = hyps
            body_m = _BODY_RE.search(inner)
            points = {}
            if body_m:
                b = body_m.group(1)
                m = _HEAD_RE.search(b)
                if m:
                    points["head"] = dict(_ATTR_RE.findall(m.group(1)))
                for cont, pair_re in _PAIR_RE.items():
                    cm = pair_re.search(b)
                    if cm:
                        for side, sattrs in _SIDE_RE.findall(cm.group(1)):
                            points[f"{cont}.{side}"] = dict(_ATTR_RE.findall(sattrs))
            d["body"] = points
            out[(int(fnum), kind, int(eid))] = d
    return out


def _independent_stats(entities: dict) -> dict:
    frames = sorted({f for f, _, _ in entities})
    return {
        "frames": len(frames),
        "first_frame": frames[0] if frames else None,
        "last_frame": frames[-1] if frames else None,
        "targets": len({i for _, k, i in entities if k == "object"}),
        "groups": len({i for _, k, i in entities if k == "group"}),
        "objects": sum(1 for _, k, _ in entities if k == "object"),
        "group_records": sum(1 for _, k, _ in entities if k == "group"),
        "events": 0,
    }


@pytest.mark.slow
def test_all_caviar_files_stats_and_round_trip_through_hmtt_xml(shared_data):
    """All 30 CAVIARDATA1 files and feecp1gt.xml: stats equal an independent regex count,
    and CAVIAR -> hmtt XML -> CAVIAR keeps every box, id, membership, orientation, label,
    appearance, hypothesis and body point (compared by the independent parser)."""
    for path in _caviar_files(shared_data):
        assert detect_format(path) == "caviar"
        data = path.read_bytes()
        original = _regex_entities(data.decode("utf-8"))
        ann = caviar.from_tree(parse_xml(data), str(path))
        assert ann.stats() == _independent_stats(original), path
        back = hmtt_xml.from_tree(parse_xml(hmtt_xml.to_bytes(ann)), "mem")
        assert back == ann, path
        rewritten = _regex_entities(caviar.to_bytes(back).decode("utf-8"))
        assert rewritten == original, path


def test_feecp_round_trip_through_files(shared_data, tmp_path):
    ann = load_annotation(require(shared_data / FEECP))
    h = tmp_path / "gt.xml"
    assert save_annotation(ann, h) == []  # hmtt XML: lossless
    assert load_annotation(h) == ann
    c = tmp_path / "gt.caviar.xml"
    assert save_annotation(load_annotation(h), c) == []
    assert detect_format(c) == "caviar"
    assert load_annotation(c) == ann
    # 383 frames listed again, the empty ones included
    assert c.read_text().count("<frame number=") == 383


def test_feecp_content_matches_the_dataset_description(shared_data):
    ann = load_annotation(require(shared_data / FEECP), "caviar")
    assert ann.sequence.name == "EnterExitCrossingPaths1front"
    assert (ann.sequence.first_frame, ann.sequence.n_frames) == (0, 383)
    assert ann.target_ids(Kind.SINGLE) == [0, 1, 2, 3]
    assert ann.target_ids(Kind.GROUP) == [0]  # group 0 and object 0 coexist
    assert ann.target(0, Kind.GROUP).members == (0, 1)
    g = ann.records_at(0, Kind.GROUP)[0]
    assert g.members == (0, 1)
    assert g.box == Box.from_centre(363, 143, 28, 63)
    o = ann.records_at(0, Kind.SINGLE)[0]
    assert o.box == Box(349.0, 112.0, 24.0, 54.0)  # xc=361 yc=139 w=24 h=54
    assert o.attribute("caviar.orientation") == "90"
    assert o.attribute("caviar.appearance") == "appear"
    assert o.attribute("caviar.role") == "walker" and ann.target(0).label == "walker"
    assert o.attribute("caviar.hypothesis.prev") == "0.0"
    assert ann.records_at(30) == ()  # frames 27-93 are empty
    assert ann.track(2)[0].frame == 94
    assert ann.track(2)[-1].frame == 374 and ann.track(3)[0].frame == 180


def test_body_parts_and_box_attribute_order(shared_data):
    path = require(shared_data / "caviar_CAVIARDATA1_gt/20-Meet_WalkTogether2/mwt2gt.xml")
    ann = load_annotation(path)
    r = ann.records_at(0, Kind.SINGLE)[0]
    # <box h="51" w="60" xc="168" yc="117"/>: attributes in the other order
    assert r.box == Box(138.0, 91.5, 60.0, 51.0)
    assert r.head == (152.0, 112.0)
    assert r.part("right_shoulder") == (153.0, 126.0)
    assert r.part("left_hand") == (148.0, 96.0)
    assert r.part("right_foot") == (189.0, 139.0) and r.part("left_foot") == (193.0, 131.0)
    assert r.feet == (191.0, 135.0)  # derived: mean of the two feet
    assert r.attribute("caviar.body.head.gaze") == "0"
    assert r.attribute("caviar.body.head.size") == "6"
    assert r.attribute("caviar.body.left_foot.size") == "5"
    assert r.attribute("caviar.body.right_shoulder.occluded") == "no"


CRLF_DOC = (
    '<?xml version="1.0" encoding="UTF-8"?><dataset name="t">\r\n'
    '<frame number="3">\r\n<objectlist>\r\n'
    '<object id="7">\r\n<orientation>12</orientation>\r\n'
    '<box h="10" w="4" xc="20.5" yc="30"/>\r\n'
    '<appearance>occluded</appearance>\r\n'
    '<hypothesislist>\r\n<hypothesis evaluation="1.0" id="1" prev="1.0">\r\n'
    '<movement evaluation="1.0">walking</movement>\r\n<role evaluation="1.0">walker</role>\r\n'
    '<context evaluation="1.0">walking</context>\r\n'
    '<situation evaluation="1.0">moving</situation>\r\n'
    '</hypothesis>\r\n</hypothesislist>\r\n</object>\r\n</objectlist>\r\n'
    '<grouplist/>\r\n</frame>\r\n</dataset>\r\n')


def test_crlf_and_occluded_appearance(tmp_path):
    p = tmp_path / "crlf.xml"
    p.write_bytes(CRLF_DOC.encode())
    ann = load_annotation(p)
    (r,) = ann.records
    assert (r.frame, r.target_id, r.kind) == (3, 7, Kind.SINGLE)
    assert r.box == Box(18.5, 25.0, 4.0, 10.0)
    assert r.occluded and r.attribute("caviar.appearance") == "occluded"
    assert ann.sequence.first_frame == 0 and ann.sequence.n_frames == 4  # CAVIAR frames from 0


def _doc(obj: str) -> bytes:
    return (f'<dataset name="t">\n<frame number="0">\n<objectlist>\n{obj}\n</objectlist>\n'
            '<grouplist/>\n</frame>\n</dataset>\n').encode()


@pytest.mark.parametrize("obj, line, element, words", [
    ('<object id="1">\n<orientation>0</orientation>\n</object>', 4, "object", "no <box>"),
    ('<object id="1">\n<box xc="1" yc="1" w="-4" h="2"/>\n</object>', 5, "box", "w must be >= 0"),
    ('<object id="1">\n<box xc="1" yc="nan" w="4" h="2"/>\n</object>', 5, "box", "finite"),
    ('<object id="1">\n<orientation>nan</orientation>\n<box xc="1" yc="1" w="4" h="2"/>\n'
     '</object>', 5, "orientation", "orientation must be finite"),
    ('<object id="x">\n<box xc="1" yc="1" w="4" h="2"/>\n</object>', 4, "object", "integer"),
    ('<object id="1">\n<box xc="1" yc="1" w="4"/>\n</object>', 5, "box", "missing h"),
    ('<object id="1">\n<box xc="1" yc="1" w="4" h="2"/>\n<hat/>\n</object>', 6, "hat",
     "unexpected"),
    ('<object id="1">\n<box xc="1" yc="1" w="4" h="2"/>\n<appearance>gone</appearance>\n'
     '</object>', 6, "appearance", "appearance must be"),
    ('<object id="1"><box xc="1" yc="1" w="4" h="2"/></object>\n'
     '<object id="1"><box xc="1" yc="1" w="4" h="2"/></object>', 5, "object", "twice"),
])
def test_malformed_cvml_names_file_line_element(tmp_path, obj, line, element, words):
    p = tmp_path / "bad.xml"
    p.write_bytes(_doc(obj))
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "caviar")
    e = ei.value
    assert (e.path, e.line, e.element) == (str(p), line, element)
    assert words in str(e)


def test_bad_group_members(tmp_path):
    p = tmp_path / "bad.xml"
    p.write_bytes(b'<dataset name="t">\n<frame number="0">\n<objectlist/>\n<grouplist>\n'
                  b'<group id="0"><box xc="1" yc="1" w="4" h="2"/>\n'
                  b'<members>0;one</members></group>\n</grouplist>\n</frame>\n</dataset>\n')
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "caviar")
    assert ei.value.line == 6 and ei.value.element == "members"


def test_comments_and_processing_instructions_inside_text_elements_are_skipped(tmp_path):
    # el.text stops at the first comment or PI: <members><!-- c -->0,1</members> read as
    # no members at all, <movement><?pi?>walking</movement> as an empty movement
    plain = tmp_path / "plain.xml"
    plain.write_bytes(CRLF_DOC.encode())
    noisy = tmp_path / "noisy.xml"
    noisy.write_bytes(CRLF_DOC.replace("<orientation>12", "<orientation><!-- deg -->12")
                      .replace(">occluded<", "><?editor x?>occluded<")
                      .replace(">walking</movement>", "><!-- m -->walk<!-- n -->ing</movement>")
                      .encode())
    assert load_annotation(noisy, "caviar") == load_annotation(plain, "caviar")
    group = (b'<dataset name="t">\n<frame number="0">\n<objectlist/>\n<grouplist>\n'
             b'<group id="0"><box xc="1" yc="1" w="4" h="2"/>\n'
             b'<members><!-- the pair -->0,1</members></group>\n</grouplist>\n</frame>\n'
             b'</dataset>\n')
    p = tmp_path / "group.xml"
    p.write_bytes(group)
    (r,) = load_annotation(p, "caviar").records
    assert r.members == (0, 1)


def test_an_element_inside_a_text_element_is_refused(tmp_path):
    # an XInclude (never expanded) or any other element where CVML has text
    p = tmp_path / "xi.xml"
    p.write_bytes(_doc('<object id="1">\n<box xc="1" yc="1" w="4" h="2"/>\n<appearance>'
                       '<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="a.txt" '
                       'parse="text"/>visible</appearance>\n</object>'))
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "caviar")
    assert (ei.value.path, ei.value.line) == (str(p), 6)
    assert "text only" in str(ei.value) and "appearance" in str(ei.value)


def test_writing_a_non_caviar_annotation_derives_appearance_and_warns(tmp_path):
    ann = Annotation(
        targets=(Target(1, label="walker"), Target(5, Kind.GROUP, members=(1, 2))),
        records=(
            TargetRecord(0, 1, box=Box(0, 0, 4, 8)),
            TargetRecord(1, 1, ellipse=Ellipse(10, 10, 8, 4, 1.5707963267948966), occluded=True),
            TargetRecord(2, 1, box=Box(2, 0, 4, 8), parts=(("feet", 4.0, 8.0),)),
            TargetRecord(2, 2, box=Box(20, 0, 4, 8)),
            TargetRecord(2, 5, kind=Kind.GROUP, box=Box(0, 0, 30, 8)),
        ))
    p = tmp_path / "out.xml"
    dropped = save_annotation(ann, p, "caviar")
    assert any("derived" in d for d in dropped)
    assert any("feet" in d for d in dropped)
    back = load_annotation(p, "caviar")
    apps = [r.attribute("caviar.appearance") for r in back.track(1)]
    assert apps == ["appear", "occluded", "disappear"]
    assert back.track(1)[1].attribute("caviar.orientation") == "90"
    assert back.track(1)[1].box == Ellipse(10, 10, 8, 4, 1.5707963267948966).bounding_box()
    assert back.records_at(2, Kind.GROUP)[0].members == (1, 2)
    assert back.track(1)[0].attribute("caviar.role") == "walker"
    assert back.track(2)[0].attribute("caviar.role") == "none"


def test_caviar_module_api_bytes_are_deterministic(shared_data):
    ann = caviar.read(require(shared_data / FEECP))
    assert caviar.to_bytes(ann) == caviar.to_bytes(ann)
    assert hmtt_xml.to_bytes(ann) == hmtt_xml.to_bytes(caviar.read(require(shared_data / FEECP)))


def test_mot_frames_become_caviar_and_pets_frames_from_0_and_back(tmp_path):
    from hmtt.datasets.formats import mot, pets

    text = "1,4,10,20,8,16,1,1,1\n3,4,12,20,8,16,1,1,1\n"
    ann = mot.parse_text(text, "gt.txt")  # MOT frame 1 is the sequence's first image
    for module, name in ((caviar, "CAVIAR"), (pets, "PETS")):
        assert f"the original frame numbers (frame 1 is written as {name} frame 0)" in \
            module.losses(ann)
        back = module.from_tree(parse_xml(module.to_bytes(ann)), "mem")
        assert [r.frame for r in back.records] == [0, 2]  # image 1 of 3 is frame 0
        assert back.sequence.first_frame == 0
        assert mot.to_text(back) == mot.to_text(ann)  # and back to MOT frames 1 and 3
    # a CAVIAR file listing frames from 5 annotates frames 5.. of a sequence from 0
    from hmtt.annotations import SequenceInfo

    part = Annotation(SequenceInfo(first_frame=0), records=(
        TargetRecord(5, 4, box=Box(10, 20, 8, 16)), TargetRecord(6, 4, box=Box(12, 20, 8, 16))))
    doc = caviar.to_bytes(part)
    assert re.findall(rb'<frame number="(\d+)"', doc) == [b"5", b"6"]
    late = caviar.from_tree(parse_xml(doc), "mem")
    assert (late.sequence.first_frame, late.sequence.n_frames) == (0, 7)
    assert [ln.split(",")[0] for ln in mot.to_text(late).splitlines()] == ["6", "7"]
