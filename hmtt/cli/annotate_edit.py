"""``hmtt-annotate`` editing subcommands: init, every edit command, apply, undo, redo, log,
masks, review.

Every edit subcommand is one line of the edit-script language
(:mod:`hmtt.annotate.script`) with the annotation file first::

    hmtt-annotate swap GT.xml 3 4 120        ≡  the script line  "swap 3 4 120"

Each edit takes the file's lock, is journalled in ``GT.xml.journal`` and saved atomically
before the command returns (:mod:`hmtt.annotate.store`); ``undo``/``redo`` walk the
journal, ``log`` shows it.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from pathlib import Path

from hmtt.cli._common import (EXIT_FAIL, EXIT_OK, add_common, add_skip_corrupt,
                              format_choices, positive_int, print_json)
from hmtt.datasets.spec import SEQUENCE_HELP

__all__ = ["register"]

_RAW = argparse.RawDescriptionHelpFormatter
SEQUENCE_ATTR = "sequence"  # annotation attribute: the sequence spec given to init


def _store(args):
    from hmtt.annotate.store import AnnotationStore

    store = AnnotationStore(args.gt_file, format=getattr(args, "format", None),
                            timeout=args.wait).open()
    for note in store.recovered:  # what opening repaired or noticed (a crash, an outside edit)
        print(f"hmtt-annotate: note: {args.gt_file}: {note}", file=sys.stderr)
    return store


def _add_store_args(p: argparse.ArgumentParser, *, json_flag: bool = True) -> None:
    p.add_argument("--wait", type=float, default=0.0, metavar="SECONDS",
                   help="wait this long for another editor's lock (default: fail at once)")
    p.add_argument("--format", default=None, metavar="FORMAT", choices=format_choices(),
                   help="the file's format (hmtt, caviar, pets, mot, cvat); detected when "
                        "omitted and kept when saving")
    add_common(p, json_flag=json_flag)


def _warn_losses(store, quiet: bool = False) -> None:
    if store.pending and not quiet:
        who = ", ".join(t.kind.who(t.target_id) for t in store.pending)
        print(f"hmtt-annotate: note: {store.path}: {who} {'has' if len(store.pending) == 1 else 'have'} "
              f"no region yet; a {store.format} file holds a target only through its records, "
              "so its journal keeps it until set-region gives it one", file=sys.stderr)
    for loss in store.last_losses:
        print(f"hmtt-annotate: warning: the {store.format} format loses {loss}", file=sys.stderr)
    if store.last_unsaved:
        what = ("could not keep this edit: nothing changed" if store.last_noop
                else "could not keep all of this edit")
        print(f"hmtt-annotate: warning: the {store.format} file {what} ({store.last_unsaved} "
              "differ once saved); convert to hmtt XML to keep everything", file=sys.stderr)


def _keeps_sequence(fmt: str) -> bool:
    """Whether files of format ``fmt`` keep the annotation attribute ``sequence`` (only
    hmtt XML keeps free annotation attributes)."""
    from hmtt.annotations import Annotation, attrs
    from hmtt.datasets.formats import FORMATS

    losses = FORMATS[fmt].losses
    return losses(Annotation(attributes=attrs({SEQUENCE_ATTR: "x"}))) == losses(Annotation())


def _sequence_loader(gt_file: str, ann, skip_corrupt: bool = False, fmt: str = "hmtt"):
    def load(spec: str | None):
        from hmtt.datasets import open_sequence

        spec = spec or dict(ann.attributes).get(SEQUENCE_ATTR)
        if not spec:
            from hmtt.errors import AnnotationError

            why = ("it has no 'sequence' attribute (init records the sequence there)"
                   if _keeps_sequence(fmt) else
                   f"the {fmt} format cannot keep the sequence given to init")
            raise AnnotationError(f"{gt_file}: no sequence recorded: {why}; pass --sequence "
                                  "SEQUENCE.")
        return open_sequence(spec, skip_corrupt=skip_corrupt)
    return load


def _context(args, store):
    from hmtt.annotate.script import EditContext

    return EditContext(base_dir=Path(args.gt_file).resolve().parent,
                       sequence=_sequence_loader(args.gt_file, store.annotation,
                                                 getattr(args, "skip_corrupt", False),
                                                 store.format),
                       quiet=getattr(args, "quiet", True))


def _report(args, store, entry_cmd: str, ctx, *, dry_run: bool = False) -> None:
    from hmtt.annotate.codec import diff_summary

    noop = store.last_noop and not dry_run
    entries = store.entries()
    last = {} if noop else (entries[-1] if entries else {})
    summary = "" if dry_run else "no change" if noop else diff_summary(last.get("diff", {}))
    if args.json:
        print_json({"file": args.gt_file, "command": entry_cmd, "entry": last.get("n"),
                    "changes": summary, "notes": list(ctx.notes) if ctx else [],
                    "dry_run": dry_run, "losses": store.last_losses})
        return
    if args.quiet:
        return
    for n in (ctx.notes if ctx else []):
        print(n)
    if dry_run:
        return
    first = entry_cmd.splitlines()[0] if entry_cmd else ""
    if noop:
        print(f"{args.gt_file}: no change ({first}); nothing journalled")
    else:
        print(f"{args.gt_file}: entry {last.get('n')}: {first} ({summary})")


# --------------------------------------------------------------------------- edit commands

def _add_spec_args(p: argparse.ArgumentParser, spec) -> None:
    for a in spec.args:
        mv = a.metavar or a.name.upper().replace("-", "_")
        helptext = a.help
        if a.choices and not all(c in a.help for c in a.choices):
            helptext += f" (one of {', '.join(a.choices)})"
        if a.flag:
            p.add_argument(f"--{a.name}", dest=a.dest, action="store_true", help=helptext)
        elif a.option:
            p.add_argument(f"--{a.name}", dest=a.dest, metavar=mv, default=None,
                           action="append" if a.multi else "store", help=helptext)
        elif a.rest:
            p.add_argument(a.dest, metavar=mv, nargs="*", help=helptext)
        elif a.optional:
            p.add_argument(a.dest, metavar=mv, nargs="?", default=None, help=helptext)
        else:
            p.add_argument(a.dest, metavar=mv, help=helptext)


def _edit_parser(sub, spec, name: str) -> None:
    import textwrap

    desc = textwrap.fill(spec.help[0].upper() + spec.help[1:] + ".", 88)
    if spec.example:
        desc += f"\n\nScript line example:\n    {spec.example}"
    desc += "\n\n" + textwrap.fill(
        "The edit is journalled (undo with 'hmtt-annotate undo') and saved atomically "
        "before the command returns.", 88)
    p = sub.add_parser(name, help=spec.help, description=desc, formatter_class=_RAW)
    p.add_argument("gt_file", metavar="GT", help="the annotation file")
    _add_spec_args(p, spec)
    _add_store_args(p)
    if any(a.dest == "sequence" for a in spec.args):  # propagate reads the frames
        add_skip_corrupt(p)
    p.set_defaults(func=_cmd_edit, spec_name=spec.name)


def _cmd_edit(args) -> int:
    from hmtt.annotate.script import command_from_raw

    from hmtt.annotate.script import COMMANDS

    spec = COMMANDS[args.spec_name]
    raw = {}
    for a in spec.args:
        v = getattr(args, a.dest)
        raw[a.dest] = v
    cmd = command_from_raw(spec.name, raw)
    with _store(args) as store:
        ctx = _context(args, store)
        new = cmd.apply(store.annotation, ctx)
        store.commit(new, cmd.text())
        _warn_losses(store, args.quiet)
        _report(args, store, cmd.text(), ctx)
    return EXIT_OK


# --------------------------------------------------------------------------- init

INIT_HELP = f"""Create a new annotation file for a sequence, with a fresh journal.

SEQUENCE is {SEQUENCE_HELP}.
Its size, frame rate and frame numbers go into the file, and its spec is kept
(attribute 'sequence') for propagate; only hmtt XML keeps it (a CAVIAR, PETS, MOT or
CVAT file cannot: init warns, and propagate then needs --sequence).

  --from FILE          import an existing ground truth in any supported format
  --from-tracker NAME  pre-annotate with one of our trackers (records marked tracker-made,
                       listed by review until accepted)
  --from-sequence-gt   import the sequence's own ground truth (a synthetic scene's exact
                       one, a MOTChallenge gt/gt.txt, a hmtt-data synth folder's gt.xml)
  (none of them)       an empty annotation"""


def _run_tracker(name: str, seq, quiet: bool):
    """Run a tracker of :data:`hmtt.pipeline.TRACKERS` (the contract ``hmtt-eval run`` uses:
    ``get_tracker(name)(sequence, quiet=...)`` returns an object whose ``result`` is an
    Annotation) and mark its records as tracker-made keyframes to review."""
    from hmtt.annotations import Annotation, Source
    from hmtt.errors import HmttError
    from hmtt.pipeline import get_tracker

    out = get_tracker(name)(seq, quiet=quiet)  # name checked by _cmd_init
    result = out if isinstance(out, Annotation) else getattr(out, "result", None)
    if not isinstance(result, Annotation):
        raise HmttError(f"tracker {name!r} returned {type(out).__name__}, not an annotation.")
    return result.with_records(r.replace(source=Source.TRACKER, keyframe=True)
                               for r in result.records)


def _cmd_init(args) -> int:
    import os

    from hmtt.annotate import edits
    from hmtt.annotate.store import AnnotationStore
    from hmtt.annotations import Annotation, Provenance
    from hmtt.datasets import open_sequence
    from hmtt.errors import AnnotationError

    if sum(map(bool, (args.from_file, args.from_tracker, args.from_sequence_gt))) > 1:
        raise AnnotationError("give one of --from, --from-tracker, --from-sequence-gt.")
    if args.from_tracker:
        from hmtt.cli._common import check_tracker_name

        check_tracker_name(args.from_tracker, "--from-tracker")  # before opening the sequence
    seq = open_sequence(args.sequence, skip_corrupt=args.skip_corrupt)
    info = seq.info()
    spec = args.sequence
    if os.path.exists(spec):
        spec = str(Path(spec).resolve())
    if args.from_file:
        from hmtt.datasets.formats import load_annotation

        from hmtt.cli._common import without_low_level

        ann = without_low_level(load_annotation(args.from_file, args.from_format),
                                args.from_file)  # not people to annotate
        if ann.sequence.first_frame != info.first_frame:
            # the file's first frame is the sequence's first image (a MOTChallenge file's
            # frame 1 on a folder numbered from 0), whatever number each gives it
            from hmtt.annotate.edits import renumber_frames

            print(f"hmtt-annotate: warning: {args.from_file} numbers its first frame "
                  f"{ann.sequence.first_frame} and the sequence {info.first_frame}: its frames "
                  f"renumbered by {info.first_frame - ann.sequence.first_frame:+d}",
                  file=sys.stderr)
            ann = renumber_frames(ann, info.first_frame)
        ann = ann.replace(sequence=info)
        source = f"--from {args.from_file}"
    elif args.from_sequence_gt:
        ann = seq.ground_truth()
        if ann is None:
            raise AnnotationError(f"{args.sequence}: the sequence carries no ground truth.")
        ann = ann.replace(sequence=info)
        source = "--from-sequence-gt"
    elif args.from_tracker:
        ann = _run_tracker(args.from_tracker, seq, args.quiet).replace(sequence=info)
        source = f"--from-tracker {args.from_tracker}"
    else:
        from hmtt import __version__

        ann = Annotation(info, provenance=Provenance("hmtt-annotate", __version__))
        source = "(empty)"
    outside = [r for r in ann.records if not info.first_frame <= r.frame <= seq.last_frame]
    if outside:
        raise AnnotationError(
            f"{len(outside)} record(s) lie outside the sequence's frames {info.first_frame}.."
            f"{seq.last_frame} (first at frame {outside[0].frame}); is the file for this "
            "sequence, with the same frame numbering?")
    ann = edits.set_attribute(ann, SEQUENCE_ATTR, spec)
    command = f"init {args.sequence} {source}"
    store = AnnotationStore.create(args.out, ann, command=command, format=args.format,
                                   overwrite=args.force)
    try:
        _warn_losses(store, args.quiet)
        if SEQUENCE_ATTR not in dict(store.annotation.attributes):
            print(f"hmtt-annotate: warning: the {store.format} format cannot keep the sequence "
                  f"{spec!r}: propagate on {args.out} will need --sequence {shlex.quote(spec)}",
                  file=sys.stderr)
        stats = store.annotation.stats()
        if args.json:
            print_json({"file": args.out, "format": store.format, "sequence": info.name,
                        "frames": info.n_frames, "source": source, **{
                            f"gt_{k}": v for k, v in stats.items()}})
        elif not args.quiet:
            print(f"{args.out}: new {store.format} annotation of {info.name} ({info.n_frames} "
                  f"frames, {info.width}x{info.height}), {stats['objects']} records from {source}")
    finally:
        store.close()
    return EXIT_OK


# --------------------------------------------------------------------------- apply

APPLY_HELP = """Apply a script of edit commands (one per line, '#' comments) as ONE journal
entry: the whole script is checked first, then applied; if a line fails nothing is saved.
EDITS '-' reads the script from standard input.

Lines are the edit subcommands without the file, e.g.
    swap 3 4 120
    set-region 3 80 ellipse 120.5 88 60 24 90
    interpolate 3 --frames 80-90 --easing smooth
See annotate/README.md for the language and annotate/examples/ for a session."""


def _cmd_apply(args) -> int:
    from hmtt.annotate.script import apply_commands, parse_script

    if args.edits == "-":
        text, source = sys.stdin.read(), "<stdin>"
    else:
        from hmtt.errors import FormatError

        try:
            text = Path(args.edits).read_text(encoding="utf-8")
        except OSError as exc:
            raise FormatError(f"cannot read the script: {exc.strerror or exc}",
                              path=args.edits) from None
        except UnicodeDecodeError as exc:
            line = Path(args.edits).read_bytes()[:exc.start].count(b"\n") + 1
            raise FormatError(f"the script is not UTF-8 text (byte {exc.start})",
                              path=args.edits, line=line) from None
        source = args.edits
    commands = parse_script(text, source=source)
    with _store(args) as store:
        ctx = _context(args, store)
        if args.dry_run:
            # a dry run needs no lock-free path: it simply never commits
            apply_commands(store.annotation, commands, ctx)
            if args.json:
                print_json({"file": args.gt_file, "commands": len(commands),
                            "notes": ctx.notes, "dry_run": True})
            else:
                for n in ctx.notes:
                    print(n)
                print(f"{source}: {len(commands)} command(s) apply cleanly (dry run, nothing "
                      "saved)")
            return EXIT_OK
        new = apply_commands(store.annotation, commands, ctx)
        body = "\n".join(c.text() for c in commands)
        entry_cmd = f"# apply {source}\n{body}"
        store.commit(new, entry_cmd)
        _warn_losses(store, args.quiet)
        _report(args, store, entry_cmd, ctx)
    return EXIT_OK


# --------------------------------------------------------------------------- undo / redo / log

def _cmd_undo(args) -> int:
    with _store(args) as store:
        done = store.undo(args.steps) if args.command == "undo" else store.redo(args.steps)
        if args.json:
            print_json({"file": args.gt_file, args.command: [
                {"entry": e["n"], "command": e.get("command", "")} for e in done]})
        elif not args.quiet:
            for e in done:
                first = e.get("command", "").splitlines()[0]
                print(f"{args.gt_file}: {args.command} of entry {e['n']}: {first}")
    return EXIT_OK


LOG_HELP = """Show the journal of an annotation file: every init, edit (with what changed),
undo and redo, newest last.

  --script   print the edits in effect now (undone ones left out) as a replayable script
  --events   list the file's events with their numbers (for 'event edit --index N')"""


def _cmd_log(args) -> int:
    from hmtt.annotate.codec import diff_summary
    from hmtt.annotate.journal import Journal, undo_stacks
    from hmtt.annotate.store import describe_entry, journal_path

    if args.events:
        from hmtt.datasets.formats import load_annotation

        ann = load_annotation(args.gt_file, args.format)
        rows = [{"index": i, "kind": e.kind.value, "frame": e.frame, "end_frame": e.end_frame,
                 "targets": list(e.targets), "partners": list(e.partners), "group": e.group}
                for i, e in enumerate(ann.events)]
        if args.json:
            print_json({"file": args.gt_file, "events": rows})
        else:
            for r in rows:
                end = "" if r["end_frame"] is None else f"-{r['end_frame']}"
                grp = "" if r["group"] is None else f" group {r['group']}"
                print(f"#{r['index']:<4} {r['kind']:<14} frame {r['frame']}{end}  targets "
                      f"{r['targets']} partners {r['partners']}{grp}")
        return EXIT_OK
    if not Path(args.gt_file).exists():
        from hmtt.errors import AnnotationError

        raise AnnotationError(f"{args.gt_file}: no such annotation file.")
    entries, torn = Journal(journal_path(args.gt_file)).read()
    done, undone = undo_stacks(entries, str(journal_path(args.gt_file)))
    if args.script:
        by_n = {e["n"]: e for e in entries}
        lines = []
        for n in done:
            cmd = by_n[n]["command"]
            lines.extend(cmd.splitlines())
        text = "\n".join(lines) + ("\n" if lines else "")
        if args.json:
            print_json({"file": args.gt_file, "script": text})
        else:
            sys.stdout.write(text)
        return EXIT_OK
    if args.json:
        print_json({"file": args.gt_file, "entries": [
            {k: e.get(k) for k in ("n", "op", "command", "t", "ref", "before", "after")}
            | {"changes": diff_summary(e["diff"]) if "diff" in e else None}
            for e in entries], "undoable": done, "redoable": undone, "torn_last_line": torn})
        return EXIT_OK
    for e in entries:
        extra = f"   [{diff_summary(e['diff'])}]" if "diff" in e else ""
        mark = " (undone)" if e["n"] in undone else ""
        print(describe_entry(e) + extra + mark)
    if torn:
        print("(the last line was cut by a crash; it is dropped at the next edit)")
    return EXIT_OK


# --------------------------------------------------------------------------- masks / review

MASKS_HELP = """Export per-target, per-frame mask PNGs in two sets (thesis §6.3, Fig. 6.22):
OUT/full/    whole extent, occluded parts included (tracking evaluation)
OUT/visible/ visible parts only: minus the occluded regions (segmentation evaluation)
Files OUT/{full,visible}/{t|g}ID/FRAME.png (t a person, g a group; 8-bit, image size,
255 inside) and OUT/index.json. A record's extent is its mask file (placed at its X0 Y0
when set-region got a crop), else its contour, else its ellipse, else its box; pixel
(i, j) is the square [i, i+1) x [j, j+1), inside when its centre is.

The mask PNGs an earlier export left in OUT that this one does not list (records no longer
in the file or not selected) are removed, with a note saying how many; no other file is,
nor a PNG that a record's region is read from (set-region ... mask).

People and groups are separate id namespaces: --targets 1,2 exports the people 1 and 2
(--kind group: the groups 1 and 2); without --targets, --kind picks one namespace and
both are exported by default."""


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        w = h = 0
    if w <= 0 or h <= 0:
        from hmtt.errors import AnnotationError

        raise AnnotationError(f"--size must be WxH with positive numbers. Got {text!r}.")
    return w, h


def _cmd_masks(args) -> int:
    from hmtt.annotate.masks import export_masks, mask_sources, remove_stale_masks
    from hmtt.annotate.script import _ids, parse_frames
    from hmtt.annotate.store import read_annotation
    from hmtt.cli._common import check_out_dir

    check_out_dir(args.out)  # before any mask is built
    ann = read_annotation(args.gt_file, args.format)[0]
    width = height = None
    if args.size:
        width, height = _size(args.size)
    elif not (ann.sequence.width and ann.sequence.height):  # CAVIAR, PETS, MOT: no size
        from hmtt.errors import AnnotationError

        raise AnnotationError(f"{args.gt_file}: the file gives no image size; pass --size WxH")
    from hmtt.annotations import Kind

    if args.kind is not None:
        kinds = (Kind(args.kind),)
    else:  # ids name people unless --kind group says otherwise
        kinds = (Kind.SINGLE,) if args.targets else (Kind.SINGLE, Kind.GROUP)
    base_dir = Path(args.gt_file).resolve().parent
    index = export_masks(ann, args.out, width=width, height=height, base_dir=base_dir,
                         frames=parse_frames(args.frames) if args.frames else None,
                         targets=_ids(args.targets) if args.targets else None,
                         kinds=kinds, quiet=args.quiet)
    # after the new export is written: an earlier export's masks that index.json no longer lists
    # never the mask files the annotation reads its regions from (a touched-up export's PNG)
    removed = len(remove_stale_masks(args.out, index, sources=mask_sources(ann, base_dir)))
    if removed and not args.quiet:
        print(f"hmtt-annotate masks: note: {args.out}: removed {removed} mask PNG(s) of an "
              "earlier export that this one does not list", file=sys.stderr)
    n = len(index["records"])
    if args.json:
        summary = {"out": args.out, "records": n, "files": 2 * n, "width": index["width"],
                   "height": index["height"]}
        if removed:
            summary["removed"] = removed
        print_json(summary)
    elif not args.quiet:
        print(f"{args.out}: {2 * n} mask PNGs ({n} records, full and visible sets)")
    return EXIT_OK


REVIEW_HELP = """List likely annotation mistakes:
  id-jump              a centre moves > JUMP_FACTOR x the box's smaller side (the larger of
                       the two frames' values) and > 8 px between consecutive frames
  outside-image        a box that does not meet the image; centre-outside: centre outside it
  identical-boxes      two ids with (nearly) the same box in a frame
  unmarked-gap         missing frames in a track without an 'outside' mark
  event-target-absent  an event naming a target that has no record at its frame
  unreviewed           tracker-made records not yet accepted (information)
Exit code 0; with --strict, 1 when any error-level issue is found."""


def _cmd_review(args) -> int:
    from hmtt.annotate.review import ReviewConfig, review
    from hmtt.annotate.store import read_annotation

    ann = read_annotation(args.gt_file, args.format)[0]
    if args.size:
        w, h = _size(args.size)
        ann = ann.replace(sequence=dataclasses.replace(ann.sequence, width=w, height=h))
    try:
        cfg = ReviewConfig(jump_factor=args.jump_factor, identical_iou=args.identical_iou,
                           report_unreviewed=not args.no_unreviewed)
    except ValueError as exc:
        from hmtt.errors import ConfigError

        raise ConfigError(str(exc)) from None
    issues = review(ann, cfg)
    counts = {s: sum(1 for i in issues if i.severity == s) for s in ("error", "warning", "info")}
    if args.json:
        print_json({"file": args.gt_file, "issues": [i.to_json() for i in issues],
                    "counts": counts})
    else:
        for i in issues:
            print(i.line())
        if not args.quiet:
            print(f"{args.gt_file}: {counts['error']} error(s), {counts['warning']} warning(s), "
                  f"{counts['info']} note(s)")
    return EXIT_FAIL if args.strict and counts["error"] else EXIT_OK


# --------------------------------------------------------------------------- registration

def register(subparsers) -> None:
    """Add init, the edit commands, apply, undo, redo, log, masks and review."""
    from hmtt.annotate.script import COMMANDS

    p = subparsers.add_parser("init", help="create an annotation for a sequence",
                              description=INIT_HELP, formatter_class=_RAW)
    p.add_argument("sequence", metavar="SEQUENCE", help="the sequence (see above)")
    add_skip_corrupt(p)
    p.add_argument("--out", required=True, metavar="GT", help="the annotation file to create")
    p.add_argument("--from", dest="from_file", metavar="FILE", default=None,
                   help="import this ground-truth file (hmtt, caviar, pets, mot, cvat)")
    p.add_argument("--from-format", default=None, metavar="FORMAT", choices=format_choices(),
                   help="format of --from (detected when omitted)")
    p.add_argument("--from-tracker", default=None, metavar="NAME",
                   help="pre-annotate with this tracker")
    p.add_argument("--from-sequence-gt", action="store_true",
                   help="import the sequence's own ground truth")
    p.add_argument("--format", default=None, metavar="FORMAT", choices=format_choices(),
                   help="format of the new file (default from its name: .xml hmtt, "
                        ".cvat.xml cvat, .caviar.xml caviar ...)")
    p.add_argument("--force", action="store_true", help="replace an existing file (and journal)")
    add_common(p)
    p.set_defaults(func=_cmd_init)

    event_sub = None
    for name, spec in COMMANDS.items():
        if name.startswith("event "):
            if event_sub is None:
                ep = subparsers.add_parser("event", help="add, edit or remove events",
                                           description="Add, edit or remove events.")
                event_sub = ep.add_subparsers(dest="event_command", metavar="ACTION",
                                              required=True)
            _edit_parser(event_sub, spec, name.split()[1])
        else:
            _edit_parser(subparsers, spec, name)

    p = subparsers.add_parser("apply", help="apply a script of edit commands",
                              description=APPLY_HELP, formatter_class=_RAW)
    p.add_argument("gt_file", metavar="GT", help="the annotation file")
    p.add_argument("edits", metavar="EDITS", help="the script ('-': standard input)")
    add_skip_corrupt(p)
    p.add_argument("--dry-run", action="store_true", help="check and apply in memory, save nothing")
    _add_store_args(p)
    p.set_defaults(func=_cmd_apply)

    for name, what in (("undo", "undo the last edits"), ("redo", "redo the last undone edits")):
        p = subparsers.add_parser(name, help=what, description=(
            f"{what[0].upper() + what[1:]} (from the journal GT.journal). Each {name} is "
            "itself journalled; a new edit clears the redo list."), formatter_class=_RAW)
        p.add_argument("gt_file", metavar="GT", help="the annotation file")
        p.add_argument("-n", "--steps", type=positive_int, default=1, metavar="N",
                       help="how many (default 1)")
        _add_store_args(p)
        p.set_defaults(func=_cmd_undo)

    p = subparsers.add_parser("log", help="show the edit journal", description=LOG_HELP,
                              formatter_class=_RAW)
    p.add_argument("gt_file", metavar="GT", help="the annotation file")
    p.add_argument("--script", action="store_true", help="print the edits in effect as a script")
    p.add_argument("--events", action="store_true", help="list the events with their numbers")
    p.add_argument("--format", default=None, metavar="FORMAT", choices=format_choices(),
                   help="the file's format")
    add_common(p)
    p.set_defaults(func=_cmd_log)

    p = subparsers.add_parser("masks", help="export visible and full mask PNGs",
                              description=MASKS_HELP, formatter_class=_RAW)
    p.add_argument("gt_file", metavar="GT", help="the annotation file")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--frames", default=None, metavar="FRAMES", help="frame or range FIRST-LAST")
    p.add_argument("--targets", default=None, metavar="IDS",
                   help="comma-separated ids (people, or groups with --kind group)")
    p.add_argument("--kind", choices=("single", "group"), default=None,
                   help="id namespace: single (people; the default with --targets) or group "
                        "(default without --targets: both)")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="image size (default: the annotation's sequence size)")
    p.add_argument("--format", default=None, metavar="FORMAT", choices=format_choices(),
                   help="the file's format")
    add_common(p)
    p.set_defaults(func=_cmd_masks)

    p = subparsers.add_parser("review", help="list likely annotation mistakes",
                              description=REVIEW_HELP, formatter_class=_RAW)
    p.add_argument("gt_file", metavar="GT", help="the annotation file")
    p.add_argument("--jump-factor", type=float, default=0.5, metavar="F",
                   help="id jump threshold, times the smaller box side (default 0.5)")
    p.add_argument("--identical-iou", type=float, default=0.95, metavar="IOU",
                   help="IoU above which two ids' boxes count as identical (default 0.95)")
    p.add_argument("--no-unreviewed", action="store_true",
                   help="do not list tracker-made records still to review")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="image size for the outside-image checks when the file has none "
                        "(CAVIAR, MOT)")
    p.add_argument("--strict", action="store_true", help="exit 1 when errors are found")
    p.add_argument("--format", default=None, metavar="FORMAT", choices=format_choices(),
                   help="the file's format")
    add_common(p)
    p.set_defaults(func=_cmd_review)
