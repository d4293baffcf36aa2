"""CVAT for video 1.1: tracks with boxes/polygons, outside/occluded/keyframe, lossless
import/export."""

from __future__ import annotations

import re

import numpy as np
import pytest

from hmtt.annotations import Annotation, Kind, SequenceInfo, Source, Target, TargetRecord
from hmtt.datasets.formats import cvat, detect_format, load_annotation, save_annotation
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import FormatError
from hmtt.geometry import Box, Polygon

CVAT = b"""<?xml version="1.0" encoding="utf-8"?>
<annotations>
  <version>1.1</version>
  <meta>
    <task>
      <id>12</id>
      <name>walkers</name>
      <size>10</size>
      <mode>interpolation</mode>
      <overlap>5</overlap>
      <start_frame>0</start_frame>
      <stop_frame>9</stop_frame>
      <created>2024-01-01 00:00:00</created>
      <labels>
        <label><name>person</name><attributes/></label>
        <label><name>bag</name></label>
      </labels>
      <original_size><width>384</width><height>288</height></original_size>
    </task>
    <dumped>2024-01-02 00:00:00</dumped>
  </meta>
  <track id="0" label="person" source="manual">
    <box frame="0" outside="0" occluded="0" keyframe="1" xtl="10.00" ytl="20.00" xbr="30.00" ybr="80.00" z_order="0">
      <attribute name="pose">walking</attribute>
    </box>
    <box frame="1" outside="0" occluded="0" keyframe="0" xtl="12.50" ytl="20.50" xbr="32.50" ybr="80.50" z_order="0">
      <attribute name="pose">walking</attribute>
    </box>
    <box frame="2" outside="0" occluded="0" keyframe="1" xtl="15.00" ytl="21.00" xbr="35.00" ybr="81.00" z_order="1">
      <attribute name="pose">standing</attribute>
    </box>
    <box frame="3" outside="1" occluded="0" keyframe="1" xtl="15.00" ytl="21.00" xbr="35.00" ybr="81.00" z_order="1">
      <attribute name="pose">standing</attribute>
    </box>
    <box frame="6" outside="0" occluded="0" keyframe="1" xtl="40.25" ytl="21.00" xbr="60.00" ybr="81.00" z_order="0">
      <attribute name="pose">walking</attribute>
    </box>
    <box frame="7" outside="1" occluded="0" keyframe="1" xtl="40.25" ytl="21.00" xbr="60.00" ybr="81.00" z_order="0">
      <attribute name="pose">walking</attribute>
    </box>
  </track>
  <track id="4" label="bag" source="auto" group_id="2">
    <polygon frame="2" outside="0" occluded="0" keyframe="1" points="1.00,2.00;5.00,2.00;3.00,6.50" z_order="0">
    </polygon>
    <polygon frame="3" outside="0" occluded="1" keyframe="1" points="2.00,2.00;6.00,2.00;4.00,6.50" z_order="0">
    </polygon>
    <polygon frame="4" outside="1" occluded="0" keyframe="1" points="2.00,2.00;6.00,2.00;4.00,6.50" z_order="0">
    </polygon>
  </track>
</annotations>
"""

_SHAPE_RE = re.compile(r'<(box|polygon) ([^>]*?)/?>')
_ATTR_RE = re.compile(r'(\w+)="([^"]*)"')


def _shapes(text: str) -> list[tuple]:
    """Independent reading of every shape: (track id, shape, attributes as numbers where
    numeric, shape attributes), by regular expressions."""
    out = []
    for tid, label, body in re.findall(r'<track id="(\d+)" label="([^"]*)"[^>]*>(.*?)</track>',
                                       text, re.S):
        for m in re.finditer(r'<(box|polygon) ([^>]*?)(/>|>(.*?)</\1>)', body, re.S):
            a = dict(_ATTR_RE.findall(m.group(2)))
            for k in ("xtl", "ytl", "xbr", "ybr"):
                if k in a:
                    a[k] = float(a[k])
            if "points" in a:
                a["points"] = tuple(tuple(float(v) for v in p.split(",")) for p in a["points"].split(";"))
            sub = tuple(re.findall(r'<attribute name="([^"]*)">([^<]*)</attribute>', m.group(4) or ""))
            out.append((int(tid), label, m.group(1), tuple(sorted(a.items())), sub))
    return sorted(out)


def test_read_cvat_video(tmp_path):
    p = tmp_path / "annotations.xml"
    p.write_bytes(CVAT)
    assert detect_format(p) == "cvat"
    ann = load_annotation(p)
    s = ann.sequence
    assert (s.name, s.width, s.height, s.first_frame, s.n_frames) == ("walkers", 384, 288, 0, 10)
    assert [r.frame for r in ann.track(0)] == [0, 1, 2, 6]  # outside frames 3 and 7: no record
    r0, r1, r2, r6 = ann.track(0)
    assert r0.box == Box(10, 20, 20, 60) and r0.keyframe and r0.source == Source.MANUAL
    assert r1.box == Box(12.5, 20.5, 20, 60)  # CVAT's interpolation between frames 0 and 2
    assert not r1.occluded and not r1.keyframe and r1.source == Source.INTERPOLATED
    assert r2.attribute("cvat.z_order") == "1" and r2.attribute("cvat.attr.pose") == "standing"
    assert r6.box == Box(40.25, 21, 19.75, 60)
    t0 = ann.target(0)
    assert t0.label == "person" and dict(t0.attributes)["cvat.outside"] == "3 7"
    t4 = ann.target(4)
    assert dict(t4.attributes) == {"cvat.source": "auto", "cvat.group_id": "2", "cvat.outside": "4"}
    b2, b3 = ann.track(4)
    assert b2.contour == Polygon(((1, 2), (5, 2), (3, 6.5))) and b2.box is None
    assert b3.occluded
    assert dict(ann.attributes)["cvat.task.overlap"] == "5"
    assert ann.stats() == {"frames": 5, "first_frame": 0, "last_frame": 6, "targets": 2,
                           "groups": 0, "objects": 6, "group_records": 0, "events": 0}


def test_export_is_lossless(tmp_path):
    p = tmp_path / "annotations.xml"
    p.write_bytes(CVAT)
    ann = load_annotation(p)
    out = tmp_path / "out.cvat.xml"
    assert save_annotation(ann, out) == []
    assert detect_format(out) == "cvat"
    assert load_annotation(out) == ann
    # every shape (outside markers included) is written back with the same values
    assert _shapes(out.read_text()) == _shapes(CVAT.decode())
    text = out.read_text()
    assert "<overlap>5</overlap>" in text and "<id>12</id>" in text
    assert "<name>bag</name>" in text and "created" not in text
    # ... and through hmtt XML as well
    h = tmp_path / "gt.xml"
    save_annotation(ann, h)
    out2 = tmp_path / "out2.cvat.xml"
    save_annotation(load_annotation(h), out2)
    assert out2.read_bytes() == out.read_bytes()


def test_outside_markers_are_derived_for_other_annotations(tmp_path):
    ann = Annotation(
        sequence=SequenceInfo(first_frame=1, n_frames=6),
        targets=(Target(3, label="person"),),
        records=(TargetRecord(1, 3, box=Box(0, 0, 2, 2)), TargetRecord(2, 3, box=Box(1, 0, 2, 2)),
                 TargetRecord(5, 3, box=Box(4, 0, 2, 2), keyframe=False,
                              source=Source.INTERPOLATED),
                 TargetRecord(6, 3, box=Box(5, 0, 2, 2))))
    out = tmp_path / "o.xml"
    dropped = save_annotation(ann, out, "cvat")
    assert any("CVAT frame 0" in d for d in dropped)
    shapes = [(a[0][1], a) for *_, a, _ in _shapes(out.read_text())]
    frames = [(dict(a)["frame"], dict(a)["outside"]) for _, a in shapes]
    # records at CVAT frames 0,1,4,5; an outside marker at 2 (gap); none after 5 (last frame)
    assert sorted(frames, key=lambda f: int(f[0])) == [("0", "0"), ("1", "0"), ("2", "1"),
                                                        ("4", "0"), ("5", "0")]
    back = load_annotation(out)
    assert [r.frame for r in back.track(3)] == [0, 1, 4, 5]
    # the record after the gap has no keyframe before it in its run: CVAT would not show it
    # unless it is one
    assert [r.keyframe for r in back.track(3)] == [True, True, True, True]
    assert any("interpolated flag of 1 records" in d for d in dropped)


@pytest.mark.parametrize("shape, words, element", [
    ('<box frame="0" outside="0" occluded="0" keyframe="1" xtl="5" ytl="0" xbr="1" ybr="1"/>',
     "reversed", "box"),
    ('<box frame="0" outside="2" occluded="0" keyframe="1" xtl="0" ytl="0" xbr="1" ybr="1"/>',
     "0 or 1", "box"),
    ('<box frame="-1" outside="0" occluded="0" keyframe="1" xtl="0" ytl="0" xbr="1" ybr="1"/>',
     ">= 0", "box"),
    ('<polygon frame="0" outside="0" occluded="0" keyframe="1" points="0,0;1,1"/>',
     "at least 3", "polygon"),
    ('<points frame="0" outside="0" occluded="0" keyframe="1" points="0,0"/>',
     "not supported", "points"),
])
def test_bad_shapes_are_located(tmp_path, shape, words, element):
    p = tmp_path / "bad.xml"
    p.write_bytes(f'<annotations>\n<version>1.1</version>\n<track id="0" label="p">\n{shape}\n'
                  '</track>\n</annotations>\n'.encode())
    with pytest.raises(FormatError) as ei:
        load_annotation(p, "cvat")
    assert (ei.value.line, ei.value.element) == (4, element)
    assert words in str(ei.value)


def test_comments_and_processing_instructions_inside_text_elements_are_skipped(tmp_path):
    # el.text / findtext stop at the first comment or PI: <size><!-- c -->10</size> read
    # as no size (n_frames from the records), <name><?pi?>walkers</name> as an empty name
    plain = tmp_path / "plain.xml"
    plain.write_bytes(CVAT)
    noisy = tmp_path / "noisy.xml"
    noisy.write_bytes(CVAT.replace(b"<size>10", b"<size><!-- frames -->10")
                      .replace(b"<name>walkers", b"<name><?tool x?>walkers")
                      .replace(b"<width>384", b"<width><!-- px -->384")
                      .replace(b"<name>person", b"<name><!-- l -->person")
                      .replace(b"<version>1.1", b"<version><!-- v -->1.1")
                      .replace(b'"pose">walking', b'"pose"><!-- a -->walking'))
    ann = load_annotation(noisy)
    assert (ann.sequence.name, ann.sequence.n_frames, ann.sequence.width) == ("walkers", 10, 384)
    assert ann == load_annotation(plain)


def test_an_element_inside_a_text_element_is_refused(tmp_path):
    p = tmp_path / "xi.xml"
    p.write_bytes(CVAT.replace(b"<size>10</size>",
                               b'<size><xi:include xmlns:xi="http://www.w3.org/2001/XInclude" '
                               b'href="n.txt" parse="text"/></size>'))
    with pytest.raises(FormatError) as ei:
        load_annotation(p)
    assert (ei.value.path, ei.value.line) == (str(p), 8)
    assert "text only" in str(ei.value) and "<size>" in str(ei.value)


def test_cvat_for_images_is_refused_clearly(tmp_path):
    p = tmp_path / "img.xml"
    p.write_bytes(b'<annotations><version>1.1</version>\n<image id="0" name="a.jpg"/></annotations>')
    with pytest.raises(FormatError) as ei:
        load_annotation(p)
    assert "CVAT for video 1.1" in str(ei.value) and ei.value.line == 2


def test_groups_are_not_written(tmp_path):
    ann = Annotation(records=(TargetRecord(0, 1, box=Box(0, 0, 1, 1)),
                              TargetRecord(0, 0, kind=Kind.GROUP, box=Box(0, 0, 2, 2))))
    dropped = cvat.losses(ann)
    assert any("group" in d for d in dropped)
    out = tmp_path / "o.xml"
    cvat.write(ann, out)
    assert load_annotation(out).target_ids(Kind.GROUP) == []


OUTSIDE_ONLY = b"""<annotations><version>1.1</version>
<track id="0" label="person">
  <box frame="0" outside="1" occluded="0" keyframe="1" xtl="1" ytl="2" xbr="10" ybr="20"/>
  <box frame="3" outside="1" occluded="0" keyframe="1" xtl="1" ytl="2" xbr="10" ybr="20"/>
</track>
<track id="1" label="person">
  <box frame="1" outside="0" occluded="0" keyframe="1" xtl="1" ytl="2" xbr="10" ybr="20"/>
</track>
</annotations>"""


def test_a_track_with_only_outside_shapes_is_reported_as_lost(tmp_path):
    # It is read as a declared target without records; no format but hmtt XML can hold
    # such a target, and the writers used to drop it while reporting "lossless".
    src = tmp_path / "outside.xml"
    src.write_bytes(OUTSIDE_ONLY)
    ann = load_annotation(src)
    assert ann.target_ids() == [0, 1] and [r.target_id for r in ann.records] == [1]
    for fmt, name in (("cvat", "o.cvat.xml"), ("caviar", "o.caviar.xml"),
                      ("pets", "o.pets.xml"), ("mot", "o.txt")):
        dropped = save_annotation(ann, tmp_path / name, fmt)
        assert "1 target(s) without any record (target 0): not written" in dropped, fmt
        assert load_annotation(tmp_path / name, fmt).target_ids() == [1], fmt
    assert save_annotation(ann, tmp_path / "o.xml", "hmtt") == []
    assert load_annotation(tmp_path / "o.xml").target_ids() == [0, 1]


def _cvat_doc(meta: str, track: str) -> bytes:
    return (f'<?xml version="1.0" encoding="utf-8"?><annotations><version>1.1</version>'
            f'<meta>{meta}</meta>{track}</annotations>').encode()


def _box(frame, x, *, outside=0, keyframe=1, extra=""):
    return (f'<box frame="{frame}" outside="{outside}" occluded="0" keyframe="{keyframe}" '
            f'xtl="{x}" ytl="10" xbr="{x + 10}" ybr="30" z_order="0"{extra}/>')


def test_start_frame_and_step_map_cvat_frames_to_task_frames(tmp_path):
    meta = ("<task><size>4</size><start_frame>100</start_frame><stop_frame>115</stop_frame>"
            "<frame_filter>step=5</frame_filter></task>")
    doc = _cvat_doc(meta, f'<track id="0" label="person">{_box(100, 0)}'
                          f'{_box(105, 5, keyframe=0)}{_box(110, 10, outside=1)}</track>')
    p = tmp_path / "a.xml"
    p.write_bytes(doc)
    ann = load_annotation(p, "cvat")
    assert [r.frame for r in ann.records] == [0, 1]  # CVAT frames 100, 105: task frames 0, 1
    assert ann.sequence.n_frames == 4
    out = tmp_path / "b.xml"
    save_annotation(ann, out, "cvat")
    frames = [dict(a)["frame"] for *_, a, _ in _shapes(out.read_text())]
    assert sorted(frames) == ["100", "105", "110"]  # written back in CVAT's numbers
    bad = _cvat_doc(meta, f'<track id="0" label="person">{_box(102, 0)}</track>')
    p.write_bytes(bad)
    with pytest.raises(FormatError, match=r"frame 102 is not a frame of this task \(start_frame "
                                          r"100, step 5\)"):
        load_annotation(p, "cvat")


def test_job_export_meta(tmp_path):
    meta = ("<job><size>5</size><start_frame>20</start_frame><stop_frame>24</stop_frame></job>"
            "<original_size><width>640</width><height>480</height></original_size>")
    p = tmp_path / "job.xml"
    p.write_bytes(_cvat_doc(meta, f'<track id="3" label="person">{_box(21, 0)}</track>'))
    ann = load_annotation(p, "cvat")
    assert (ann.sequence.width, ann.sequence.height, ann.sequence.n_frames) == (640, 480, 5)
    assert [r.frame for r in ann.records] == [1]


def test_no_outside_marker_beyond_the_task_and_tracks_closed_after_edits(tmp_path):
    from hmtt.annotate import edits
    from hmtt.datasets.formats import mot

    ann = mot.parse_text("".join(f"{f},1,{f},10,10,20,1,1,1\n" for f in (1, 2, 3, 5)), "gt.txt")
    text = cvat.to_bytes(ann).decode()
    # the task's frames are 0..4: the gap at 2 starts with a marker (MOT has no holes), and
    # none follows the last frame (CVAT refuses a shape beyond the task)
    assert "<size>5</size>" in text
    assert [(dict(a)["frame"], dict(a)["outside"]) for *_, a, _ in _shapes(text)] == [
        ("0", "0"), ("1", "0"), ("2", "0"), ("3", "1"), ("4", "0")]
    meta = "<task><size>10</size><start_frame>0</start_frame><stop_frame>9</stop_frame></task>"
    track = "".join(_box(f, f) for f in range(10))
    p = tmp_path / "t.xml"
    p.write_bytes(_cvat_doc(meta, f'<track id="0" label="person">{track}</track>'))
    ann = load_annotation(p, "cvat")

    def markers(a, tid):
        return [dict(x)["frame"] for t, _, _, x, _ in _shapes(cvat.to_bytes(a).decode())
                if t == tid and dict(x)["outside"] == "1"]

    # split at 5: track 0 ends at 4 (else CVAT would hold its last box to frame 9)
    assert markers(edits.split(ann, 0, 5), 0) == ["5"]
    # frames marked outside start with a marker; deleted records leave a hole that CVAT
    # interpolates, as hmtt-annotate review says (unmarked-gap)
    assert markers(edits.mark_outside(ann, 0, (3, 5)), 0) == ["3"]
    assert markers(edits.delete_records(ann, 0, (3, 5)), 0) == []


def test_keyframe_flags_follow_cvat_interpolation(tmp_path):
    meta = "<task><size>5</size><start_frame>0</start_frame><stop_frame>4</stop_frame></task>"
    # frame 1 is CVAT's linear interpolation of keyframes 0 and 2; frame 3 is not that of
    # 2 and 4 (smooth easing, a hand edit ...): CVAT would show 30 there unless it is one
    track = (_box(0, 0) + _box(1, 10, keyframe=0) + _box(2, 20)
             + _box(3, 31, keyframe=0) + _box(4, 40))
    p = tmp_path / "k.xml"
    p.write_bytes(_cvat_doc(meta, f'<track id="0" label="person">{track}</track>'))
    ann = load_annotation(p, "cvat")
    out = tmp_path / "k2.xml"
    save_annotation(ann, out, "cvat")
    back = load_annotation(out, "cvat")
    assert [r.keyframe for r in back.track(0)] == [True, False, True, True, True]
    assert "the interpolated flag of 1 records" in cvat.losses(ann)[0]


def _cvat_interpolation(back):
    """What CVAT shows for each record of ``back`` (a CVAT read-back): a keyframe's box, or
    the linear interpolation of the keyframes around it (held after the last one)."""
    shown = []
    for t in back.targets:
        track = back.track(t.target_id)
        for i, r in enumerate(track):
            if r.keyframe:
                shown.append(r.box.xyxy)
                continue
            prev = next(q for q in reversed(track[:i]) if q.keyframe)
            nxt = next((q for q in track[i + 1:] if q.keyframe), None)
            a = np.array(prev.box.xyxy)
            shown.append(tuple(a if nxt is None else a + (np.array(nxt.box.xyxy) - a) * (
                (r.frame - prev.frame) / (nxt.frame - prev.frame))))
    return shown


def test_a_deleted_keyframe_promotes_only_the_records_cvat_cannot_interpolate_again(tmp_path):
    # keyframes 0, 5, 10 with CVAT's interpolation between them (x 0 -> 10 -> 30); deleting
    # the keyframe at 5 leaves 1-4 and 6-9 on two lines that meet at no kept keyframe. Two
    # of them made keyframes (4 and 6, or any pair around 5) give every other one back
    # exactly; promoting all eight, as the writer did, loses eight interpolated flags
    meta = "<task><size>11</size><start_frame>0</start_frame><stop_frame>10</stop_frame></task>"
    xs = [2 * f if f <= 5 else 10 + 4 * (f - 5) for f in range(11)]
    track = "".join(_box(f, x, keyframe=int(f % 5 == 0)) for f, x in enumerate(xs))
    p = tmp_path / "d.xml"
    p.write_bytes(_cvat_doc(meta, f'<track id="0" label="person">{track}</track>'))
    from hmtt.annotate import edits

    ann = edits.delete_records(load_annotation(p, "cvat"), 0, (5, 5))
    out = tmp_path / "d2.xml"
    save_annotation(ann, out, "cvat")
    back = load_annotation(out, "cvat")
    assert [r.box.xyxy for r in back.records] == [r.box.xyxy for r in ann.records]
    promoted = [r.frame for a, r in zip(ann.records, back.records) if r.keyframe and not a.keyframe]
    assert len(promoted) == 2, promoted
    assert "the interpolated flag of 2 records" in " ".join(cvat.losses(ann))
    # and CVAT's own interpolation of the kept keyframes gives every record back
    assert np.abs(np.array(_cvat_interpolation(back)) - np.array(
        [r.box.xyxy for r in ann.records])).max() <= 0.011
    assert cvat.to_bytes(back) == out.read_bytes()


def test_rotated_box_is_its_rectangle_and_comes_back_rotated(tmp_path):
    from hmtt.datasets.formats import mot

    meta = "<task><size>1</size><start_frame>0</start_frame><stop_frame>0</stop_frame></task>"
    box = ('<box frame="0" outside="0" occluded="0" keyframe="1" xtl="0" ytl="0" xbr="20" '
           'ybr="10" rotation="90" z_order="0"/>')
    p = tmp_path / "r.xml"
    p.write_bytes(_cvat_doc(meta, f'<track id="0" label="person">{box}</track>'))
    (r,) = load_annotation(p, "cvat").records
    # 20 x 10 about (10, 5), turned a quarter: 10 wide, 20 tall
    assert r.box.xywh == pytest.approx((5, -5, 10, 20))
    assert len(r.contour.points) == 4
    assert mot.to_text(load_annotation(p, "cvat")).split(",")[2:6] == ["5", "-5", "10", "20"]
    out = cvat.to_bytes(load_annotation(p, "cvat")).decode()
    assert 'xtl="0" ytl="0" xbr="20" ybr="10"' in out and 'rotation="90"' in out
    assert cvat.losses(load_annotation(p, "cvat")) == []


def _fewest_by_brute_force(ann) -> int:
    """The fewest keyframes from which CVAT's interpolation gives every record of the
    track back: every superset of the records' own keyframes tried (a gap starts a new
    run, after an outside marker; occlusion comes from the keyframe before)."""
    import itertools

    track = ann.track(0)
    n = len(track)
    g = [np.array(r.box.xyxy + (0.0,)) for r in track]
    run = np.cumsum([0] + [int(b.frame - a.frame > 1) for a, b in zip(track, track[1:])])

    def gives_back(key):
        for i, r in enumerate(track):
            if key[i]:
                continue
            j = next((j for j in range(i - 1, -1, -1) if key[j]), None)
            if j is None or run[j] != run[i] or track[j].occluded != r.occluded:
                return False
            k = next((k for k in range(i + 1, n) if key[k] and run[k] == run[i]), None)
            want = g[j] if k is None else g[j] + (g[k] - g[j]) * (
                (r.frame - track[j].frame) / (track[k].frame - track[j].frame))
            if np.abs(g[i] - want).max() > 0.011:
                return False
        return True

    free = [i for i, r in enumerate(track) if not r.keyframe]
    for extra in range(len(free) + 1):
        for chosen in itertools.combinations(free, extra):
            key = [r.keyframe or i in chosen for i, r in enumerate(track)]
            if gives_back(key):
                return sum(key)
    raise AssertionError("every record a keyframe always works")


def test_keyframe_promotion_is_the_fewest_that_cvat_interpolates_back(tmp_path):
    # small random tracks on a coarse grid (so that records often lie on the lines between
    # others): x moves by a few whole pixels a frame, some frames missing, some occluded
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(2, 10))
        frames = np.sort(rng.choice(14, size=n, replace=False))
        x = np.cumsum(rng.choice([0, 1, 1, 2, 2, 4], size=n)).astype(float)
        recs = tuple(TargetRecord(int(f), 0, box=Box(x[i], 10, 10, 20),
                                  keyframe=bool(rng.random() < 0.3),
                                  occluded=bool(rng.random() < 0.15))
                     for i, f in enumerate(frames))
        recs = tuple(r.replace(source=Source.MANUAL if r.keyframe else Source.INTERPOLATED)
                     for r in recs)
        ann = Annotation(SequenceInfo("r", 100, 100, 25.0, 0, 14), targets=(Target(0),),
                         records=recs)
        back = cvat.from_tree(parse_xml(cvat.to_bytes(ann)), "mem")
        assert [r.box for r in back.records] == [r.box for r in ann.records]
        assert all(b.keyframe for a, b in zip(ann.records, back.records) if a.keyframe)
        assert sum(r.keyframe for r in back.records) == _fewest_by_brute_force(ann), ann


def _cvat_shown(doc: bytes) -> dict[int, tuple]:
    """What CVAT shows per frame of the one box track of ``doc`` from its keyframe="1"
    shapes only (its TrackManager.get_interpolated_shapes): corners linear between
    consecutive keyframes, rotation the short way round, and the shapes after a visible
    keyframe interpolated toward the next keyframe *even when that is an outside marker*;
    after the last one, held to the task's end. Values: (xtl, ytl, xbr, ybr, rotation)."""
    root = parse_xml(doc).getroot()
    end = int(root.findtext("meta/task/stop_frame")) + 1
    keys = [(int(b.get("frame")), b.get("outside") == "1",
             np.array([float(b.get(k)) for k in ("xtl", "ytl", "xbr", "ybr")]),
             float(b.get("rotation", 0))) for b in root.find("track") if b.get("keyframe") == "1"]
    shown = {}

    def between(a, b):
        (f0, _, p0, r0), (f1, _, p1, r1) = a, b
        turn = ((r1 - r0 + 180) % 360) - 180
        for f in range(f0 + 1, f1):
            off = (f - f0) / (f1 - f0)
            shown[f] = (*(p0 + (p1 - p0) * off), (r0 + turn * off + 360) % 360)

    for a, b in zip(keys, keys[1:] + [None]):
        if not a[1]:
            shown[a[0]] = (*a[2], a[3])
            between(a, b if b is not None else (end, False, a[2], a[3]))
    return shown


def _assert_cvat_shows_every_record(ann):
    doc = cvat.to_bytes(ann)
    shown = _cvat_shown(doc)
    for r in ann.records:
        rb = cvat.rotated_box(r)
        b, rot = rb if rb is not None else (r.box, 0.0)
        got = np.array(shown[r.frame])
        assert np.abs(got[:4] - b.xyxy).max() <= 0.011 + 1e-9, (r.frame, got, b.xyxy)
        assert abs((got[4] - rot + 180) % 360 - 180) <= 0.011, (r.frame, got[4], rot)
    return doc


def test_cvat_interpolates_the_records_after_the_last_keyframe_toward_the_marker(tmp_path):
    # CVAT interpolates a visible keyframe toward the next keyframe even when that is an
    # outside marker; the marker carried the last record's box (x 0.01), so frame 1 was
    # shown at 0.0033, not its -0.01 (0.013 px off): the marker now carries the keyframe's
    recs = tuple(TargetRecord(f, 0, box=Box(x, 10, 10, 20), keyframe=f == 0,
                              source=Source.MANUAL if f == 0 else Source.INTERPOLATED)
                 for f, x in ((0, 0.0), (1, -0.01), (2, 0.01)))
    ann = Annotation(SequenceInfo("r", 100, 100, 25.0, 0, 10), targets=(Target(0),),
                     records=recs)
    doc = _assert_cvat_shows_every_record(ann)
    assert doc.count(b'keyframe="1"') == 2  # frame 0 and the marker at 3
    back = cvat.from_tree(parse_xml(doc), "mem")
    assert [r.box for r in back.records] == [r.box for r in recs]


def _rotated(frame, degrees, keyframe):
    b = Box(10, 10, 20, 10)
    return TargetRecord(frame, 0, box=Polygon(tuple(map(tuple, cvat._rectangle(b, degrees))))
                        .bounding_box(),
                        contour=Polygon(tuple(map(tuple, cvat._rectangle(b, degrees)))),
                        keyframe=keyframe, attributes=(("cvat.rotation", repr(degrees)),),
                        source=Source.MANUAL if keyframe else Source.INTERPOLATED)


@pytest.mark.parametrize("degrees, keyframes", [
    ((350.0, 0.0, 10.0), 2),    # CVAT's own in-between of 350 and 10: it stays interpolated
    ((10.0, 180.0, 350.0), 3),  # linear but CVAT turns the short way (0): a keyframe
])
def test_cvat_rotation_interpolates_the_short_way_round(degrees, keyframes):
    # CVAT turns from one keyframe's rotation to the next by the smaller angle; the writer
    # took rotation as a plain number, so it promoted CVAT's 0 between 350 and 10 (and
    # warned of a lost interpolated flag) and wrote 180 between 10 and 350 as interpolated,
    # which CVAT shows at 0
    recs = tuple(_rotated(f, d, f != 1) for f, d in enumerate(degrees))
    ann = Annotation(SequenceInfo("r", 100, 100, 25.0, 0, 3), targets=(Target(0),),
                     records=recs)
    doc = _assert_cvat_shows_every_record(ann)
    assert doc.count(b'keyframe="1"') == keyframes
    assert not any("interpolated flag" in x for x in cvat.losses(ann)) == (keyframes == 2)


@pytest.mark.parametrize("search_work", [64, 0])  # 0: the greedy fallback of long searches
def test_keyframes_of_random_tracks_are_what_cvat_shows_every_record_from(monkeypatch,
                                                                          search_work):
    # CVAT's own interpolation (_cvat_shown) of only the written keyframes gives every
    # record back: gaps (outside markers), occlusion, rotations and near-tolerance steps
    monkeypatch.setattr(cvat, "_SEARCH_WORK", search_work)
    rng = np.random.default_rng(43)
    for _ in range(200):
        n = int(rng.integers(2, 16))
        frames = np.sort(rng.choice(20, size=n, replace=False))
        x = np.cumsum(rng.choice([0, 1, 2, 4], size=n) + rng.choice([0, 0.011, -0.0105], n))
        rot = np.cumsum(rng.choice([0, 5, 10, -10, 170], size=n)) % 360
        rotate = rng.random() < 0.3
        recs = []
        for i, f in enumerate(frames):
            key = bool(rng.random() < 0.3)
            r = _rotated(int(f), float(rot[i]), key) if rotate else TargetRecord(
                int(f), 0, box=Box(float(x[i]), 10, 10, 20), keyframe=key,
                source=Source.MANUAL if key else Source.INTERPOLATED)
            recs.append(r.replace(occluded=bool(rng.random() < 0.1)))
        ann = Annotation(SequenceInfo("r", 100, 100, 25.0, 0, 20), targets=(Target(0),),
                         records=tuple(recs))
        _assert_cvat_shows_every_record(ann)


def test_a_long_interpolated_line_with_a_kink_at_its_end_is_written_in_seconds():
    # one keyframe, then 20000 records on a line whose last four jump by 3 px: the
    # breadth-first search expanded every record of the line, each looking to its end
    # (128 s); past its budget it now goes greedily, here to the same 4 keyframes
    import time

    n = 20000
    recs = tuple(TargetRecord(f, 0, box=Box(0.5 * f + (3.0 if f > n - 5 else 0.0), 10, 10, 20),
                              keyframe=f == 0,
                              source=Source.MANUAL if f == 0 else Source.INTERPOLATED)
                 for f in range(n))
    ann = Annotation(SequenceInfo("r", 100, 100, 25.0, 0, n), targets=(Target(0),),
                     records=recs)
    start = time.perf_counter()
    doc = cvat.to_bytes(ann)
    assert time.perf_counter() - start < 10
    assert doc.count(b'keyframe="1"') == 4
    _assert_cvat_shows_every_record(ann)


@pytest.mark.parametrize("degrees, keyframe", [
    ((0.0, 180.0, 180.0), (True, False, True)),  # was IndexError in _fewest_keyframes
    ((0.0, 180.0), (True, False)),               # was an endless breadth-first search
])
def test_a_half_turn_between_two_records_is_written(degrees, keyframe):
    # np.unwrap leaves a step of exactly 180 degrees as it is, and ends() refused every k
    # 180 degrees round, even the next record (no record between it and j to give back):
    # no end at all, so path() raised or looped for ever
    recs = tuple(_rotated(f, d, k) for f, (d, k) in enumerate(zip(degrees, keyframe)))
    ann = Annotation(SequenceInfo("r", 100, 100, 25.0, 0, 10), targets=(Target(0),),
                     records=recs)
    _assert_cvat_shows_every_record(ann)
