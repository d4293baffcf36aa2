"""``hmtt-track``: run a tracker on a sequence and write its tracks.

The tracker is chosen by name from the registry :data:`hmtt.pipeline.TRACKERS` (``hmtt``,
``llt``, ``pf``, ``baseline``, and whatever is registered there with
:func:`hmtt.pipeline.register_tracker`); each runner returns a
:class:`~hmtt.pipeline.TrackingOutput`. The CLI writes ``DIR/tracks.txt`` (MOTChallenge:
the sequence's first frame is frame 1) and ``DIR/tracks.xml`` (hmtt XML, the sequence's
own frame numbers), and with ``--save-maps`` the class maps as PNG.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hmtt.cli._common import (add_common, add_skip_corrupt, check_out_dir, check_regions_used,
                              check_tracker_name, make_parser, print_json, run)
from hmtt.datasets.spec import SEQUENCE_HELP
from hmtt.errors import HmttError

__all__ = ["build_parser", "main", "encode_class_maps", "write_class_maps",
           "class_map_name", "is_class_map_name", "remove_stale_class_maps"]

DESCRIPTION = f"""Run a multiple-target tracker on a sequence and write its tracks.

SEQUENCE is {SEQUENCE_HELP}.

Writes OUT/tracks.txt (MOTChallenge results; the sequence's first frame is frame 1, so
CAVIAR frame 0 is written as 1) and OUT/tracks.xml (hmtt XML in the sequence's own frame
numbers, with the tracker's groups and its event stream: entering, exiting, appearing,
grouping, grouped, group, splitting, dissolving, occluded ...; for trackers with low-level
tracks these are included as targets marked level=llt, which tracks.txt leaves out). With --save-maps, also the per-pixel class maps
as PNG (Fig. 5.15a colours: foreground magenta, shadow green, highlight red, dark
foreground yellow, light foreground orange, intensity foreground lilac, intensity
background cyan, unmodelled dark blue, unmodelled and moving white), one
classmap_NNNNNN.png per frame; the classmap_NNNNNN.png files of an earlier run that this
run did not write (frames past its end) are removed, and said so; no other file is.

Without --regions, a synthetic scene's own ROI is used, otherwise the whole image."""


def _trackers() -> list[tuple[str, str]]:
    from hmtt.pipeline import TRACKERS

    return [(n, TRACKERS[n].description) for n in sorted(TRACKERS)]


def build_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {n:<9} {d}" for n, d in _trackers())
    p = make_parser("hmtt-track", DESCRIPTION + "\n\ntrackers:\n" + lines)
    p.add_argument("sequence", metavar="SEQUENCE", help="sequence to track (see above)")
    add_skip_corrupt(p)
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="output folder for tracks.txt and tracks.xml")
    p.add_argument("--tracker", "--stage", dest="tracker", default="hmtt", metavar="NAME",
                   help="tracker to run (default hmtt, the full hierarchical tracker; see the "
                        "list above)")
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="TOML configuration of the tracker (hmtt: [detection], [lowlevel] and "
                        "[highlevel] tables; llt: [detection] and [lowlevel])")
    p.add_argument("--regions", type=Path, metavar="FILE",
                   help="scene regions TOML (roi, security_border, ignore), image pixels")
    p.add_argument("--save-maps", "--save-classmap", dest="save_maps", nargs="?", type=Path,
                   const=True, default=None, metavar="DIR",
                   help="write the class maps as PNG to DIR (default OUT/classmaps)")
    add_common(p)
    return p


def class_map_name(number: int) -> str:
    """The file name of frame ``number``'s class map: ``classmap_NNNNNN.png``."""
    return f"classmap_{number:06d}.png"


def is_class_map_name(name: str) -> bool:
    """Whether ``name`` is one :func:`class_map_name` gives (for some frame number)."""
    if not (name.startswith("classmap_") and name.endswith(".png")):
        return False
    digits = name[len("classmap_"):-len(".png")]
    try:
        number = int(digits)
    except ValueError:
        return False
    return class_map_name(number) == name  # not "classmap_1.png", "classmap_+00001.png"


def remove_stale_class_maps(out_dir: Path, written) -> list[Path]:
    """Remove the class-map files (:func:`is_class_map_name`) in ``out_dir`` whose names are
    not in ``written``: an earlier, longer run's frames past this run's end, which would look
    like part of it. No other file is touched. Returns the removed paths, sorted."""
    keep = set(written)
    stale = sorted(p for p in Path(out_dir).iterdir()
                   if is_class_map_name(p.name) and p.name not in keep and p.is_file())
    for p in stale:
        p.unlink()
    return stale


def encode_class_maps(class_maps) -> dict[str, bytes]:
    """``{frame number: (H, W) uint8 class map}`` as ``{"classmap_NNNNNN.png": PNG bytes}``
    coloured per class (Fig. 5.15a), in frame order; nothing written."""
    import cv2
    import numpy as np

    from hmtt.detection.segmentation import colourise

    pngs = {}
    for number in sorted(class_maps):
        rgb = colourise(np.asarray(class_maps[number]))
        ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
        if not ok:
            raise HmttError(f"frame {number}: PNG encoding of the class map failed")
        pngs[class_map_name(number)] = buf.tobytes()
    return pngs


def _write_pngs(pngs: dict[str, bytes], out_dir: Path) -> int:
    from hmtt._io import atomic_write_all

    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_all({out_dir / name: data for name, data in pngs.items()})
    return len(pngs)


def write_class_maps(class_maps, out_dir: Path) -> int:
    """Write ``{frame number: (H, W) uint8 class map}`` as ``classmap_NNNNNN.png`` coloured
    per class (Fig. 5.15a), all encoded before any is written. Returns the number of files
    written."""
    return _write_pngs(encode_class_maps(class_maps), out_dir)


def _handle(args: argparse.Namespace) -> int:
    from hmtt.annotations import Kind
    from hmtt.datasets import open_sequence
    from hmtt._io import atomic_write_all
    from hmtt.datasets.formats import hmtt_xml, mot
    from hmtt.pipeline import get_tracker, with_low_level

    check_tracker_name(args.tracker)
    entry = get_tracker(args.tracker)
    maps = args.out / "classmaps" if args.save_maps is True else args.save_maps
    txt, xml = args.out / "tracks.txt", args.out / "tracks.xml"
    # what would fail only after the (possibly long) run, checked before it
    if maps is not None and not entry.class_maps:
        raise HmttError(f"tracker {args.tracker!r} produces no class maps; drop --save-maps")
    check_regions_used(args.tracker, args.regions)
    check_out_dir(args.out)
    if maps is not None:  # OUT/classmaps too: a file there would fail after the run
        check_out_dir(maps, "--save-maps")
    for p in (txt, xml):
        if p.is_dir():
            raise HmttError(f"{p}: is a folder; the output file cannot replace it")
    seq = open_sequence(args.sequence, skip_corrupt=args.skip_corrupt)
    out = entry(seq, config=args.config, regions=args.regions, quiet=args.quiet,
                keep_layers=maps is not None)
    result = with_low_level(out.result, out.low_level)  # LLTs as targets marked level=llt
    # tracks.txt holds the tracker's single-target tracks, not its low-level tracks
    tracks_only = out.result.with_records(r for r in out.result.records if r.kind == Kind.SINGLE)
    # all serialised before any is written (the class maps too): a writer that fails
    # leaves the previous run's files as they were, not a new tracks.txt beside an old
    # tracks.xml or new tracks beside old class maps
    txt_data, xml_data = mot.to_text(tracks_only), hmtt_xml.to_bytes(result)
    pngs = None
    if maps is not None:
        if out.class_maps is None:  # a registry entry that says otherwise
            raise HmttError(f"tracker {args.tracker!r} produced no class maps")
        pngs = encode_class_maps(out.class_maps)
    atomic_write_all({txt: txt_data, xml: xml_data})
    summary = dict(out.summary, sequence=seq.name, tracks_txt=str(txt), tracks_xml=str(xml))
    if pngs is not None:
        summary["class_maps"] = str(maps)
        summary["class_map_files"] = _write_pngs(pngs, maps)
        # after the new maps are written: an earlier, longer run's frames past this run's end
        if removed := remove_stale_class_maps(maps, pngs):
            summary["class_map_files_removed"] = len(removed)
            if not args.quiet:
                print(f"hmtt-track: note: {maps}: removed {len(removed)} class map(s) of an "
                      "earlier run that this run did not write", file=sys.stderr)
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"{seq.name}: {summary.get('frames', '?')} frames -> {txt}, {xml}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv, _handle)
