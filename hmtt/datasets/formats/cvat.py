"""CVAT for video XML 1.1 (the "interpolation" export: one ``<track>`` per object)::

    <annotations>
      <version>1.1</version>
      <meta><task><name/><size/><mode>interpolation</mode><start_frame/><stop_frame/>
                  <labels><label><name>person</name></label></labels>
                  <original_size><width/><height/></original_size></task></meta>
      <track id="0" label="person" source="manual">
        <box frame="0" outside="0" occluded="0" keyframe="1"
             xtl="10.0" ytl="20.0" xbr="40.0" ybr="100.0" z_order="0">
          <attribute name="pose">walking</attribute>
        </box>
        <box frame="5" outside="1" occluded="0" keyframe="1" .../>   the track ends here
      </track>
      <track id="1" label="person"><polygon frame="0" ... points="x,y;x,y;x,y"/></track>
    </annotations>

Mapping: a track is a single target (``id``, ``label``; ``source`` and ``group_id`` kept as
target attributes ``cvat.source`` / ``cvat.group_id``). Each shape with ``outside="0"`` is
a record: ``<box>`` → ``box`` (``xtl ytl xbr ybr`` corners; with a ``rotation``, the
rotated rectangle as ``contour`` and its bounding box as ``box``), ``<polygon>`` →
``contour``; ``occluded`` → ``TargetRecord.occluded``; ``keyframe`` →
``TargetRecord.keyframe`` (and ``source`` is ``interpolated`` for ``keyframe="0"``,
``manual`` otherwise); ``z_order`` and ``rotation`` (when not 0) → ``cvat.z_order`` /
``cvat.rotation``; shape ``<attribute>`` s → ``cvat.attr.{name}``. A shape with
``outside="1"`` makes *no* record; its frame is kept in the target attribute
``cvat.outside`` (space-separated frames; empty when the track has none). Frames are the
task's 0-based frames (``first_frame`` 0; CVAT's ``frame`` is ``start_frame + step ×`` task
frame, ``frame_filter`` ``step=N``); ``<size>`` → ``n_frames``; ``<original_size>`` →
width/height; the task's (or a job export's) ``id``, ``mode``, ``overlap``,
``start_frame``, ``stop_frame``, ``frame_filter`` and the label names are kept as
annotation attributes ``cvat.task.*`` / ``cvat.labels``.

Writing (docs/formats.md): outside markers as read for a CVAT track (a gap without one is
a hole CVAT interpolates), at every gap for other tracks, and after every track's last
record unless that is the task's last frame, never beyond it; a record is written as
``keyframe="0"`` only where CVAT's linear interpolation between the keyframes around it
gives it back, with the fewest other records made keyframes for that (polygons: always
keyframes); other annotations are renumbered from 0; boxes are derived from ellipses where
needed; groups, events, parts and other attributes cannot be held (see :func:`losses`).
CVAT for *images* (``<image>`` elements) is refused with a clear message.
"""

from __future__ import annotations

import bisect
import os

import numpy as np
from lxml import etree

from hmtt._io import atomic_write_bytes
from hmtt.annotations import Annotation, Kind, SequenceInfo, Source, Target, TargetRecord, attrs
from hmtt.datasets.formats._common import (child_text, element_text, fmt_num, located,
                                           parse_bool01, parse_float, parse_int, record_box,
                                           recordless_targets, renumbering_loss, where)
from hmtt.datasets.xmlsafe import parse_xml
from hmtt.errors import AnnotationError, FormatError
from hmtt.geometry import Box, Polygon

__all__ = ["read", "write", "losses", "to_bytes", "from_tree", "rotated_box", "ROTATION_ATTR"]

C = "cvat."
ROTATION_ATTR = C + "rotation"  # a rotated box's angle, degrees as CVAT wrote it
_TASK_KEYS = ("id", "mode", "overlap", "start_frame", "stop_frame", "frame_filter")
_UNSUPPORTED = ("polyline", "points", "cuboid", "ellipse", "mask", "skeleton", "tag")


def _points(text: str | None, path, el) -> Polygon:
    if text is None:
        raise FormatError("missing attribute 'points'", **where(path, el))
    pts = []
    for tok in text.strip().split(";"):
        if not tok.strip():
            continue
        xs, sep, ys = tok.partition(",")
        if not sep:
            raise FormatError(f"points must be 'x,y;x,y;...'. Got {text[:60]!r}.",
                              **where(path, el))
        pts.append((parse_float(xs, "point x", path, el), parse_float(ys, "point y", path, el)))
    if len(pts) < 3:
        raise FormatError(f"a polygon needs at least 3 points. Got {len(pts)}.", **where(path, el))
    return located(path, el, lambda: Polygon(tuple(pts)))


def _frame_step(text: str | None, path, el) -> int:
    """The step of a CVAT ``frame_filter`` (``step=N``; empty: 1)."""
    t = (text or "").strip()
    if not t:
        return 1
    key, sep, val = t.partition("=")
    if key.strip() != "step" or not sep:
        raise FormatError(f"frame_filter must be 'step=N'. Got {t!r}.", **where(path, el))
    return parse_int(val, "frame_filter step", path, el, min_value=1)


def _count(el, what: str, path) -> int | None:
    """The whole number >= 0 an optional meta element holds (None when absent or blank)."""
    text = None if el is None else element_text(el, path).strip()
    return parse_int(text, what, path, el, min_value=0) if text else None


def _read_meta(meta, path, out_attrs: dict[str, str]) -> dict:
    """Sequence information of ``<meta><task>`` (a task export) or ``<meta><job>`` (a job
    export, whose ``original_size`` sits under ``<meta>``); ``start``/``step`` map CVAT's
    frame numbers to task frames (``frame = start + step * task frame``)."""
    info: dict = {"start": 0, "step": 1}
    task = meta.find("task")
    if task is None:
        task = meta.find("job")
    if task is None:
        return info
    # element_text, not .text/findtext: a comment in <size> must not empty it
    name = child_text(task, "name", path)
    if name is not None:
        info["name"] = name.strip()
    if (v := _count(task.find("size"), "task size", path)) is not None:
        info["n_frames"] = v
    for k in _TASK_KEYS:
        v = child_text(task, k, path)
        if v is not None and v.strip():
            out_attrs[f"{C}task.{k}"] = v.strip()
    if (v := _count(task.find("start_frame"), "start_frame", path)) is not None:
        info["start"] = v
    el = task.find("frame_filter")
    if el is not None:
        info["step"] = _frame_step(element_text(el, path), path, el)
    osz = task.find("original_size")
    if osz is None:
        osz = meta.find("original_size")
    if osz is not None:
        for k in ("width", "height"):
            if (v := _count(osz.find(k), f"original_size {k}", path)) is not None:
                info[k] = v
    labels = [(child_text(lb, "name", path) or "").strip()
              for lb in task.iterfind("labels/label")]
    if labels:
        out_attrs[C + "labels"] = "\n".join(labels)
    return info


def from_tree(tree: etree._ElementTree, path: str) -> Annotation:
    root = tree.getroot()
    if root.tag != "annotations":
        raise FormatError(f"root element is <{root.tag}>, expected <annotations>",
                          **where(path, root))
    ann_attrs: dict[str, str] = {}
    info: dict = {"start": 0, "step": 1}
    version = None
    records: list[TargetRecord] = []
    targets: list[Target] = []
    track_ids: dict[int, int] = {}
    for child in root:
        if not isinstance(child.tag, str):
            continue
        if child.tag == "version":
            version = element_text(child, path).strip()
            if not version.startswith("1."):
                raise FormatError(f"CVAT XML version 1.x expected. Got {version!r}.",
                                  **where(path, child))
        elif child.tag == "meta":
            info = _read_meta(child, path, ann_attrs)
        elif child.tag == "image":
            raise FormatError("this is a CVAT for images export (<image> elements); export the "
                              "task as 'CVAT for video 1.1'", **where(path, child))
        elif child.tag == "track":
            tid = parse_int(child.get("id"), "track id", path, child, min_value=0)
            if tid in track_ids:
                raise FormatError(f"track {tid} appears twice (first at line {track_ids[tid]})",
                                  **where(path, child))
            track_ids[tid] = child.sourceline
            t, recs = _read_track(child, tid, path, info["start"], info["step"])
            targets.append(t)
            records.extend(recs)
        elif child.tag == "tag":
            raise FormatError("frame tags are not supported by hmtt's CVAT reader",
                              **where(path, child))
        else:
            raise FormatError(f"unexpected <{child.tag}> in <annotations>", **where(path, child))
    if version is None:
        raise FormatError("no <version> element (CVAT XML 1.1 has <version>1.1</version>)",
                          **where(path, root))
    seq = located(path, root, lambda: SequenceInfo(
        name=info.get("name", ""), width=info.get("width", 0), height=info.get("height", 0),
        first_frame=0, n_frames=info.get("n_frames")))
    return located(path, root, lambda: Annotation(sequence=seq, targets=tuple(targets),
                                                  records=tuple(records),
                                                  attributes=attrs(ann_attrs)))


def _read_track(tr, tid: int, path, start: int = 0,
                step: int = 1) -> tuple[Target, list[TargetRecord]]:
    t_attrs = {}
    for k in ("source", "group_id"):
        if tr.get(k) is not None:
            t_attrs[C + k] = tr.get(k)
    records = []
    outside: list[int] = []
    frames: dict[int, int] = {}
    for sh in tr:
        if not isinstance(sh.tag, str):
            continue
        if sh.tag in _UNSUPPORTED:
            raise FormatError(f"<{sh.tag}> shapes are not supported (hmtt reads <box> and "
                              "<polygon> tracks)", **where(path, sh))
        if sh.tag not in ("box", "polygon"):
            raise FormatError(f"unexpected <{sh.tag}> in <track>", **where(path, sh))
        number = parse_int(sh.get("frame"), "frame", path, sh, min_value=0)
        frame, rest = divmod(number - start, step)
        if rest or frame < 0:  # CVAT writes frame = start_frame + step * task frame
            raise FormatError(f"frame {number} is not a frame of this task (start_frame {start}, "
                              f"step {step})", **where(path, sh))
        if frame in frames:
            raise FormatError(f"track {tid} has two shapes at frame {frame} (first at line "
                              f"{frames[frame]})", **where(path, sh))
        frames[frame] = sh.sourceline
        is_out = parse_bool01(sh.get("outside"), "outside", path, sh, default=False)
        occluded = parse_bool01(sh.get("occluded"), "occluded", path, sh, default=False)
        keyframe = parse_bool01(sh.get("keyframe"), "keyframe", path, sh, default=True)
        r_attrs = {}
        z = sh.get("z_order")
        if z is not None:
            parse_int(z, "z_order", path, sh)
            if z.strip() != "0":
                r_attrs[C + "z_order"] = z.strip()
        rot, degrees = sh.get("rotation"), 0.0
        if rot is not None:
            degrees = parse_float(rot, "rotation", path, sh)
            if degrees != 0.0:
                r_attrs[ROTATION_ATTR] = rot.strip()
        for a in sh:
            if not isinstance(a.tag, str):
                continue
            if a.tag != "attribute" or a.get("name") is None:
                raise FormatError(f"unexpected <{a.tag}> in <{sh.tag}> (expected "
                                  "<attribute name=...>)", **where(path, a))
            r_attrs[f"{C}attr.{a.get('name')}"] = element_text(a, path)
        if sh.tag == "box":
            xtl, ytl, xbr, ybr = (parse_float(sh.get(k), k, path, sh)
                                  for k in ("xtl", "ytl", "xbr", "ybr"))
            if xbr < xtl or ybr < ytl:
                raise FormatError(f"box corners are reversed (xtl={sh.get('xtl')}, "
                                  f"xbr={sh.get('xbr')}, ytl={sh.get('ytl')}, "
                                  f"ybr={sh.get('ybr')}): negative size", **where(path, sh))
            box = located(path, sh, lambda: Box.from_xyxy(xtl, ytl, xbr, ybr))
            geom = {"box": box}
            if degrees != 0.0:  # the region is the rotated rectangle, the box its bounds
                corners = _rectangle(box, degrees)
                geom = {"contour": located(path, sh, lambda: Polygon(tuple(map(tuple, corners)))),
                        "box": Box.from_xyxy(*corners.min(axis=0), *corners.max(axis=0))}
        else:
            geom = {"contour": _points(sh.get("points"), path, sh)}
        if is_out:
            outside.append(frame)
            continue
        records.append(located(path, sh, lambda: TargetRecord(
            frame=frame, target_id=tid, kind=Kind.SINGLE, occluded=occluded, keyframe=keyframe,
            source=Source.MANUAL if keyframe else Source.INTERPOLATED,
            attributes=attrs(r_attrs), **geom)))
    # always set (empty: the track had no outside marker); the writer emits these and one
    # after every record whose next frame has none
    t_attrs[C + "outside"] = " ".join(str(f) for f in sorted(outside))
    return Target(tid, Kind.SINGLE, label=tr.get("label", ""), attributes=attrs(t_attrs)), records


def read(path: str | os.PathLike[str]) -> Annotation:
    """Read a CVAT for video 1.1 XML file; errors name file, line and element."""
    return from_tree(parse_xml(path), str(path))


# ----------------------------------------------------------------------------- writing

def _text(parent, tag: str, text: str) -> etree._Element:
    el = etree.SubElement(parent, tag)
    el.text = text
    return el


def _outside_frames(ann: Annotation, t: Target, frames: list[int], size: int) -> list[int]:
    """Task frames of a track's outside markers, all before ``size`` (CVAT refuses a shape
    beyond the task's last frame; its own exports close a track ending there with none).

    A track read from CVAT (``cvat.outside`` set) keeps its markers, so a gap without one
    stays a hole that CVAT interpolates (``hmtt-annotate review`` reports it); any other
    track is absent in every gap, so each gap starts with a marker. Either way a marker
    follows the last record: the track ends there (a split or a deletion at the end), where
    CVAT would otherwise hold the last shape to the task's end."""
    have = set(frames)
    stored = dict(t.attributes).get(C + "outside")
    if stored is None:
        out = {f + 1 for f in frames}
    else:
        out = set()
        for tok in stored.split():
            try:
                out.add(int(tok) - ann.sequence.first_frame)
            except ValueError:
                raise AnnotationError(f"target {t.target_id}: cvat.outside must list frame "
                                      f"numbers. Got {stored!r}.") from None
        if frames:
            out.add(frames[-1] + 1)
    return sorted(f for f in out if f not in have and 0 <= f < size)


def _shape_kind(recs: tuple[TargetRecord, ...]) -> str:
    # a polygon track: every record a contour, beside at most the box it implies (its
    # bounding box, as set-region polygon stores it); a rotated box stays a box
    if all(r.contour is not None and len(r.contour.points) >= 3
           and (r.box is None or (r.box == r.contour.bounding_box()
                                  and r.attribute(ROTATION_ATTR) is None)) for r in recs):
        return "polygon"
    return "box"


def rotated_box(r: TargetRecord) -> tuple[Box, float] | None:
    """The unrotated box and angle (degrees) of a record read from a rotated CVAT box: its
    contour is the rotated rectangle, its box that rectangle's bounding box."""
    rot = r.attribute(ROTATION_ATTR)
    if rot is None or r.contour is None or len(r.contour.points) != 4:
        return None
    p = np.asarray(r.contour.points, float)
    w, h = np.hypot(*(p[1] - p[0])), np.hypot(*(p[2] - p[1]))
    c = p.mean(axis=0)
    if not np.allclose(_rectangle(Box(c[0] - w / 2, c[1] - h / 2, w, h), float(rot)), p,
                       atol=1e-6):
        return None  # the contour was edited: no longer the rotated box
    return Box(c[0] - w / 2, c[1] - h / 2, w, h), float(rot)


def _rectangle(b: Box, degrees: float) -> np.ndarray:
    """(4, 2) corners of box ``b`` rotated by ``degrees`` about its centre, clockwise on the
    image (y down), from the top-left corner on: CVAT's ``rotation``."""
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    cx, cy = b.x + b.w / 2, b.y + b.h / 2
    d = np.array([[-b.w / 2, -b.h / 2], [b.w / 2, -b.h / 2], [b.w / 2, b.h / 2],
                  [-b.w / 2, b.h / 2]])
    return np.column_stack([cx + c * d[:, 0] - s * d[:, 1], cy + s * d[:, 0] + c * d[:, 1]])


def _geometry(kind: str, r: TargetRecord) -> np.ndarray:
    """What CVAT interpolates between keyframes: box corners and rotation, or the points."""
    if kind == "polygon":
        return np.asarray(r.contour.points, float).reshape(-1)
    rb = rotated_box(r)
    b, rot = rb if rb is not None else (record_box(r), 0.0)
    return np.array([*b.xyxy, rot])


def _carried(r: TargetRecord) -> tuple:
    """What an interpolated CVAT shape takes from the keyframe before it."""
    return (r.occluded, r.attribute(C + "z_order", "0"),
            tuple(sorted((k, v) for k, v in r.attributes if k.startswith(C + "attr."))))


_INTERPOLATION_TOLERANCE = 0.011  # px: CVAT exports coordinates with two decimals
_SEARCH_WORK = 64  # records ends() may look at per record of a stretch before path() goes greedy


def _keyframes(kind: str, rel: list[int], recs: tuple[TargetRecord, ...],
               outs: list[int]) -> list[bool]:
    """The keyframe flag to write per record. CVAT keeps only keyframes and interpolates the
    frames between them again (linearly for boxes, taking occlusion and attributes from the
    keyframe before), so a record read as ``keyframe="0"`` stays one only where CVAT's
    interpolation gives it back; as few other records as that allows are made keyframes
    (:func:`_fewest_keyframes`; a polygon's always: CVAT interpolates polygons its own
    way). A last check promotes any record the interpolation still misses, repeated until
    no record changes, each round one pass over the track."""
    n = len(recs)
    key = [r.keyframe or kind == "polygon" for r in recs]
    if all(key):
        return key
    outs_sorted = sorted(outs)
    run = [bisect.bisect_right(outs_sorted, f) for f in rel]  # markers before: run index
    geom = [_geometry(kind, r) for r in recs]
    # rotation unwrapped along the track (350 then 10 is a turn of 20 degrees, as CVAT
    # takes it), so that the lines _fewest_keyframes draws are CVAT's
    turn = np.unwrap([g[-1] for g in geom], period=360.0)
    geom = [np.append(g[:-1], a) for g, a in zip(geom, turn)]
    carried = [_carried(r) for r in recs]
    key = _fewest_keyframes(rel, geom, carried, key, run)
    while True:
        prev, p = [None] * n, None
        for i in range(n):
            prev[i] = p
            if key[i]:
                p = i
        nxt, q = [None] * n, None
        for i in range(n - 1, -1, -1):
            nxt[i] = q
            if key[i]:
                q = i
        new = list(key)
        for i in range(n):
            if key[i]:
                continue
            j, k = prev[i], nxt[i]
            if j is None or run[j] != run[i] or carried[j] != carried[i]:
                new[i] = True
                continue
            want = geom[j]
            if k is not None and run[k] == run[i]:
                offset = (rel[i] - rel[j]) / (rel[k] - rel[j])
                want = geom[j] + (geom[k] - geom[j]) * offset
                want[-1] = geom[j][-1] + _cvat_turn(geom[k][-1], geom[j][-1]) * offset
            if geom[i].shape != want.shape:
                new[i] = True
                continue
            err = np.abs(geom[i] - want)
            err[-1] = abs((err[-1] + 180.0) % 360.0 - 180.0)  # angles: the way round
            if err.max() > _INTERPOLATION_TOLERANCE:
                new[i] = True
        if new == key:
            return key
        key = new


def _cvat_turn(right: float, left: float) -> float:
    """The rotation CVAT interpolates from ``left`` to ``right`` degrees (its
    ``find_angle_diff``): the short way round, and 1 degree for exactly -180."""
    d = ((right - left + 180.0) % 360.0) - 180.0  # in [-180, 180)
    return 1.0 if d == -180.0 else d  # CVAT's branch for |d| >= 180 gives 1 there


def _fewest_keyframes(rel: list[int], geom: list[np.ndarray], carried: list[tuple],
                      key: list[bool], run: list[int]) -> list[bool]:
    """``key`` with the fewest records added as keyframes such that CVAT's interpolation
    gives every other record back: per run of records between outside markers, its first
    record is a keyframe (nothing comes before it), and between two consecutive keyframes
    ``j``, ``k`` every record lies on the line from ``j`` to ``k`` (within
    ``_INTERPOLATION_TOLERANCE``) and carries ``j``'s occlusion and attributes; after the
    run's last keyframe every record equals it (CVAT holds it to the marker).

    Each stretch between two keyframes that interpolation does not already give back is a
    shortest path over its records (``j -> k`` allowed as above), so a deleted keyframe
    costs the two records around it instead of the whole stretch. Deterministic: the same
    track always gets the same keyframes."""
    tol = _INTERPOLATION_TOLERANCE
    work = [0]  # records looked at by ends(), which bounds path()'s search
    g = np.asarray(geom, float)
    t = np.asarray(rel, float)
    ids: dict[tuple, int] = {}
    cid = np.array([ids.setdefault(c, len(ids)) for c in carried])
    out = list(key)

    def ends(j: int, last: int) -> np.ndarray:
        """The records ``k`` in ``(j, last]`` that CVAT interpolates the records between
        ``j`` and ``k`` back from (the slopes allowed by every record between, per
        coordinate, form an interval: ``k``'s slope must lie in it). Looked for in windows
        growing 4x until the interval is empty: no farther ``k`` can be one then."""
        inf = np.full((1, g.shape[1]), np.inf)
        width = 32
        while True:
            stop = min(last, j + width)
            work[0] += stop - j
            d = g[j + 1:stop + 1] - g[j]
            dt = (t[j + 1:stop + 1] - t[j])[:, None]
            lo = np.maximum.accumulate((d - tol) / dt, axis=0)
            hi = np.minimum.accumulate((d + tol) / dt, axis=0)
            other = np.logical_or.accumulate(cid[j + 1:stop + 1] != cid[j])  # carried differs
            slope = d / dt
            # farther round, CVAT turns the other way; but the next record (nothing
            # between to give back) is an end whatever the turn, even a half one
            turn_ok = (np.abs(d[:, -1]) < 180.0) | (np.arange(len(d)) == 0)
            ok = (slope >= np.vstack([-inf, lo[:-1]])).all(axis=1) & \
                (slope <= np.vstack([inf, hi[:-1]])).all(axis=1) & \
                ~np.concatenate([[False], other[:-1]]) & turn_ok
            if stop == last or other[-1] or (lo[-1] > hi[-1]).any():
                return np.flatnonzero(ok) + j + 1
            width *= 4

    def holds(first: int, last: int) -> np.ndarray:
        """Per record of ``first..last``: whether CVAT, holding its shape to the run's end
        ``last``, gives every record after it back (same shape and carried values)."""
        cur = g[first:last + 1]
        high = np.maximum.accumulate(cur[::-1], axis=0)[::-1]  # max over i..last
        low = np.minimum.accumulate(cur[::-1], axis=0)[::-1]
        same = np.append(cid[first + 1:last + 1] == cid[first:last], True)
        same = np.logical_and.accumulate(same[::-1])[::-1]  # i..last carry the same values
        out_ = np.ones(len(cur), bool)
        out_[:-1] = same[:-1] & ((high[1:] - cur[:-1]) <= tol).all(axis=1) & \
            ((cur[:-1] - low[1:]) <= tol).all(axis=1)
        return out_

    def path(a: int, last: int, hold: np.ndarray | None) -> None:
        """Fewest keyframes from ``a`` to ``last``: a keyframe (``hold`` None), or the
        run's last record, held from the last keyframe (``hold[k - a]``: ``k`` can be
        that keyframe). Breadth first, so the first end found is reached by the fewest;
        farthest records first, which usually finds it after a few.

        Each record of a level looks as far as its line goes, so a long level costs the
        square of the stretch (a 10000-record line with a kink at its end: 40 s): past
        _SEARCH_WORK records looked at per record of the stretch, the rest of it goes
        greedily instead (each keyframe the farthest the line from the previous one
        reaches), not the fewest but close, and the check in :func:`_keyframes` still
        makes every record come back."""
        budget = work[0] + _SEARCH_WORK * (last - a + 1)
        parent: dict[int, int] = {}
        seen = np.zeros(last - a + 1, bool)
        level, found = [a], None
        while found is None and work[0] <= budget:
            reached = []
            for j in sorted(level, reverse=True):
                ks = ends(j, last)[::-1]
                for k in ks[~seen[ks - a]].tolist():
                    seen[k - a] = True
                    parent[k] = j
                    reached.append(k)
                    if (k == last) if hold is None else hold[k - a]:
                        found = k
                        break
                if found is not None or work[0] > budget:
                    break
            level = reached
        if found is None:  # too long a search: greedily from a
            j = a
            while True:
                ks = ends(j, last)
                done = ks[hold[ks - a]] if hold is not None else ks[ks == last]
                k = int(done[0]) if done.size else int(ks[-1])
                out[k] = True
                if done.size:
                    return
                j = k
        k = found
        while k != a:
            out[k] = True
            k = parent[k]

    start = 0
    while start < len(rel):
        end = start
        while end + 1 < len(rel) and run[end + 1] == run[start]:
            end += 1
        out[start] = True
        forced = [i for i in range(start, end + 1) if out[i]]
        for a, b in zip(forced, forced[1:]):
            if b - a > 1 and int(ends(a, b)[-1]) != b:
                path(a, b, None)
        hold = holds(forced[-1], end)
        if not hold[0]:
            path(forced[-1], end, hold)
        start = end + 1
    return out


def _shape(track, kind: str, frame: int, r: TargetRecord, *, outside: bool,
           keyframe: bool) -> None:
    el = etree.SubElement(track, kind)
    el.set("frame", str(frame))
    el.set("outside", "1" if outside else "0")
    el.set("occluded", "0" if outside else ("1" if r.occluded else "0"))
    el.set("keyframe", "1" if outside or keyframe else "0")
    rb = rotated_box(r) if kind == "box" else None
    if kind == "box":
        b = rb[0] if rb is not None else record_box(r)
        x1, y1, x2, y2 = b.xyxy
        for k, v in (("xtl", x1), ("ytl", y1), ("xbr", x2), ("ybr", y2)):
            el.set(k, fmt_num(v))
    else:
        el.set("points", ";".join(f"{fmt_num(x)},{fmt_num(y)}" for x, y in r.contour.points))
    el.set("z_order", r.attribute(C + "z_order", "0"))
    if rb is not None:
        el.set("rotation", r.attribute(ROTATION_ATTR))
    for k, v in r.attributes:
        if k.startswith(C + "attr."):
            a = etree.SubElement(el, "attribute")
            a.set("name", k[len(C + "attr."):])
            a.text = v


def _task_size(ann: Annotation) -> int:
    if ann.sequence.n_frames is not None:
        return ann.sequence.n_frames
    frames = ann.frames()
    return (frames[-1] - ann.sequence.first_frame + 1) if frames else 0


def _track_plan(ann: Annotation, t: Target, size: int):
    """How a target's track is written: shape kind, task frames of its records, outside
    markers, and the keyframe flag per task frame."""
    recs = ann.track(t.target_id)
    kind = _shape_kind(recs)
    rel = [r.frame - ann.sequence.first_frame for r in recs]
    if rel and rel[0] < 0:
        raise AnnotationError(f"target {t.target_id}: frame {recs[0].frame} is before the "
                              f"first frame {ann.sequence.first_frame}")
    outs = _outside_frames(ann, t, rel, size)
    return kind, rel, outs, dict(zip(rel, _keyframes(kind, rel, recs, outs)))


def to_bytes(ann: Annotation) -> bytes:
    """The CVAT for video 1.1 document of the single targets of ``ann``."""
    root = etree.Element("annotations")
    _text(root, "version", "1.1")
    meta = etree.SubElement(root, "meta")
    task = etree.SubElement(meta, "task")
    a = dict(ann.attributes)
    size = _task_size(ann)
    _text(task, "id", a.get(C + "task.id", "0"))
    _text(task, "name", ann.sequence.name)
    _text(task, "size", str(size))
    _text(task, "mode", a.get(C + "task.mode", "interpolation"))
    _text(task, "overlap", a.get(C + "task.overlap", "0"))
    _text(task, "start_frame", a.get(C + "task.start_frame", "0"))
    _text(task, "stop_frame", a.get(C + "task.stop_frame", str(max(size - 1, 0))))
    if C + "task.frame_filter" in a:
        _text(task, "frame_filter", a[C + "task.frame_filter"])
    singles = [t for t in ann.targets if t.kind == Kind.SINGLE]
    names = [n for n in a.get(C + "labels", "").split("\n") if n]
    for t in singles:
        label = t.label or "person"
        if label not in names:
            names.append(label)
    labels = etree.SubElement(task, "labels")
    for n in names:
        lb = etree.SubElement(labels, "label")
        _text(lb, "name", n)
    if ann.sequence.width or ann.sequence.height:
        osz = etree.SubElement(task, "original_size")
        _text(osz, "width", str(ann.sequence.width))
        _text(osz, "height", str(ann.sequence.height))
    try:  # CVAT's frame numbers: start_frame + step * task frame (as read)
        start = int(a.get(C + "task.start_frame", "0") or 0)
        step = _frame_step(a.get(C + "task.frame_filter"), None, None)
    except (ValueError, FormatError) as exc:
        raise AnnotationError(f"cvat.task.start_frame / frame_filter: {exc}") from None
    for t in singles:
        recs = ann.track(t.target_id)
        if not recs:  # no geometry to write a shape with: reported by losses()
            continue
        if t.target_id < 0:
            raise AnnotationError(f"CVAT track ids are non-negative. Got target {t.target_id}.")
        track = etree.SubElement(root, "track")
        track.set("id", str(t.target_id))
        track.set("label", t.label or "person")
        ta = dict(t.attributes)
        track.set("source", ta.get(C + "source", "manual"))
        if C + "group_id" in ta:
            track.set("group_id", ta[C + "group_id"])
        kind, rel, outs, keys = _track_plan(ann, t, size)
        by_frame = dict(zip(rel, recs))
        key_frames = [g for g in rel if keys[g]]  # ascending, as rel
        for f in sorted(set(rel) | set(outs)):
            number = start + step * f  # CVAT's frame numbers (task frame f)
            if f in by_frame:
                _shape(track, kind, number, by_frame[f], outside=False, keyframe=keys[f])
            else:
                # the last keyframe's shape: CVAT interpolates the shapes after it toward
                # this marker, so they are held, as _keyframes assumed
                i = bisect.bisect_left(key_frames, f)
                ref = by_frame[key_frames[i - 1]] if i else by_frame[rel[0]]
                _shape(track, kind, number, ref, outside=True, keyframe=True)
    try:
        return etree.tostring(root, xml_declaration=True, encoding="utf-8", pretty_print=True)
    except ValueError as exc:
        raise AnnotationError(f"cannot write CVAT XML: {exc}") from None


def losses(ann: Annotation) -> list[str]:
    """What CVAT for video (as hmtt writes it) cannot hold."""
    out = []
    groups = [r for r in ann.records if r.kind == Kind.GROUP]
    if groups:
        out.append(f"{len(groups)} group records of {len(ann.target_ids(Kind.GROUP))} groups and "
                   "their memberships (written tracks are single targets)")
    singles = [r for r in ann.records if r.kind == Kind.SINGLE]
    kinds = {t.target_id: _shape_kind(ann.track(t.target_id)) for t in ann.targets
             if t.kind == Kind.SINGLE and ann.track(t.target_id)}
    if c := sum(1 for r in singles if kinds.get(r.target_id) == "box" and r.box is None):
        out.append(f"{c} records have no box: their box is derived from the ellipse/contour")
    if c := sum(1 for r in singles if r.mask_file
                or (r.contour is not None and kinds.get(r.target_id) == "box"
                    and rotated_box(r) is None)  # a rotated box's contour is the box itself
                or r.own_ellipse):
        out.append(f"ellipse/mask (or contour beside a box) geometry of {c} records")
    if c := sum(1 for r in singles if r.parts or r.occluded_regions):
        out.append(f"head/feet/body points and occluded regions of {c} records")
    if c := sum(1 for r in singles if not r.visible):
        out.append(f"visible=False of {c} records")
    if c := sum(1 for r in singles if r.confidence is not None):
        out.append(f"confidence of {c} records")
    size, made_key = _task_size(ann), 0
    for t in ann.targets:
        if t.kind == Kind.SINGLE and ann.track(t.target_id):
            _, rel, _, keys = _track_plan(ann, t, size)
            made_key += sum(1 for f, r in zip(rel, ann.track(t.target_id))
                            if keys[f] and not r.keyframe)
    if made_key:
        out.append(f"the interpolated flag of {made_key} records, written as keyframes (CVAT "
                   "keeps only keyframes and would interpolate other values there)")
    if c := sum(1 for r in singles if r.attribute(ROTATION_ATTR) is not None
                and rotated_box(r) is None):
        out.append(f"rotation of {c} records whose rotated box was edited (their bounding box "
                   "is written unrotated)")
    if c := sum(1 for r in singles if r.source not in (
            Source.MANUAL if r.keyframe else Source.INTERPOLATED,)):
        out.append(f"source of {c} records (CVAT keeps the keyframe flag only)")
    if c := sum(1 for r in singles if any(not k.startswith(C) for k, _ in r.attributes)):
        out.append(f"non-CVAT attributes of {c} records")
    if any(any(not k.startswith(C) for k, _ in t.attributes) for t in ann.targets):
        out.append("non-CVAT target attributes")
    if ann.events:
        out.append(f"{len(ann.events)} events")
    out += renumbering_loss(ann, "CVAT", 0)
    if ann.sequence.fps:
        out.append("frame rate")
    if ann.provenance is not None or any(not k.startswith(C) for k, _ in ann.attributes):
        out.append("provenance and annotation attributes")
    out += recordless_targets(ann)
    return out


def write(ann: Annotation, path: str | os.PathLike[str]) -> list[str]:
    """Write ``ann`` as CVAT for video 1.1 XML, atomically; returns :func:`losses`."""
    atomic_write_bytes(path, to_bytes(ann))
    return losses(ann)
