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
:func:`remove_stale_masks` removes the mask PNGs of an earlier export that the new index
does not list (``hmtt-annotate masks`` calls it after each export).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

import numpy as np

from hmtt._io import atomic_write_all
from hmtt._progress import progress
from hmtt.annotate.edits import mask_origin
from hmtt.annotations import Annotation, Kind, TargetRecord
from hmtt.errors import AnnotationError
from hmtt.geometry import Mask, box_mask, ellipse_mask, polygon_mask

__all__ = ["full_mask", "visible_mask", "record_masks", "export_masks", "mask_path",
           "is_mask_path", "mask_sources", "remove_stale_masks"]

MASK_SETS = ("full", "visible")
"""The two mask sets, the sub-folders of ``OUT``."""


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


def _target_folder(prefix: str, target_id: int) -> str:
    return f"{prefix}{target_id:04d}"


def _frame_file(frame: int) -> str:
    return f"{frame:06d}.png"


def mask_path(out_dir: Path, which: str, rec: TargetRecord) -> Path:
    prefix = "g" if rec.kind == Kind.GROUP else "t"
    return Path(out_dir) / which / _target_folder(prefix, rec.target_id) / _frame_file(rec.frame)


def is_mask_path(relative: str | Path) -> bool:
    """Whether ``relative`` (to ``OUT``) is a path :func:`mask_path` gives for some record:
    ``{full,visible}/{t|g}ID/FRAME.png`` spelt as the writer spells it (not ``t7`` nor
    ``0011.png`` where it writes ``t0007`` and ``000011.png``)."""
    parts = Path(relative).parts
    if len(parts) != 3 or parts[0] not in MASK_SETS or parts[1][:1] not in ("t", "g"):
        return False
    folder, name = parts[1], parts[2]
    try:
        target_id, frame = int(folder[1:]), int(name.removesuffix(".png"))
    except ValueError:
        return False
    return _target_folder(folder[0], target_id) == folder and _frame_file(frame) == name


def mask_sources(ann: Annotation, base_dir: Path | None = None) -> set[Path]:
    """The mask files ``ann``'s records take their region from (``set-region`` with a PNG),
    resolved (relative ones against ``base_dir``): an annotation's input, which may be an
    earlier export's PNG touched up by hand."""
    out = set()
    for r in ann.records:
        if r.mask_file is not None:
            p = Path(r.mask_file)
            out.add((p if p.is_absolute() or base_dir is None else base_dir / p).resolve())
    return out


def remove_stale_masks(out_dir: str | Path, index: dict, *,
                       sources: Iterable[str | Path] = ()) -> list[Path]:
    """Remove the mask PNGs in ``out_dir`` that :func:`export_masks` would name
    (:func:`is_mask_path`) and that ``index`` (the export just written) does not list: an
    earlier export's records that this one does not have. No other file is touched; a
    target folder (and ``full/``, ``visible/``) left empty by the removal is removed too.
    A ``full/``, ``visible/`` or target folder that is a symbolic link is not looked into:
    the folder it points to is not the exporter's. ``sources`` (:func:`mask_sources`) are
    never removed: the annotation reads its regions from them. Returns the removed files,
    sorted."""
    out = Path(out_dir)
    keep = {out / e[which] for e in index["records"] for which in MASK_SETS}
    inputs = {Path(p).resolve() for p in sources}
    removed: list[Path] = []
    for which in MASK_SETS:
        top = out / which
        if top.is_symlink() or not top.is_dir():
            continue
        emptied = False
        for folder in sorted(top.iterdir()):
            if folder.is_symlink() or not folder.is_dir():
                continue
            stale = sorted(p for p in folder.iterdir()
                           if is_mask_path(p.relative_to(out)) and p not in keep
                           and p.is_file() and p.resolve() not in inputs)
            for p in stale:
                p.unlink()
            removed += stale
            if stale and not any(folder.iterdir()):
                folder.rmdir()
                emptied = True
        if emptied and not any(top.iterdir()):
            top.rmdir()
    return removed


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
    region) leaves a previous export in ``out_dir`` as it was. The PNGs of a previous
    export that this one does not write are left; :func:`remove_stale_masks` removes them.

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
    # OUT and its per-target folders made (OUT also when no record was selected); the index last
    index_text = json.dumps(index, indent=1, sort_keys=True) + "\n"
    atomic_write_all({**pngs, out / "index.json": index_text})
    return index
