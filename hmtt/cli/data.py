"""``hmtt-data``: synthetic scenes, sequence information and verification, the demo.

Subcommands
-----------
``synth SCENARIO --out DIR [--seed N] [--size WxH] [--frames N]``
    Generate a built-in synthetic scene and write ``DIR/frames/`` and ``DIR/gt.xml``.
``list [--json]``
    The built-in scenarios with one-line descriptions.
``info SEQUENCE [--json] [--verify] [--skip-corrupt]``
    Name, frame count, first frame number, size and frame rate of any sequence; with
    ``--verify`` every frame is decoded and unreadable or truncated frames are reported by
    index and file (exit code 1).
``demo --out DIR``
    The main job on the embedded default: generate the ``groups`` scene, write it, and
    render ground-truth previews and a contact sheet.
"""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from pathlib import Path

from hmtt.cli._common import (EXIT_FAIL, EXIT_OK, EXIT_USAGE, add_common, check_out_dir,
                              int_at_least, make_parser, positive_int, print_json, run)
from hmtt.datasets.spec import SEQUENCE_HELP
from hmtt.errors import ConfigError, FrameReadError

__all__ = ["main", "build_parser"]


DESCRIPTION = f"""Synthetic scenes with exact ground truth, sequence information and checks.

SEQUENCE is {SEQUENCE_HELP}.

examples:
  hmtt-data list
  hmtt-data synth groups --out runs/groups --seed 3
  hmtt-data info ../shared/data/tud_campus --json --verify
  hmtt-data demo --out runs/demo"""

DEMO_SCENARIO = "groups"


class _BadParameter(Exception):
    """A generator parameter was rejected: a usage error (exit code 2)."""


# ---------------------------------------------------------------------- argument types
def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)[xX](\d+)", text.strip())
    if not m or int(m.group(1)) <= 0 or int(m.group(2)) <= 0:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 384x288. Got {text!r}.")
    return int(m.group(1)), int(m.group(2))


_seed = int_at_least(0, "an integer seed")


def _usage_error(args: argparse.Namespace, message: str) -> int:
    print(f"{args.prog}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _scenarios() -> dict[str, str]:
    from hmtt.datasets.synth import SCENARIOS  # the generator, loaded on use

    return dict(SCENARIOS)


def _generate(args: argparse.Namespace, scenario: str):
    from hmtt.datasets import synth

    kwargs: dict = {"seed": args.seed}
    if getattr(args, "size", None) is not None:
        kwargs["size"] = args.size
    if getattr(args, "frames", None) is not None:
        kwargs["n_frames"] = args.frames
    try:
        return synth.generate(scenario, **kwargs)
    except ConfigError as exc:  # the generator's own parameter checks (size, frame count)
        raise _BadParameter(str(exc)) from exc


def _write_scene(scene, out: Path, quiet: bool) -> None:
    from hmtt.datasets import synth

    synth.write_scene(scene, out, quiet=quiet)


def _scene_summary(scenario: str, seed: int, out: Path, scene) -> dict:
    """What ``synth --json`` (and ``demo --json``) print about a written scene."""
    return {"scenario": scenario, "seed": seed, "out": str(out),
            "frames_dir": str(out / "frames"), "ground_truth": str(out / "gt.xml"),
            **scene.info_dict()}


# ---------------------------------------------------------------------- synth
def cmd_synth(args: argparse.Namespace) -> int:
    scenarios = _scenarios()
    if args.scenario not in scenarios:
        return _usage_error(args, f"unknown scenario {args.scenario!r}; choose from "
                                  f"{', '.join(sorted(scenarios))} (see `hmtt-data list`)")
    out = Path(args.out)
    check_out_dir(out)  # before the scene is generated, not at the first frame written
    scene = _generate(args, args.scenario)
    _write_scene(scene, out, args.quiet)
    summary = _scene_summary(args.scenario, args.seed, out, scene)
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"wrote {scene.n_frames} frames {scene.width}x{scene.height} of {args.scenario!r} "
              f"(seed {args.seed}) to {out / 'frames'} and ground truth to {out / 'gt.xml'}")
    return EXIT_OK


# ---------------------------------------------------------------------- list
def cmd_list(args: argparse.Namespace) -> int:
    scenarios = _scenarios()
    if args.json:
        print_json({"scenarios": [{"name": k, "description": v} for k, v in scenarios.items()]})
    else:
        width = max((len(k) for k in scenarios), default=0)
        for name, description in scenarios.items():
            print(f"{name:<{width}}  {description}")
    return EXIT_OK


# ---------------------------------------------------------------------- info
def _verify(seq, quiet: bool) -> list[dict]:
    """Decode every frame strictly; one record per unreadable frame."""
    from hmtt._progress import progress

    strict = getattr(seq, "decode", None)
    bad = []
    for index in progress(range(seq.n_frames), total=seq.n_frames, desc=f"verify {seq.name}",
                          quiet=quiet):
        try:
            strict(index) if strict is not None else seq[index]
        except FrameReadError as exc:
            reason = str(exc)
            where = f"frame {exc.index}" + (f" ({exc.path})" if exc.path else "") + ": "
            if reason.startswith(where):
                reason = reason[len(where):]
            bad.append({"index": index, "number": seq.first_frame + index,
                        "file": exc.path, "error": reason})
    truncation = getattr(seq, "truncation", None)  # a video cut short of its declared length
    if truncation:
        bad.append({"index": seq.n_frames, "number": seq.first_frame + seq.n_frames,
                    "file": str(getattr(seq, "path", seq.name)), "error": truncation})
    return bad


def cmd_info(args: argparse.Namespace) -> int:
    from hmtt.datasets import open_sequence
    from hmtt.datasets.sequences import CorruptFrameWarning

    # Under --verify missing frames are opened as gaps and reported with the rest.
    lenient = args.skip_corrupt or args.verify
    with warnings.catch_warnings():
        if args.verify:
            warnings.simplefilter("ignore", CorruptFrameWarning)  # reported below instead
        seq = open_sequence(args.sequence, skip_corrupt=lenient)
        info = seq.info_dict()
        bad = _verify(seq, args.quiet) if args.verify else None
    if bad is not None:
        info["verified"] = not bad
        info["bad_frames"] = bad
    if args.json:
        print_json(info)
    else:
        print(f"name:        {info['name']}")
        print(f"frames:      {info['frames']}")
        print(f"first_frame: {info['first_frame']}")
        print(f"size:        {info['width']}x{info['height']}")
        print(f"fps:         {info['fps']:g}" + ("  (unknown)" if not info["fps"] else ""))
        if bad is not None:
            print(f"verified:    {'all frames decode' if not bad else f'{len(bad)} bad frame(s)'}")
    if bad:
        for b in bad:
            print(f"{args.prog}: bad frame {b['index']} (number {b['number']}) {b['file']}: "
                  f"{b['error']}", file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK


# ---------------------------------------------------------------------- demo
def _preview_numbers(first: int, n_frames: int, count: int) -> list[int]:
    """``count`` frame numbers spread evenly over the sequence (ends included)."""
    count = max(1, min(count, n_frames))
    if count == 1:
        return [first]
    return sorted({first + round(k * (n_frames - 1) / (count - 1)) for k in range(count)})


def cmd_demo(args: argparse.Namespace) -> int:
    from hmtt._progress import progress
    from hmtt.reports import preview

    out = Path(args.out)
    check_out_dir(out)  # before the scene is generated, not at the first frame written
    scene = _generate(args, DEMO_SCENARIO)
    _write_scene(scene, out, args.quiet)
    gt = scene.ground_truth()
    numbers = _preview_numbers(scene.first_frame, scene.n_frames, args.previews)
    previews_dir = out / "previews"
    previews_dir.mkdir(parents=True, exist_ok=True)
    images = []
    for number in progress(numbers, total=len(numbers), desc="previews", quiet=args.quiet):
        frame = scene.frame(number)
        drawn = preview.draw_annotations(frame.image, gt.records_at(number),
                                         preview.active_events(gt.events, number),
                                         title=f"{scene.name} frame {number}")
        preview.write_png(previews_dir / f"frame_{number:06d}.png", drawn)
        images.append(drawn)
    sheet_path = out / "contact_sheet.png"
    preview.write_png(sheet_path, preview.contact_sheet(images))  # titles carry the numbers
    summary = {**_scene_summary(DEMO_SCENARIO, args.seed, out, scene),
               "previews": [str(previews_dir / f"frame_{n:06d}.png") for n in numbers],
               "contact_sheet": str(sheet_path)}
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"wrote the {DEMO_SCENARIO!r} scene ({scene.n_frames} frames) to {out}: "
              f"frames/, gt.xml, {len(numbers)} previews in previews/, contact_sheet.png")
    return EXIT_OK


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    p = make_parser("hmtt-data", DESCRIPTION)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("synth", help="generate a synthetic scene: DIR/frames/ and DIR/gt.xml",
                       description="Generate a built-in synthetic scene with exact ground truth "
                                   "and write DIR/frames/ and DIR/gt.xml. Same seed, same bytes.")
    s.add_argument("scenario", metavar="SCENARIO", help="scenario name (see `hmtt-data list`)")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder")
    s.add_argument("--seed", type=_seed, default=0, metavar="N", help="random seed (default 0)")
    s.add_argument("--size", type=_size, default=None, metavar="WxH",
                   help="frame size (default 384x288; 768x576 on request)")
    s.add_argument("--frames", type=positive_int, default=None, metavar="N",
                   help="number of frames (default: the scenario's)")
    add_common(s)
    s.set_defaults(func=cmd_synth)

    s = sub.add_parser("list", help="list the built-in scenarios",
                       description="List the built-in synthetic scenarios with a one-line "
                                   "description each.")
    s.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    s.set_defaults(func=cmd_list)

    s = sub.add_parser("info", help="name, frames, first frame, size, fps of a sequence",
                       description=f"Print a sequence's name, frame count, first frame number, "
                                   f"size and frame rate (0 = unknown).\n\nSEQUENCE is "
                                   f"{SEQUENCE_HELP}.",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("sequence", metavar="SEQUENCE", help="the sequence")
    s.add_argument("--verify", action="store_true",
                   help="decode every frame; report missing, unreadable or truncated frames by "
                        "index and file and exit with 1 if there is any")
    s.add_argument("--skip-corrupt", action="store_true",
                   help="open even when frames are missing or corrupt (they are replaced by the "
                        "previous good frame, with a warning)")
    add_common(s)
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("demo", help="generate the 'groups' scene and render its ground truth",
                       description="The main job on the embedded default: generate the 'groups' "
                                   "synthetic scene, write DIR/frames/ and DIR/gt.xml, and render "
                                   "ground-truth previews (DIR/previews/) and a contact sheet "
                                   "(DIR/contact_sheet.png).")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder")
    s.add_argument("--seed", type=_seed, default=0, metavar="N", help="random seed (default 0)")
    s.add_argument("--frames", type=positive_int, default=None, metavar="N",
                   help="number of frames (default: the scenario's, 300)")
    s.add_argument("--previews", type=positive_int, default=12, metavar="N",
                   help="number of preview frames, spread evenly (default 12)")
    add_common(s)
    s.set_defaults(func=cmd_demo)
    p.set_defaults(prog="hmtt-data")
    for name, action in sub.choices.items():
        action.set_defaults(prog=f"hmtt-data {name}")
    return p


def _guarded(func):
    def handler(args: argparse.Namespace) -> int:
        try:
            return func(args)
        except _BadParameter as exc:
            return _usage_error(args, str(exc))
    return handler


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    return run(parser, argv, handler=_dispatch)


def _dispatch(args: argparse.Namespace) -> int:
    func = getattr(args, "func", None)
    if func is None:
        build_parser().print_help(sys.stderr)
        return EXIT_USAGE
    return _guarded(func)(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
