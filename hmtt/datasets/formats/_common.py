"""Helpers shared by the ground-truth format modules: number parsing and formatting,
located errors, attribute lookups."""

from __future__ import annotations

import math
import os
from typing import Callable, Iterable, Iterator, TypeVar

from lxml import etree

from hmtt.annotations import Attrs, attrs
from hmtt.errors import AnnotationError, FormatError

T = TypeVar("T")

__all__ = ["fmt_num", "fmt_exact", "parse_float", "parse_int", "parse_bool01", "where",
           "located", "get_attr", "merge_attrs", "split_attrs", "attr_dict",
           "recordless_targets", "parse_centre_box", "write_centre_box", "box_only_losses"]


def fmt_exact(v: float) -> str:
    """``repr`` of a float: ``float(fmt_exact(v)) == v`` exactly (canonical hmtt XML)."""
    if not math.isfinite(v):
        raise AnnotationError(f"cannot write a non-finite number. Got {v!r}.")
    return repr(float(v))


def fmt_num(v: float) -> str:
    """A coordinate for the foreign formats (CAVIAR, PETS, MOT, CVAT).

    Integral values are written as integers (``361``, as CAVIAR and MOT files have them).
    Other values are written with ``repr`` when 15 significant digits already give the
    exact float, else rounded to 15 significant digits: a value read as ``548.2`` that went
    through ``x = xc - w/2`` and back (``xc = x + w/2``) is written ``548.2`` again
    instead of ``548.2000000000001``.
    """
    v = float(v)
    if not math.isfinite(v):
        raise AnnotationError(f"cannot write a non-finite number. Got {v!r}.")
    if v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    s15 = f"{v:.15g}"
    return repr(v) if float(s15) == v else s15


def where(path: str | os.PathLike[str] | None, el: etree._Element | None = None,
          element: str | None = None) -> dict:
    """Keyword arguments of :class:`FormatError` for an element."""
    return {"path": None if path is None else str(path),
            "line": None if el is None else el.sourceline,
            "element": element if element is not None else (
                None if el is None or not isinstance(el.tag, str) else el.tag)}


def located(path, el, func: Callable[[], T]) -> T:
    """Run ``func`` and turn ``ValueError`` / :class:`AnnotationError` (from the shared
    types' validation) into a :class:`FormatError` located at ``el``."""
    try:
        return func()
    except FormatError:
        raise
    except (ValueError, TypeError, AnnotationError) as exc:
        raise FormatError(str(exc), **where(path, el)) from None


def element_text(el: etree._Element, path) -> str:
    """The character data of a text-only element (``<members>0,1</members>``).

    ``el.text`` stops at the first comment or processing instruction, so
    ``<members><!-- pair -->0,1</members>`` would read as empty: the text around comments
    and processing instructions is joined instead. A child element is a
    :class:`FormatError` naming it (e.g. an ``xi:include``, which is never expanded).
    """
    parts = [el.text or ""]
    for child in el:
        if isinstance(child.tag, str):
            raise FormatError(f"unexpected <{child.tag}> in <{el.tag}> (text only)",
                              **where(path, child))
        parts.append(child.tail or "")
    return "".join(parts)


def child_text(el: etree._Element, tag: str, path) -> str | None:
    """:func:`element_text` of the first ``tag`` child of ``el`` (None without one)."""
    child = el.find(tag)
    return None if child is None else element_text(child, path)


def get_attr(el: etree._Element, name: str, path, *, required: bool = True,
             default: str | None = None) -> str | None:
    v = el.get(name)
    if v is None:
        if required:
            raise FormatError(f"missing attribute {name!r}", **where(path, el))
        return default
    return v


def parse_float(text: str | None, what: str, path, el, *, finite: bool = True,
                min_value: float | None = None) -> float:
    if text is None:
        raise FormatError(f"missing {what}", **where(path, el))
    try:
        v = float(text.strip())
    except ValueError:
        raise FormatError(f"{what} must be a number. Got {text!r}.", **where(path, el)) from None
    if finite and not math.isfinite(v):
        raise FormatError(f"{what} must be finite. Got {text!r}.", **where(path, el))
    if min_value is not None and v < min_value:
        raise FormatError(f"{what} must be >= {min_value:g}. Got {text!r}.", **where(path, el))
    return v


def parse_int(text: str | None, what: str, path, el, *, min_value: int | None = None) -> int:
    if text is None:
        raise FormatError(f"missing {what}", **where(path, el))
    s = text.strip()
    try:
        v = int(s)
    except ValueError:
        raise FormatError(f"{what} must be an integer. Got {text!r}.", **where(path, el)) from None
    if min_value is not None and v < min_value:
        raise FormatError(f"{what} must be >= {min_value}. Got {text!r}.", **where(path, el))
    return v


def parse_bool01(text: str | None, what: str, path, el, default: bool | None = None) -> bool:
    if text is None:
        if default is None:
            raise FormatError(f"missing {what}", **where(path, el))
        return default
    s = text.strip().lower()
    if s in ("1", "true", "yes"):
        return True
    if s in ("0", "false", "no"):
        return False
    raise FormatError(f"{what} must be 0 or 1. Got {text!r}.", **where(path, el))


def attr_dict(a: Attrs) -> dict[str, str]:
    return dict(a)


def merge_attrs(base: Attrs, extra: dict[str, str] | Iterable[tuple[str, str]]) -> Attrs:
    d = dict(base)
    d.update(dict(extra))
    return attrs(d)


def split_attrs(a: Attrs, prefix: str) -> tuple[dict[str, str], dict[str, str]]:
    """``(with_prefix, others)``: attributes starting with ``prefix`` (prefix removed) and
    the rest."""
    mine, rest = {}, {}
    for k, v in a:
        if k.startswith(prefix):
            mine[k[len(prefix):]] = v
        else:
            rest[k] = v
    return mine, rest


MAX_LISTED_FRAMES = 10_000_000  # frames a per-frame writer lists (about 4 days at 30 fps)


def frame_range(ann) -> range:
    """Frame numbers a per-frame XML writer lists: the sequence's range when ``n_frames`` is
    known (widened to every record), else from the first to the last record.

    Raises
    ------
    AnnotationError
        A range of more than :data:`MAX_LISTED_FRAMES` frames (one stray frame number far
        off would otherwise have the writer emit millions of empty frames)."""
    frames = ann.frames()
    if ann.sequence.n_frames is not None:
        first = ann.sequence.first_frame
        last = first + ann.sequence.n_frames - 1
        if frames:
            first, last = min(first, frames[0]), max(last, frames[-1])
    elif not frames:
        return range(0)
    else:
        first, last = frames[0], frames[-1]
    if last - first + 1 > MAX_LISTED_FRAMES:
        raise AnnotationError(f"frames {first}..{last} span {last - first + 1} frames; this "
                              f"format lists every frame and {MAX_LISTED_FRAMES} is the limit "
                              "(a stray frame number?)")
    return range(first, last + 1)


def record_box(r) -> "Box":
    """``r.region_box()`` for the box-only formats, with numeric trouble (an ellipse so
    large that its bounding box overflows) reported as :class:`AnnotationError`."""
    try:
        return r.region_box()
    except (OverflowError, ValueError) as exc:
        raise AnnotationError(f"frame {r.frame}, {r.kind.who(r.target_id)}: cannot derive a box "
                              f"from the region: {exc}") from None


def renumbering_loss(ann, format_name: str, base: int) -> list[str]:
    """The loss of a writer whose format numbers the sequence's first frame ``base`` (MOT
    1; CVAT, CAVIAR, PETS 0): the original frame numbers, when they start elsewhere."""
    if ann.sequence.first_frame != base and ann.records:
        return [f"the original frame numbers (frame {ann.sequence.first_frame} is written as "
                f"{format_name} frame {base})"]
    return []


def recordless_targets(ann) -> list[str]:
    """The loss of the declared targets (single or group) that have no record: a CVAT
    track with only ``outside`` shapes, a target kept after its records were removed. The
    per-frame formats (CAVIAR, PETS, MOT, CVAT) hold a target only through its records, so
    such a target is not written; ``[]`` when every target has a record."""
    with_records = {(r.kind, r.target_id) for r in ann.records}
    missing = [t for t in ann.targets if (t.kind, t.target_id) not in with_records]
    if not missing:
        return []
    shown = ", ".join(t.kind.who(t.target_id) for t in missing[:5])
    more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
    return [f"{len(missing)} target(s) without any record ({shown}{more}): not written"]


def parse_centre_box(el: etree._Element, path) -> "Box":
    """A ``<box xc= yc= w= h=/>`` element (CAVIAR and PETS: centre and size in pixels,
    attributes in any order) as a :class:`~hmtt.geometry.Box`; sizes must be >= 0."""
    from hmtt.geometry import Box

    xc, yc = (parse_float(el.get(k), k, path, el) for k in ("xc", "yc"))
    w, h = (parse_float(el.get(k), k, path, el, min_value=0.0) for k in ("w", "h"))
    return located(path, el, lambda: Box.from_centre(xc, yc, w, h))


def write_centre_box(parent: etree._Element, box, order: tuple[str, ...] = ("xc", "yc", "w", "h")
                     ) -> etree._Element:
    """Append ``<box xc= yc= w= h=/>`` for ``box`` (a :class:`~hmtt.geometry.Box`) to
    ``parent``, attributes in ``order`` (CAVIAR writes ``xc yc w h``, PETS ``h w xc yc``)."""
    xc, yc = box.centre
    values = {"xc": xc, "yc": yc, "w": box.w, "h": box.h}
    el = etree.SubElement(parent, "box")
    for k in order:
        el.set(k, fmt_num(values[k]))
    return el


def box_only_losses(ann, format_name: str) -> list[str]:
    """The losses shared by the formats that hold single-target boxes only (PETS, MOT):
    group records, boxes derived from other regions, the other geometry, parts, and the
    occlusion/visibility flags."""
    from hmtt.annotations import Kind

    out = []
    groups = [r for r in ann.records if r.kind == Kind.GROUP]
    if groups:
        out.append(f"{len(groups)} group records of {len(ann.target_ids(Kind.GROUP))} groups "
                   f"({format_name} has single targets only) and their memberships")
    singles = [r for r in ann.records if r.kind == Kind.SINGLE]
    if c := sum(1 for r in singles if r.box is None):
        out.append(f"{c} records have no box: their box is derived from the ellipse/contour")
    if c := sum(1 for r in singles if r.contour is not None or r.mask_file
                or r.own_ellipse):
        out.append(f"ellipse/contour/mask geometry of {c} records (only boxes are written)")
    if c := sum(1 for r in singles if r.parts):
        out.append(f"head/feet/body points of {c} records")
    if c := sum(1 for r in singles if r.occluded or r.occluded_regions or not r.visible):
        out.append(f"occlusion/visibility flags of {c} records")
    return out


def dataset_frames(tree: etree._ElementTree, path) -> Iterator[tuple[int, etree._Element]]:
    """``(frame number, <frame> element)`` of a CAVIAR / PETS ``<dataset>`` document, in
    document order; anything but ``<frame>`` children (comments aside) is a FormatError."""
    root = tree.getroot()
    if root.tag != "dataset":
        raise FormatError(f"root element is <{root.tag}>, expected <dataset>", **where(path, root))
    for fr in root:
        if not isinstance(fr.tag, str):
            continue
        if fr.tag != "frame":
            raise FormatError(f"unexpected <{fr.tag}> in <dataset>", **where(path, fr))
        yield parse_int(fr.get("number"), "frame number", path, fr), fr
