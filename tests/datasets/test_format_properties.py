"""Property-based tests of the ground-truth formats.

* Random valid Annotations round-trip through every writer/reader pair, each generated
  within what the format holds (hmtt XML: everything; CAVIAR, PETS, MOT, CVAT: subsets).
* Every reader, fed truncated, mutated or random input, raises only HmttError subclasses.
"""

from __future__ import annotations

import math
import re
import string

import numpy as np

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hmtt.annotations import (Annotation, Event, EventKind, Kind, Provenance, SequenceInfo,
                              Source, Target, TargetRecord, attrs)
from hmtt.datasets.formats import FORMATS, caviar, cvat, hmtt_xml, mot, pets
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import HmttError
from hmtt.geometry import Box, Ellipse, Polygon

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# ----------------------------------------------------------------------------- strategies

# XML-representable text (no surrogates, no C0 controls other than tab/newline, no U+FFFE/F)
_CHARS = st.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="\ufffe\uffff")
xml_text = st.text(st.one_of(_CHARS, st.sampled_from("\t\n")), max_size=8)
word = st.text(string.ascii_letters + string.digits + "_-", min_size=1, max_size=8)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
nonneg = st.floats(min_value=0.0, allow_nan=False, allow_infinity=False, width=64)
half = st.integers(-2000, 2000).map(lambda i: i / 2)          # exact in every conversion
half_pos = st.integers(0, 2000).map(lambda i: i / 2)
free_attrs = st.dictionaries(xml_text, xml_text, max_size=3).map(attrs)


@st.composite
def ellipses(draw):
    a, b = sorted((draw(nonneg), draw(nonneg)), reverse=True)
    return Ellipse(draw(finite), draw(finite), a, b, draw(finite))




def _finite_extent(points) -> bool:
    """The points span less than the float range (a Polygon refuses a wider one)."""
    xs, ys = [x for x, _ in points], [y for _, y in points]
    return not points or (math.isfinite(max(xs) - min(xs)) and math.isfinite(max(ys) - min(ys)))


polygons = st.lists(st.tuples(finite, finite), max_size=5).filter(_finite_extent).map(
    lambda p: Polygon(tuple(p)))


@st.composite
def full_records(draw, frame: int, kind: Kind, tid: int, singles: list[int]) -> TargetRecord:
    geom = draw(st.fixed_dictionaries({}, optional={
        "ellipse": ellipses(), "box": st.builds(Box, finite, finite, nonneg, nonneg),
        "contour": polygons, "mask_file": xml_text}))
    if not geom:
        geom = {"box": draw(st.builds(Box, finite, finite, nonneg, nonneg))}
    names = draw(st.lists(xml_text, unique=True, max_size=3))
    return TargetRecord(
        frame=frame, target_id=tid, kind=kind, visible=draw(st.booleans()),
        occluded=draw(st.booleans()), occluded_regions=tuple(draw(st.lists(polygons, max_size=2))),
        parts=tuple((n, draw(finite), draw(finite)) for n in names),
        members=draw(st.none() | st.lists(st.sampled_from(singles or [0]), max_size=3).map(tuple))
        if kind == Kind.GROUP else None,
        keyframe=draw(st.booleans()), source=draw(st.sampled_from(list(Source))),
        confidence=draw(st.none() | finite), attributes=draw(free_attrs), **geom)


@st.composite
def full_annotations(draw) -> Annotation:
    """Anything hmtt.annotations can hold."""
    keys = draw(st.lists(st.tuples(st.integers(-3, 12), st.sampled_from(list(Kind)),
                                   st.integers(-2, 6)), unique=True, max_size=12))
    singles = sorted({k[2] for k in keys if k[1] == Kind.SINGLE})
    records = [draw(full_records(f, k, i, singles)) for f, k, i in keys]
    extra = draw(st.lists(st.tuples(st.sampled_from(list(Kind)), st.integers(-2, 9)), unique=True,
                          max_size=3))
    targets = {}
    for kind, tid in {(k, i) for _, k, i in keys} | set(extra):
        targets[(kind, tid)] = Target(
            tid, kind, label=draw(xml_text),
            members=tuple(draw(st.lists(st.integers(-2, 6), max_size=3))) if kind == Kind.GROUP else (),
            attributes=draw(free_attrs))
    events = []
    for _ in range(draw(st.integers(0, 3))):
        f = draw(st.integers(-3, 12))
        events.append(Event(draw(st.sampled_from(list(EventKind))), f,
                            targets=tuple(draw(st.lists(st.integers(-2, 6), max_size=3))),
                            partners=tuple(draw(st.lists(st.integers(-2, 6), max_size=2))),
                            group=draw(st.none() | st.integers(-2, 6)),
                            end_frame=draw(st.none() | st.integers(f, f + 5)),
                            attributes=draw(free_attrs)))
    prov = draw(st.none() | st.builds(Provenance, xml_text, xml_text, free_attrs))
    seq = SequenceInfo(name=draw(xml_text), width=draw(st.integers(0, 5000)),
                       height=draw(st.integers(0, 5000)), fps=draw(finite),
                       first_frame=draw(st.integers(-5, 5)),
                       n_frames=draw(st.none() | st.integers(0, 30)))
    return Annotation(sequence=seq, targets=tuple(targets.values()), records=tuple(records),
                      events=tuple(events), provenance=prov, attributes=draw(free_attrs))


def _frames_and_ids(draw, *, first: int, max_frames: int = 8, ids=st.integers(0, 9),
                    min_size: int = 0):
    return draw(st.lists(st.tuples(st.integers(first, first + max_frames), ids), unique=True,
                         min_size=min_size, max_size=10))


centre_box = st.builds(Box.from_centre, half, half, half_pos, half_pos)
cvml_text = st.text(string.ascii_lowercase + " ", max_size=10).map(str.strip)


@st.composite
def caviar_annotations(draw) -> Annotation:
    """What CVML holds: objects and groups with boxes, members, orientation, appearance,
    one hypothesis, body points (and the derived feet)."""
    first = draw(st.integers(0, 3))
    keys = draw(st.lists(st.tuples(st.integers(first, first + 8), st.sampled_from(list(Kind)),
                                   st.integers(0, 5)), unique=True, max_size=10))
    records = []
    for f, kind, tid in keys:
        app = draw(st.sampled_from(["appear", "visible", "disappear", "occluded"]))
        a = {"caviar.orientation": str(draw(st.integers(0, 179))), "caviar.appearance": app,
             "caviar.hypothesis.id": "1", "caviar.hypothesis.prev": draw(st.sampled_from(["0.0", "1.0"])),
             "caviar.hypothesis.evaluation": "1.0"}
        for fld in ("movement", "role", "context", "situation"):
            a[f"caviar.{fld}"] = draw(cvml_text)
            a[f"caviar.{fld}.evaluation"] = draw(st.sampled_from(["1.0", "0.5"]))
        parts = []
        if kind == Kind.SINGLE:
            for name in draw(st.lists(st.sampled_from(sorted(caviar.BODY_PARTS.values())),
                                      unique=True, max_size=4)):
                parts.append((name, draw(half), draw(half)))
                a[f"caviar.body.{name}.evaluation"] = "1"
            feet = [(x, y) for n, x, y in parts if n.endswith("_foot")]
            if feet:
                parts.append(("feet", sum(p[0] for p in feet) / len(feet),
                              sum(p[1] for p in feet) / len(feet)))
        members = tuple(draw(st.lists(st.integers(0, 5), max_size=3))) if kind == Kind.GROUP else None
        records.append(TargetRecord(f, tid, kind, box=draw(centre_box), occluded=app == "occluded",
                                    parts=tuple(parts), members=members, attributes=attrs(a)))
    last = max([f for f, _, _ in keys], default=first)
    n = last - first + 1 + draw(st.integers(0, 3))
    return Annotation(sequence=SequenceInfo(name=draw(xml_text.map(str.strip)), first_frame=first,
                                            n_frames=n), records=tuple(records))


@st.composite
def pets_annotations(draw) -> Annotation:
    first = draw(st.integers(0, 3))
    keys = _frames_and_ids(draw, first=first)
    records = [TargetRecord(f, i, box=draw(centre_box)) for f, i in keys]
    last = max([f for f, _ in keys], default=first)
    return Annotation(sequence=SequenceInfo(name=draw(xml_text), first_frame=first,
                                            n_frames=last - first + 1 + draw(st.integers(0, 2))),
                      records=tuple(records))


quarter = st.integers(-4000, 4000).map(lambda i: i / 4)
quarter_pos = st.integers(0, 4000).map(lambda i: i / 4)
mot_value = st.integers(0, 100).map(lambda i: str(i / 4) if i % 3 else str(i))


@st.composite
def mot_annotations(draw) -> Annotation:
    # at least one line: an empty file has no column layout to keep
    keys = _frames_and_ids(draw, first=1, ids=st.integers(-3, 20), min_size=1)
    records = [TargetRecord(f, i, box=draw(st.builds(Box, quarter, quarter, quarter_pos, quarter_pos)),
                            confidence=draw(quarter),
                            attributes=attrs({"mot.class": draw(mot_value),
                                              "mot.visibility": draw(mot_value)}))
               for f, i in keys]
    return Annotation(sequence=SequenceInfo(first_frame=1), records=tuple(records),
                      attributes=(("mot.columns", "9"),))


@st.composite
def cvat_annotations(draw) -> Annotation:
    keys = _frames_and_ids(draw, first=0, max_frames=9)
    ids = sorted({i for _, i in keys})
    shape = {i: draw(st.sampled_from(["box", "polygon"])) for i in ids}
    records = []
    for f, i in keys:
        kf = draw(st.booleans())
        a = {}
        if draw(st.booleans()):
            a["cvat.z_order"] = str(draw(st.integers(1, 5)))
        for name in draw(st.lists(word, unique=True, max_size=2)):
            a[f"cvat.attr.{name}"] = draw(st.text(st.characters(blacklist_categories=("Cs", "Cc"),
                                                                 blacklist_characters="\ufffe\uffff"),
                                                  max_size=6))
        if shape[i] == "box":
            x, y, w, h = draw(quarter), draw(quarter), draw(quarter_pos), draw(quarter_pos)
            geom = {"box": Box(x, y, w, h)}
        else:
            pts = draw(st.lists(st.tuples(quarter, quarter), min_size=3, max_size=5))
            geom = {"contour": Polygon(tuple(pts))}
        records.append(TargetRecord(f, i, occluded=draw(st.booleans()), keyframe=kf,
                                    source=Source.MANUAL if kf else Source.INTERPOLATED,
                                    attributes=attrs(a), **geom))
    targets = tuple(Target(i, label=draw(word)) for i in ids)
    last = max([f for f, _ in keys], default=0)
    return Annotation(sequence=SequenceInfo(name=draw(word), width=draw(st.integers(0, 999)),
                                            height=draw(st.integers(0, 999)), first_frame=0,
                                            n_frames=last + 1 + draw(st.integers(0, 3))),
                      targets=targets, records=tuple(records))


# ----------------------------------------------------------------------------- round trips

@SETTINGS
@given(full_annotations())
def test_hmtt_xml_round_trips_everything(ann):
    data = hmtt_xml.to_bytes(ann)
    back = hmtt_xml.from_tree(parse_xml(data), "mem")
    assert back == ann
    assert hmtt_xml.to_bytes(back) == data  # deterministic, canonical


@SETTINGS
@given(caviar_annotations())
def test_caviar_round_trip(ann):
    back = caviar.from_tree(parse_xml(caviar.to_bytes(ann)), "mem")
    # CAVIAR numbers the sequence's first frame 0: a sequence starting elsewhere comes back
    # renumbered, image k still image k, and the writer says so
    assert back.records == ann.renumbered(0).records
    assert back.sequence == ann.renumbered(0).sequence
    assert back.renumbered(ann.sequence.first_frame).records == ann.records
    for t in back.targets:
        recs = ann.track(t.target_id, t.kind)
        assert t.label == recs[0].attribute("caviar.role")
        if t.kind == Kind.GROUP:
            assert t.members == tuple(sorted({m for r in recs for m in r.members}))
    assert caviar.losses(ann) == _renumbering(ann, "CAVIAR")
    assert caviar.losses(back) == []


def _renumbering(ann, name):
    if ann.sequence.first_frame == 0 or not ann.records:
        return []
    return [f"the original frame numbers (frame {ann.sequence.first_frame} is written as "
            f"{name} frame 0)"]


@SETTINGS
@given(pets_annotations())
def test_pets_round_trip(ann):
    back = pets.from_tree(parse_xml(pets.to_bytes(ann)), "mem")
    assert back == ann.renumbered(0)  # PETS numbers the sequence's first frame 0
    assert pets.losses(ann) == _renumbering(ann, "PETS")
    assert pets.losses(back) == []


@SETTINGS
@given(mot_annotations())
def test_mot_round_trip(ann):
    back = mot.parse_text(mot.to_text(ann), "mem")
    assert back == ann
    assert mot.losses(ann) == []


@SETTINGS
@given(cvat_annotations())
def test_cvat_round_trip(ann):
    data = cvat.to_bytes(ann)
    back = cvat.from_tree(parse_xml(data), "mem")
    # CVAT keeps keyframes only: a record read back as interpolated is what CVAT's linear
    # interpolation between the keyframes around it gives, with the occlusion, z-order and
    # attributes of the keyframe before it; every other record comes back a keyframe
    assert [r.replace(keyframe=True, source=Source.MANUAL) for r in back.records] == \
        [r.replace(keyframe=True, source=Source.MANUAL) for r in ann.records]
    for t in back.targets:
        track = back.track(t.target_id)
        markers = [int(f) for f in dict(t.attributes)["cvat.outside"].split()]
        for i, r in enumerate(track):
            if r.keyframe:
                continue
            assert r.box is not None and r.source == Source.INTERPOLATED
            assert not ann.track(t.target_id)[i].keyframe  # only ever promoted
            prev = next(q for q in reversed(track[:i]) if q.keyframe)
            # CVAT holds the keyframe before an outside marker up to it
            nxt = next((q for q in track[i + 1:] if q.keyframe), None)
            if nxt is not None and any(r.frame < m < nxt.frame for m in markers):
                nxt = None
            assert all(f in {q.frame for q in track} for f in range(prev.frame, r.frame))
            assert (r.occluded, r.attributes) == (prev.occluded, prev.attributes)
            a = np.array(prev.box.xyxy)
            want = a if nxt is None else a + (np.array(nxt.box.xyxy) - a) * (
                (r.frame - prev.frame) / (nxt.frame - prev.frame))
            assert np.abs(np.array(r.box.xyxy) - want).max() <= 0.011
    promoted = sum(1 for a, b in zip(ann.records, back.records) if a.keyframe != b.keyframe)
    assert bool(promoted) == any("interpolated flag" in x for x in cvat.losses(ann))
    assert [(t.target_id, t.label) for t in back.targets] == [(t.target_id, t.label)
                                                              for t in ann.targets]
    assert (back.sequence.name, back.sequence.n_frames, back.sequence.width) == (
        ann.sequence.name, ann.sequence.n_frames, ann.sequence.width)
    assert cvat.to_bytes(back) == data  # outside markers and meta reproduced exactly
    assert cvat.losses(back) == []


@SETTINGS
@given(full_annotations(), st.sampled_from(["caviar", "pets", "mot", "cvat"]))
def test_any_annotation_writes_in_every_format_or_fails_cleanly(ann, fmt, ):
    """Lossy writers accept any Annotation (reporting losses) or refuse with HmttError;
    what they write reads back."""
    spec = FORMATS[fmt]
    try:
        if fmt == "mot":
            data = mot.to_text(ann).encode()
        else:
            data = {"caviar": caviar, "pets": pets, "cvat": cvat}[fmt].to_bytes(ann)
    except HmttError:
        return
    assert isinstance(spec.losses(ann), list)
    try:
        if fmt == "mot":
            mot.parse_text(data.decode(), "mem")
        else:
            {"caviar": caviar, "pets": pets, "cvat": cvat}[fmt].from_tree(parse_xml(data), "mem")
    except HmttError:
        pass  # e.g. a negative CVAT frame cannot be read back: refused, not crashed


# ----------------------------------------------------------------------------- fuzzing

def _samples() -> dict[str, bytes]:
    ann = Annotation(
        sequence=SequenceInfo(name="s", width=10, height=10, fps=25.0, first_frame=0, n_frames=4),
        targets=(Target(1, label="person"), Target(2, label="person"),
                 Target(0, Kind.GROUP, members=(1, 2))),
        records=(TargetRecord(0, 1, box=Box(1, 2, 3, 4), ellipse=Ellipse(2, 4, 4, 3, 0.5),
                              parts=(("head", 2.0, 2.0), ("left_foot", 2.0, 6.0))),
                 TargetRecord(1, 1, box=Box(1.5, 2, 3, 4), occluded=True, keyframe=False,
                              contour=Polygon(((1, 2), (4, 2), (2, 6)))),
                 TargetRecord(1, 2, box=Box(5, 2, 3, 4), confidence=0.5),
                 TargetRecord(1, 0, kind=Kind.GROUP, box=Box(1, 2, 8, 4), members=(1, 2)),
                 TargetRecord(2, 3, contour=Polygon(((1, 2), (4, 2), (2, 6))))),
        events=(Event(EventKind.GROUPING, 1, targets=(1,), partners=(2,), group=0),))
    return {"hmtt": hmtt_xml.to_bytes(ann), "caviar": caviar.to_bytes(ann),
            "pets": pets.to_bytes(ann), "mot": mot.to_text(ann).encode(),
            "cvat": cvat.to_bytes(ann)}


SAMPLES = _samples()
BAD_VALUES = ["nan", "NaN", "-inf", "INF", "-5", "-1e309", "1e400", "abc", "", " ", "0x10",
              "1,2", "99999999999999999999999", "-0", "1.5", "\u00e9", "&amp;", "single",
              "group", "true"]
_ATTR_VALUE_RE = re.compile(rb'="[^"]*"')
_TEXT_RE = re.compile(rb">([^<]+)<")


def _read_all(fmt: str, data: bytes, tmp_path) -> None:
    p = tmp_path / f"fuzz.{fmt}"
    p.write_bytes(data)
    try:
        FORMATS[fmt].read(p)
    except HmttError:
        pass
    try:  # and through detection
        from hmtt.datasets.formats import load_annotation
        load_annotation(p)
    except HmttError:
        pass


def test_samples_are_valid(tmp_path):
    for fmt, data in SAMPLES.items():
        p = tmp_path / f"ok.{fmt}"
        p.write_bytes(data)
        assert FORMATS[fmt].read(p).records


@SETTINGS
@given(fmt=st.sampled_from(sorted(SAMPLES)), data=st.data())
def test_truncated_input_raises_only_hmtt_errors(tmp_path_factory, fmt, data):
    doc = SAMPLES[fmt]
    cut = data.draw(st.integers(0, len(doc) - 1))
    _read_all(fmt, doc[:cut], tmp_path_factory.mktemp("t"))


@SETTINGS
@given(fmt=st.sampled_from(sorted(SAMPLES)), data=st.data())
def test_mutated_values_raise_only_hmtt_errors(tmp_path_factory, fmt, data):
    doc = SAMPLES[fmt]
    if fmt == "mot":
        lines = doc.decode().splitlines()
        i = data.draw(st.integers(0, len(lines) - 1))
        toks = lines[i].split(",")
        j = data.draw(st.integers(0, len(toks) - 1))
        toks[j] = data.draw(st.sampled_from(BAD_VALUES))
        if data.draw(st.booleans()):
            toks = toks[:data.draw(st.integers(0, len(toks)))]
        lines[i] = ",".join(toks)
        mutated = ("\n".join(lines) + "\n").encode()
    else:
        spans = [m.span() for m in _ATTR_VALUE_RE.finditer(doc)] + [
            m.span(1) for m in _TEXT_RE.finditer(doc) if m.group(1).strip()]
        assume(spans)
        mutated = doc
        for _ in range(data.draw(st.integers(1, 3))):
            spans = [m.span() for m in _ATTR_VALUE_RE.finditer(mutated)] + [
                m.span(1) for m in _TEXT_RE.finditer(mutated) if m.group(1).strip()]
            a, b = data.draw(st.sampled_from(spans))
            value = data.draw(st.sampled_from(BAD_VALUES)).replace("&amp;", "&amp;").encode()
            if mutated[a:a + 2] == b'="':
                mutated = mutated[:a] + b'="' + value + b'"' + mutated[b:]
            else:
                mutated = mutated[:a] + value.replace(b"<", b"") + mutated[b:]
    _read_all(fmt, mutated, tmp_path_factory.mktemp("m"))


@SETTINGS
@given(fmt=st.sampled_from(sorted(SAMPLES)), data=st.data())
def test_structural_mutations_raise_only_hmtt_errors(tmp_path_factory, fmt, data):
    doc = bytearray(SAMPLES[fmt])
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["flip", "delete", "insert", "dup"]))
        i = data.draw(st.integers(0, len(doc) - 1))
        if op == "flip":
            doc[i] = data.draw(st.integers(0, 255))
        elif op == "delete":
            del doc[i:i + data.draw(st.integers(1, 40))]
        elif op == "insert":
            doc[i:i] = data.draw(st.sampled_from([b"<x/>", b"</frame>", b"<frame number=\"1\">",
                                                  b"<box/>", b"<!--", b"&lol;", b"\x00",
                                                  b"<object id=\"1\"/>", b"\r\n", b",,,",
                                                  b"<![CDATA[x]]>", b"<?pi x?>"]))
        else:
            j = data.draw(st.integers(i, min(len(doc), i + 200)))
            doc[j:j] = doc[i:j]
        if not doc:
            break
    _read_all(fmt, bytes(doc), tmp_path_factory.mktemp("s"))


@SETTINGS
@given(fmt=st.sampled_from(sorted(SAMPLES)), blob=st.binary(max_size=300))
def test_random_bytes_raise_only_hmtt_errors(tmp_path_factory, fmt, blob):
    _read_all(fmt, blob, tmp_path_factory.mktemp("r"))


def test_nan_and_negative_sizes_are_refused(tmp_path):
    bad = {
        "hmtt": SAMPLES["hmtt"].replace(b'w="3.0"', b'w="-3.0"', 1),
        "caviar": SAMPLES["caviar"].replace(b'w="3"', b'w="NaN"', 1),
        "pets": SAMPLES["pets"].replace(b'h="4"', b'h="-4"', 1),
        "mot": SAMPLES["mot"].replace(b",3,4,", b",nan,4,", 1),
        "cvat": SAMPLES["cvat"].replace(b'xbr="4"', b'xbr="-40"', 1),
    }
    for fmt, data in bad.items():
        assert data != SAMPLES[fmt], fmt
        p = tmp_path / f"bad.{fmt}"
        p.write_bytes(data)
        try:
            FORMATS[fmt].read(p)
        except HmttError as exc:
            assert exc.line is not None, (fmt, str(exc))
        else:
            raise AssertionError(f"{fmt}: bad value accepted")
