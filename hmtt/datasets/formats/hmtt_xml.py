"""Canonical hmtt XML: the lossless file form of :class:`hmtt.annotations.Annotation`.

Layout (schema: ``hmtt/datasets/schema/hmtt.xsd``; full description in docs/formats.md)::

    <hmtt version="1">
      <sequence name= width= height= fps= first_frame= [n_frames=]/>
      [<provenance tool= version=><param name= value=/>...</provenance>]
      <attr name= value=/>...                                   annotation attributes
      <targets><target id= kind= label= [members="0 1"]><attr/>...</target>...</targets>
      <frames>
        <frame number=>
          <record target= kind= source= keyframe= visible= occluded= [confidence=]
                  [mask=] [members="0 1"]>
            [<ellipse cx= cy= major= minor= angle=/>]   angle in radians (hmtt.geometry)
            [<box x= y= w= h=/>]
            [<contour points="x,y x,y ..."/>]
            <occluded_region points=/>...
            <part name= x= y=/>...
            <attr name= value=/>...
          </record>
        </frame>
      </frames>
      <events><event kind= frame= [end_frame=] targets= partners= [group=]><attr/>...</event></events>
    </hmtt>

Floats are written with ``repr`` (exact round trip); booleans as ``1``/``0``. The output is
deterministic: the same Annotation gives byte-identical files. Reading validates against
the XSD first, then builds the objects; every error names the file, line and element.
"""

from __future__ import annotations

import os
from functools import lru_cache
from importlib import resources

from lxml import etree

from hmtt._io import atomic_write_bytes
from hmtt.annotations import (Annotation, Event, EventKind, Kind, Provenance, SequenceInfo,
                              Source, Target, TargetRecord)
from hmtt.datasets.formats._common import fmt_exact, located, parse_float, where
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import AnnotationError, FormatError
from hmtt.geometry import Box, Ellipse, Polygon

__all__ = ["read", "write", "losses", "to_bytes", "from_tree", "schema", "schema_errors",
           "FORMAT_VERSION"]

FORMAT_VERSION = "1"


@lru_cache(maxsize=1)
def schema() -> etree.XMLSchema:
    """The shipped XSD (``hmtt/datasets/schema/hmtt.xsd``), parsed once."""
    data = resources.files("hmtt.datasets").joinpath("schema", "hmtt.xsd").read_bytes()
    return etree.XMLSchema(parse_xml(data, name="hmtt.xsd"))


# ----------------------------------------------------------------------------- writing

def _b(v: bool) -> str:
    return "1" if v else "0"


def _ids(ids) -> str:
    return " ".join(str(int(i)) for i in ids)


def _points(poly: Polygon) -> str:
    return " ".join(f"{fmt_exact(x)},{fmt_exact(y)}" for x, y in poly.points)


def _set(el: etree._Element, name: str, value: str) -> None:
    try:
        el.set(name, value)
    except ValueError as exc:  # control characters cannot be stored in XML
        raise AnnotationError(f"<{el.tag}> {name}={value!r} cannot be written to XML: {exc}"
                              ) from None


def _sub(parent: etree._Element, tag: str, **values: str) -> etree._Element:
    el = etree.SubElement(parent, tag)
    for k, v in values.items():
        _set(el, k, v)
    return el


def _attrs_out(parent: etree._Element, items, tag: str = "attr") -> None:
    for k, v in items:
        el = etree.SubElement(parent, tag)
        _set(el, "name", k)
        _set(el, "value", v)


_INT_MIN, _INT_MAX = -(2 ** 31), 2 ** 31 - 1  # the schema's xs:int


def _beyond_xs_int(ann: Annotation):
    """Where ``ann`` holds an id or frame number outside xs:int, in document order."""
    def bad(*values) -> bool:
        return any(v is not None and not _INT_MIN <= int(v) <= _INT_MAX for v in values)

    if bad(ann.sequence.first_frame):
        yield f"sequence first_frame {ann.sequence.first_frame}"
    for t in ann.targets:
        if bad(t.target_id, *t.members):
            yield f"target {t.target_id} (or one of its members)"
    for r in ann.records:
        if bad(r.frame, r.target_id, *(r.members or ())):
            yield f"frame {r.frame}, target {r.target_id}"
    for ev in ann.events:
        if bad(ev.frame, ev.end_frame, ev.group, *ev.targets, *ev.partners):
            yield f"event {ev.kind.value} at frame {ev.frame}"


def _check_ints(ann: Annotation) -> None:
    """Ids and frame numbers the schema can hold (xs:int): a document hmtt writes must be
    one hmtt reads back, so a larger value is refused before anything is written."""
    what = next(_beyond_xs_int(ann), None)
    if what is not None:
        raise AnnotationError(f"{what}: ids and frame numbers must lie in "
                              f"{_INT_MIN}..{_INT_MAX} (xs:int) to be written as hmtt XML")


def to_bytes(ann: Annotation) -> bytes:
    """The canonical XML document of ``ann`` (UTF-8, deterministic).

    Raises
    ------
    AnnotationError
        An id or frame number outside xs:int (nothing is written).
    """
    _check_ints(ann)
    root = etree.Element("hmtt", version=FORMAT_VERSION)
    s = ann.sequence
    seq = _sub(root, "sequence", name=s.name, width=str(s.width), height=str(s.height),
               fps=fmt_exact(s.fps), first_frame=str(s.first_frame))
    if s.n_frames is not None:
        seq.set("n_frames", str(s.n_frames))
    if ann.provenance is not None:
        pv = _sub(root, "provenance", tool=ann.provenance.tool, version=ann.provenance.version)
        _attrs_out(pv, ann.provenance.parameters, "param")
    _attrs_out(root, ann.attributes)
    targets = etree.SubElement(root, "targets")
    for t in ann.targets:
        el = _sub(targets, "target", id=str(t.target_id), kind=t.kind.value, label=t.label)
        if t.members:
            el.set("members", _ids(t.members))
        _attrs_out(el, t.attributes)
    frames = etree.SubElement(root, "frames")
    for number, recs in ann.by_frame():
        fr = _sub(frames, "frame", number=str(number))
        for r in recs:
            rec = _sub(fr, "record", target=str(r.target_id), kind=r.kind.value,
                       source=Source(r.source).value, keyframe=_b(r.keyframe),
                       visible=_b(r.visible), occluded=_b(r.occluded))
            if r.confidence is not None:
                rec.set("confidence", fmt_exact(r.confidence))
            if r.mask_file is not None:
                _set(rec, "mask", r.mask_file)
            if r.members is not None:
                rec.set("members", _ids(r.members))
            if r.ellipse is not None:
                e = r.ellipse
                _sub(rec, "ellipse", cx=fmt_exact(e.cx), cy=fmt_exact(e.cy),
                     major=fmt_exact(e.major), minor=fmt_exact(e.minor), angle=fmt_exact(e.angle))
            if r.box is not None:
                b = r.box
                _sub(rec, "box", x=fmt_exact(b.x), y=fmt_exact(b.y), w=fmt_exact(b.w),
                     h=fmt_exact(b.h))
            if r.contour is not None:
                _sub(rec, "contour", points=_points(r.contour))
            for poly in r.occluded_regions:
                _sub(rec, "occluded_region", points=_points(poly))
            for name, x, y in r.parts:
                _sub(rec, "part", name=name, x=fmt_exact(x), y=fmt_exact(y))
            _attrs_out(rec, r.attributes)
    events = etree.SubElement(root, "events")
    for ev in ann.events:
        el = _sub(events, "event", kind=ev.kind.value, frame=str(ev.frame))
        if ev.end_frame is not None:
            el.set("end_frame", str(ev.end_frame))
        el.set("targets", _ids(ev.targets))
        el.set("partners", _ids(ev.partners))
        if ev.group is not None:
            el.set("group", str(ev.group))
        _attrs_out(el, ev.attributes)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write(ann: Annotation, path: str | os.PathLike[str]) -> list[str]:
    """Write ``ann`` as canonical hmtt XML, atomically. Lossless: returns ``[]``."""
    atomic_write_bytes(path, to_bytes(ann))
    return []


def losses(ann: Annotation) -> list[str]:
    """hmtt XML holds everything: always ``[]``."""
    return []


# ----------------------------------------------------------------------------- reading

def schema_errors(tree: etree._ElementTree) -> list[tuple[str, int | None, str | None]]:
    """``(message, line, element tag)`` of every XSD violation of ``tree`` (``[]`` when it
    follows the schema); the element is found from the error's XPath when it names one."""
    sch = schema()
    if sch.validate(tree):
        return []
    out = []
    for err in sch.error_log:
        el = None
        if err.path:
            try:
                found = tree.xpath(err.path)
                el = found[0] if found and isinstance(found[0], etree._Element) else None
            except etree.XPathError:
                el = None
        out.append((err.message, err.line or None, None if el is None else el.tag))
    return out


def _schema_error(tree: etree._ElementTree, path: str) -> None:
    errors = schema_errors(tree)
    if errors:
        message, line, element = errors[0]
        raise FormatError(f"does not follow the hmtt schema: {message}", path=path, line=line,
                          element=element)


def _float(el, name, path) -> float:
    return parse_float(el.get(name), f"{name}", path, el)


def _bool(el, name) -> bool:
    return el.get(name).strip() in ("1", "true")  # xs:boolean, whitespace collapsed


def _int_list(text: str | None) -> tuple[int, ...]:
    return tuple(int(t) for t in (text or "").split())


def _poly(el, path) -> Polygon:
    text = el.get("points", "")
    pts = []
    for tok in text.split():
        xs, _, ys = tok.partition(",")
        pts.append((parse_float(xs, "polygon x", path, el), parse_float(ys, "polygon y", path, el)))
    return located(path, el, lambda: Polygon(tuple(pts)))


def _attrs_in(parent, tag: str = "attr"):
    # document order, as written (Attrs are normally sorted; an unsorted tuple survives too)
    return tuple((a.get("name"), a.get("value")) for a in parent.iterchildren(tag))


def from_tree(tree: etree._ElementTree, path: str, *, check_schema: bool = True) -> Annotation:
    """Build the Annotation from a parsed hmtt document (validating it first)."""
    root = tree.getroot()
    if root.tag != "hmtt":
        raise FormatError(f"root element is <{root.tag}>, expected <hmtt>", **where(path, root))
    if check_schema:
        _schema_error(tree, path)
    s = root.find("sequence")
    n_frames = s.get("n_frames")
    seq = located(path, s, lambda: SequenceInfo(
        name=s.get("name"), width=int(s.get("width")), height=int(s.get("height")),
        fps=_float(s, "fps", path), first_frame=int(s.get("first_frame")),
        n_frames=None if n_frames is None else int(n_frames)))
    pv_el = root.find("provenance")
    prov = None if pv_el is None else Provenance(
        tool=pv_el.get("tool"), version=pv_el.get("version"), parameters=_attrs_in(pv_el, "param"))
    targets = []
    for t in root.find("targets").iterchildren("target"):
        targets.append(located(path, t, lambda t=t: Target(
            target_id=int(t.get("id")), kind=Kind(t.get("kind")), label=t.get("label"),
            members=_int_list(t.get("members")), attributes=_attrs_in(t))))
    seen_t: dict = {}
    for t, el in zip(targets, root.find("targets").iterchildren("target")):
        if t.key in seen_t:
            raise FormatError(f"{t.kind} target {t.target_id} is declared twice (first at line "
                              f"{seen_t[t.key]})", **where(path, el))
        seen_t[t.key] = el.sourceline
    records = []
    seen_r: dict = {}
    for fr in root.find("frames").iterchildren("frame"):
        number = int(fr.get("number"))
        for rec in fr.iterchildren("record"):
            records.append(_record(rec, number, path))
            key = (number, rec.get("kind"), int(rec.get("target")))
            if key in seen_r:
                raise FormatError(f"frame {number}: two records for {key[1]} {key[2]} (first at "
                                  f"line {seen_r[key]})", **where(path, rec))
            seen_r[key] = rec.sourceline
    events = []
    for ev in root.find("events").iterchildren("event"):
        end = ev.get("end_frame")
        group = ev.get("group")
        events.append(located(path, ev, lambda ev=ev, end=end, group=group: Event(
            kind=EventKind(ev.get("kind")), frame=int(ev.get("frame")),
            targets=_int_list(ev.get("targets")), partners=_int_list(ev.get("partners")),
            group=None if group is None else int(group),
            end_frame=None if end is None else int(end), attributes=_attrs_in(ev))))
    return located(path, root, lambda: Annotation(
        sequence=seq, targets=tuple(targets), records=tuple(records), events=tuple(events),
        provenance=prov, attributes=_attrs_in(root)))


def _record(rec: etree._Element, number: int, path: str) -> TargetRecord:
    e_el, b_el, c_el = rec.find("ellipse"), rec.find("box"), rec.find("contour")
    ellipse = box = contour = None
    if e_el is not None:
        vals = [_float(e_el, k, path) for k in ("cx", "cy", "major", "minor", "angle")]
        ellipse = located(path, e_el, lambda: Ellipse(*vals))
    if b_el is not None:
        vals = [_float(b_el, k, path) for k in ("x", "y", "w", "h")]
        box = located(path, b_el, lambda: Box(*vals))
    if c_el is not None:
        contour = _poly(c_el, path)
    occ = tuple(_poly(o, path) for o in rec.iterchildren("occluded_region"))
    parts = tuple((p.get("name"), _float(p, "x", path), _float(p, "y", path))
                  for p in rec.iterchildren("part"))
    names = [p[0] for p in parts]
    if len(set(names)) != len(names):
        raise FormatError(f"frame {number}: a part name appears twice ({sorted(names)})",
                          **where(path, rec))
    conf = rec.get("confidence")
    members = rec.get("members")
    return located(path, rec, lambda: TargetRecord(
        frame=number, target_id=int(rec.get("target")), kind=Kind(rec.get("kind")),
        ellipse=ellipse, box=box, contour=contour, mask_file=rec.get("mask"),
        visible=_bool(rec, "visible"), occluded=_bool(rec, "occluded"),
        occluded_regions=occ, parts=parts,
        members=None if members is None else _int_list(members),
        keyframe=_bool(rec, "keyframe"), source=Source(rec.get("source")),
        confidence=None if conf is None else parse_float(conf, "confidence", path, rec),
        attributes=_attrs_in(rec)))


def read(path: str | os.PathLike[str]) -> Annotation:
    """Read a canonical hmtt XML file.

    Raises
    ------
    FormatError
        With file, line and element: malformed XML, schema violations, impossible values
        (negative sizes, non-finite numbers, duplicate records or declarations).
    UnsafeXMLError
        Entity declarations or external references.
    """
    tree = parse_xml(path)
    return from_tree(tree, str(path))
