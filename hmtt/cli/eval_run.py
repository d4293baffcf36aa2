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
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from hmtt._io import atomic_write_all
from hmtt.annotations import Annotation
from hmtt.cli._common import (UsageError, add_common, add_mot_preprocessing, add_skip_corrupt,
                              check_out_dir, check_regions_used, check_tracker_name,
                              format_choices, positive_int, print_json)
from hmtt.datasets.spec import SEQUENCE_HELP, SYNTH_SPEC
from hmtt.errors import HmttError

__all__ = ["register", "available_trackers", "DEFAULT_TRACKER",
           "evaluate_run", "RunOutputs", "compare_runs", "build_comparison", "target_errors", "identity_tracks", "frame_count_series", "event_pairs",
           "thesis_tables", "DEMO_SEQUENCE"]

DEMO_SEQUENCE = "synth:groups"
"""The built-in synthetic scene ``hmtt-eval demo`` runs on."""



# --------------------------------------------------------------------------- trackers

@dataclass(frozen=True)
class TrackerRun:
    """What a tracker produced on a sequence: its result annotation, optional internals
    for the recording, and its parameters."""

    result: Annotation
    layers: Any = None  # hmtt.reports.recording.TrackerLayers or None
    parameters: Mapping[str, object] = field(default_factory=dict)


DEFAULT_TRACKER = "hmtt"
"""``--tracker`` default: the hierarchical tracker of Chapter 5."""


def _registry() -> dict[str, str]:
    """Tracker name → description, from the tracker registry :data:`hmtt.pipeline.TRACKERS`
    (``hmtt``, ``llt``, and ``pf``, ``baseline`` as they register). ``run`` fails with a
    clear error for a name that is not there; it never substitutes a tracker."""
    try:
        from hmtt import pipeline
    except ImportError:  # an installation without the tracking core
        return {}
    return {str(name): str(getattr(entry, "description", ""))
            for name, entry in getattr(pipeline, "TRACKERS", {}).items()}


def available_trackers() -> list[str]:
    """Names of the trackers that ``hmtt-eval run --tracker`` accepts."""
    return sorted(_registry())


def _check_tracker(name: str) -> None:
    check_tracker_name(name, hint=" To score another tracker's output, pass it with --pred.")


def _class_colours(names: Mapping[int, str]) -> dict[int, tuple[int, ...]]:
    """Segmentation colours of Fig. 5.15a; background classes transparent so the frame
    shows through."""
    try:
        from hmtt.detection.segmentation import CLASS_COLOURS
    except ImportError:
        return {}
    out: dict[int, tuple[int, ...]] = {int(c): tuple(rgb) for c, rgb in CLASS_COLOURS.items()}
    for cid, name in names.items():
        if str(name).upper() in ("BGC", "BGI", "BB"):
            out[int(cid)] = (0, 0, 0, 0)
    return out


def _run_tracker(name: str, sequence, *, quiet: bool, keep_layers: bool, config=None,
                 regions=None) -> TrackerRun:
    """Run a tracker of :data:`hmtt.pipeline.TRACKERS`. Its low-level tracks join the
    result as targets marked ``level = llt`` (counted by Table 6.6, never scored as tracks);
    with ``keep_layers`` its blobs and class maps go to the recording (memory: one
    ``H × W`` byte map per frame)."""
    _check_tracker(name)
    from hmtt.pipeline import get_tracker, with_low_level

    out = get_tracker(name)(sequence, config=config, regions=regions, quiet=quiet,
                            keep_layers=keep_layers)
    if not isinstance(getattr(out, "result", None), Annotation):
        raise HmttError(f"tracker {name!r} returned {type(out).__name__} without a result "
                        "annotation.")
    return TrackerRun(with_low_level(out.result, out.low_level), tracker_layers(out),
                      run_parameters(out))


def tracker_layers(out):
    """The recording layers of a tracker's output (low-level tracks, blobs, class maps),
    or None when it kept none."""
    from hmtt.reports.recording import TrackerLayers

    if out.low_level is None and out.blobs is None and out.class_maps is None:
        return None
    maps = out.class_maps
    return TrackerLayers(low_level=out.low_level, blobs=out.blobs,
                         class_map=maps.get if maps is not None else None,
                         class_names=dict(out.class_names),
                         class_colours=_class_colours(out.class_names))


def _is_timing(key: str) -> bool:
    return key in ("seconds", "fps") or key.endswith(("_seconds", "_fps"))


def run_parameters(out) -> dict:
    """``tracker.*`` run parameters: the tracker's summary and configuration, without its
    timings (``seconds``, ``fps``, ``*_seconds``, ``*_fps``), which vary from run to run
    and would break the byte-identical outputs."""
    params = {f"tracker.{k}": v for k, v in (out.summary or {}).items() if not _is_timing(k)}
    for k, v in _flat_params(out.parameters or {}).items():
        params.setdefault(f"tracker.{k}", v)
    return params


def _flat_params(obj: Mapping, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in obj.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flat_params(v, key + "."))
        else:
            out[key] = v
    return out


# --------------------------------------------------------------------------- report inputs
# Conversions from hmtt.evaluate.Scores (matching, CLEAR, identity, HOTA, thesis measures,
# all computed there) to the plain tables of hmtt.reports.html.ReportData.

_TRAJECTORY_LABELS = {
    "targets": "targets (ground truth)",
    "gt_groups": "groups (ground truth)",
    "llt": "low-level tracks (#LLT)",
    "hlt_targets": "high-level trackers for targets (#HLT)",
    "hlt_groups": "high-level trackers for groups (#HLT groups)",
    "result_tracks": "result tracks scored",
    "temporarily_broken_ids": "temporarily broken IDs",
    "permanently_broken_ids": "permanently broken IDs",
    "id_blips": "identity blips (shorter than a break)",
    "false_positive_tracks": "false positive tracks",
    "false_negative_tracks": "false negative tracks",
    "false_positive_track_rate": "false positive track rate (Senior et al.)",
    "false_negative_track_rate": "false negative track rate (Senior et al.)",
    "detection_lag_mean": "detection lag, mean (frames; Senior et al.)",
    "detection_lag_max": "detection lag, max (frames)",
    "track_incompleteness_mean": "track incompleteness, mean (Senior et al.)",
    "id_broken_rate": "ID-broken rate (Zhao & Nevatia)",
    "detection_rate": "detection rate (Zhao & Nevatia)",
    "false_alarms_per_frame": "false alarms per frame (Zhao & Nevatia)",
}
_MAX_EVENT_ROWS = 300  # event pairs listed in the report (all are in metrics.json)


def target_errors(scores) -> list:
    """:class:`~hmtt.reports.recording.TargetErrors` (x, y, major, minor) from the scores'
    error series (Fig. 6.21)."""
    from hmtt.reports.recording import ERROR_MEASURES, TargetErrors

    kind = scores.config.kind
    return [TargetErrors(s.target_id, s.frames, {m: s.values[m] for m in ERROR_MEASURES
                                                 if m in s.values}, kind)
            for s in scores.thesis.errors]


def identity_tracks(scores) -> list:
    """Identity-timeline rows from the scores' CLEAR matching."""
    from hmtt.reports.html import IdentityTrack

    kind = scores.config.kind
    return [IdentityTrack(tid, frames, rids, kind)
            for tid, frames, rids in scores.identity_timeline()]


def frame_count_series(scores) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-frame counts (records, matches, misses, false positives, switches)."""
    rows = scores.per_frame_rows()
    frames = np.array([r["frame"] for r in rows], np.int64)
    names = {"gt": "ground truth", "pred": "result", "matches": "matches", "misses": "misses",
             "false_positives": "false positives", "switches": "identity switches"}
    return frames, {label: np.array([r[k] for r in rows], float) for k, label in names.items()}


def event_pairs(scores) -> list:
    """Event-timeline rows (Table 6.5 pairing) from the scores."""
    from hmtt.reports.html import EventPair

    return [EventPair(p.kind, p.gt_frame, p.result_frame, tuple(p.gt_targets or p.result_targets))
            for p in scores.thesis.events.pairs]


def _mean_std(cell: Mapping | None) -> str | None:
    if not isinstance(cell, Mapping) or cell.get("mean") is None:
        return None
    return f"{cell['mean']:.2f} ± {cell['std']:.2f}"


def thesis_tables(scores) -> list:
    """Tables 6.4 (position and size error), 6.6 (trajectory measures, overall and per
    target) and 6.5 (events by kind, then every pair)."""
    from hmtt.reports.html import Table

    from hmtt.annotations import Kind

    t = scores.thesis
    prefix = "G" if scores.config.kind == Kind.GROUP else ""  # as the figures and recording
    pos, size = t.position_error, t.size_error
    rows = []
    for tid in pos.get("per_target", {}):
        p, s = pos["per_target"][tid], size["per_target"].get(tid, {})
        n = (p.get("x") or {}).get("n")
        rows.append((f"{prefix}{tid}", n, _mean_std(p.get("x")), _mean_std(p.get("y")),
                     _mean_std(s.get("major")), _mean_std(s.get("minor")),
                     _mean_std(p.get("distance")), _mean_std(s.get("area"))))
    po, so = pos.get("overall", {}), size.get("overall", {})
    rows.append(("all", (po.get("x") or {}).get("n"), _mean_std(po.get("x")),
                 _mean_std(po.get("y")), _mean_std(so.get("major")), _mean_std(so.get("minor")),
                 _mean_std(po.get("distance")), _mean_std(so.get("area"))))
    tables = [Table(
        "Table 6.4: position and size error",
        ("target", "matched frames", "x (px)", "y (px)", "major axis (px)", "minor axis (px)",
         "centroid distance (px)", "box area (px²)"), tuple(rows),
        note=f"mean ± standard deviation of |result − ground truth| over the matched frames; "
             f"{pos.get('extent', 'full')} extent of the ground truth")]
    summ = t.trajectory.summary
    tables.append(Table("Table 6.6: trajectory measures", ("measure", "value"),
                        tuple((_TRAJECTORY_LABELS.get(k, k.replace("_", " ")), v)
                              for k, v in summ.items()),
                        note="definitions in docs/evaluation.md"))
    per = scores.per_target_rows()
    if per:
        cols = ("target", "frames", "matched_frames", "detection_lag", "result_ids",
                "temporarily_broken", "permanently_broken", "fn_track", "assigned_track",
                "track_incompleteness")
        tables.append(Table("Trajectory measures per target", tuple(c.replace("_", " ") for c in cols),
                            tuple((f"{prefix}{r.get('target')}", *(r.get(c) for c in cols[1:]))
                                  for r in per)))
    ev = t.events.summary
    kinds = ev.get("per_kind") or {}
    if kinds or ev.get("annotated") or ev.get("computed"):
        cols = ("annotated", "computed", "matched", "missed", "spurious", "mean_offset",
                "mean_abs_offset")
        rows = [(k, *(v.get(c) for c in cols)) for k, v in sorted(kinds.items())]
        rows.append(("all", *(ev.get(c) for c in cols)))
        tables.append(Table("Table 6.5: events", ("event", *(c.replace("_", " ") for c in cols)),
                            tuple(rows), note="offset: computed − annotated frame"))
        pairs = t.events.pairs
        prow = tuple((p.kind, p.gt_frame, p.result_frame, p.offset,
                      " ".join(map(str, p.gt_targets)), " ".join(map(str, p.result_targets)))
                     for p in pairs[:_MAX_EVENT_ROWS])
        if prow:
            tables.append(Table("Table 6.5: annotated and computed events",
                                ("event", "annotated frame", "computed frame", "offset",
                                 "annotated targets", "computed targets"), prow,
                                note=("" if len(pairs) <= _MAX_EVENT_ROWS else
                                      f"first {_MAX_EVENT_ROWS} of {len(pairs)} rows; all in "
                                      "metrics.json") + " — missing annotated frame: spurious; "
                                      "missing computed frame: missed"))
    return tables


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


# --------------------------------------------------------------------------- outputs

@dataclass(frozen=True)
class RunOutputs:
    """Files one run wrote, the ``metrics.json`` object, the scoring warnings and how long
    each stage took (seconds)."""

    out_dir: Path
    metrics: dict
    files: dict[str, Path]
    timings: dict[str, float]
    warnings: tuple[str, ...] = ()


def _csv_rows(metrics: Mapping[str, Any], scores) -> list[tuple]:
    """Long-form rows ``(scope, target, frame, measure, value)``: every scalar of the
    summary (nested keys joined by dots), then per target, then per frame."""
    from hmtt.reports.html import flatten_metrics

    flat: dict[str, object] = {}
    flatten_metrics("", {k: v for k, v in metrics.items() if k != "run"}, flat)
    rows: list[tuple] = [("summary", "", "", k, flat[k]) for k in sorted(flat)]
    for r in scores.per_target_rows():
        tid = r.get("target")
        for k, v in r.items():
            if k != "target":
                rows.append(("target", tid, "", k, v))
    for r in scores.per_frame_rows():
        f = r.get("frame")
        for k, v in r.items():
            if k != "frame":
                rows.append(("frame", "", f, k, v))
    return rows


def _csv_text(rows: list[tuple]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("scope", "target", "frame", "measure", "value"))
    for r in rows:
        v = r[4]
        if v is None:
            v = ""
        elif isinstance(v, bool):
            v = int(v)
        elif isinstance(v, float):
            v = repr(v) if math.isfinite(v) else ""
        w.writerow((*r[:4], v))
    return buf.getvalue()


def evaluate_run(out_dir: str | Path, *, gt: Annotation, result: Annotation, sequence=None,
                 sequence_name: str = "", tracker: str = "", layers=None,
                 parameters: Mapping[str, object] | None = None,
                 inputs: Mapping[str, str | Path | None] | None = None, config=None,
                 quiet: bool = True, recording: bool = True, figures: bool = True,
                 timings: Mapping[str, float] | None = None,
                 notes: Sequence[str] = ()) -> RunOutputs:
    """Score ``result`` against ``gt`` with :func:`hmtt.evaluate.score` and write
    ``metrics.json``, ``metrics.csv``, ``report.html`` and (unless ``recording`` is False)
    ``recording.rrd`` into ``out_dir``.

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
    recording, figures : bool
        Write the recording; put the matplotlib figures in the report.
    timings : mapping, optional
        Earlier stage timings (e.g. ``track``) to include in the returned figures.
    notes : sequence of str
        Warnings of the steps before scoring (e.g. frames renumbered), listed in the report
        and ``metrics.json`` with the scoring's own.

    Raises
    ------
    hmtt.errors.EvaluationError
        Inputs that cannot be scored together.

    A ``recording.rrd`` of an earlier run in ``out_dir`` is removed once scoring succeeds,
    so that it never sits beside other results.
    """
    from hmtt.evaluate import EvalConfig, score
    from hmtt.reports.html import (FrameCounts, ReportData, input_checksums, render_report,
                                   software_versions)
    from hmtt.reports.recording import write_recording

    config = config or EvalConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    times = dict(timings or {})
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scores = score(gt, result, config)
    notes = tuple(dict.fromkeys([*notes, *(str(w.message) for w in caught)]))
    metrics = _json_safe(scores.to_json_dict())
    times["score"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    errors = target_errors(scores)
    frames, series = frame_count_series(scores)
    versions = software_versions()
    checks = input_checksums(dict(inputs or {}), exclude=(out,))
    params = {str(k): v for k, v in (parameters or {}).items()}
    params.update({f"eval.{k}": v for k, v in (metrics.get("config") or {}).items()})
    run_section = {
        "sequence": sequence_name, "tracker": tracker, "frames": int(len(frames)),
        "parameters": {k: str(v) for k, v in sorted(params.items())},
        "versions": versions,
        "inputs": [{"label": i.label, "location": i.location, "sha256": i.sha256,
                    "bytes": i.size} for i in checks],
        "warnings": list(notes),
    }
    doc = {**metrics, "run": _json_safe(run_section)}
    (out / "recording.rrd").unlink(missing_ok=True)  # an earlier run's, whatever follows
    files = {"metrics.json": out / "metrics.json", "metrics.csv": out / "metrics.csv",
             "report.html": out / "report.html"}
    # the three files are rendered before any is written: a writer that fails leaves the
    # previous run's files as they were, not a new metrics.json beside an old report.html
    texts = {"metrics.json": json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n",
             "metrics.csv": _csv_text(_csv_rows(metrics, scores))}
    times["metrics"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    from hmtt.reports.html import SUMMARY_KEYS

    data = ReportData(
        title=f"hmtt evaluation: {tracker or 'results'} on {sequence_name or 'sequence'}",
        sequence=sequence_name, tracker=tracker,
        summary={k: metrics.get(k) for k in SUMMARY_KEYS if k in metrics},
        tables=thesis_tables(scores), target_errors=errors, identity=identity_tracks(scores),
        events=event_pairs(scores), frame_counts=FrameCounts(frames, series),
        parameters=params, versions=versions, inputs=checks, notes=notes,
        n_frames=len(frames))
    texts["report.html"] = render_report(data, figures=figures)
    atomic_write_all({files[name]: text for name, text in texts.items()})
    times["report"] = time.perf_counter() - t0

    if recording:
        t0 = time.perf_counter()
        files["recording.rrd"] = out / "recording.rrd"
        rec_result, rec_layers = _split_llt(result, layers, config)
        write_recording(files["recording.rrd"], sequence=sequence, gt=gt, result=rec_result,
                        errors=errors, layers=rec_layers, quiet=quiet,
                        recording_name=f"{tracker or 'results'} on {sequence_name}")
        times["recording"] = time.perf_counter() - t0
    return RunOutputs(out, doc, files, times, notes)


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

def build_comparison(run_dirs: Sequence[str | Path], out_dir: str | Path, *,
                     names: Sequence[str] | None = None,
                     title: str = "hmtt comparison") -> tuple[list[dict], dict[str, str]]:
    """What :func:`compare_runs` writes, rendered and nothing written: ``(runs, texts)``,
    ``runs`` as in its result and ``texts`` ``{"report.html": ..., "comparison.csv": ...}``.
    Every check on the run folders and on ``out_dir`` is made here."""
    from hmtt.reports.html import RunSummary, flatten_metrics, render_comparison

    if not run_dirs:
        raise HmttError("compare needs at least one run folder.")
    if names is not None and len(names) != len(run_dirs):
        raise UsageError(f"--names gives {len(names)} names for {len(run_dirs)} run folders.")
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
        from hmtt.evaluate.score import SUMMARY_KEYS

        for k in SUMMARY_KEYS:  # the values the comparison plots and ranks
            v = metrics.get(k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise HmttError(f"{path}: {k} must be a number or null. Got {v!r}.")
        name = names[i] if names else (Path(d).resolve().name or str(d))
        runs.append(RunSummary(name, str(d), {k: v for k, v in metrics.items() if k != "run"}))
    seen = [r.name for r in runs]
    if len(set(seen)) != len(seen):
        raise UsageError(f"run names must differ (got {seen}); pass --names.")
    out = Path(out_dir)
    if (out / "metrics.json").is_file():  # one of the runs, or another run's folder
        raise UsageError(f"--out {out_dir} is an `hmtt-eval run` folder (it has metrics.json): "
                         "the comparison would overwrite its report.html; give another folder.")
    texts = {"report.html": render_comparison(runs, title=title)}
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
    texts["comparison.csv"] = buf.getvalue()
    return [{"name": r.name, "folder": r.location} for r in runs], texts


def compare_runs(run_dirs: Sequence[str | Path], out_dir: str | Path, *,
                 names: Sequence[str] | None = None, title: str = "hmtt comparison") -> dict:
    """Read each run folder's ``metrics.json`` and write ``report.html`` (side by side)
    and ``comparison.csv`` (one row per run, one column per scalar measure) into
    ``out_dir``. Returns ``{"runs": [...], "files": {...}}``."""
    # both rendered before either is written: a step that fails leaves the previous
    # comparison as it was, not a new report.html beside an old comparison.csv
    runs, texts = build_comparison(run_dirs, out_dir, names=names, title=title)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {name: out / name for name in texts}
    atomic_write_all({files[name]: text for name, text in texts.items()})
    return {"runs": runs, "files": {name: str(path) for name, path in files.items()}}


# --------------------------------------------------------------------------- commands

def _load_gt(args, sequence) -> tuple[Annotation, str | None]:
    if args.gt:
        from hmtt.cli.eval import _load

        return _load(args.gt, getattr(args, "gt_format", None), "ground truth"), args.gt
    gt = sequence.ground_truth() if sequence is not None else None
    if gt is None:
        raise HmttError(f"{args.sequence}: the sequence carries no ground truth; pass --gt FILE.")
    return gt, None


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
    from hmtt.cli.eval import _load, _with_sequence
    from hmtt.datasets import open_sequence

    config = _eval_config(args)
    if args.pred and (getattr(args, "config", None) or getattr(args, "regions", None)):
        raise UsageError("--config and --regions configure the tracker run; with --pred "
                         "nothing is run")
    for fmt, path in (("--gt-format", "gt"), ("--pred-format", "pred")):
        if getattr(args, path) is None and getattr(args, f"{path}_format", None) is not None:
            raise UsageError(f"{fmt} names the format of --{path}, and no --{path} is given")
    check_out_dir(args.out)  # before any work, not after tracking and scoring
    if not args.no_recording:  # before any work, not after scoring
        from hmtt.reports.recording import check_recording_enabled

        check_recording_enabled(Path(args.out) / "recording.rrd")
    if not args.pred:
        args.tracker = args.tracker or DEFAULT_TRACKER
        _check_tracker(args.tracker)  # before the (possibly long) sequence opening
        check_regions_used(args.tracker, getattr(args, "regions", None))
    sequence = open_sequence(args.sequence, skip_corrupt=getattr(args, "skip_corrupt", False))
    gt, gt_path = _load_gt(args, sequence)
    timings: dict[str, float] = {}
    layers, params = None, {}
    if args.pred:
        result = _load(args.pred, args.pred_format, "result")
        tracker = args.tracker or Path(args.pred).name
    else:
        tracker = args.tracker
        if not args.quiet:
            print(f"running tracker {tracker} on {sequence.name} ({sequence.n_frames} frames)",
                  file=sys.stderr)
        t0 = time.perf_counter()
        run = _run_tracker(tracker, sequence, quiet=args.quiet,
                           keep_layers=not args.no_recording,
                           config=getattr(args, "config", None),
                           regions=getattr(args, "regions", None))
        timings["track"] = time.perf_counter() - t0
        result, layers, params = run.result, run.layers, dict(run.parameters)
    with warnings.catch_warnings(record=True) as caught:  # e.g. frames renumbered
        warnings.simplefilter("always")
        gt = _with_sequence(gt, sequence, f"ground truth {gt_path or args.sequence}")
        result = _with_sequence(result, sequence, f"result {args.pred or tracker}")
    if not args.quiet:
        print(f"scoring {tracker} on {sequence.name} ({sequence.n_frames} frames)", file=sys.stderr)
    outputs = evaluate_run(
        args.out, gt=gt, result=result, sequence=sequence, sequence_name=args.sequence,
        tracker=tracker, layers=layers, parameters={"tracker": tracker, **params},
        inputs={"sequence": args.sequence, "ground truth": gt_path,
                "results": args.pred, "tracker config": getattr(args, "config", None),
                "regions": getattr(args, "regions", None)},
        config=config, quiet=args.quiet, recording=not args.no_recording,
        timings=timings, notes=[str(w.message) for w in caught])
    for w in outputs.warnings:
        print(f"hmtt-eval: warning: {w}", file=sys.stderr)
    _print_outputs(args, outputs, {"sequence": args.sequence, "tracker": tracker})
    return 0


def _eval_config(args):
    # the same evaluation options, with the same meaning, as `hmtt-eval score`
    from hmtt.cli.eval import _config

    return _config(args)


def _cmd_demo(args: argparse.Namespace) -> int:
    args.sequence = DEMO_SEQUENCE
    if args.seed is not None or args.frames is not None:
        args.sequence += f":{args.seed or 0}"
    if args.frames is not None:
        args.sequence += f":384x288:{args.frames}"
    args.gt = None
    args.gt_format = None
    args.pred = None
    args.pred_format = None
    return _cmd_run(args)


def _cmd_compare(args: argparse.Namespace) -> int:
    check_out_dir(args.out)  # before the run folders are read
    info = compare_runs(args.runs, args.out, names=args.names, title=args.title)
    if args.json:
        print_json(info)
    else:
        for name, path in info["files"].items():
            print(f"wrote {path}")
    return 0


def register(subparsers) -> None:
    """Add ``run``, ``demo`` and ``compare`` to ``hmtt-eval``'s subcommands."""
    p = subparsers.add_parser(
        "run", help="run a tracker on a sequence, score it, write report and recording",
        description="Run a tracker on SEQUENCE (or take another tracker's results with\n"
                    "--pred), score against the ground truth and write DIR/metrics.json,\n"
                    "DIR/metrics.csv, DIR/report.html and DIR/recording.rrd.\n\n"
                    "SEQUENCE is an image folder, a video file, a MOTChallenge folder, a\n"
                    f"folder written by `hmtt-data synth`, or {SYNTH_SPEC}.\n"
                    "An unknown --tracker name lists the installed trackers.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sequence", metavar="SEQUENCE", help=SEQUENCE_HELP)
    add_skip_corrupt(p)
    p.add_argument("--gt", help="ground-truth file (default: the sequence's own)")
    p.add_argument("--gt-format", choices=format_choices(),
                   help="ground-truth format (default: from the file)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--tracker", help="tracker to run (default: hmtt)")
    src.add_argument("--pred", help="score this results file instead of running a tracker")
    p.add_argument("--pred-format", choices=format_choices(),
                   help="results format (default: from the file)")
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="TOML configuration of the tracker, as `hmtt-track --config`")
    p.add_argument("--regions", type=Path, metavar="FILE",
                   help="scene regions TOML (roi, security_border, ignore), as `hmtt-track`")
    _add_output_options(p)
    p.set_defaults(func=_cmd_run)

    p = subparsers.add_parser(
        "demo", help=f"run, score and report on the built-in synthetic scene {DEMO_SEQUENCE}",
        description=f"`hmtt-eval run {DEMO_SEQUENCE} --out DIR`: the default tracker on the "
                    "built-in synthetic scene with its exact ground truth.")
    p.add_argument("--tracker", help="tracker to run (default: hmtt)")
    p.add_argument("--seed", type=int, help="scene seed (default 0)")
    p.add_argument("--frames", type=positive_int, help="number of frames (default: the scenario's)")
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
    from hmtt.evaluate.config import ClearBackend, Extent, MatchKind

    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    g = p.add_argument_group("evaluation (as `hmtt-eval score`)")
    g.add_argument("--iou", type=float, default=0.5, metavar="T",
                   help="minimum similarity of a CLEAR / identity match (default 0.5)")
    g.add_argument("--match", choices=[m.value for m in MatchKind],
                   default=MatchKind.BOX_IOU.value, help="region similarity (default box-iou)")
    g.add_argument("--extent", choices=[e.value for e in Extent], default=Extent.FULL.value,
                   help="position/size errors on the full extent or the visible part")
    g.add_argument("--kind", choices=["single", "group"], default="single",
                   help="score single targets (default) or groups")
    g.add_argument("--event-window", type=int, metavar="N",
                   help="largest |frame offset| pairing an annotated and a computed event")
    add_mot_preprocessing(g)
    p.set_defaults(backend=ClearBackend.NATIVE.value)
    p.add_argument("--no-recording", action="store_true", help="do not write recording.rrd")
    add_common(p)
