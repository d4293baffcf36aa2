"""``hmtt-annotate render``: preview PNGs of a ground truth drawn on its frames."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from hmtt.cli._common import (EXIT_OK, add_common, add_skip_corrupt, check_out_dir,
                              format_choices, positive_int, print_json)
from hmtt.annotations import Kind
from hmtt.datasets.spec import SEQUENCE_HELP
from hmtt.errors import AnnotationError, SequenceError

__all__ = ["register", "parse_frames", "render"]

HELP = """Draw an annotation file on its sequence's frames: contours, ellipses, boxes,
ids in consistent colours, occluded parts hatched, head/feet marks and the frame's events
as text. Writes DIR/frame_NNNNNN.png per frame (dataset frame numbers) and, with --sheet,
DIR/sheet.png, a contact sheet of the rendered frames. The low-level tracks of a
tracker output (hmtt-track's tracks.xml: targets marked level=llt, other views of the
tracked people) are left out, with a note; --low-level draws them too.

examples:
  hmtt-annotate render gt.xml --sequence synth:groups --frames 100:140 --out previews --sheet
  hmtt-annotate render gt/gt.txt --from mot --sequence TUD-Campus --frames 1:10 --out p"""

MAX_SHEET = 48  # frames on a contact sheet at most (evenly sampled beyond that)


def parse_frames(text: str) -> tuple[int | None, int | None]:
    """``A:B`` or ``A-B`` (inclusive, dataset frame numbers, as every ``hmtt-annotate``
    command takes them), ``A:`` / ``:B`` open-ended, or ``A``."""
    sep = ":" if ":" in text else "-" if "-" in text.strip().lstrip("-") else None
    parts = [text] if sep is None else text.split(sep)
    try:
        if len(parts) == 1:
            a = b = int(parts[0])
        elif len(parts) == 2 and (sep == ":" or (parts[0].strip() and parts[1].strip())):
            a = int(parts[0]) if parts[0].strip() else None
            b = int(parts[1]) if parts[1].strip() else None
        else:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--frames expects A:B or A-B (inclusive frame numbers), A: or :B. Got {text!r}."
        ) from None
    if a is not None and b is not None and b < a:
        raise argparse.ArgumentTypeError(f"--frames: end {b} is before start {a}.")
    return a, b


def register(subparsers) -> None:
    p = subparsers.add_parser("render", help="draw an annotation on its frames (PNG previews)",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="annotation file (hmtt, caviar, pets, mot, cvat)")
    p.add_argument("--from", dest="format", metavar="FORMAT", default=None,
                   choices=format_choices(),
                   help="format of FILE (default: inferred)")
    p.add_argument("--sequence", required=True, metavar="SEQ",
                   help=f"the frames: {SEQUENCE_HELP}")
    add_skip_corrupt(p)
    p.add_argument("--frames", type=parse_frames, default=(None, None), metavar="A:B",
                   help="inclusive range of dataset frame numbers, A:B or A-B; A: and :B "
                        "are open-ended (default: the whole sequence)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--sheet", action="store_true", help="also write DIR/sheet.png")
    p.add_argument("--cols", type=positive_int, default=None, metavar="N",
                   help="contact-sheet columns (default: about square)")
    p.add_argument("--no-events", action="store_true", help="do not list the frame's events")
    p.add_argument("--low-level", action="store_true",
                   help="also draw the low-level tracks of a tracker output (targets marked "
                        "level=llt; left out by default)")
    p.add_argument("--strip", type=int, action="append", default=[], metavar="ID",
                   help="also write DIR/strip_tID.png, the target's crops over the frames "
                        "(repeatable)")
    add_common(p)
    p.set_defaults(func=_run)


def render(ann, seq, first: int | None, last: int | None, out: Path, *, sheet: bool = False,
           cols: int | None = None, events: bool = True, quiet: bool = False,
           strips: tuple[int, ...] = (), name: str | None = None) -> dict:
    """Render frames ``first..last`` (dataset numbers, inclusive) of ``seq`` with ``ann``
    drawn; returns the summary printed by ``--json``. ``name`` (the annotation file) starts
    the error messages about it."""
    where = f"{name}: " if name else ""
    from hmtt._progress import progress
    from hmtt.reports.preview import (active_events, contact_sheet, crop_strip,
                                      draw_annotations, write_png)

    lo = seq.first_frame if first is None else first
    hi = seq.last_frame if last is None else last
    if lo < seq.first_frame or hi > seq.last_frame:
        raise SequenceError(f"{seq.name}: frames {lo}:{hi} outside the sequence "
                            f"({seq.first_frame}:{seq.last_frame})")
    known = ann.target_ids(Kind.SINGLE)
    for tid in strips:  # an unknown id fails before any work
        if tid not in known:
            raise AnnotationError(f"{where}--strip {tid}: no target {tid} (known target ids: "
                                  f"{', '.join(map(str, known)) or 'none'}).")
    out.mkdir(parents=True, exist_ok=True)
    files, tiles, names = [], [], []
    strip_crops: dict[int, list] = {tid: [] for tid in strips}
    numbers = list(range(lo, hi + 1))
    pick = set(numbers)
    if len(numbers) > MAX_SHEET:
        step = len(numbers) / MAX_SHEET
        pick = {numbers[int(i * step)] for i in range(MAX_SHEET)}
    for number in progress(numbers, total=len(numbers), desc="render", quiet=quiet):
        frame = seq.frame(number)
        evs = active_events(ann.events, number) if events else ()
        img = draw_annotations(frame.image, ann.records_at(number), evs,
                               title=f"frame {number}")
        path = out / f"frame_{number:06d}.png"
        write_png(path, img)
        files.append(str(path))
        if sheet and number in pick:
            tiles.append(img)
            names.append(str(number))
        for tid in strips:
            rec = next((r for r in ann.records_at(number, Kind.SINGLE) if r.target_id == tid), None)
            if rec is not None and number in pick:
                strip_crops[tid].append((img, rec.region_box(), str(number)))
    sheet_path = None
    if sheet and tiles:
        width = tiles[0].shape[1]
        cell = min(width, 320)
        ncols = cols if cols is not None else int(math.ceil(math.sqrt(len(tiles))))
        sheet_path = out / "sheet.png"
        write_png(sheet_path, contact_sheet(tiles, ncols, cell_width=cell))
    strip_paths = {}
    for tid, crops in strip_crops.items():
        if not crops:
            raise AnnotationError(f"{where}target {tid} has no record in frames {lo}:{hi}: no "
                                  "strip.")
        path = out / f"strip_t{tid}.png"
        write_png(path, crop_strip([c[0] for c in crops], [c[1] for c in crops],
                                   labels=[c[2] for c in crops]))
        strip_paths[str(tid)] = str(path)
    return {"frames": len(files), "first": lo, "last": hi, "out": str(out),
            "sheet": None if sheet_path is None else str(sheet_path), "strips": strip_paths}


def _run(args) -> int:
    from hmtt.datasets import open_sequence
    from hmtt.datasets.formats import load_annotation

    check_out_dir(args.out)  # before the annotation and the sequence are read
    ann = load_annotation(args.file, args.format)
    if not args.low_level:  # not more people to draw
        from hmtt.cli._common import without_low_level

        ann = without_low_level(ann, args.file, prog="hmtt-annotate render",
                                hint="; --low-level draws them", quiet=args.quiet)
    seq = open_sequence(args.sequence, skip_corrupt=args.skip_corrupt)
    if ann.sequence.first_frame != seq.first_frame:
        # the file's first frame is the sequence's first image (a MOTChallenge file's frame 1
        # drawn on a synth folder's frame 0), whatever number each gives it
        print(f"hmtt-annotate render: warning: {args.file} numbers its first frame "
              f"{ann.sequence.first_frame} and {seq.name} {seq.first_frame}: its frames "
              f"renumbered by {seq.first_frame - ann.sequence.first_frame:+d}", file=sys.stderr)
        ann = ann.renumbered(seq.first_frame)
    summary = render(ann, seq, args.frames[0], args.frames[1], Path(args.out),
                     sheet=args.sheet, cols=args.cols, events=not args.no_events,
                     quiet=args.quiet, strips=tuple(args.strip), name=args.file)
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"wrote {summary['frames']} previews to {summary['out']}"
              + (f" and {summary['sheet']}" if summary["sheet"] else ""))
    return EXIT_OK
