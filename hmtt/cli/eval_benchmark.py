"""``hmtt-eval benchmark``: every tracker of a suite on every sequence of it, one report.

A *suite* (TOML, format in ``evaluate/README.md``; the project's own is
``evaluate/suite.toml``) lists sequences with their ground truth and scene regions, and the
trackers / configurations to compare (the hierarchical tracker, its Table 6.7 ablations, the
particle filter of Chapter 4, the MOG2 + SORT baseline …). The command runs each tracker on
each sequence through the machinery of ``hmtt-eval run`` (:func:`hmtt.cli.eval_run.evaluate_run`:
one folder per pair with ``metrics.json``, ``metrics.csv``, ``report.html``, optionally
``recording.rrd``), compares the runs of each sequence as
:func:`hmtt.cli.eval_run.compare_runs` does, and writes into ``DIR``:

* ``report.html`` — the comparison (per sequence and tracker: MOTA, IDF1, HOTA, permanently
  and temporarily broken IDs, position error, frames per second), the best value per metric
  and sequence, "where the reference tracker wins and loses", skipped sequences with their
  reason and failed runs with their message (:mod:`hmtt.reports.benchmark`);
* ``comparison.csv`` — one row per sequence × tracker, the same columns;
* ``comparison.json`` — rows, skipped sequences, errors, best values, wins and losses;
* ``runs/SEQUENCE/TRACKER/`` — the individual runs; ``sequences/SEQUENCE/`` — the
  ``hmtt-eval compare`` report of each sequence (every scalar measure side by side).

A sequence whose files are absent is skipped with the reason stated in the report; a tracker
that fails on a sequence is an error row with its message (traceback in the run folder's
``error.txt``); the command goes on and exits with 1 at the end when any run failed.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import re
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence as Seq

from hmtt._io import atomic_write_all, atomic_write_text
from hmtt.annotations import Annotation
from hmtt.cli._common import (UsageError, add_common, add_skip_corrupt, check_out_dir,
                              print_json)
from hmtt.datasets.sequence import Sequence
from hmtt.datasets.shared_data import SHARED_DATA_ENV, shared_data_dir
from hmtt.errors import ConfigError, HmttError

__all__ = ["register", "Suite", "SuiteSequence", "SuiteTracker", "load_suite", "run_benchmark",
           "BenchmarkResult", "METRICS", "metric_values", "best_per_metric", "wins_and_losses",
           "DEFAULT_SUITE"]

DEFAULT_SUITE = "evaluate/suite.toml"
"""The project's own suite, relative to the project root."""

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


@dataclass(frozen=True)
class Metric:
    """A column of the comparison: ``path`` into ``metrics.json`` (dotted), or ``None`` for
    values from the tracker's own summary (frames per second)."""

    key: str
    label: str
    path: str | None
    higher_better: bool
    description: str


METRICS: tuple[Metric, ...] = (
    Metric("MOTA", "MOTA", "MOTA", True, "CLEAR MOT accuracy (py-motmetrics conventions)"),
    Metric("IDF1", "IDF1", "IDF1", True, "identity F1 (Ristani et al.)"),
    Metric("HOTA", "HOTA", "HOTA", True, "HOTA, mean over alpha (TrackEval)"),
    Metric("permanently_broken_ids", "perm. broken IDs", "trajectory.permanently_broken_ids",
           False, "permanently broken IDs (Table 6.6, §6.3)"),
    Metric("temporarily_broken_ids", "temp. broken IDs", "trajectory.temporarily_broken_ids",
           False, "temporarily broken IDs (Table 6.6, §6.3)"),
    Metric("position_error", "position error (px)", "position_error.overall.distance.mean",
           False, "mean centre error: mean distance between matched result and ground-truth "
                  "centroids, pixels (Table 6.4, Senior et al.)"),
    Metric("fps", "frames/s", None, True, "tracking speed: frames / seconds of the tracker "
                                          "(detector training included, scoring excluded)"),
)
"""The comparison's columns, in order. Direction says which value is best."""

_EXTRA = (("IDSW", "IDSW"), ("MOTP", "MOTP"), ("FP", "FP"), ("FN", "FN"),
          ("llt", "trajectory.llt"), ("hlt_targets", "trajectory.hlt_targets"))
"""Further values of metrics.json copied into comparison.csv/json (not ranked)."""


# --------------------------------------------------------------------------- suite

@dataclass(frozen=True)
class SuiteSequence:
    """One sequence of a suite, paths resolved.

    Attributes
    ----------
    name : str — run-folder name (letters, digits, ``. _ -``)
    spec : str — what :func:`hmtt.datasets.open_sequence` opens (path or ``synth:...``)
    gt : Path or None — ground-truth file; None: the sequence's own
    gt_format : str or None — its format (None: inferred)
    regions : Path or None — scene-region TOML for the trackers that use regions
    skip : str — reason to skip it (given in the suite), or empty
    description : str
    """

    name: str
    spec: str
    gt: Path | None = None
    gt_format: str | None = None
    regions: Path | None = None
    skip: str = ""
    description: str = ""

    def missing(self) -> str:
        """Why the sequence cannot run (an absent input), or an empty string."""
        if self.skip:
            return self.skip
        out = []
        if not self.spec.startswith("synth:") and not Path(self.spec).exists():
            out.append(f"frames not found: {self.spec}")
        if self.gt is not None and not self.gt.is_file():
            out.append(f"ground truth not found: {self.gt}")
        if self.regions is not None and not self.regions.is_file():
            out.append(f"regions file not found: {self.regions}")
        return "; ".join(out)


@dataclass(frozen=True)
class SuiteTracker:
    """One tracker configuration of a suite.

    Attributes
    ----------
    name : str — run-folder name and row name
    tracker : str — name in :data:`hmtt.pipeline.TRACKERS`
    label : str — what the report shows
    config : mapping — configuration tables (as the tracker's TOML config file); empty: defaults
    """

    name: str
    tracker: str
    label: str = ""
    config: Mapping[str, Any] = field(default_factory=dict)

    @property
    def display(self) -> str:
        return self.label or self.name


@dataclass(frozen=True)
class Suite:
    """A parsed suite file."""

    path: Path
    root: Path
    shared_data: Path
    title: str
    reference: str
    sequences: tuple[SuiteSequence, ...]
    trackers: tuple[SuiteTracker, ...]
    evaluation: Any  # hmtt.evaluate.EvalConfig
    compare_with: tuple[str, ...] | None = None  # the reference's rivals in "wins and loses"; None: all

    def select(self, *, trackers: Seq[str] | None = None,
               sequences: Seq[str] | None = None) -> "Suite":
        """The suite restricted to the named trackers / sequences (suite order kept)."""
        import dataclasses

        seqs, trks = self.sequences, self.trackers
        if sequences:
            _check_names("sequence", sequences, [s.name for s in seqs], self.path)
            seqs = tuple(s for s in seqs if s.name in set(sequences))
        if trackers:
            _check_names("tracker", trackers, [t.name for t in trks], self.path)
            trks = tuple(t for t in trks if t.name in set(trackers))
        return dataclasses.replace(self, sequences=seqs, trackers=trks)


def _check_names(what: str, asked: Seq[str], valid: Seq[str], path: Path, *,
                 option: str | None = None) -> None:
    """A ConfigError for each name of ``asked`` not in ``valid``; given the command-line
    ``option`` the names came from, a usage error naming it."""
    bad = [a for a in asked if a not in valid]
    if not bad:
        return
    names = ', '.join(map(repr, bad))
    if option is not None:
        raise UsageError(f"{option}: no {what} named {names} in {path}; the suite's {what}s "
                         f"are {', '.join(valid)}.")
    raise ConfigError(f"{path}: no {what} named {names}; the suite's {what}s are "
                      f"{', '.join(valid)}.")


def _project_root(suite_path: Path) -> Path:
    for d in suite_path.resolve().parents:
        if (d / "pyproject.toml").is_file():
            return d
    return suite_path.resolve().parent


def _expand(text: str, variables: Mapping[str, str], where: str) -> str:
    def sub(m: re.Match) -> str:
        if m.group(1) not in variables:
            raise ConfigError(f"{where}: unknown variable ${{{m.group(1)}}}; known: "
                              f"{', '.join('${' + k + '}' for k in sorted(variables))}.")
        return variables[m.group(1)]

    return _VAR.sub(sub, text)


def _path(text: str, root: Path, variables: Mapping[str, str], where: str) -> Path:
    p = Path(_expand(text, variables, where)).expanduser()
    return p if p.is_absolute() else root / p


def _str(entry: Mapping, key: str, where: str, *, required: bool = False) -> str | None:
    if key not in entry:
        if required:
            raise ConfigError(f"{where}: missing key {key!r}.")
        return None
    v = entry[key]
    if not isinstance(v, str) or (required and not v):
        raise ConfigError(f"{where}: {key!r} must be a non-empty string. Got {v!r}.")
    return v


def _keys(entry: Mapping, valid: set[str], where: str) -> None:
    unknown = sorted(set(entry) - valid)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; valid keys are {sorted(valid)}.")


def _name(entry: Mapping, where: str) -> str:
    name = _str(entry, "name", where, required=True)
    if not _NAME.match(name):
        raise ConfigError(f"{where}: name {name!r} must be letters, digits, '.', '_' or '-' "
                          "(it names a folder).")
    return name


def _entries(data: Mapping, key: str, valid: set[str], p: Path):
    """The ``[[key]]`` tables of a suite: ``(name, where, table)`` each, the table's keys
    checked against ``valid``; at least one is required."""
    raw = data.get(key, [])
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f"{p}: the suite needs at least one [[{key}]] entry.")
    for i, e in enumerate(raw):
        where = f"{p}: {key}[{i}]"
        if not isinstance(e, dict):
            raise ConfigError(f"{where}: expected a table.")
        _keys(e, valid, where)
        name = _name(e, where)
        yield name, f"{p}: {key[:-1]} {name!r}", e


def load_suite(path: str | os.PathLike[str], *, shared_data: str | os.PathLike[str] | None = None,
               root: str | os.PathLike[str] | None = None) -> Suite:
    """Read a suite file.

    Parameters
    ----------
    path : path
        The suite (TOML).
    shared_data : path, optional
        Value of ``${SHARED_DATA}``; default: the environment variable ``SHARED_DATA``, else
        ``ROOT/../shared/data`` (:func:`hmtt.datasets.shared_data_dir` with the root below).
    root : path, optional
        Folder that relative paths start from; default: the suite's ``root`` key (relative
        to the suite file), else the nearest folder above the suite holding a
        ``pyproject.toml`` (the project root), else the suite's folder.

    Raises
    ------
    hmtt.errors.ConfigError
        Unreadable file, unknown keys, bad names or values (the message names the entry).
    """
    from hmtt.config import config_from_dict, read_toml
    from hmtt.evaluate import EvalConfig

    p = Path(path)
    data = read_toml(p, "suite file")
    _keys(data, {"title", "reference", "compare_with", "root", "evaluation", "sequences",
                 "trackers"}, str(p))
    if root is not None:
        base = Path(root)
    elif "root" in data:
        # ${SHARED_DATA} may place it, when given or set (its default needs the root);
        # any other variable is unknown (${ROOT} is this)
        sd = shared_data if shared_data is not None else os.environ.get(SHARED_DATA_ENV)
        early = {"SHARED_DATA": str(Path(sd))} if sd else {}
        base = p.resolve().parent / Path(_expand(_str(data, "root", str(p)), early,
                                                 f"{p}: root")).expanduser()
    else:
        base = _project_root(p)
    base = base.resolve()
    shared_data = shared_data_dir(shared_data, root=base)
    variables = {"SHARED_DATA": str(shared_data), "ROOT": str(base)}

    seqs: list[SuiteSequence] = []
    for name, where, e in _entries(data, "sequences", {"name", "spec", "gt", "gt_format",
                                                        "regions", "skip", "description"}, p):
        spec = _expand(_str(e, "spec", where, required=True), variables, where)
        if not spec.startswith("synth:"):
            spec = str(_path(spec, base, variables, where))
        gt = _str(e, "gt", where)
        regions = _str(e, "regions", where)
        seqs.append(SuiteSequence(
            name=name, spec=spec, gt=_path(gt, base, variables, where) if gt else None,
            gt_format=_str(e, "gt_format", where),
            regions=_path(regions, base, variables, where) if regions else None,
            skip=_str(e, "skip", where) or "", description=_str(e, "description", where) or ""))
    trks: list[SuiteTracker] = []
    for name, where, e in _entries(data, "trackers", {"name", "tracker", "label", "config"}, p):
        cfg = e.get("config", {})
        if not isinstance(cfg, dict):
            raise ConfigError(f"{where}: 'config' must be a table of configuration tables.")
        trks.append(SuiteTracker(name, _str(e, "tracker", where) or name,
                                 _str(e, "label", where) or "", cfg))
    for what, items in (("sequence", seqs), ("tracker", trks)):
        names = [x.name for x in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"{p}: {what} names must differ; repeated: {dup}.")
    ev = data.get("evaluation", {})
    try:
        evaluation = config_from_dict(EvalConfig, ev, where="evaluation")
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from exc
    reference = _str(data, "reference", str(p)) or "hmtt"
    compare_with = data.get("compare_with")
    if compare_with is not None:
        if not (isinstance(compare_with, list) and all(isinstance(c, str) for c in compare_with)):
            raise ConfigError(f"{p}: 'compare_with' must be a list of tracker entry names. "
                              f"Got {compare_with!r}.")
        _check_names("tracker", compare_with, [t.name for t in trks], p)
        compare_with = tuple(compare_with)
    return Suite(p, base, Path(shared_data), _str(data, "title", str(p)) or "hmtt benchmark",
                 reference, tuple(seqs), tuple(trks), evaluation, compare_with)


# --------------------------------------------------------------------------- running

class _WithGroundTruth(Sequence):
    """A sequence whose :meth:`ground_truth` is the suite's ground-truth file, so that
    trackers initialised from ground truth (the particle filter, §6.2's protocol) see the
    same annotation that scores them. Frames and every other attribute are the wrapped
    sequence's."""

    def __init__(self, inner: Sequence, gt: Annotation) -> None:
        self._inner, self._gt = inner, gt
        self.name, self.n_frames = inner.name, inner.n_frames
        self.width, self.height = inner.width, inner.height
        self.fps, self.first_frame = inner.fps, inner.first_frame

    def _read(self, index: int):
        return self._inner._read(index)

    def __iter__(self):
        return iter(self._inner)

    def iter_range(self, start: int = 0, stop: int | None = None):
        return self._inner.iter_range(start, stop)

    def ground_truth(self) -> Annotation:
        return self._gt

    def __getattr__(self, name: str):  # roi, masks … of synthetic scenes
        if name.startswith("__") or name in ("_inner", "_gt"):
            raise AttributeError(name)
        return getattr(self._inner, name)


@dataclass
class Row:
    """One sequence × tracker result."""

    sequence: str
    tracker: str
    label: str
    registry_name: str
    status: str  # "ok" or "error"
    values: dict[str, float | int | None] = field(default_factory=dict)
    extra: dict[str, float | int | None] = field(default_factory=dict)
    frames: int | None = None
    seconds: float | None = None
    folder: str = ""
    message: str = ""

    def to_json(self) -> dict:
        return {"sequence": self.sequence, "tracker": self.tracker, "label": self.label,
                "registry_name": self.registry_name, "status": self.status,
                **{m.key: self.values.get(m.key) for m in METRICS},
                **{k: self.extra.get(k) for k, _ in _EXTRA},
                "frames": self.frames, "seconds": self.seconds, "folder": self.folder,
                "message": self.message}


@dataclass
class BenchmarkResult:
    """Everything the benchmark found; ``files`` are the comparison outputs."""

    suite: Suite
    out_dir: Path
    rows: list[Row]
    skipped: list[dict]
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def errors(self) -> list[Row]:
        return [r for r in self.rows if r.status != "ok"]


def _lookup(metrics: Mapping, dotted: str):
    v: Any = metrics
    for part in dotted.split("."):
        if not isinstance(v, Mapping) or part not in v:
            return None
        v = v[part]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return v if not isinstance(v, float) or math.isfinite(v) else None


def metric_values(metrics: Mapping, fps: float | None) -> dict[str, float | int | None]:
    """The comparison's values (:data:`METRICS`) of one run from its ``metrics.json``
    object and the tracker's frames per second."""
    return {m.key: (fps if m.path is None else _lookup(metrics, m.path)) for m in METRICS}


def _config_file(tracker: SuiteTracker, folder: Path) -> Path | None:
    """The tracker's configuration tables written as ``folder/config.toml`` (kept with the
    run, loaded and checked by the tracker itself), or None for the defaults."""
    if not tracker.config:
        return None
    from hmtt.config import dumps_toml

    path = folder / "config.toml"
    atomic_write_text(path, f"# configuration of {tracker.name} ({tracker.tracker}), from the "
                            f"benchmark suite\n" + dumps_toml(dict(tracker.config)))
    return path


def _run_pair(seq_entry: SuiteSequence, sequence: Sequence, gt: Annotation,
              tracker: SuiteTracker, suite: Suite, folder: Path, *, quiet: bool,
              recordings: bool, figures: bool = True) -> Row:
    """Run one tracker on one sequence and score it with :func:`evaluate_run`."""
    from hmtt.cli.eval import _with_sequence
    from hmtt.cli.eval_run import evaluate_run, run_parameters, tracker_layers
    from hmtt.pipeline import get_tracker, with_low_level

    row = Row(seq_entry.name, tracker.name, tracker.display, tracker.tracker, "error",
              folder=str(folder))
    folder.mkdir(parents=True, exist_ok=True)
    for stale in ("error.txt", "benchmark.json", "metrics.json", "metrics.csv", "report.html",
                  "recording.rrd", "config.toml"):  # of an earlier run in the same folder
        (folder / stale).unlink(missing_ok=True)
    cfg_path = _config_file(tracker, folder)
    entry = get_tracker(tracker.tracker)
    t0 = time.perf_counter()
    out = entry(sequence, config=cfg_path, regions=seq_entry.regions, quiet=quiet,
                keep_layers=recordings)
    track_seconds = time.perf_counter() - t0
    if not isinstance(getattr(out, "result", None), Annotation):
        raise HmttError(f"tracker {tracker.tracker!r} returned {type(out).__name__} without a "
                        "result annotation.")
    summary = dict(out.summary or {})
    fps = summary.get("fps")
    if not isinstance(fps, (int, float)) or isinstance(fps, bool):
        n = summary.get("frames") or len(sequence)
        fps = n / track_seconds if track_seconds > 0 else None
    layers = tracker_layers(out) if recordings else None
    params = run_parameters(out)
    result = with_low_level(out.result, out.low_level)
    with warnings.catch_warnings(record=True) as caught:  # e.g. frames renumbered
        warnings.simplefilter("always")
        gt_s = _with_sequence(gt, sequence, f"ground truth {seq_entry.gt or seq_entry.spec}")
        result = _with_sequence(result, sequence, f"result of {tracker.name}")
    notes = [str(w.message) for w in caught]
    outputs = evaluate_run(
        folder, gt=gt_s, result=result, sequence=sequence, sequence_name=seq_entry.spec,
        tracker=tracker.name, layers=layers,
        parameters={"tracker": tracker.tracker, "benchmark.entry": tracker.name, **params},
        inputs={"sequence": seq_entry.spec, "ground truth": seq_entry.gt,
                "regions": seq_entry.regions, "config": cfg_path},
        config=suite.evaluation, quiet=True, recording=recordings, figures=figures,
        timings={"track": track_seconds}, notes=notes)
    # the table is read back from the file the run wrote: the two always agree
    metrics = json.loads((folder / "metrics.json").read_text("utf-8"))
    row.status = "ok"
    row.values = metric_values(metrics, float(fps) if fps is not None else None)
    row.extra = {k: _lookup(metrics, path) for k, path in _EXTRA}
    row.frames = summary.get("frames") if isinstance(summary.get("frames"), int) else len(sequence)
    row.seconds = round(track_seconds, 3)
    row.message = " ".join(f"warning: {n}" for n in dict.fromkeys(notes + list(outputs.warnings)))
    atomic_write_text(folder / "benchmark.json", json.dumps(
        {"status": "ok", "sequence": seq_entry.name, "tracker": tracker.name,
         "registry_name": tracker.tracker, "fps": row.values["fps"], "frames": row.frames,
         "seconds": row.seconds,
         "warnings": list(dict.fromkeys(notes + list(outputs.warnings)))},
        indent=2, sort_keys=True) + "\n")
    return row


def _resumed(folder: Path, seq_entry: SuiteSequence, tracker: SuiteTracker) -> Row | None:
    """The row of a finished earlier run in ``folder`` (``--resume``), or None."""
    bj, mj = folder / "benchmark.json", folder / "metrics.json"
    if not (bj.is_file() and mj.is_file()):
        return None
    try:
        info = json.loads(bj.read_text("utf-8"))
        metrics = json.loads(mj.read_text("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None
    if info.get("status") != "ok" or info.get("registry_name") != tracker.tracker:
        return None
    return Row(seq_entry.name, tracker.name, tracker.display, tracker.tracker, "ok",
               metric_values(metrics, info.get("fps")),
               {k: _lookup(metrics, path) for k, path in _EXTRA}, info.get("frames"),
               info.get("seconds"), str(folder), "resumed from an earlier run")


def _open(seq_entry: SuiteSequence, skip_corrupt: bool = False) -> tuple[Sequence, Annotation]:
    from hmtt.cli.eval import _load
    from hmtt.datasets import open_sequence

    sequence = open_sequence(seq_entry.spec, skip_corrupt=skip_corrupt)
    if seq_entry.gt is not None:
        gt = _load(str(seq_entry.gt), seq_entry.gt_format, "ground truth")
        return _WithGroundTruth(sequence, gt), gt
    gt = sequence.ground_truth()
    if gt is None:
        raise HmttError(f"{seq_entry.spec}: the sequence carries no ground truth and the suite "
                        f"gives none (key 'gt' of sequence {seq_entry.name!r}).")
    return sequence, gt


def _pairs(suite: Suite) -> Iterator[tuple[SuiteSequence, SuiteTracker]]:
    for s in suite.sequences:
        for t in suite.trackers:
            yield s, t


def run_benchmark(suite: Suite, out_dir: str | os.PathLike[str], *, quiet: bool = False,
                  recordings: bool = False, resume: bool = False, figures: bool = True,
                  command: str = "", log=None, skip_corrupt: bool = False) -> BenchmarkResult:
    """Run every tracker of ``suite`` on every sequence, score each run, and write the
    comparison (``report.html``, ``comparison.csv``, ``comparison.json``) into ``out_dir``.

    Parameters
    ----------
    suite : Suite
    out_dir : path
    quiet : bool
        No progress bars.
    recordings : bool
        Write each run's ``recording.rrd`` (slower; memory for the class maps).
    resume : bool
        Reuse runs already finished in ``out_dir`` (their ``benchmark.json`` and
        ``metrics.json``) instead of running them again.
    figures : bool
        Figures in the run reports and bar charts in the comparisons.
    command : str
        The command line, recorded in the outputs.
    log : callable, optional
        Called with one line of text after each run (progress for long benchmarks).
    skip_corrupt : bool
        Open the sequences leniently (``--skip-corrupt``: missing or corrupt frames replaced,
        a truncated video's decodable frames used, each with a warning).

    Returns
    -------
    BenchmarkResult
        Rows (``status`` ok / error, with the message), skipped sequences with their reason,
        files written. Tracker and scoring failures never stop the benchmark.
    """
    from hmtt._progress import progress

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[Row] = []
    skipped: list[dict] = []
    opened: dict[str, tuple[Sequence, Annotation] | None] = {}
    pairs = list(_pairs(suite))
    started = time.perf_counter()
    for i, (s, t) in enumerate(progress(pairs, total=len(pairs), desc="benchmark", quiet=quiet,
                                        unit="run")):
        if s.name not in opened:
            reason = s.missing()
            if reason:
                opened[s.name] = None
                skipped.append({"sequence": s.name, "spec": s.spec, "reason": reason})
                if log:
                    log(f"skipped {s.name}: {reason}")
            else:
                try:
                    opened[s.name] = _open(s, skip_corrupt)
                except Exception as exc:  # unreadable input: every tracker's row says so
                    opened[s.name] = exc  # type: ignore[assignment]
        state = opened[s.name]
        if state is None:
            continue
        folder = out / "runs" / s.name / t.name
        if isinstance(state, Exception):
            row = Row(s.name, t.name, t.display, t.tracker, "error", folder=str(folder),
                      message=f"cannot open the sequence or its ground truth: "
                              f"{type(state).__name__}: {state}")
        else:
            row = _resumed(folder, s, t) if resume else None
            if row is None:
                try:
                    row = _run_pair(s, state[0], state[1], t, suite, folder, quiet=quiet,
                                    recordings=recordings, figures=figures)
                except Exception as exc:  # recorded as an error row; the benchmark goes on
                    row = Row(s.name, t.name, t.display, t.tracker, "error", folder=str(folder),
                              message=f"{type(exc).__name__}: {exc}")
                    folder.mkdir(parents=True, exist_ok=True)
                    atomic_write_text(folder / "error.txt", traceback.format_exc())
        rows.append(row)
        if log:
            v = row.values
            what = (f"MOTA {_num(v.get('MOTA'))} IDF1 {_num(v.get('IDF1'))} HOTA "
                    f"{_num(v.get('HOTA'))} fps {_num(v.get('fps'))}" if row.status == "ok"
                    else f"ERROR {row.message}")
            log(f"[{i + 1}/{len(pairs)} {time.perf_counter() - started:7.0f} s] {t.name} on "
                f"{s.name}: {what}")
    result = BenchmarkResult(suite, out, rows, skipped)
    write_outputs(result, figures=figures, command=command)
    return result


def _num(v) -> str:
    if v is None:
        return "-"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


# --------------------------------------------------------------------------- analysis

def best_per_metric(rows: Seq[Row]) -> dict[str, dict[str, dict]]:
    """Per sequence and metric of :data:`METRICS`: the best value among the successful rows
    and the trackers reaching it (ties share it): ``{seq: {metric: {"value", "trackers"}}}``."""
    out: dict[str, dict[str, dict]] = {}
    for seq in dict.fromkeys(r.sequence for r in rows):
        ok = [r for r in rows if r.sequence == seq and r.status == "ok"]
        per: dict[str, dict] = {}
        for m in METRICS:
            vals = [(r.values.get(m.key), r.tracker) for r in ok
                    if r.values.get(m.key) is not None]
            if not vals:
                continue
            best = (max if m.higher_better else min)(v for v, _ in vals)
            per[m.key] = {"value": best,
                          "trackers": [name for v, name in vals if _same(v, best)]}
        out[seq] = per
    return out


def _same(a: float, b: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


def wins_and_losses(rows: Seq[Row], reference: str,
                    compare_with: Seq[str] | None = None) -> dict[str, Any]:
    """Where the ``reference`` tracker wins and loses, computed from the numbers.

    Per sequence where the reference ran: ``wins`` (metrics where it has the best value
    among itself and the ``compare_with`` trackers — default: every other tracker — with the
    runner-up), ``losses`` (metrics where one of them is better: the best one and both
    values), and ``versus``: for *every* other tracker (ablations included), the metrics
    where the reference is better, equal, worse. ``text`` holds one sentence per sequence.
    """
    out: dict[str, Any] = {"reference": reference,
                           "compared_with": None if compare_with is None else list(compare_with),
                           "sequences": {}, "text": []}
    for seq in dict.fromkeys(r.sequence for r in rows):
        ref = next((r for r in rows if r.sequence == seq and r.tracker == reference
                    and r.status == "ok"), None)
        if ref is None:
            continue
        others = [r for r in rows if r.sequence == seq and r.status == "ok" and r is not ref]
        rivals = [r for r in others if compare_with is None or r.tracker in compare_with]
        per = best_per_metric([ref, *rivals]).get(seq, {})
        wins, losses, versus = [], [], {}
        for m in METRICS:
            rv = ref.values.get(m.key)
            if rv is None:
                continue
            cand = [(r.values.get(m.key), r.tracker) for r in rivals
                    if r.values.get(m.key) is not None]
            if cand and reference in per[m.key]["trackers"]:
                rv2, rn = sorted(cand, key=lambda c: c[0], reverse=m.higher_better)[0]
                wins.append({"metric": m.key, "value": rv, "runner_up": rn,
                             "runner_up_value": rv2, "tie": _same(rv, rv2)})
            elif cand:
                losses.append({"metric": m.key, "value": rv,
                               "best": per[m.key]["trackers"], "best_value": per[m.key]["value"]})
            for v, name in ((r.values.get(m.key), r.tracker) for r in others):
                if v is None:
                    continue
                d = versus.setdefault(name, {"better": [], "equal": [], "worse": []})
                if _same(rv, v):
                    d["equal"].append(m.key)
                elif (rv > v) == m.higher_better:
                    d["better"].append(m.key)
                else:
                    d["worse"].append(m.key)
        others = rivals
        out["sequences"][seq] = {"wins": wins, "losses": losses, "versus": versus}
        label = {m.key: m.label for m in METRICS}
        parts = []
        strict = [w for w in wins if not w["tie"]]
        ties = [w for w in wins if w["tie"]]
        if strict:
            parts.append("best in " + ", ".join(
                f"{label[w['metric']]} ({_num(w['value'])} vs {w['runner_up']} "
                f"{_num(w['runner_up_value'])})" for w in strict))
        if ties:
            parts.append("tied best in " + ", ".join(
                f"{label[w['metric']]} ({_num(w['value'])}, with {w['runner_up']})"
                for w in ties))
        if losses:
            parts.append("behind in " + ", ".join(
                f"{label[lo['metric']]} ({_num(lo['value'])} vs {'/'.join(lo['best'])} "
                f"{_num(lo['best_value'])})" for lo in losses))
        if not others:
            parts.append("no tracker to compare with ran")
        out["text"].append(f"{seq}: {reference} " + "; ".join(parts or ["has no values"]) + ".")
    return out


# --------------------------------------------------------------------------- outputs

_CSV_COLUMNS = ("sequence", "tracker", "label", "registry_name", "status",
                *(m.key for m in METRICS), *(k for k, _ in _EXTRA), "frames", "seconds",
                "folder", "message")


def _csv_value(v) -> object:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return v


def write_outputs(result: BenchmarkResult, *, figures: bool = True, command: str = "") -> None:
    """``comparison.csv``, ``comparison.json``, the per-sequence ``hmtt-eval compare``
    reports and ``report.html`` of a benchmark.

    Every file is rendered before any is written (or an earlier benchmark's per-sequence
    comparison removed): a step that fails leaves the previous benchmark's comparison in
    the folder as it was, not a new ``comparison.csv`` beside an old ``report.html``.
    """
    from hmtt.cli.eval_run import build_comparison
    from hmtt.reports.benchmark import BenchmarkReport, render_benchmark_report

    out, suite = result.out_dir, result.suite
    seq_reports: dict[str, str] = {}
    texts: dict[Path, str] = {}  # every file of the comparison, in the order written
    stale: list[Path] = []  # an earlier benchmark's comparison of a sequence with no run now
    for s in suite.sequences:
        ok = [r for r in result.rows if r.sequence == s.name and r.status == "ok"]
        folder = out / "sequences" / s.name
        if not ok:  # nothing to compare: no stale comparison of an earlier benchmark either
            stale += [folder / "report.html", folder / "comparison.csv"]
            continue
        _, seq_texts = build_comparison([r.folder for r in ok], folder,
                                        names=[r.tracker for r in ok],
                                        title=f"{suite.title}: {s.name}")
        texts.update({folder / name: text for name, text in seq_texts.items()})
        seq_reports[s.name] = (folder / "report.html").relative_to(out).as_posix()
    best = best_per_metric(result.rows)
    wl = wins_and_losses(result.rows, suite.reference, suite.compare_with)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_CSV_COLUMNS)
    for r in result.rows:
        d = r.to_json()
        w.writerow([_csv_value(d[c]) for c in _CSV_COLUMNS])
    files = {"comparison.csv": out / "comparison.csv", "comparison.json": out / "comparison.json",
             "report.html": out / "report.html"}
    texts[files["comparison.csv"]] = buf.getvalue()
    doc = {
        "title": suite.title, "suite": str(suite.path), "command": command,
        "reference": suite.reference, "shared_data": str(suite.shared_data),
        "compare_with": None if suite.compare_with is None else list(suite.compare_with),
        "metrics": [{"key": m.key, "label": m.label, "source": m.path or "tracker summary",
                     "higher_is_better": m.higher_better, "description": m.description}
                    for m in METRICS],
        "sequences": [{"name": s.name, "spec": s.spec, "gt": None if s.gt is None else str(s.gt),
                       "regions": None if s.regions is None else str(s.regions),
                       "description": s.description} for s in suite.sequences],
        "trackers": [{"name": t.name, "tracker": t.tracker, "label": t.display,
                      "config": dict(t.config)} for t in suite.trackers],
        "rows": [r.to_json() for r in result.rows],
        "skipped": result.skipped,
        "errors": [{"sequence": r.sequence, "tracker": r.tracker, "message": r.message}
                   for r in result.errors],
        "best": best, "wins_and_losses": wl, "sequence_reports": seq_reports,
        "evaluation": _plain_config(suite.evaluation),
    }
    texts[files["comparison.json"]] = json.dumps(doc, indent=2, sort_keys=True,
                                                 allow_nan=False) + "\n"
    report = BenchmarkReport(
        title=suite.title, command=command, suite=str(suite.path), reference=suite.reference,
        metrics=[(m.key, m.label, m.higher_better, m.description) for m in METRICS],
        sequences=[(s.name, s.spec, s.description) for s in suite.sequences],
        trackers=[(t.name, t.display, t.tracker) for t in suite.trackers],
        rows=[r.to_json() for r in result.rows], skipped=result.skipped, best=best,
        summary_text=wl["text"], sequence_reports=seq_reports,
        evaluation=_plain_config(suite.evaluation),
        versus={seq: d["versus"] for seq, d in wl["sequences"].items()},
        compare_with=None if suite.compare_with is None else list(suite.compare_with))
    texts[files["report.html"]] = render_benchmark_report(report, figures=figures)
    for path in stale:
        path.unlink(missing_ok=True)
    atomic_write_all(texts)  # sequences/NAME of a comparison made
    result.files = files


def _plain_config(cfg) -> dict:
    from hmtt.config import config_to_dict

    d = config_to_dict(cfg)
    d.pop("alphas", None)  # the 19 HOTA thresholds, TrackEval's default
    return {k: (str(v) if not isinstance(v, (int, float, str, bool)) else v) for k, v in d.items()}


# --------------------------------------------------------------------------- command

def _print_table(result: BenchmarkResult) -> None:
    cols = [("sequence", 0), ("tracker", 0)] + [(m.label, 1) for m in METRICS]
    lines = []
    for r in result.rows:
        if r.status == "ok":
            cells = [r.sequence, r.tracker] + [_num(r.values.get(m.key)) for m in METRICS]
        else:
            cells = [r.sequence, r.tracker, f"ERROR: {r.message}"]
        lines.append(cells)
    widths = [max([len(c[0])] + [len(x[i]) for x in lines if i < len(x)
                                 and not (i == 2 and x[2].startswith("ERROR"))])
              for i, c in enumerate(cols)]
    print("  ".join(f"{c[0]:<{widths[i]}}" if i < 2 else f"{c[0]:>{widths[i]}}"
                    for i, c in enumerate(cols)))
    for x in lines:
        print("  ".join(f"{v:<{widths[i]}}" if i < 2 or v.startswith("ERROR") else
                        f"{v:>{widths[i]}}" for i, v in enumerate(x)))
    for s in result.skipped:
        print(f"skipped {s['sequence']}: {s['reason']}")
    for name, path in result.files.items():
        print(f"wrote {path}")


def _cmd_benchmark(args: argparse.Namespace) -> int:
    suite = load_suite(args.suite, shared_data=args.shared_data)
    # names typed on the command line: a usage error (exit 2) naming the option
    for option, what, asked, valid in (
            ("--sequences", "sequence", args.sequences, [s.name for s in suite.sequences]),
            ("--trackers", "tracker", args.trackers, [t.name for t in suite.trackers])):
        _check_names(what, asked or (), valid, suite.path, option=option)
    suite = suite.select(trackers=args.trackers, sequences=args.sequences)
    check_out_dir(args.out)  # before any run
    command = _command_line(args)
    log = None
    if not args.quiet:
        def log(line: str) -> None:
            print(line, file=sys.stderr, flush=True)

    result = run_benchmark(suite, args.out, quiet=args.quiet, recordings=args.recordings,
                           resume=args.resume, figures=not args.no_figures, command=command,
                           log=log, skip_corrupt=args.skip_corrupt)
    if args.json:
        print_json({"out": str(result.out_dir),
                    "files": {k: str(v) for k, v in result.files.items()},
                    "rows": [r.to_json() for r in result.rows], "skipped": result.skipped,
                    "errors": [{"sequence": r.sequence, "tracker": r.tracker,
                                "message": r.message} for r in result.errors]})
    else:
        _print_table(result)
    for r in result.errors:
        print(f"hmtt-eval: error: {r.tracker} on {r.sequence}: {r.message}", file=sys.stderr)
    return 1 if result.errors else 0


BENCHMARK_DESCRIPTION = """Run every tracker configuration of a suite on every sequence of it,
score each run as `hmtt-eval run` does (a folder per pair under DIR/runs/), and write one
comparison: DIR/report.html, DIR/comparison.csv, DIR/comparison.json (per sequence and
tracker: MOTA, IDF1, HOTA, permanently/temporarily broken IDs, position error = mean centre
error in pixels, frames per second; the best value per metric and sequence; where the
reference tracker wins and loses).

Sequences whose files are absent are skipped, with the reason in the report. A tracker that
fails on a sequence becomes an error row with its message; the benchmark goes on and exits
with 1 at the end. Suite format: evaluate/README.md."""


def register(subparsers) -> None:
    """Add ``benchmark`` to ``hmtt-eval``'s subcommands."""
    p = subparsers.add_parser(
        "benchmark", help="every tracker of a suite on every sequence, one comparison report",
        description=BENCHMARK_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--suite", default=DEFAULT_SUITE, metavar="SUITE",
                   help=f"suite file (TOML; default {DEFAULT_SUITE})")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--trackers", nargs="+", metavar="NAME",
                   help="only these tracker entries of the suite (default: all)")
    p.add_argument("--sequences", nargs="+", metavar="NAME",
                   help="only these sequence entries of the suite (default: all)")
    p.add_argument("--shared-data", metavar="DIR",
                   help="value of ${SHARED_DATA} in the suite (default: environment variable "
                        "SHARED_DATA, else ROOT/../shared/data)")
    rec = p.add_mutually_exclusive_group()
    rec.add_argument("--recordings", action="store_true",
                     help="write each run's recording.rrd (default: none, faster)")
    rec.add_argument("--no-recording", dest="recordings", action="store_false",
                     help="no recordings (the default)")
    p.add_argument("--resume", action="store_true",
                   help="reuse the runs already finished in DIR instead of running them again")
    p.add_argument("--no-figures", action="store_true", help="no bar charts in the reports")
    add_skip_corrupt(p)
    add_common(p)
    p.set_defaults(func=_cmd_benchmark, recordings=False)


def _command_line(args: argparse.Namespace) -> str:
    """The benchmark's command line rebuilt from its options (recorded in the outputs)."""
    import shlex

    parts = ["hmtt-eval", "benchmark", "--suite", args.suite, "--out", args.out]
    for opt, val in (("--trackers", args.trackers), ("--sequences", args.sequences)):
        if val:
            parts += [opt, *val]
    if args.shared_data:
        parts += ["--shared-data", args.shared_data]
    flags = (("--recordings", args.recordings), ("--resume", args.resume),
             ("--no-figures", args.no_figures), ("--skip-corrupt", args.skip_corrupt),
             ("--quiet", args.quiet))
    parts += [flag for flag, on in flags if on]
    return shlex.join(parts)
