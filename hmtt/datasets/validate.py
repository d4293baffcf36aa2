"""Check a ground-truth file: the XSD (hmtt XML) plus semantic rules, as a list of problems.

Semantic rules (every format; hmtt XML with line numbers):

* every record belongs to a declared target (hmtt XML declares targets in ``<targets>``);
* a target is declared once, a target has at most one record per frame;
* group members (a group's ``members`` and a group record's ``members``) are existing
  single targets;
* events name existing targets (``targets`` and ``partners`` single targets, ``group`` a
  group) and end after they start;
* frames (records and events) lie inside the sequence range ``first_frame ..
  first_frame + n_frames - 1`` when ``n_frames`` is known;
* sizes are non-negative (box ``w``/``h``, ellipse axes with ``major >= minor``) and
  numbers finite.

Other formats are read with their reader (whose :class:`~hmtt.errors.FormatError` becomes
a problem) and the Annotation is checked.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from hmtt.annotations import Annotation, Kind
from hmtt.datasets.formats import detect_format, load_annotation
from hmtt.datasets.formats import hmtt_xml
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import FormatError

__all__ = ["Problem", "validate", "check_annotation"]


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a file: where (file, 1-based line, element) and what."""

    message: str
    path: str
    line: int | None = None
    element: str | None = None

    def __str__(self) -> str:
        where = self.path + (f":{self.line}" if self.line is not None else "")
        el = f" <{self.element}>" if self.element else ""
        return f"{where}:{el} {self.message}"

    def as_dict(self) -> dict:
        return {"path": self.path, "line": self.line, "element": self.element,
                "message": self.message}


def _from_error(exc: FormatError, path: str) -> Problem:
    return Problem(exc.message, exc.path or path, exc.line, exc.element)


def validate(path: str | os.PathLike[str], format: str | None = None) -> list[Problem]:
    """All problems found in a ground-truth file (empty list: valid).

    Parameters
    ----------
    path : path
    format : str, optional
        ``hmtt caviar pets mot cvat``; inferred from the content when None.
    """
    p = str(path)
    try:
        fmt = format or detect_format(p)
    except FormatError as exc:
        return [_from_error(exc, p)]
    if fmt == "hmtt":
        return _validate_hmtt(p)
    try:
        ann = load_annotation(p, fmt)
    except FormatError as exc:
        return [_from_error(exc, p)]
    return check_annotation(ann, p)


# ----------------------------------------------------------------------------- model checks

def check_annotation(ann: Annotation, path: str = "") -> list[Problem]:
    """Semantic problems of an in-memory Annotation (no line numbers)."""
    out: list[Problem] = []
    singles = set(ann.target_ids(Kind.SINGLE))
    groups = set(ann.target_ids(Kind.GROUP))
    s = ann.sequence
    lo = s.first_frame
    hi = None if s.n_frames is None else s.first_frame + s.n_frames - 1

    def in_range(f: int) -> bool:
        return f >= lo and (hi is None or f <= hi)

    rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
    for t in ann.targets:
        missing = [m for m in t.members if m not in singles]
        if missing:
            out.append(Problem(f"group {t.target_id} has members {missing} that are not single "
                               "targets", path, element="target"))
    for r in ann.records:
        if not in_range(r.frame):
            out.append(Problem(f"frame {r.frame} ({r.kind} {r.target_id}) is outside the "
                               f"sequence range {rng}", path, element="record"))
        if r.members:
            missing = [m for m in r.members if m not in singles]
            if missing:
                out.append(Problem(f"frame {r.frame}: group {r.target_id} has members {missing} "
                                   "that are not single targets", path, element="record"))
        if r.confidence is not None and not math.isfinite(r.confidence):
            out.append(Problem(f"frame {r.frame}: {r.kind} {r.target_id} confidence is not "
                               "finite", path, element="record"))
    for e in ann.events:
        out.extend(_event_problems(e.kind.value, e.frame, e.end_frame, e.targets, e.partners,
                                   e.group, singles, groups, in_range, rng, path, None))
    return out


def _event_problems(kind, frame, end, targets, partners, group, singles, groups, in_range, rng,
                    path, line) -> list[Problem]:
    out = []
    missing = [t for t in tuple(targets) + tuple(partners) if t not in singles]
    if missing:
        out.append(Problem(f"event {kind} at frame {frame} names targets {missing} that do not "
                           "exist", path, line, "event"))
    if group is not None and group not in groups:
        out.append(Problem(f"event {kind} at frame {frame} names group {group} that does not "
                           "exist", path, line, "event"))
    if not in_range(frame) or (end is not None and not in_range(end)):
        out.append(Problem(f"event {kind} at frame {frame} is outside the sequence range {rng}",
                           path, line, "event"))
    if end is not None and end < frame:
        out.append(Problem(f"event {kind}: end_frame {end} is before frame {frame}", path, line,
                           "event"))
    return out


# ----------------------------------------------------------------------------- hmtt XML

def _ids(text: str | None) -> list[int]:
    return [int(t) for t in (text or "").split()]


def _validate_hmtt(path: str) -> list[Problem]:
    try:
        tree = parse_xml(path)
    except FormatError as exc:
        return [_from_error(exc, path)]
    root = tree.getroot()
    if root.tag != "hmtt":
        return [Problem(f"root element is <{root.tag}>, expected <hmtt>", path, root.sourceline,
                        root.tag)]
    errors = hmtt_xml.schema_errors(tree)
    if errors:
        return [Problem(f"schema: {message}", path, line, element)
                for message, line, element in errors]
    out: list[Problem] = []
    seq = root.find("sequence")
    lo = int(seq.get("first_frame"))
    n = seq.get("n_frames")
    hi = None if n is None else lo + int(n) - 1
    rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"

    def in_range(f: int) -> bool:
        return f >= lo and (hi is None or f <= hi)

    declared: dict[tuple[str, int], int] = {}
    for t in root.find("targets").iterchildren("target"):
        key = (t.get("kind"), int(t.get("id")))
        if key in declared:
            out.append(Problem(f"{key[0]} target {key[1]} is declared twice (first at line "
                               f"{declared[key]})", path, t.sourceline, "target"))
        else:
            declared[key] = t.sourceline
    singles = {i for k, i in declared if k == "single"}
    groups = {i for k, i in declared if k == "group"}
    for t in root.find("targets").iterchildren("target"):
        missing = [m for m in _ids(t.get("members")) if m not in singles]
        if missing:
            out.append(Problem(f"group {t.get('id')} has members {missing} that are not declared "
                               "single targets", path, t.sourceline, "target"))
        if t.get("kind") == "single" and t.get("members"):
            out.append(Problem(f"single target {t.get('id')} has members (only groups have "
                               "members)", path, t.sourceline, "target"))
    for fr in root.find("frames").iterchildren("frame"):
        f = int(fr.get("number"))
        if not in_range(f):
            out.append(Problem(f"frame {f} is outside the sequence range {rng}", path,
                               fr.sourceline, "frame"))
        seen: set = set()
        for rec in fr.iterchildren("record"):
            key = (rec.get("kind"), int(rec.get("target")))
            who = f"frame {f}: {key[0]} {key[1]}"
            if key not in declared:
                out.append(Problem(f"{who}: record of an undeclared target", path,
                                   rec.sourceline, "record"))
            if key in seen:
                out.append(Problem(f"{who}: two records in one frame", path, rec.sourceline,
                                   "record"))
            seen.add(key)
            missing = [m for m in _ids(rec.get("members")) if m not in singles]
            if missing:
                out.append(Problem(f"{who}: members {missing} are not declared single targets",
                                   path, rec.sourceline, "record"))
            out.extend(_geometry_problems(rec, who, path))
    for ev in root.find("events").iterchildren("event"):
        end = ev.get("end_frame")
        group = ev.get("group")
        out.extend(_event_problems(ev.get("kind"), int(ev.get("frame")),
                                   None if end is None else int(end), _ids(ev.get("targets")),
                                   _ids(ev.get("partners")),
                                   None if group is None else int(group), singles, groups,
                                   in_range, rng, path, ev.sourceline))
    if not out:  # anything the reader still refuses (polygon syntax, ...)
        try:
            hmtt_xml.from_tree(tree, path, check_schema=False)
        except FormatError as exc:
            out.append(_from_error(exc, path))
    return out


def _geometry_problems(rec, who: str, path: str) -> list[Problem]:
    out = []
    for el in rec.iter():
        if not isinstance(el.tag, str) or el is rec and el.get("confidence") is None:
            continue
        for k, v in el.attrib.items():
            if k in ("cx", "cy", "major", "minor", "angle", "x", "y", "w", "h", "confidence"):
                if not math.isfinite(float(v)):
                    out.append(Problem(f"{who}: {k}={v} is not finite", path, el.sourceline,
                                       el.tag))
    box = rec.find("box")
    if box is not None:
        w, h = float(box.get("w")), float(box.get("h"))
        if w < 0 or h < 0:
            out.append(Problem(f"{who}: negative box size w={box.get('w')} h={box.get('h')}",
                               path, box.sourceline, "box"))
    e = rec.find("ellipse")
    if e is not None:
        major, minor = float(e.get("major")), float(e.get("minor"))
        if minor < 0 or major < 0:
            out.append(Problem(f"{who}: negative ellipse axis major={e.get('major')} "
                               f"minor={e.get('minor')}", path, e.sourceline, "ellipse"))
        elif major < minor:
            out.append(Problem(f"{who}: ellipse major axis {e.get('major')} is shorter than the "
                               f"minor axis {e.get('minor')}", path, e.sourceline, "ellipse"))
    if all(rec.find(t) is None for t in ("ellipse", "box", "contour")) and rec.get("mask") is None:
        out.append(Problem(f"{who}: a record needs a region (ellipse, box, contour or mask)",
                           path, rec.sourceline, "record"))
    return out
