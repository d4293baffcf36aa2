"""Per-target, per-frame mask PNGs in two sets (§6.3, Fig. 6.22).

* ``full/`` — the target's whole extent, occluded parts included (tracking evaluation);
* ``visible/`` — the visible parts only: the full extent minus the occluded-region
  polygons, empty for a record marked not visible (segmentation evaluation).

A record's full extent is, by priority, its mask file (a crop placed at its
``mask.origin``, :func:`hmtt.annotate.edits.mask_origin`), its contour, its ellipse, its
box, sampled as in the unit-square grid of :mod:`hmtt.geometry`: pixel ``(i, j)`` is the square
``[i, i+1) × [j, j+1)``, inside when its centre is (so a box and the polygon of the same
rectangle give the same pixels). Files: ``OUT/{full,visible}/{t|g}{id:04d}/{frame:06d}.png``
(``t`` a person, ``g`` a group), 8-bit, image size, 255 inside; ``OUT/index.json`` lists
every file with its pixel count. ``OUT`` and its sub-folders are created.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

import numpy as np

from hmtt._io import atomic_write_bytes, atomic_write_text
from hmtt._progress import progress
from hmtt.annotate.edits import mask_origin
from hmtt.annotations import Annotation, Kind, TargetRecord
from hmtt.errors import AnnotationError
from hmtt.geometry import Mask, box_mask, ellipse_mask, polygon_mask

__all__ = ["full_mask", "visible_mask", "record_masks", "export_masks", "mask_path"]


def _who(rec: TargetRecord) -> str:
    return f"frame {rec.frame}, {'group' if rec.kind == Kind.GROUP else 'target'} {rec.target_id}"


def full_mask(rec: TargetRecord, width: int, height: int, *,
              base_dir: Path | None = None) -> Mask:
    """The record's whole extent as a mask of a ``width × height`` image (pixels sampled as
    in the unit-square grid of :mod:`hmtt.geometry`; a mask PNG placed at the record's ``mask.origin``)."""
    if rec.mask_file is not None:
        from hmtt.annotate.script import read_mask_png

        p = Path(rec.mask_file)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        x0, y0 = mask_origin(rec)
        m = read_mask_png(p, x0, y0)
    elif rec.contour is not None and len(rec.contour.points) >= 3:
        m = polygon_mask(rec.contour)
    elif rec.ellipse is not None:
        m = ellipse_mask(rec.ellipse)
    elif rec.box is not None:
        m = box_mask(rec.box)
    else:
        raise AnnotationError(f"{_who(rec)}: no region.")
    return m.clipped(width, height).cropped()


def visible_mask(rec: TargetRecord, full: Mask, width: int, height: int) -> Mask:
    """``full`` minus the record's occluded regions (empty when not visible)."""
    if not rec.visible:
        return Mask.empty()
    out = full
    for poly in rec.occluded_regions:
        out = out.difference(polygon_mask(poly))
    return out


def record_masks(rec: TargetRecord, width: int, height: int, *,
                 base_dir: Path | None = None) -> tuple[Mask, Mask]:
    """``(full, visible)`` masks of one record."""
    full = full_mask(rec, width, height, base_dir=base_dir)
    return full, visible_mask(rec, full, width, height)


def mask_path(out_dir: Path, which: str, rec: TargetRecord) -> Path:
    prefix = "g" if rec.kind == Kind.GROUP else "t"
    return Path(out_dir) / which / f"{prefix}{rec.target_id:04d}" / f"{rec.frame:06d}.png"


def _png(mask: Mask, width: int, height: int) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", mask.to_full(width, height).astype(np.uint8) * 255)
    if not ok:  # pragma: no cover - cv2 always encodes uint8 images
        raise AnnotationError("cannot encode a mask PNG.")
    return buf.tobytes()


def export_masks(ann: Annotation, out_dir: str | Path, *, width: int | None = None,
                 height: int | None = None, base_dir: Path | None = None,
                 frames: tuple[int, int] | None = None,
                 targets: Iterable[int] | None = None, kinds: Iterable[Kind] = (Kind.SINGLE,
                                                                                  Kind.GROUP),
                 quiet: bool = True) -> dict:
    """Write the two mask sets; returns the index (also written as ``index.json``).

    Every mask PNG and the index are built in memory before any file is written (each
    then atomically): a record whose region cannot be read (a missing mask file, no
    region) leaves a previous export in ``out_dir`` as it was.

    Parameters
    ----------
    width, height : int, optional
        Image size in pixels (default: the annotation's sequence size; required when that is
        unknown).
    frames : (first, last), optional
        Only these frames. ``targets``: only these ids. ``kinds``: namespaces to export.
    """
    W = width or ann.sequence.width
    H = height or ann.sequence.height
    if not W or not H:
        raise AnnotationError("the image size is unknown: give the width and height.")
    out = Path(out_dir)
    want = None if targets is None else set(targets)
    kinds = set(kinds)
    recs = [r for r in ann.records
            if r.kind in kinds and (want is None or r.target_id in want)
            and (frames is None or frames[0] <= r.frame <= frames[1])]
    files = []
    # every PNG encoded before any is written: a record that fails leaves the previous
    # export as it was, not new masks of the records before it beside an old index.json
    pngs: dict[Path, bytes] = {}
    for r in progress(recs, total=len(recs), desc="masks", quiet=quiet, unit="record"):
        full, vis = record_masks(r, W, H, base_dir=base_dir)
        entry = {"frame": r.frame, "target": r.target_id, "kind": r.kind.value}
        for which, m in (("full", full), ("visible", vis)):
            p = mask_path(out, which, r)
            pngs[p] = _png(m, W, H)
            entry[which] = str(p.relative_to(out))
            entry[f"{which}_pixels"] = m.area
        files.append(entry)
    index = {"width": W, "height": H, "sequence": ann.sequence.name, "records": files}
    index_text = json.dumps(index, indent=1, sort_keys=True) + "\n"
    for p, data in pngs.items():
        p.parent.mkdir(parents=True, exist_ok=True)  # OUT and its per-target folders
        atomic_write_bytes(p, data)
    out.mkdir(parents=True, exist_ok=True)  # also when no record was selected
    atomic_write_text(out / "index.json", index_text)
    return index
