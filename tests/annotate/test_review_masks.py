"""Review checks and mask export on constructed cases."""

from __future__ import annotations

import json

import cv2
import numpy as np

from hmtt.annotate import edits
from hmtt.annotate.masks import export_masks, record_masks
from hmtt.annotate.review import ReviewConfig, review
from hmtt.annotations import (Annotation, Event, EventKind, SequenceInfo, Source, TargetRecord)
from hmtt.geometry import Box, Ellipse, Polygon
from _shared import write_previous

SEQ = SequenceInfo("r", 100, 80, 25.0, 0, 30)


def checks(ann, **kw):
    return [(i.check, i.frame, i.targets) for i in review(ann, ReviewConfig(**kw))]


def test_review_finds_each_kind_of_mistake():
    recs = [TargetRecord(f, 1, box=Box(2 * f, 10, 10, 20)) for f in range(6)]
    recs[3] = recs[3].replace(box=Box(40, 10, 10, 20))       # jumps 34 px in one frame
    recs += [TargetRecord(f, 2, box=Box(50, 40, 10, 20)) for f in (0, 1, 2, 6)]  # gap 3-5
    recs += [TargetRecord(1, 3, box=Box(50.2, 40, 10, 20))]   # a duplicate of 2 at frame 1
    recs += [TargetRecord(2, 4, box=Box(150, 10, 10, 10)),    # outside the 100x80 image
             TargetRecord(3, 4, box=Box(95, 10, 10, 10), source=Source.TRACKER)]
    ann = Annotation(SEQ, records=tuple(recs),
                     events=(Event(EventKind.EXITING, 7, (1,)), Event(EventKind.ENTERING, 0, (2,)),
                             Event(EventKind.EXITING, 7, (2,))))
    got = checks(ann)
    assert ("id-jump", 3, (1,)) in got and ("id-jump", 4, (1,)) in got
    assert ("unmarked-gap", 3, (2,)) in got
    assert ("identical-boxes", 1, (2, 3)) in got
    assert ("outside-image", 2, (4,)) in got
    assert ("centre-outside", 3, (4,)) in got
    assert ("unreviewed", 3, (4,)) in got
    assert ("event-target-absent", 7, (1,)) in got           # 1 ends at 5
    assert ("event-target-absent", 7, (2,)) not in got       # exiting: present at 6
    assert ("id-jump", 3, (4,)) not in got                   # boxes cut by the border
    assert len(got) == 8
    # thresholds and marks silence them
    fixed = edits.mark_outside(ann, 2, (3, 5))
    assert ("unmarked-gap", 3, (2,)) not in checks(fixed)
    assert not any(c[0] == "id-jump" for c in checks(ann, jump_factor=6.0))


def test_masks_full_and_visible(tmp_path):
    occ = Polygon(((0, 0), (100, 0), (100, 20), (0, 20)))  # hides rows 0..19
    recs = (TargetRecord(0, 1, box=Box(10, 10, 20, 20), occluded=True, occluded_regions=(occ,)),
            TargetRecord(0, 2, ellipse=Ellipse(60, 40, 20, 10, 0.0), visible=False, occluded=True),
            TargetRecord(1, 1, box=Box(10, 10, 20, 20)))
    ann = Annotation(SEQ, records=recs)
    full, vis = record_masks(recs[0], 100, 80)
    assert full.area == 400 and full.bounding_box() == Box(10, 10, 20, 20)
    assert vis.area == 200 and vis.bounding_box() == Box(10, 20, 20, 10)
    index = export_masks(ann, tmp_path / "m")
    assert len(index["records"]) == 3
    img = cv2.imread(str(tmp_path / "m/visible/t0001/000000.png"), cv2.IMREAD_UNCHANGED)
    assert img.shape == (80, 100) and img.dtype == np.uint8
    assert (img == 255).sum() == 200 and img[20:30, 10:30].min() == 255
    full2 = cv2.imread(str(tmp_path / "m/full/t0002/000000.png"), cv2.IMREAD_UNCHANGED)
    # the pixels whose centres (i + 1/2, j + 1/2) lie in the 20x10 ellipse at (60, 40)
    inside = sum(((i + 0.5 - 60) / 10) ** 2 + ((j + 0.5 - 40) / 5) ** 2 <= 1
                 for i in range(100) for j in range(80))
    assert (full2 > 0).sum() == inside > 140
    vis2 = cv2.imread(str(tmp_path / "m/visible/t0002/000000.png"), cv2.IMREAD_UNCHANGED)
    assert vis2.max() == 0                                   # not visible at all
    on_disk = json.loads((tmp_path / "m/index.json").read_text())
    assert on_disk["records"][0]["visible_pixels"] == 200
    sub = export_masks(ann, tmp_path / "s", frames=(1, 1))
    assert [(r["frame"], r["target"]) for r in sub["records"]] == [(1, 1)]


def test_mask_export_samples_every_shape_at_pixel_centres(tmp_path):
    """Pixel (i, j) is the square [i, i+1) x [j, j+1), inside when its centre is: a box
    and the polygon of the same square give the same pixels, and a crop PNG lands at its
    mask.origin."""
    import cv2

    sq = Polygon(((10, 10), (20, 10), (20, 20), (10, 20)))
    full_c, _ = record_masks(TargetRecord(0, 1, contour=sq), 100, 80)
    full_b, _ = record_masks(TargetRecord(0, 1, box=Box(10, 10, 10, 10)), 100, 80)
    assert full_c == full_b and full_b.area == 100 and full_b.bounding_box() == Box(10, 10, 10, 10)
    # a box with fractional corners: centres 10.5 .. 12.5 lie in [10.2, 13.2), 20.5 in [20, 21)
    frac, _ = record_masks(TargetRecord(0, 1, box=Box(10.2, 20, 3, 1)), 100, 80)
    assert frac.bounding_box() == Box(10, 20, 3, 1)
    # a region leaving the image is cut at its border
    edge, _ = record_masks(TargetRecord(0, 1, box=Box(95, 75, 10, 10)), 100, 80)
    assert edge.bounding_box() == Box(95, 75, 5, 5)
    # a 4x2 crop placed at (30, 40), half of it occluded by a polygon over its left half
    cv2.imwrite(str(tmp_path / "c.png"), np.full((2, 4), 255, np.uint8))
    rec = TargetRecord(0, 1, box=Box(30, 40, 4, 2), mask_file="c.png",
                       attributes=(("mask.origin", "30,40"),), occluded=True,
                       occluded_regions=(Polygon(((30, 40), (32, 40), (32, 42), (30, 42))),))
    full, vis = record_masks(rec, 100, 80, base_dir=tmp_path)
    assert full.bounding_box() == Box(30, 40, 4, 2) and full.area == 8
    assert vis.bounding_box() == Box(32, 40, 2, 2) and vis.area == 4


def test_a_record_that_fails_leaves_the_previous_export(tmp_path):
    # each record's PNGs were renamed into place before the next record's masks were built,
    # so a record whose mask file is missing left new masks of the records before it
    # beside the previous export's index.json
    import pytest

    from hmtt.errors import AnnotationError

    out = tmp_path / "m"
    previous = write_previous(out, ("index.json", "full/t0001/000000.png",
                                    "visible/t0001/000000.png"))
    listing = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    ann = Annotation(SEQ, records=(TargetRecord(0, 1, box=Box(10, 10, 20, 20)),
                                   TargetRecord(1, 1, box=Box(10, 10, 20, 20),
                                                mask_file="missing.png")))
    with pytest.raises(AnnotationError, match="missing.png: mask file not found"):
        export_masks(ann, out, base_dir=tmp_path)
    assert {n: (out / n).read_bytes() for n in previous} == previous
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == listing  # no new file


def test_remove_stale_masks_removes_only_the_exporters_files_the_index_does_not_list(tmp_path):
    # an earlier export's PNGs of records not in the new one stayed beside an index.json
    # that lists only the new files
    from hmtt.annotate.masks import is_mask_path, remove_stale_masks

    out = tmp_path / "m"
    ann = Annotation(SEQ, records=tuple(TargetRecord(f, 1, box=Box(10, 10, 20, 20))
                                        for f in range(4))
                     + (TargetRecord(0, 2, box=Box(50, 10, 20, 20)),))
    export_masks(ann, out)
    other = ["full/t0001/notes.txt", "full/t0001/0001.png", "full/t0001/000002.PNG",
             "full/t1/000000.png", "full/x0001/000000.png", "extra/t0001/000000.png",
             "full/000000.png", "visible/g0002/000003.png.bak", "README"]
    for n in other:
        (out / n).parent.mkdir(parents=True, exist_ok=True)
        (out / n).write_bytes(b"mine")
    index = export_masks(ann, out, frames=(0, 1), targets=[1])  # drops frames 2, 3 and target 2
    removed = remove_stale_masks(out, index)
    assert [str(p.relative_to(out)) for p in removed] == [
        "full/t0001/000002.png", "full/t0001/000003.png", "full/t0002/000000.png",
        "visible/t0001/000002.png", "visible/t0001/000003.png", "visible/t0002/000000.png"]
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    listed = [e[w] for e in index["records"] for w in ("full", "visible")]
    assert on_disk == sorted(listed + other + ["index.json"])
    assert not (out / "full/t0002").exists() and not (out / "visible/t0002").exists()
    assert remove_stale_masks(out, index) == []                      # nothing left to remove
    # an export of nothing removes every mask, and the folders they emptied
    assert len(remove_stale_masks(out, export_masks(ann, out, targets=[9]))) == 4
    assert not (out / "visible/t0001").exists() and (out / "full/t0001/notes.txt").is_file()
    assert (out / "visible/g0002/000003.png.bak").is_file()
    clean = tmp_path / "c"
    export_masks(ann, clean)
    assert len(remove_stale_masks(clean, export_masks(ann, clean, targets=[9]))) == 10
    assert sorted(p.name for p in clean.iterdir()) == ["index.json"]
    assert is_mask_path("full/t0007/000011.png") and is_mask_path("visible/g12345/1234567.png")
    for bad in ("full/t7/000011.png", "full/t0007/11.png", "full/t+007/000011.png",
                "full/t00_7/000011.png", "full/T0007/000011.png", "other/t0007/000011.png",
                "full/t0007/000011", "full/t0007/sub/000011.png"):
        assert not is_mask_path(bad), bad


def test_remove_stale_masks_does_not_follow_a_symlinked_folder(tmp_path):
    # OUT/full/t0001 a link to another folder: its 000005.png (not the exporter's) was
    # deleted, then rmdir of the link failed with '[Errno 20] Not a directory' (exit 1
    # after the export was written)
    import os

    from hmtt.annotate.masks import remove_stale_masks

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "000005.png").write_bytes(b"user data")
    out = tmp_path / "m"
    (out / "full").mkdir(parents=True)
    os.symlink(mine, out / "full" / "t0001")
    (tmp_path / "vis").mkdir()
    (tmp_path / "vis" / "t0001").mkdir()
    (tmp_path / "vis" / "t0001" / "000005.png").write_bytes(b"user data")
    os.symlink(tmp_path / "vis", out / "visible")
    ann = Annotation(SEQ, records=(TargetRecord(0, 2, box=Box(10, 10, 20, 20)),))
    assert remove_stale_masks(out, export_masks(ann, out)) == []
    assert (mine / "000005.png").read_bytes() == b"user data"
    assert (tmp_path / "vis" / "t0001" / "000005.png").read_bytes() == b"user data"
    assert (out / "full" / "t0001").is_symlink() and (out / "visible").is_symlink()
