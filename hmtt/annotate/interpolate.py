"""Keyframe interpolation: fill the frames between two keyframes of a target.

Between consecutive keyframes ``k0`` (frame ``f0``) and ``k1`` (frame ``f1``) every frame
``f`` gets a record whose geometry is ``k0 + s·(k1 − k0)`` with ``s = ease((f − f0)/(f1 − f0))``:

* ellipse: centre and axes linearly, the angle along the *shortest arc* (an ellipse's
  orientation is defined modulo π, so 170° → 10° passes through 0°, not 90°);
* box: ``x, y, w, h`` linearly;
* contour: vertex by vertex when both keyframes have contours with the same number of
  vertices (otherwise no contour);
* parts present in both keyframes (head, feet …): linearly.

Generated records are ``Source.INTERPOLATED`` with ``keyframe=False``; an existing
non-keyframe record in between gets the new geometry (and the interpolated parts) but keeps
its own occlusion flags, hidden regions, attributes and the parts that interpolation does
not give; a keyframe is never touched (a point set with ``set-part`` on an interpolated
frame makes that record a keyframe: :func:`hmtt.annotate.edits.set_part`). A gap with a frame marked absent (an ``outside`` mark of
:func:`hmtt.annotate.edits.mark_outside`, or a CVAT ``outside`` marker:
:func:`hmtt.annotate.edits.absent_frames`) is not filled, nor one longer than ``max_gap``. The occluded flag is kept only when both
keyframes have it; hidden-region polygons are not interpolated. Free attributes are those
of the earlier keyframe (a CAVIAR ``appearance`` becomes ``visible`` or ``occluded``, a
CAVIAR ``orientation`` follows interpolated ellipses, a mask's ``mask.origin`` is left
out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hmtt.annotate.edits import (MASK_ORIGIN_ATTR, FrameRange, _caviar_appearance,
                                 _caviar_orientation, _name, _target, absent_frames)
from hmtt.annotations import Annotation, Kind, Source, TargetRecord
from hmtt.errors import AnnotationError
from hmtt.geometry import Box, Ellipse, Polygon

__all__ = ["EASINGS", "InterpolationConfig", "SkippedGap", "interpolate", "interpolate_records",
           "lerp_angle", "skipped_gaps"]

EASINGS = {
    "linear": lambda t: t,
    "smooth": lambda t: t * t * (3.0 - 2.0 * t),  # smoothstep: zero speed at both keyframes
    "ease-in": lambda t: t * t,
    "ease-out": lambda t: 1.0 - (1.0 - t) * (1.0 - t),
}


@dataclass(frozen=True, slots=True)
class InterpolationConfig:
    """How interpolation fills gaps."""

    easing: str = "linear"  # one of EASINGS: linear, smooth (3t²−2t³), ease-in, ease-out
    max_gap: int | None = None  # leave gaps of more than this many frames empty (None: fill all)

    def __post_init__(self) -> None:
        if self.easing not in EASINGS:
            raise ValueError(f"easing must be one of {', '.join(EASINGS)}. Got {self.easing!r}.")
        if self.max_gap is not None and self.max_gap < 1:
            raise ValueError(f"max_gap must be >= 1 or None. Got {self.max_gap}.")


def lerp_angle(a0: float, a1: float, s: float) -> float:
    """Orientation (radians, modulo π) a fraction ``s`` of the way from ``a0`` to ``a1``
    along the shortest arc."""
    d = (a1 - a0 + math.pi / 2.0) % math.pi - math.pi / 2.0
    return (a0 + s * d) % math.pi


def _lerp(a: float, b: float, s: float) -> float:
    return a + s * (b - a)


def interpolate_records(k0: TargetRecord, k1: TargetRecord, frame: int,
                        easing: str = "linear") -> TargetRecord:
    """The interpolated record of ``k0``'s target at ``frame`` (strictly between the two
    keyframes)."""
    if not k0.frame < frame < k1.frame:
        raise AnnotationError(f"frame {frame} is not between keyframes {k0.frame} and {k1.frame}.")
    s = EASINGS[easing]((frame - k0.frame) / (k1.frame - k0.frame))
    try:
        b0, b1 = k0.region_box(), k1.region_box()
    except AnnotationError:
        raise AnnotationError(f"{_name(k0.kind, k0.target_id)}: keyframes {k0.frame}/{k1.frame} "
                              "have only mask files; set a box, ellipse or polygon to "
                              "interpolate.") from None
    ellipse = box = contour = None
    if k0.ellipse is not None or k1.ellipse is not None:
        e0, e1 = k0.region_ellipse(), k1.region_ellipse()
        ellipse = Ellipse.make(_lerp(e0.cx, e1.cx, s), _lerp(e0.cy, e1.cy, s),
                               _lerp(e0.major, e1.major, s), _lerp(e0.minor, e1.minor, s),
                               lerp_angle(e0.angle, e1.angle, s))
    if k0.box is not None or k1.box is not None or ellipse is None:
        box = Box(*(_lerp(a, b, s) for a, b in zip(b0.xywh, b1.xywh)))
    if (k0.contour is not None and k1.contour is not None
            and len(k0.contour.points) == len(k1.contour.points)):
        contour = Polygon(tuple((_lerp(x0, x1, s), _lerp(y0, y1, s)) for (x0, y0), (x1, y1)
                                in zip(k0.contour.points, k1.contour.points)))
    p1 = {n: (x, y) for n, x, y in k1.parts}
    parts = tuple((n, _lerp(x, p1[n][0], s), _lerp(y, p1[n][1], s)) for n, x, y in k0.parts
                  if n in p1)
    # k0's attributes, but not the place of a mask file the generated record does not have
    attributes = tuple((k, v) for k, v in k0.attributes if k != MASK_ORIGIN_ATTR)
    rec = TargetRecord(frame, k0.target_id, k0.kind, ellipse=ellipse, box=box, contour=contour,
                       visible=k0.visible or k1.visible, occluded=k0.occluded and k1.occluded,
                       parts=parts, members=k0.members, keyframe=False,
                       source=Source.INTERPOLATED, attributes=attributes)
    # a CAVIAR 'appear' of k0 must not be copied onto the frames after it, nor its
    # orientation when the keyframes' ellipses turn
    if k0.ellipse is not None or k1.ellipse is not None:
        rec = _caviar_orientation(rec, rec.ellipse)
    return _caviar_appearance(rec)


@dataclass(frozen=True, slots=True)
class SkippedGap:
    """A gap between two keyframes that :func:`interpolate` leaves empty, and why."""

    kind: Kind
    target_id: int
    first: int  # first frame of the gap
    last: int  # last frame of the gap
    absent: tuple[int, ...]  # its frames marked absent (outside marks, CVAT markers)
    too_long: bool  # longer than ``max_gap``


def _gaps(ann: Annotation, target_id: int | None, frames: FrameRange | None, kind: Kind,
          cfg: InterpolationConfig):
    """Every gap between consecutive keyframes (both in ``frames``) of the selected targets:
    ``(kind, target_id, track, k0, k1, skipped)``, ``skipped`` the :class:`SkippedGap`
    when the gap is left empty, else None."""
    if target_id is not None:
        keys = [(Kind(kind), int(target_id))]
        _target(ann, int(target_id), Kind(kind))  # raises for an unknown id
    else:
        keys = [t.key for t in ann.targets]
    for k, tid in keys:
        track = ann.track(tid, k)
        kfs = [r for r in track if r.keyframe
               and (frames is None or frames[0] <= r.frame <= frames[1])]
        marked = absent_frames(ann, tid, k)
        for k0, k1 in zip(kfs, kfs[1:]):
            gap = k1.frame - k0.frame - 1
            if gap <= 0:
                continue
            too_long = cfg.max_gap is not None and gap > cfg.max_gap
            absent = tuple(f for f in range(k0.frame + 1, k1.frame) if f in marked)
            skipped = (SkippedGap(k, tid, k0.frame + 1, k1.frame - 1, absent, too_long)
                       if too_long or absent else None)
            yield k, tid, track, k0, k1, skipped


def skipped_gaps(ann: Annotation, *, target_id: int | None = None,
                 frames: FrameRange | None = None, kind: Kind = Kind.SINGLE,
                 config: InterpolationConfig | None = None) -> list[SkippedGap]:
    """The gaps :func:`interpolate` (same arguments) leaves empty: a frame in them is
    marked absent, or they are longer than ``max_gap``."""
    cfg = config or InterpolationConfig()
    return [g[5] for g in _gaps(ann, target_id, frames, kind, cfg) if g[5] is not None]


def interpolate(ann: Annotation, *, target_id: int | None = None,
                frames: FrameRange | None = None, kind: Kind = Kind.SINGLE,
                config: InterpolationConfig | None = None) -> Annotation:
    """Fill the gaps between consecutive keyframes.

    Parameters
    ----------
    ann : Annotation
    target_id : int, optional
        Only this target (of ``kind``); every target of every kind when None.
    frames : (first, last), optional
        Only between keyframes that both lie in this inclusive range.
    config : InterpolationConfig, optional
        Easing and maximum gap.

    Returns
    -------
    Annotation with the generated records (keyframes untouched). :func:`skipped_gaps`
    lists the gaps left empty.
    """
    cfg = config or InterpolationConfig()
    replaced: dict[tuple, TargetRecord] = {}
    for k, tid, track, k0, k1, skipped in _gaps(ann, target_id, frames, kind, cfg):
        if skipped is not None:
            continue
        existing = {r.frame: r for r in track if k0.frame < r.frame < k1.frame}
        for f in range(k0.frame + 1, k1.frame):
            new = interpolate_records(k0, k1, f, cfg.easing)
            old = existing.get(f)
            if old is not None:  # the geometry is regenerated, the frame's flags kept
                made = {p[0] for p in new.parts}
                new = new.replace(visible=old.visible, occluded=old.occluded,
                                  occluded_regions=old.occluded_regions,
                                  attributes=old.attributes,
                                  parts=new.parts + tuple(p for p in old.parts
                                                          if p[0] not in made))
                if k0.ellipse is not None or k1.ellipse is not None:
                    new = _caviar_orientation(new, new.ellipse)
            replaced[(f, k, tid)] = new
    if not replaced:
        return ann
    keep = [r for r in ann.records if (r.frame, r.kind, r.target_id) not in replaced]
    return ann.with_records(keep + list(replaced.values()))
