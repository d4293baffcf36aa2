"""``hmtt-eval``: score tracking results against ground truth.

Subcommands: ``score`` (here) and those registered by the modules of
:data:`SUBCOMMAND_MODULES` (``eval_run``: run, demo, compare). Each such module has
``register(subparsers)``; a handler returns the exit code.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import warnings

from hmtt.cli._common import (UsageError, add_common, add_mot_preprocessing, add_skip_corrupt,
                              format_choices, make_parser, print_json, run)
from hmtt.datasets.spec import SEQUENCE_HELP
from hmtt.errors import EvaluationError, HmttError

DESCRIPTION = """Score tracking results against ground truth: the thesis's measures (position
and size error, broken identities, event timing) and CLEAR MOT, IDF1 and HOTA."""

SUBCOMMAND_MODULES = ("eval_run", "eval_benchmark", "pf_experiment")

SCORE_DESCRIPTION = """Score any tracker's results (PRED) against ground truth (GT), both in any
supported format (hmtt caviar pets mot cvat; inferred from the content when not given).

Standard metrics: CLEAR MOT (MOTA, MOTP as the mean IoU of matches, IDSW, FP, FN, MT/PT/ML,
Frag) and IDF1/IDP/IDR with py-motmetrics' conventions; HOTA, DetA, AssA, LocA as TrackEval
(means over alpha = 0.05..0.95). Thesis measures: position and size error (Table 6.4),
trajectory measures (Table 6.6), event timing (Table 6.5), detection lag, track
incompleteness, ID-broken rate. Definitions: docs/evaluation.md.

--json prints one object with the keys MOTA MOTP IDF1 IDP IDR HOTA DetA AssA LocA IDSW FP FN
MT PT ML Frag, more standard values, and position_error, size_error, trajectory, events."""


def _load(path: str, fmt: str | None, what: str):
    from hmtt.datasets.formats import load_annotation

    try:
        return load_annotation(path, fmt)
    except FileNotFoundError as exc:
        raise EvaluationError(f"{what} file not found: {path}") from exc
    except IsADirectoryError as exc:
        raise EvaluationError(f"{what}: {path} is a folder, not a file") from exc


def _with_sequence(ann, seq, what: str):
    """The annotation with the sequence's size and frame range filled in, its frames
    numbered like the sequence's (a MOTChallenge file's frame 1 is the sequence's first
    frame, whatever number that has; warned); a declared size that disagrees with the
    sequence, and records in frames the sequence does not have, are errors."""
    from hmtt.annotations import SequenceInfo
    from hmtt.evaluate import EvaluationWarning

    s = ann.sequence
    if s.width and s.height and (s.width, s.height) != (seq.width, seq.height):
        raise EvaluationError(f"{what} is for a {s.width}x{s.height} sequence but "
                              f"{seq.name or 'the sequence'} is {seq.width}x{seq.height}.")
    if s.first_frame != seq.first_frame:
        warnings.warn(f"{what} numbers its first frame {s.first_frame} and "
                      f"{seq.name or 'the sequence'} {seq.first_frame}: its frames renumbered by "
                      f"{seq.first_frame - s.first_frame:+d}.", EvaluationWarning, stacklevel=2)
        ann = ann.renumbered(seq.first_frame)
    last = seq.first_frame + seq.n_frames - 1
    outside = [r for r in ann.records if not seq.first_frame <= r.frame <= last]
    if seq.n_frames and outside:
        r = min(outside, key=lambda r: r.frame)
        raise EvaluationError(f"{what}: {len(outside)} record(s) outside the frames of "
                              f"{seq.name or 'the sequence'} ({seq.first_frame}..{last}; "
                              f"first: frame {r.frame}, {r.kind.value} {r.target_id}).")
    info = SequenceInfo(name=s.name or seq.name, width=seq.width, height=seq.height,
                        fps=s.fps or seq.fps, first_frame=seq.first_frame, n_frames=seq.n_frames)
    return ann.replace(sequence=info)


def _config(args):
    from hmtt.evaluate import EvalConfig

    kw = {"threshold": args.iou, "match": args.match, "extent": args.extent,
          "backend": args.backend, "kind": args.kind,
          "mot_preprocessing": args.mot_preprocessing}
    if args.event_window is not None:
        kw["event_window"] = args.event_window
    try:
        return EvalConfig(**kw)
    except ValueError as exc:
        raise UsageError(f"invalid evaluation option: {exc}") from exc


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4f}"
    return str(v)


def _table(title: str, rows) -> list[str]:
    rows = [(str(k), _fmt(v)) for k, v in rows]
    w = max((len(k) for k, _ in rows), default=0)
    return [title] + [f"  {k:<{w}}  {v}" for k, v in rows] + [""]


def render_text(d: dict) -> str:
    """The readable report of ``hmtt-eval score`` (without ``--json``)."""
    from hmtt.evaluate import SUMMARY_KEYS

    out = _table("Standard metrics (CLEAR MOT / identity as py-motmetrics, HOTA as TrackEval)",
                 [(k, d.get(k)) for k in SUMMARY_KEYS]
                 + [(k, d.get(k)) for k in ("recall", "precision", "DetRe", "DetPr", "AssRe",
                                            "AssPr", "num_frames", "num_gt_ids", "num_pred_ids")])
    pe, se = d["position_error"]["overall"], d["size_error"]["overall"]
    rows = []
    for name, sec in (("x", pe), ("y", pe), ("major", se), ("minor", se)):
        s = sec[name]
        rows.append((f"{name} error (px)", "-" if s["mean"] is None else
                     f"{s['mean']:.2f} ± {s['std']:.2f}  (n={s['n']})"))
    out += _table(f"Table 6.4: position and size error, mean ± std of |result − GT| "
                  f"({d['position_error']['extent']} extent)", rows)
    tr = d["trajectory"]
    out += _table("Table 6.6: trajectory measures", [
        (k.replace("_", " "), tr[k]) for k in (
            "targets", "llt", "hlt_targets", "hlt_groups", "temporarily_broken_ids",
            "permanently_broken_ids", "false_positive_tracks", "false_negative_tracks",
            "detection_lag_mean", "track_incompleteness_mean", "id_broken_rate")])
    ev = d["events"]
    out += _table("Table 6.5: event timing", [
        (k.replace("_", " "), ev[k]) for k in ("annotated", "computed", "matched", "missed",
                                               "spurious", "mean_offset", "mean_abs_offset")])
    return "\n".join(out)


def _cmd_score(args: argparse.Namespace) -> int:
    from hmtt.evaluate import EvaluationWarning, score

    config = _config(args)
    gt = _load(args.gt, args.gt_format, "ground truth")
    pred = _load(args.pred, args.pred_format, "result")
    with warnings.catch_warnings():  # each one printed (run's printer), none deduplicated
        warnings.simplefilter("always", EvaluationWarning)
        if args.sequence:
            from hmtt.datasets import open_sequence

            seq = open_sequence(args.sequence, skip_corrupt=args.skip_corrupt)
            gt = _with_sequence(gt, seq, f"ground truth {args.gt}")
            pred = _with_sequence(pred, seq, f"result {args.pred}")
        scores = score(gt, pred, config)
    d = scores.to_json_dict()
    if args.json:
        print_json(d)
    else:
        sys.stdout.write(render_text(d) + "\n")
    return 0


def _add_score(sub) -> None:
    from hmtt.evaluate.config import ClearBackend, Extent, MatchKind

    p = sub.add_parser("score", help="score results against ground truth (any formats)",
                       description=SCORE_DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gt", required=True, metavar="GT", help="ground-truth file")
    p.add_argument("--pred", required=True, metavar="PRED", help="results file (any tracker)")
    p.add_argument("--gt-format", metavar="F", choices=format_choices(),
                   help="ground-truth format (default: inferred)")
    p.add_argument("--pred-format", metavar="F", choices=format_choices(),
                   help="results format (default: inferred)")
    p.add_argument("--sequence", metavar="SEQ",
                   help=f"the frames ({SEQUENCE_HELP}): "
                        "gives image size and frame range, checked against both files")
    p.add_argument("--iou", type=float, default=0.5, metavar="T",
                   help="minimum similarity of a CLEAR / identity match (default 0.5)")
    p.add_argument("--match", choices=[m.value for m in MatchKind], default=MatchKind.BOX_IOU.value,
                   help="region similarity (default box-iou)")
    p.add_argument("--extent", choices=[e.value for e in Extent], default=Extent.FULL.value,
                   help="position/size errors on the full extent or the visible part")
    p.add_argument("--backend", choices=[b.value for b in ClearBackend],
                   default=ClearBackend.NATIVE.value,
                   help="CLEAR/identity engine: native (fast) or motmetrics (same numbers)")
    p.add_argument("--kind", choices=["single", "group"], default="single",
                   help="score single targets (default) or groups")
    p.add_argument("--event-window", type=int, metavar="N",
                   help="largest |frame offset| pairing an annotated and a computed event")
    add_mot_preprocessing(p)
    add_skip_corrupt(p)
    add_common(p)
    p.set_defaults(func=_cmd_score)


def build_parser():
    p = make_parser("hmtt-eval", DESCRIPTION)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    _add_score(sub)
    for name in SUBCOMMAND_MODULES:  # all built: a missing one is an error, not a hidden command
        importlib.import_module(f"hmtt.cli.{name}").register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv)
