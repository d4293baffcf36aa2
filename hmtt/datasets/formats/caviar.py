"""CAVIAR CVML ground truth (EC Funded CAVIAR project/IST 2001 37540).

Layout read and written::

    <dataset name="Walk1">
      <frame number="0">
        <objectlist>
          <object id="0">
            <orientation>90</orientation>              degrees, text kept as is
            <box xc="361" yc="139" w="24" h="54"/>     centre and size; attributes in any order
            [<body>                                    8 CAVIARDATA1 files
               <head xc= yc= size= gaze= evaluation= occluded=/>
               <shoulders><right .../><left .../></shoulders>
               <hands><right xc= yc= size= evaluation= occluded=/><left .../></hands>
               <feet><right .../><left .../></feet>
             </body>]
            <appearance>appear|visible|disappear|occluded</appearance>
            <hypothesislist>
              <hypothesis id="1" prev="0.0" evaluation="1.0">
                <movement evaluation="1.0">walking</movement>
                <role evaluation="1.0">walker</role>
                <context evaluation="1.0">walking</context>
                <situation evaluation="1.0">moving</situation>
              </hypothesis>
            </hypothesislist>
          </object>
        </objectlist>
        <grouplist>
          <group id="0"> ... as object, plus <members>0,1</members> </group>
        </grouplist>
      </frame>
    </dataset>

Mapping to :mod:`hmtt.annotations` (object ids → ``Kind.SINGLE``, group ids →
``Kind.GROUP``: separate namespaces). What the model has no field for goes into the
record's ``attributes`` with these keys, so that CAVIAR → hmtt → CAVIAR keeps everything:

``caviar.orientation``
    the ``<orientation>`` text (degrees).
``caviar.appearance``
    the ``<appearance>`` text; ``occluded`` also sets ``TargetRecord.occluded``.
``caviar.hypothesis.id`` / ``.prev`` / ``.evaluation``; ``caviar.movement``,
``caviar.role``, ``caviar.context``, ``caviar.situation`` and their ``.evaluation``
    the first hypothesis; the k-th (k ≥ 2) uses the prefix ``caviar.hyp{k}.``;
    ``caviar.hypotheses`` holds the count when it is not 1.
``caviar.body.{part}.{size,gaze,evaluation,occluded}``
    the attributes of the body points; the points themselves are ``parts``: ``head``,
    ``left_shoulder``, ``right_shoulder``, ``left_hand``, ``right_hand``, ``left_foot``,
    ``right_foot``, plus a derived ``feet`` (mean of the foot points present), which is not
    written back. ``caviar.body`` = ``1`` marks a ``<body>`` without points.

Targets: a group's ``members`` is the union of its per-frame ``<members>``; each group
record carries its own ``members``. ``Target.label`` is the role of the target's first
hypothesis in its first record. The sequence name is ``<dataset name>``. Frame ``N`` is
image ``N`` of the sequence, whose first image is frame 0 (CAVIAR numbering): ``first_frame``
is 0 and ``n_frames`` one more than the highest ``<frame number>`` listed (empty frames
included), so the writer lists the same frames again (from 0). An annotation whose sequence
starts at another number is written with its first frame as frame 0 (a MOTChallenge file's
frame 1 becomes CAVIAR frame 0; reported by :func:`losses`).

Writing an Annotation that did not come from CAVIAR: appearance is derived (``appear`` on
a target's first record, ``disappear`` on its last, ``occluded`` when occluded, else
``visible``); orientation is the ellipse angle in degrees (0 when there is none); the
hypothesis is ``id=1`` with ``none`` values (role: the target's label).
"""

from __future__ import annotations

import math
import os
import re
from collections import defaultdict

from lxml import etree

from hmtt._io import atomic_write_bytes
from hmtt.annotations import Annotation, Kind, SequenceInfo, Target, TargetRecord, attrs
from hmtt.datasets.formats._common import (dataset_frames, element_text, fmt_num, frame_range,
                                           located,
                                           parse_float, parse_centre_box, parse_int, record_box,
                                           recordless_targets, renumbering_loss, split_attrs,
                                           where,
                                           write_centre_box)
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import AnnotationError, FormatError

__all__ = ["read", "write", "losses", "to_bytes", "from_tree", "BODY_PARTS"]

P = "caviar."
_HYP_FIELDS = ("movement", "role", "context", "situation")
_HYP_ATTRS = ("id", "prev", "evaluation")
# (container element, side element) -> hmtt part name
BODY_PARTS = {
    ("head", None): "head",
    ("shoulders", "left"): "left_shoulder",
    ("shoulders", "right"): "right_shoulder",
    ("hands", "left"): "left_hand",
    ("hands", "right"): "right_hand",
    ("feet", "left"): "left_foot",
    ("feet", "right"): "right_foot",
}
_PART_ELEMENT = {v: k for k, v in BODY_PARTS.items()}
_POINT_ATTR_ORDER = ("size", "gaze", "evaluation", "occluded")
_APPEARANCES = ("appear", "visible", "disappear", "occluded")


# ----------------------------------------------------------------------------- reading

def _text(el, tag: str, path, *, required: bool = True) -> tuple[str | None, etree._Element | None]:
    child = el.find(tag)
    if child is None:
        if required:
            raise FormatError(f"<{el.tag} id={el.get('id')!r}> has no <{tag}>",
                              **where(path, el))
        return None, None
    return element_text(child, path).strip(), child


def _hyp_prefix(k: int) -> str:
    return P if k == 1 else f"{P}hyp{k}."


def _read_hypotheses(el, path, out: dict[str, str]) -> None:
    hl = el.find("hypothesislist")
    if hl is None:
        out[P + "hypotheses"] = "none"
        return
    hyps = [h for h in hl if isinstance(h.tag, str)]
    for h in hyps:
        if h.tag != "hypothesis":
            raise FormatError(f"unexpected <{h.tag}> in <hypothesislist>", **where(path, h))
    if len(hyps) != 1:
        out[P + "hypotheses"] = str(len(hyps))
    for k, h in enumerate(hyps, start=1):
        pre = _hyp_prefix(k)
        for a in _HYP_ATTRS:
            v = h.get(a)
            if v is not None:
                out[f"{pre}hypothesis.{a}"] = v
        for child in h:
            if not isinstance(child.tag, str):
                continue
            if child.tag not in _HYP_FIELDS:
                raise FormatError(f"unexpected <{child.tag}> in <hypothesis>", **where(path, child))
            out[pre + child.tag] = element_text(child, path).strip()
            ev = child.get("evaluation")
            if ev is not None:
                out[f"{pre}{child.tag}.evaluation"] = ev


def _point(el, path) -> tuple[float, float]:
    return (parse_float(el.get("xc"), "xc", path, el), parse_float(el.get("yc"), "yc", path, el))


def _read_body(body, path, out: dict[str, str]) -> list[tuple[str, float, float]]:
    parts: list[tuple[str, float, float]] = []

    def add(name: str, el) -> None:
        if any(p[0] == name for p in parts):
            raise FormatError(f"body part {name} appears twice", **where(path, el))
        x, y = _point(el, path)
        parts.append((name, x, y))
        for k, v in el.attrib.items():
            if k not in ("xc", "yc"):
                out[f"{P}body.{name}.{k}"] = v

    for child in body:
        if not isinstance(child.tag, str):
            continue
        if child.tag == "head":
            add("head", child)
        elif child.tag in ("shoulders", "hands", "feet"):
            for side in child:
                if not isinstance(side.tag, str):
                    continue
                if side.tag not in ("left", "right"):
                    raise FormatError(f"unexpected <{side.tag}> in <{child.tag}>",
                                      **where(path, side))
                add(BODY_PARTS[(child.tag, side.tag)], side)
        else:
            raise FormatError(f"unexpected <{child.tag}> in <body>", **where(path, child))
    if not parts:
        out[P + "body"] = "1"
    feet = [(x, y) for n, x, y in parts if n in ("left_foot", "right_foot")]
    if feet:
        parts.append(("feet", sum(p[0] for p in feet) / len(feet),
                      sum(p[1] for p in feet) / len(feet)))
    return parts


_OBJECT_CHILDREN = {"orientation", "box", "body", "appearance", "hypothesislist", "members"}


def _read_entity(el, number: int, kind: Kind, path) -> TargetRecord:
    tid = parse_int(el.get("id"), "id", path, el)
    for child in el:
        if isinstance(child.tag, str) and (child.tag not in _OBJECT_CHILDREN or (
                child.tag == "members" and kind == Kind.SINGLE)):
            raise FormatError(f"unexpected <{child.tag}> in <{el.tag}>", **where(path, child))
    out: dict[str, str] = {}
    orient, orient_el = _text(el, "orientation", path, required=False)
    if orient is not None:
        parse_float(orient, "orientation", path, orient_el)  # degrees: a finite number
        out[P + "orientation"] = orient
    box_el = el.find("box")
    if box_el is None:
        raise FormatError(f"<{el.tag} id={el.get('id')!r}> has no <box>", **where(path, el))
    box = parse_centre_box(box_el, path)
    appearance, app_el = _text(el, "appearance", path, required=False)
    if appearance is not None:
        if appearance not in _APPEARANCES:
            raise FormatError(f"appearance must be one of {', '.join(_APPEARANCES)}. Got "
                              f"{appearance!r}.", **where(path, app_el))
        out[P + "appearance"] = appearance
    _read_hypotheses(el, path, out)
    parts: list = []
    body = el.find("body")
    if body is not None:
        parts = _read_body(body, path, out)
    members = None
    if kind == Kind.GROUP:
        text, m_el = _text(el, "members", path)
        try:
            members = tuple(int(t) for t in re.split(r"[,\s]+", text) if t)
        except ValueError:
            raise FormatError(f"members must be comma-separated object ids. Got {text!r}.",
                              **where(path, m_el)) from None
    conf = el.get("confidence")
    return located(path, el, lambda: TargetRecord(
        frame=number, target_id=tid, kind=kind, box=box,
        occluded=appearance == "occluded", parts=tuple(parts), members=members,
        confidence=None if conf is None else parse_float(conf, "confidence", path, el),
        attributes=attrs(out)))


def from_tree(tree: etree._ElementTree, path: str) -> Annotation:
    root = tree.getroot()
    records: list[TargetRecord] = []
    seen: dict[tuple, int] = {}
    numbers: list[int] = []
    for number, fr in dataset_frames(tree, path):
        numbers.append(number)
        for lst in fr:
            if not isinstance(lst.tag, str):
                continue
            if lst.tag not in ("objectlist", "grouplist"):
                raise FormatError(f"unexpected <{lst.tag}> in <frame>", **where(path, lst))
            kind, tag = (Kind.SINGLE, "object") if lst.tag == "objectlist" else (Kind.GROUP, "group")
            for el in lst:
                if not isinstance(el.tag, str):
                    continue
                if el.tag != tag:
                    raise FormatError(f"unexpected <{el.tag}> in <{lst.tag}>", **where(path, el))
                r = _read_entity(el, number, kind, path)
                key = (number, kind, r.target_id)
                if key in seen:
                    raise FormatError(f"frame {number}: {tag} {r.target_id} appears twice (first "
                                      f"at line {seen[key]})", **where(path, el))
                seen[key] = el.sourceline
                records.append(r)
    if len(set(numbers)) != len(numbers):
        dup = sorted({n for n in numbers if numbers.count(n) > 1})[0]
        raise FormatError(f"frame {dup} is listed twice", path=path, element="frame")
    # frame N is image N of the sequence, whose first image is frame 0 (CAVIAR numbering)
    n_frames = (max(numbers) + 1) if numbers else 0
    seq = located(path, root, lambda: SequenceInfo(name=root.get("name", ""), first_frame=0,
                                                   n_frames=n_frames))
    targets = _targets(records)
    return located(path, root, lambda: Annotation(sequence=seq, targets=targets,
                                                  records=tuple(records)))


def _targets(records: list[TargetRecord]) -> tuple[Target, ...]:
    first: dict[tuple, TargetRecord] = {}
    members: dict[int, set[int]] = defaultdict(set)
    for r in sorted(records, key=lambda r: r.frame):
        first.setdefault(r.key, r)
        if r.kind == Kind.GROUP and r.members:
            members[r.target_id].update(r.members)
    out = []
    for key, r in first.items():
        out.append(Target(r.target_id, r.kind, label=r.attribute(P + "role", "") or "",
                          members=tuple(sorted(members.get(r.target_id, ()))) if r.kind == Kind.GROUP else ()))
    return tuple(out)


def read(path: str | os.PathLike[str]) -> Annotation:
    """Read a CAVIAR CVML file (LF or CRLF line endings).

    Raises
    ------
    FormatError
        With file, line and element for anything that is not CVML.
    """
    return from_tree(parse_xml(path), str(path))


# ----------------------------------------------------------------------------- writing

def _sub_text(parent, tag: str, text: str, **attrib: str) -> etree._Element:
    el = etree.SubElement(parent, tag)
    for k, v in attrib.items():
        el.set(k, v)
    el.text = text
    return el


def _appearance(r: TargetRecord, first: bool, last: bool) -> str:
    v = r.attribute(P + "appearance")
    if v is not None:
        return v
    if r.occluded:
        return "occluded"
    if first:
        return "appear"
    if last:
        return "disappear"
    return "visible"


def _orientation(r: TargetRecord) -> str:
    v = r.attribute(P + "orientation")
    if v is not None:
        return v
    if r.ellipse is not None:
        return str(int(round(math.degrees(r.ellipse.angle % math.pi))) % 180)
    return "0"


def _write_hypotheses(el, r: TargetRecord, t: Target | None) -> None:
    mine, _ = split_attrs(r.attributes, P)
    count = mine.get("hypotheses")
    if count == "none":  # the object had no <hypothesislist>
        return
    hl = etree.SubElement(el, "hypothesislist")
    n = int(count) if count is not None and count.isdigit() else 1
    for k in range(1, n + 1):
        pre = "" if k == 1 else f"hyp{k}."
        stored = {key[len(pre):]: v for key, v in mine.items() if key.startswith(pre)
                  and (key[len(pre):].split(".")[0] in _HYP_FIELDS + ("hypothesis",))}
        if not stored:  # not from CAVIAR: a neutral hypothesis
            stored = {"hypothesis.id": str(k), "hypothesis.prev": "1.0",
                      "hypothesis.evaluation": "1.0"}
            for f in _HYP_FIELDS:
                stored[f] = t.label if (f == "role" and t is not None and t.label) else "none"
                stored[f + ".evaluation"] = "1.0"
        h = etree.SubElement(hl, "hypothesis")
        for a in _HYP_ATTRS:
            if f"hypothesis.{a}" in stored:
                h.set(a, stored[f"hypothesis.{a}"])
        for f in _HYP_FIELDS:
            if f in stored:
                c = _sub_text(h, f, stored[f])
                if f + ".evaluation" in stored:
                    c.set("evaluation", stored[f + ".evaluation"])


def _write_body(el, r: TargetRecord) -> None:
    mine, _ = split_attrs(r.attributes, P + "body.")
    points = [(n, x, y) for n, x, y in r.parts if n in _PART_ELEMENT]
    if not points and P + "body" not in dict(r.attributes):
        return
    body = etree.SubElement(el, "body")
    by_name = {n: (x, y) for n, x, y in points}

    def point(parent, tag, name):
        x, y = by_name[name]
        p = etree.SubElement(parent, tag)
        p.set("xc", fmt_num(x))
        p.set("yc", fmt_num(y))
        extra = {k.split(".", 1)[1]: v for k, v in mine.items() if k.split(".", 1)[0] == name}
        for a in _POINT_ATTR_ORDER:
            if a in extra:
                p.set(a, extra.pop(a))
        for a in sorted(extra):
            p.set(a, extra[a])

    if "head" in by_name:
        point(body, "head", "head")
    for container in ("shoulders", "hands", "feet"):
        sides = [s for s in ("right", "left") if BODY_PARTS[(container, s)] in by_name]
        if sides:
            c = etree.SubElement(body, container)
            for s in sides:
                point(c, s, BODY_PARTS[(container, s)])


def _write_entity(parent, r: TargetRecord, t: Target | None, first: bool, last: bool) -> None:
    tag = "object" if r.kind == Kind.SINGLE else "group"
    el = etree.SubElement(parent, tag)
    el.set("id", str(r.target_id))
    if r.confidence is not None:
        el.set("confidence", fmt_num(r.confidence))
    _sub_text(el, "orientation", _orientation(r))
    write_centre_box(el, record_box(r))
    if r.kind == Kind.SINGLE:
        _write_body(el, r)
    if r.kind == Kind.GROUP:
        members = r.members if r.members is not None else (t.members if t is not None else ())
        _sub_text(el, "members", ",".join(str(m) for m in members))
    _sub_text(el, "appearance", _appearance(r, first, last))
    _write_hypotheses(el, r, t)


def to_bytes(ann: Annotation) -> bytes:
    """The CVML document of ``ann``: every frame from ``first_frame`` for ``n_frames``
    frames (or up to the last record), each with an ``objectlist`` and a ``grouplist``; the
    sequence's first frame is written as frame 0 (CAVIAR numbering)."""
    ann = ann.renumbered(0)
    root = etree.Element("dataset")
    root.set("name", ann.sequence.name)
    targets = {t.key: t for t in ann.targets}
    bounds: dict[tuple, tuple[int, int]] = {}
    for r in ann.records:
        lo, hi = bounds.get(r.key, (r.frame, r.frame))
        bounds[r.key] = (min(lo, r.frame), max(hi, r.frame))
    for number in frame_range(ann):
        fr = etree.SubElement(root, "frame")
        fr.set("number", str(number))
        recs = ann.records_at(number)
        for kind, tag in ((Kind.SINGLE, "objectlist"), (Kind.GROUP, "grouplist")):
            lst = etree.SubElement(fr, tag)
            for r in recs:
                if r.kind == kind:
                    lo, hi = bounds[r.key]
                    _write_entity(lst, r, targets.get(r.key), r.frame == lo, r.frame == hi)
    try:
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    except ValueError as exc:
        raise AnnotationError(f"cannot write CAVIAR XML: {exc}") from None


def losses(ann: Annotation) -> list[str]:
    """What CVML cannot hold: events, ellipses/contours/masks (only the box is written),
    occluded regions, parts other than CAVIAR's body points, non-CAVIAR attributes,
    keyframe/source flags, ``visible=False``, image size and fps, provenance."""
    out = []
    n = len(ann.records)
    def count(pred) -> int:
        return sum(1 for r in ann.records if pred(r))
    if ann.events:
        out.append(f"{len(ann.events)} events (CAVIAR has no event list)")
    if c := count(lambda r: r.box is None):
        out.append(f"{c} of {n} records have no box: their box is derived from the "
                   "ellipse/contour")
    if c := count(lambda r: r.contour is not None or r.mask_file or r.own_ellipse):
        out.append(f"ellipse/contour/mask geometry of {c} records (only boxes are written)")
    if c := count(lambda r: bool(r.occluded_regions)):
        out.append(f"occluded regions of {c} records")
    if c := count(lambda r: any(p[0] not in _PART_ELEMENT and p[0] != "feet" for p in r.parts)
                  or (r.part("feet") is not None and r.part("left_foot") is None
                      and r.part("right_foot") is None)):
        out.append(f"parts other than CAVIAR body points in {c} records (e.g. a single feet point)")
    if c := count(lambda r: r.kind == Kind.GROUP and r.parts):
        out.append(f"body parts of {c} group records")
    if c := count(lambda r: any(not k.startswith(P) for k, _ in r.attributes)):
        out.append(f"non-CAVIAR attributes of {c} records")
    if c := count(lambda r: not r.keyframe or r.source.value not in ("manual",)):
        out.append(f"keyframe/source flags of {c} records")
    if c := count(lambda r: not r.visible):
        out.append(f"visible=False of {c} records")
    if any(t.attributes for t in ann.targets):
        out.append("target attributes")
    if any(t.label and t.label != _first_role(ann, t) for t in ann.targets):
        out.append("target labels that are not the role of the first hypothesis")
    if ann.sequence.width or ann.sequence.height or ann.sequence.fps:
        out.append("image size and frame rate")
    if ann.provenance is not None or ann.attributes:
        out.append("provenance and annotation attributes")
    out += renumbering_loss(ann, "CAVIAR", 0)
    out += recordless_targets(ann)
    return out


def _first_role(ann: Annotation, t: Target) -> str:
    tr = ann.track(t.target_id, t.kind)
    return (tr[0].attribute(P + "role", "") or "") if tr else ""


def write(ann: Annotation, path: str | os.PathLike[str]) -> list[str]:
    """Write ``ann`` as CAVIAR CVML, atomically; returns :func:`losses`."""
    data = to_bytes(ann)
    atomic_write_bytes(path, data)
    return losses(ann)
