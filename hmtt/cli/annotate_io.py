"""``hmtt-annotate stats | convert | validate``: count, convert and check ground truth.

Formats: ``hmtt`` (canonical XML), ``caviar`` (CVML), ``pets`` (PETS 2009 XML), ``mot``
(MOTChallenge txt), ``cvat`` (CVAT for video 1.1). Inferred from the content when reading
and from the file name when writing (``.txt`` mot, ``.cvat.xml`` cvat, ``.caviar.xml``
caviar, ``.pets.xml`` pets, other ``.xml`` hmtt) unless ``--from`` / ``--to`` say.
"""

from __future__ import annotations

import argparse
import sys

from hmtt.cli._common import EXIT_FAIL, EXIT_OK, add_common, print_json

FORMAT_NAMES = ("hmtt", "caviar", "pets", "mot", "cvat")

STATS_HELP = """Count what a ground-truth file holds.

JSON keys: frames (frames with at least one record), first_frame / last_frame (of those),
targets (distinct single-target ids), groups (distinct group ids), objects (per-frame
single-target records), group_records (per-frame group records), events, pending (targets
added by hmtt-annotate that have no region yet: a CAVIAR, PETS, MOTChallenge or CVAT file
holds a target only through its records, so its journal keeps them; they are counted in
targets and groups too), format, path."""

CONVERT_HELP = """Convert a ground-truth file between formats.

What the output format cannot hold (for example groups when writing MOTChallenge or PETS,
events when writing CAVIAR) is listed as a warning on stderr. hmtt XML holds everything.
The output is written atomically (temporary file + rename)."""

VALIDATE_HELP = """Check a ground-truth file: the XSD (hmtt XML) plus semantic rules (records
of undeclared targets, group members that do not exist, events naming absent targets,
frames outside the sequence range, negative sizes). Exit code 0 when valid, 1 otherwise."""


def _from_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--from", dest="from_format", choices=FORMAT_NAMES, default=None,
                   metavar="FORMAT",
                   help=f"input format ({', '.join(FORMAT_NAMES)}); inferred when omitted")


def register(subparsers) -> None:
    """Add ``stats``, ``convert`` and ``validate`` to ``hmtt-annotate``."""
    p = subparsers.add_parser("stats", help="count frames, targets, groups, records, events",
                              description=STATS_HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="ground-truth file")
    _from_arg(p)
    add_common(p)
    p.set_defaults(func=cmd_stats)

    p = subparsers.add_parser("convert", help="convert between hmtt, caviar, pets, mot, cvat",
                              description=CONVERT_HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="input ground-truth file")
    p.add_argument("output", metavar="OUT", help="output file")
    _from_arg(p)
    p.add_argument("--to", dest="to_format", choices=FORMAT_NAMES, default=None,
                   metavar="FORMAT",
                   help="output format; from OUT's name when omitted (.txt mot, .cvat.xml cvat, "
                        ".caviar.xml caviar, .pets.xml pets, other .xml hmtt)")
    add_common(p)
    p.set_defaults(func=cmd_convert)

    p = subparsers.add_parser("validate", help="XSD and semantic checks (exit 1 when invalid)",
                              description=VALIDATE_HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="ground-truth file")
    _from_arg(p)
    add_common(p)
    p.set_defaults(func=cmd_validate)


def cmd_stats(args: argparse.Namespace) -> int:
    from hmtt.annotate.store import read_annotation

    ann, pending, fmt = read_annotation(args.file, args.from_format, option="--from")
    stats = dict(ann.stats())
    stats["pending"] = len(pending)
    if args.json:
        print_json({**stats, "format": fmt, "path": args.file})
    else:
        print(f"{args.file} ({fmt})")
        for k in ("frames", "first_frame", "last_frame", "targets", "groups", "objects",
                  "group_records", "events"):
            print(f"  {k:<14}{stats[k]}")
        if pending:
            print(f"  {'pending':<14}{len(pending)} (" + ", ".join(
                t.kind.who(t.target_id) for t in pending) + ": no region yet, kept by the journal)")
    return EXIT_OK


def cmd_convert(args: argparse.Namespace) -> int:
    from hmtt.annotate.store import read_annotation
    from hmtt.datasets.formats import output_format, save_annotation

    dst = args.to_format or output_format(args.output)
    ann, _, src = read_annotation(args.input, args.from_format, option="--from")
    dropped = save_annotation(ann, args.output, dst)
    for d in dropped:
        print(f"hmtt-annotate convert: warning: {src} -> {dst} loses {d}", file=sys.stderr)
    if args.json:
        print_json({"input": args.input, "output": args.output, "from": src, "to": dst,
                    "records": len(ann.records), "dropped": dropped, "lossless": not dropped})
    elif not args.quiet:
        print(f"{args.output}: written from {len(ann.records)} records ({src} -> {dst}"
              f"{', lossless' if not dropped else ', lossy: see warnings'})")
    return EXIT_OK


def cmd_validate(args: argparse.Namespace) -> int:
    from hmtt.datasets.validate import validate

    problems = validate(args.file, args.from_format)
    if args.json:
        print_json({"path": args.file, "valid": not problems,
                    "problems": [p.as_dict() for p in problems]})
    else:
        if problems:
            for p in problems:
                print(str(p), file=sys.stderr)
            print(f"{args.file}: INVALID ({len(problems)} problem"
                  f"{'s' if len(problems) != 1 else ''})", file=sys.stderr)
        elif not args.quiet:
            print(f"{args.file}: valid")
    return EXIT_FAIL if problems else EXIT_OK
