"""``hmtt-eval run``, ``hmtt-eval demo`` and ``hmtt-eval compare``: run a tracker (or take
any tracker's results), score them, and write the report and the rerun recording.

Every run writes into its output folder:

* ``metrics.json`` — the ``hmtt-eval score --json`` object plus a ``run`` section (sequence,
  tracker, parameters, software versions, input checksums);
* ``metrics.csv`` — the same numbers in long form, one value per line
  (``scope,target,frame,measure,value``; scope ``summary``, ``target`` or ``frame``);
* ``report.html`` — the self-contained HTML report (:mod:`hmtt.reports.html`);
* ``recording.rrd`` — the rerun recording (:mod:`hmtt.reports.recording`);
  ``rerun DIR/recording.rrd`` plays it.

``compare`` reads several such folders' ``metrics.json`` and writes one side-by-side
``report.html`` and ``comparison.csv``.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from hmtt._io import atomic_write_text
from hmtt.annotations import Annotation, Kind
from hmtt.cli._common import add_common, print_json
from hmtt.errors import EvaluationError, HmttError

__all__ = ["register", "available_trackers", "evaluate_run", "RunOutputs", "compare_runs",
           "identity_tracks", "frame_count_series", "matched_errors", "DEMO_SEQUENCE"]

DEMO_SEQUENCE = "synth:groups"
"""The built-in synthetic scene ``hmtt-eval demo`` runs on."""

SEQUENCE_HELP = ("an image folder, a video file, a MOTChallenge folder, a folder written by "
                 "`hmtt-data synth`, or synth:SCENARIO[:SEED]")


# --------------------------------------------------------------------------- trackers

@dataclass(frozen=True)
class TrackerRun:
    """What a tracker produced on a sequence: its result annotation, optional internals
    for the recording, and its parameters."""

    result: Annotation
    layers: Any = None  # hmtt.reports.recording.TrackerLayers or None
    parameters: Mapping[str, object] = field(default_factory=dict)


def _registry() -> dict[str, Callable]:
    """Tracker name → factory, from the tracker registry of :mod:`hmtt.pipeline` (the
    trackers ``hmtt``, ``pf`` and ``baseline`` register there). Empty while no tracker is
    installed: ``run`` then fails with a clear error, it never substitutes one."""
    try:
        import hmtt.pipeline as pipeline  # type: ignore[import-not-found]
    except ImportError:
        return {}
    reg = getattr(pipeline, "TRACKERS", None)
    if reg is None and hasattr(pipeline, "trackers"):
        reg = pipeline.trackers()
    return dict(reg or {})


def available_trackers() -> list[str]:
    """Names of the trackers that ``hmtt-eval run --tracker`` accepts."""
    return sorted(_registry())


def _run_tracker(name: str, sequence, *, quiet: bool) -> TrackerRun:
    reg = _registry()
    if name not in reg:
        names = ", ".join(sorted(reg)) or "none (no tracker is installed yet)"
        raise HmttError(f"unknown tracker {name!r}; available trackers: {names}. To score "
                        "another tracker's output, pass it with --pred.")
    out = reg[name](sequence, quiet=quiet)
    if isinstance(out, Annotation):
        return TrackerRun(out)
    if isinstance(out, TrackerRun):
        return out
    result = getattr(out, "result", None)
    if not isinstance(result, Annotation):
        raise HmttError(f"tracker {name!r} returned {type(out).__name__}, not a result "
                        "annotation.")
    return TrackerRun(result, getattr(out, "layers", None),
                      dict(getattr(out, "parameters", {}) or {}))


# --------------------------------------------------------------------------- report inputs

def identity_tracks(fd, clear) -> list:
    """Identity-timeline rows from the CLEAR matching: for each ground-truth identity, its
    annotated frames and the result id matched at each (-1 where missed).

    Parameters
    ----------
    fd : hmtt.evaluate.FrameData
    clear : hmtt.evaluate.clear.ClearResult
    """
    from hmtt.reports.html import IdentityTrack

    n_gt = len(fd.gt_labels)
    matched = np.full((n_gt, len(fd.frames)), -1, np.int64)
    if len(clear.match_slot):
        matched[clear.match_gt, clear.match_slot] = fd.pred_labels[clear.match_pred]
    slot_of = np.searchsorted(fd.frames, fd.gt_frame)
    out = []
    for k in range(n_gt):
        sel = fd.gt_index == k
        slots = slot_of[sel]
        out.append(IdentityTrack(int(fd.gt_labels[k]), fd.frames[slots], matched[k, slots],
                                 _kind_of(fd.gt_records)))
    return out


def _kind_of(records) -> Kind:
    return records[0].kind if records else Kind.SINGLE


def frame_count_series(fd, clear) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-frame counts over the scored frames: ground-truth and result records, matches,
    false positives, misses and identity switches (CLEAR)."""
    f = len(fd.frames)
    n_gt = np.diff(fd.gt_start).astype(float)
    n_pred = np.diff(fd.pred_start).astype(float)
    matches = np.bincount(clear.match_slot, minlength=f).astype(float)
    switches = np.bincount(clear.match_slot[clear.match_switch.astype(bool)],
                           minlength=f).astype(float) if len(clear.match_slot) else np.zeros(f)
    return fd.frames, {"ground truth": n_gt, "result": n_pred, "matches": matches,
                       "false positives": n_pred - matches, "misses": n_gt - matches,
                       "identity switches": switches}


def matched_errors(fd, clear) -> list:
    """Signed position and size errors (result − ground truth, pixels) of every CLEAR
    match, per ground-truth target (Fig. 6.21): centre x/y and major/minor axes of the
    records' ellipses (derived from boxes where a record has none)."""
    from hmtt.reports.recording import TargetErrors

    if not len(clear.match_slot):
        return []
    rows = []
    for s, g, p in zip(clear.match_slot.tolist(), clear.match_gt.tolist(),
                       clear.match_pred.tolist()):
        a0, a1 = fd.gt_start[s], fd.gt_start[s + 1]
        b0, b1 = fd.pred_start[s], fd.pred_start[s + 1]
        gi = a0 + int(np.flatnonzero(fd.gt_index[a0:a1] == g)[0])
        pi = b0 + int(np.flatnonzero(fd.pred_index[b0:b1] == p)[0])
        ge = fd.gt_records[gi].region_ellipse()
        pe = fd.pred_records[pi].region_ellipse()
        rows.append((g, int(fd.frames[s]), pe.cx - ge.cx, pe.cy - ge.cy, pe.major - ge.major,
                     pe.minor - ge.minor))
    arr = np.array(rows, dtype=float)
    kind = _kind_of(fd.gt_records)
    out = []
    for g in np.unique(arr[:, 0]).astype(int):
        sub = arr[arr[:, 0] == g]
        sub = sub[np.argsort(sub[:, 1])]
        out.append(TargetErrors(int(fd.gt_labels[g]), sub[:, 1].astype(np.int64),
                                {"x": sub[:, 2], "y": sub[:, 3], "major": sub[:, 4],
                                 "minor": sub[:, 5]}, kind))
    return out


def _json_safe(obj: Any) -> Any:
    """Plain JSON values: numpy scalars/arrays converted, NaN/inf → None."""
    if isinstance(obj, Mapping):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


# --------------------------------------------------------------------------- scoring glue

def _score(gt: Annotation, pred: Annotation, config) -> tuple[dict, Any, Any, Any]:
    """Score with :func:`hmtt.evaluate.score`; return the ``score --json`` object, the
    scores object, the frame data and the CLEAR result."""
    import hmtt.evaluate as ev

    if not hasattr(ev, "score"):
        raise HmttError("hmtt.evaluate.score is not available in this installation.")
    scores = ev.score(gt, pred, config=config)
    metrics = _scores_dict(scores)
    fd = getattr(scores, "frames", None) or getattr(scores, "frame_data", None)
    clear = getattr(scores, "clear", None)
    return metrics, scores, fd, clear


def _scores_dict(scores) -> dict:
    for name in ("to_json", "to_dict", "as_dict", "summary"):
        fn = getattr(scores, name, None)
        if callable(fn):
            d = fn()
            if isinstance(d, str):
                d = json.loads(d)
            if isinstance(d, Mapping):
                return _json_safe(d)
    raise HmttError(f"cannot read the metrics of a {type(scores).__name__} object.")


# --------------------------------------------------------------------------- outputs

@dataclass(frozen=True)
class RunOutputs:
    """Files one run wrote and how long each stage took (seconds)."""

    out_dir: Path
    metrics: dict
    files: dict[str, Path]
    timings: dict[str, float]


def _csv_rows(metrics: Mapping[str, Any], per_target: Sequence, frames: np.ndarray | None,
              series: Mapping[str, np.ndarray] | None) -> list[tuple]:
    rows: list[tuple] = []
    flat: dict[str, Any] = {}

    def walk(prefix: str, obj: Any) -> None:
        if isinstance(obj, Mapping):
            for k, v in obj.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(obj, (int, float)) and not isinstance(obj, bool) or obj is None:
            flat[prefix] = obj

    walk("", {k: v for k, v in metrics.items() if k != "run"})
    for k in sorted(flat):
        rows.append(("summary", "", "", k, flat[k]))
    for te in per_target:
        name = ("G" if te.kind == Kind.GROUP else "") + str(te.target_id)
        rows.append(("target", name, "", "frames", int(te.frames.size)))
        for m, v in te.values.items():
            a = np.abs(v[np.isfinite(v)])
            rows.append(("target", name, "", f"{m}_abs_mean", float(a.mean()) if a.size else None))
            rows.append(("target", name, "", f"{m}_abs_std", float(a.std()) if a.size else None))
    if frames is not None and series:
        for i, f in enumerate(frames.tolist()):
            for name, v in series.items():
                rows.append(("frame", "", int(f), name, float(v[i])))
    return rows


def _write_csv(path: Path, rows: list[tuple]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("scope", "target", "frame", "measure", "value"))
    for r in rows:
        v = r[4]
        w.writerow((*r[:4], "" if v is None else (repr(v) if isinstance(v, float) else v)))
    atomic_write_text(path, buf.getvalue())


def _tables_from_metrics(metrics: Mapping[str, Any], errors: Sequence) -> list:
    """The thesis-style tables: Table 6.4 from the error series, Tables 6.5/6.6 from the
    ``events`` and ``trajectory`` sections of the scores."""
    from hmtt.reports.html import Table, position_error_table

    tables = []
    if errors:
        tables.append(position_error_table(errors))
    traj = metrics.get("trajectory")
    if isinstance(traj, Mapping) and traj:
        rows = tuple((k.replace("_", " "), v) for k, v in traj.items()
                     if not isinstance(v, (Mapping, list)))
        if rows:
            tables.append(Table("Table 6.6: trajectory measures", ("measure", "value"), rows))
    ev = metrics.get("events")
    if isinstance(ev, Mapping) and ev:
        scalar = tuple((k.replace("_", " "), v) for k, v in ev.items()
                       if not isinstance(v, (Mapping, list)))
        if scalar:
            tables.append(Table("Table 6.5: event timing (summary)", ("measure", "value"), scalar))
        per_kind = ev.get("by_kind") or ev.get("per_kind")
        if isinstance(per_kind, Mapping) and per_kind:
            cols = sorted({c for v in per_kind.values() if isinstance(v, Mapping) for c in v})
            rows = tuple((k, *(v.get(c) for c in cols)) for k, v in sorted(per_kind.items())
                         if isinstance(v, Mapping))
            tables.append(Table("Table 6.5: events by kind", ("event", *cols), rows))
    for key, title in (("position_error", "Position error (pixels)"),
                       ("size_error", "Size error (pixels)")):
        sec = metrics.get(key)
        if isinstance(sec, Mapping):
            overall = {k: v for k, v in sec.items() if not isinstance(v, (Mapping, list))}
            if overall:
                tables.append(Table(f"{title}: overall", ("measure", "value"),
                                    tuple(overall.items())))
    return tables


def _event_pairs(scores) -> list:
    """Event timeline rows from the scores' event matching, when it exposes one."""
    from hmtt.reports.html import EventPair

    ev = getattr(scores, "events", None)
    pairs = getattr(ev, "pairs", None) if ev is not None else None
    out = []
    for p in pairs or ():
        kind = getattr(p, "kind", "")
        out.append(EventPair(str(getattr(kind, "value", kind)), getattr(p, "gt_frame", None),
                             getattr(p, "result_frame", getattr(p, "pred_frame", None)),
                             tuple(getattr(p, "targets", ()) or ())))
    return out


def evaluate_run(out_dir: str | Path, *, gt: Annotation, result: Annotation, sequence=None,
                 sequence_name: str = "", tracker: str = "", layers=None,
                 parameters: Mapping[str, object] | None = None,
                 inputs: Mapping[str, str | Path | None] | None = None, config=None,
                 quiet: bool = True, recording: bool = True,
                 timings: Mapping[str, float] | None = None) -> RunOutputs:
    """Score ``result`` against ``gt`` and write ``metrics.json``, ``metrics.csv``,
    ``report.html`` and (unless ``recording`` is False) ``recording.rrd`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    gt, result : Annotation
        Ground truth and the tracker's output.
    sequence : hmtt.datasets.sequence.Sequence, optional
        Frames for the recording (overlays only without it).
    sequence_name, tracker : str
        Shown in the report and stored in ``metrics.json``.
    layers : hmtt.reports.recording.TrackerLayers, optional
        Tracker internals for the recording.
    parameters : mapping, optional
        Run parameters (tracker configuration …) for the report.
    inputs : mapping of label to path, optional
        Inputs whose SHA-256 the report lists.
    config : hmtt.evaluate.EvalConfig, optional
    quiet : bool
        No progress bars.
    timings : mapping, optional
        Earlier stage timings (e.g. ``track``) to include in the returned figures.
    """
    from hmtt.evaluate import EvalConfig
    from hmtt.reports.html import FrameCounts, ReportData, input_checksums, software_versions, write_report
    from hmtt.reports.recording import write_recording

    config = config or EvalConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    times = dict(timings or {})
    t0 = time.perf_counter()
    metrics, scores, fd, clear = _score(gt, result, config)
    times["score"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    errors = list(getattr(scores, "target_errors", None) or ())
    identity, frames, series = [], None, None
    if fd is not None and clear is not None:
        if not errors:
            errors = matched_errors(fd, clear)
        identity = identity_tracks(fd, clear)
        frames, series = frame_count_series(fd, clear)
    versions = software_versions()
    checks = input_checksums(dict(inputs or {}))
    eval_params = {f"eval.{k}": getattr(config, k) for k in getattr(config, "__slots__", ())}
    params = {**{str(k): v for k, v in (parameters or {}).items()}, **eval_params}
    run_section = {
        "sequence": sequence_name, "tracker": tracker,
        "frames": int(len(frames)) if frames is not None else None,
        "parameters": {k: str(v) for k, v in sorted(params.items())},
        "versions": versions,
        "inputs": [{"label": i.label, "location": i.location, "sha256": i.sha256,
                    "bytes": i.size} for i in checks],
    }
    doc = {**metrics, "run": _json_safe(run_section)}
    files = {"metrics.json": out / "metrics.json", "metrics.csv": out / "metrics.csv",
             "report.html": out / "report.html"}
    atomic_write_text(files["metrics.json"],
                      json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n")
    _write_csv(files["metrics.csv"], _csv_rows(metrics, errors, frames, series))
    times["metrics"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    notes = [str(w) for w in getattr(scores, "warnings", ()) or ()]
    data = ReportData(
        title=f"hmtt evaluation: {tracker or 'results'} on {sequence_name or 'sequence'}",
        sequence=sequence_name, tracker=tracker,
        summary={k: v for k, v in metrics.items() if not isinstance(v, (Mapping, list))},
        tables=_tables_from_metrics(metrics, errors), target_errors=errors,
        identity=identity, events=_event_pairs(scores),
        frame_counts=FrameCounts(frames, series) if frames is not None else None,
        parameters=params, versions=versions, inputs=checks, notes=notes,
        n_frames=run_section["frames"])
    write_report(files["report.html"], data)
    times["report"] = time.perf_counter() - t0

    if recording:
        t0 = time.perf_counter()
        files["recording.rrd"] = out / "recording.rrd"
        rec_result, rec_layers = _split_llt(result, layers, config)
        write_recording(files["recording.rrd"], sequence=sequence, gt=gt, result=rec_result,
                        errors=errors, layers=rec_layers, quiet=quiet,
                        recording_name=f"{tracker or 'results'} on {sequence_name}")
        times["recording"] = time.perf_counter() - t0
    return RunOutputs(out, doc, files, times)


def _split_llt(result: Annotation, layers, config):
    """Results whose targets are marked as low-level tracks (``config.llt_attribute`` =
    ``llt``) go to the recording's ``result/llt`` entity, not among the targets."""
    from hmtt.reports.recording import TrackerLayers

    attr = getattr(config, "llt_attribute", "level")
    llt_keys = {t.key for t in result.targets if dict(t.attributes).get(attr) == "llt"}
    if not llt_keys:
        return result, layers
    high = result.with_records(r for r in result.records if r.key not in llt_keys)
    low = Annotation(sequence=result.sequence,
                     records=tuple(r for r in result.records if r.key in llt_keys))
    if layers is None:
        layers = TrackerLayers(low_level=low)
    elif getattr(layers, "low_level", None) is None:
        import dataclasses

        layers = dataclasses.replace(layers, low_level=low)
    return high, layers


# --------------------------------------------------------------------------- compare

def compare_runs(run_dirs: Sequence[str | Path], out_dir: str | Path, *,
                 names: Sequence[str] | None = None, title: str = "hmtt comparison") -> dict:
    """Read each run folder's ``metrics.json`` and write ``report.html`` (side by side)
    and ``comparison.csv`` (one row per run, one column per scalar measure) into
    ``out_dir``. Returns ``{"runs": [...], "files": {...}}``."""
    from hmtt.reports.html import RunSummary, flatten_metrics, write_comparison

    if not run_dirs:
        raise HmttError("compare needs at least one run folder.")
    if names is not None and len(names) != len(run_dirs):
        raise HmttError(f"--names gives {len(names)} names for {len(run_dirs)} run folders.")
    runs = []
    for i, d in enumerate(run_dirs):
        path = Path(d) / "metrics.json"
        if not path.is_file():
            raise HmttError(f"{d}: no metrics.json (is it an `hmtt-eval run` output folder?)")
        try:
            metrics = json.loads(path.read_text("utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise HmttError(f"{path}: not valid JSON ({exc}).") from exc
        if not isinstance(metrics, dict):
            raise HmttError(f"{path}: expected a JSON object.")
        name = names[i] if names else (Path(d).resolve().name or str(d))
        runs.append(RunSummary(name, str(d), {k: v for k, v in metrics.items() if k != "run"}))
    seen = [r.name for r in runs]
    if len(set(seen)) != len(seen):
        raise HmttError(f"run names must differ (got {seen}); pass --names.")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report = write_comparison(out / "report.html", runs, title=title)
    flats = []
    for r in runs:
        d: dict[str, object] = {}
        flatten_metrics("", r.metrics, d)
        flats.append(d)
    cols = sorted({k for d in flats for k, v in d.items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool)})
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("run", *cols))
    for r, d in zip(runs, flats):
        w.writerow((r.name, *("" if d.get(c) is None else d.get(c) for c in cols)))
    atomic_write_text(out / "comparison.csv", buf.getvalue())
    return {"runs": [{"name": r.name, "folder": r.location} for r in runs],
            "files": {"report.html": str(report), "comparison.csv": str(out / "comparison.csv")}}


# --------------------------------------------------------------------------- commands

def _load_gt(args, sequence) -> tuple[Annotation, str | None]:
    if args.gt:
        from hmtt.datasets.formats import load_annotation

        return load_annotation(args.gt, getattr(args, "gt_format", None)), args.gt
    gt = sequence.ground_truth() if sequence is not None else None
    if gt is None:
        raise HmttError(f"{args.sequence}: the sequence carries no ground truth; pass --gt FILE.")
    return gt, None


def _sequence_inputs(spec: str) -> str | None:
    p = Path(spec)
    return spec if p.exists() else None


def _print_outputs(args, outputs: RunOutputs, extra: Mapping[str, object]) -> None:
    summary = {k: outputs.metrics.get(k) for k in ("MOTA", "MOTP", "IDF1", "HOTA", "IDSW",
                                                    "FP", "FN") if k in outputs.metrics}
    if args.json:
        print_json({**extra, "out": str(outputs.out_dir), "metrics": summary,
                    "files": {k: str(v) for k, v in outputs.files.items()},
                    "seconds": {k: round(v, 3) for k, v in outputs.timings.items()}})
        return
    vals = "  ".join(f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}"
                     for k, v in summary.items())
    print(vals)
    for name, path in outputs.files.items():
        print(f"wrote {path}")
    if "recording.rrd" in outputs.files:
        print(f"play it with: rerun {outputs.files['recording.rrd']}")


def _cmd_run(args: argparse.Namespace) -> int:
    from hmtt.datasets import open_sequence

    sequence = open_sequence(args.sequence)
    gt, gt_path = _load_gt(args, sequence)
    timings: dict[str, float] = {}
    layers, params = None, {}
    if args.pred:
        from hmtt.datasets.formats import load_annotation

        result = load_annotation(args.pred, args.pred_format)
        tracker = args.tracker or Path(args.pred).name
    else:
        tracker = args.tracker or "hmtt"
        t0 = time.perf_counter()
        run = _run_tracker(tracker, sequence, quiet=args.quiet)
        timings["track"] = time.perf_counter() - t0
        result, layers, params = run.result, run.layers, dict(run.parameters)
    if not args.quiet:
        print(f"scoring {tracker} on {sequence.name} ({sequence.n_frames} frames)", file=sys.stderr)
    outputs = evaluate_run(
        args.out, gt=gt, result=result, sequence=sequence, sequence_name=args.sequence,
        tracker=tracker, layers=layers, parameters={"tracker": tracker, **params},
        inputs={"sequence": _sequence_inputs(args.sequence), "ground truth": gt_path,
                "results": args.pred},
        config=_eval_config(args), quiet=args.quiet, recording=not args.no_recording,
        timings=timings)
    _print_outputs(args, outputs, {"sequence": args.sequence, "tracker": tracker})
    return 0


def _eval_config(args):
    from hmtt.evaluate import EvalConfig

    kw = {}
    if getattr(args, "threshold", None) is not None:
        kw["threshold"] = args.threshold
    try:
        return EvalConfig(**kw)
    except ValueError as exc:
        raise HmttError(str(exc)) from exc


def _cmd_demo(args: argparse.Namespace) -> int:
    args.sequence = DEMO_SEQUENCE if args.seed is None else f"{DEMO_SEQUENCE}:{args.seed}"
    args.gt = None
    args.gt_format = None
    args.pred = None
    args.pred_format = None
    return _cmd_run(args)


def _cmd_compare(args: argparse.Namespace) -> int:
    info = compare_runs(args.runs, args.out, names=args.names, title=args.title)
    if args.json:
        print_json(info)
    else:
        for name, path in info["files"].items():
            print(f"wrote {path}")
    return 0


def register(subparsers) -> None:
    """Add ``run``, ``demo`` and ``compare`` to ``hmtt-eval``'s subcommands."""
    trackers = ", ".join(available_trackers()) or "none installed yet"

    p = subparsers.add_parser(
        "run", help="run a tracker on a sequence, score it, write report and recording",
        description="Run a tracker on SEQUENCE (or take another tracker's results with "
                    "--pred), score against the ground truth and write DIR/metrics.json, "
                    "DIR/metrics.csv, DIR/report.html and DIR/recording.rrd.\n\nSEQUENCE is "
                    f"{SEQUENCE_HELP}.\nTrackers: {trackers}.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sequence", metavar="SEQUENCE", help=SEQUENCE_HELP)
    p.add_argument("--gt", help="ground-truth file (default: the sequence's own)")
    p.add_argument("--gt-format", help="ground-truth format (default: from the file)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--tracker", help="tracker to run (default: hmtt)")
    src.add_argument("--pred", help="score this results file instead of running a tracker")
    p.add_argument("--pred-format", help="results format (default: from the file)")
    _add_output_options(p)
    p.set_defaults(func=_cmd_run)

    p = subparsers.add_parser(
        "demo", help=f"run, score and report on the built-in synthetic scene {DEMO_SEQUENCE}",
        description=f"`hmtt-eval run {DEMO_SEQUENCE} --out DIR`: the default tracker on the "
                    "built-in synthetic scene with its exact ground truth.")
    p.add_argument("--tracker", help="tracker to run (default: hmtt)")
    p.add_argument("--seed", type=int, help="scene seed (default: the scenario's default)")
    _add_output_options(p)
    p.set_defaults(func=_cmd_demo)

    p = subparsers.add_parser(
        "compare", help="several runs side by side in one HTML report",
        description="Read RESULT_DIR/metrics.json of several `hmtt-eval run` folders and "
                    "write DIR/report.html (side by side) and DIR/comparison.csv.")
    p.add_argument("runs", metavar="RESULT_DIR", nargs="+", help="run output folders")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--names", nargs="+", help="display names, one per RESULT_DIR")
    p.add_argument("--title", default="hmtt comparison", help="report title")
    add_common(p)
    p.set_defaults(func=_cmd_compare)


def _add_output_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--threshold", type=float, help="matching threshold (default: 0.5 IoU)")
    p.add_argument("--no-recording", action="store_true", help="skip recording.rrd")
    add_common(p)
