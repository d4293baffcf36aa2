"""The ``hmtt-eval benchmark`` comparison report: one self-contained HTML file.

Same rules as :mod:`hmtt.reports.html`: inline CSS, figures as base64 PNG, no script, a
Content-Security-Policy that refuses any network load. Its input is plain data
(:class:`BenchmarkReport`) that :mod:`hmtt.cli.eval_benchmark` fills in from the runs'
``metrics.json``; nothing here computes a metric. Sections: the comparison table per
sequence (best value of each metric in bold), "where the reference tracker wins and loses",
failed runs with their message, skipped sequences with their reason, the bar charts, the
metric definitions and the evaluation settings.
"""

from __future__ import annotations

import html
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

from hmtt._io import atomic_write_text

__all__ = ["BenchmarkReport", "render_benchmark_report", "write_benchmark_report"]


@dataclass(frozen=True)
class BenchmarkReport:
    """What the report shows.

    Attributes
    ----------
    title, command, suite, reference : str
    metrics : list of (key, label, higher_is_better, description)
    sequences : list of (name, spec, description), suite order
    trackers : list of (name, label, registry name), suite order
    rows : list of dicts — ``sequence``, ``tracker``, ``status`` ("ok"/"error"), one value
        per metric key, ``frames``, ``folder``, ``message``
    skipped : list of dicts — ``sequence``, ``spec``, ``reason``
    best : ``{sequence: {metric: {"value", "trackers"}}}``
    summary_text : sentences "where the reference wins and loses"
    sequence_reports : ``{sequence: relative path of its hmtt-eval compare report}``
    evaluation : the evaluation settings
    versus : ``{sequence: {other tracker: {"better"|"equal"|"worse": [metric keys]}}}`` —
        the reference against each other tracker
    compare_with : the trackers "wins and loses" compares the reference with (None: all)
    """

    title: str
    command: str
    suite: str
    reference: str
    metrics: Sequence[tuple[str, str, bool, str]]
    sequences: Sequence[tuple[str, str, str]]
    trackers: Sequence[tuple[str, str, str]]
    rows: Sequence[Mapping[str, object]]
    skipped: Sequence[Mapping[str, str]] = ()
    best: Mapping[str, Mapping[str, Mapping]] = field(default_factory=dict)
    summary_text: Sequence[str] = ()
    sequence_reports: Mapping[str, str] = field(default_factory=dict)
    evaluation: Mapping[str, object] = field(default_factory=dict)
    versus: Mapping[str, Mapping[str, Mapping[str, Sequence[str]]]] = field(default_factory=dict)
    compare_with: Sequence[str] | None = None


_CSS = """
body { font-family: -apple-system, "Segoe UI", "DejaVu Sans", Arial, sans-serif; margin: 1.5em 2em; color: #222; max-width: 1250px; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; }
h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
h3 { font-size: 1.05em; margin-bottom: 0.2em; }
.meta { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.5em 0 0.3em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f0f0f0; }
td.l, th.l { text-align: left; }
td.best { font-weight: bold; }
tr.ref td { background: #eef5ff; }
tr.err td { background: #fde8e8; }
.note { color: #555; font-size: 0.85em; margin: 0 0 0.8em 0; }
.notes { background: #fff6d8; border: 1px solid #e6cf7a; padding: 0.5em 1em; }
figure { margin: 0.8em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.85em; }
code { font-size: 0.85em; word-break: break-all; }
"""


def _fmt(v: object) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "—"
        return f"{v:.4f}" if abs(v) < 100 else f"{v:.1f}"
    return str(v)


_DECIMALS = {"fps": 1, "position_error": 2}  # display precision per metric (default 4)


def _cell(key: str, v: object) -> str:
    if isinstance(v, float) and math.isfinite(v) and key in _DECIMALS:
        return f"{v:.{_DECIMALS[key]}f}"
    return _fmt(v)


def _e(v: object) -> str:
    return html.escape(str(v), quote=True)


def render_benchmark_report(data: BenchmarkReport, *, figures: bool = True) -> str:
    """The report as one HTML document (str); ``figures=False`` leaves the charts out."""
    out: list[str] = []
    w = out.append
    w("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "img-src data:; style-src 'unsafe-inline'\">\n")
    w(f"<title>{_e(data.title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n")
    w(f"<h1>{_e(data.title)}</h1>\n")
    n_ok = sum(1 for r in data.rows if r.get("status") == "ok")
    n_err = len(data.rows) - n_ok
    w(f"<p class=\"meta\">suite <code>{_e(data.suite)}</code> · {len(data.sequences)} "
      f"sequences ({len(data.skipped)} skipped) × {len(data.trackers)} trackers · "
      f"{n_ok} runs scored, {n_err} failed · reference tracker <b>{_e(data.reference)}</b></p>\n")
    if data.command:
        w(f"<p class=\"meta\">command: <code>{_e(data.command)}</code></p>\n")
    if n_err or data.skipped:
        w("<div class=\"notes\"><ul>\n")
        if n_err:
            w(f"<li>{n_err} run(s) failed: see <a href=\"#errors\">failed runs</a>.</li>\n")
        if data.skipped:
            w(f"<li>{len(data.skipped)} sequence(s) skipped: see "
              f"<a href=\"#skipped\">skipped sequences</a>.</li>\n")
        w("</ul></div>\n")

    metrics = list(data.metrics)
    w("<h2 id=\"comparison\">Comparison</h2>\n")
    w("<p class=\"note\">Best value of each metric per sequence in bold (ties share it); "
      "arrows give the direction that is better. Each tracker name links to its run report "
      "(metrics.json, metrics.csv, report.html in its folder).</p>\n")
    labels = {name: label for name, label, _ in data.trackers}
    for seq, spec, desc in data.sequences:
        rows = [r for r in data.rows if r.get("sequence") == seq]
        skip = next((s for s in data.skipped if s.get("sequence") == seq), None)
        w(f"<h3 id=\"seq-{_e(seq)}\">{_e(seq)}</h3>\n")
        w(f"<p class=\"note\"><code>{_e(spec)}</code>{(' — ' + _e(desc)) if desc else ''}")
        if seq in data.sequence_reports:
            w(f" · <a href=\"{_e(data.sequence_reports[seq])}\">every measure side by side</a>")
        w("</p>\n")
        if skip is not None:
            w(f"<p class=\"notes\">skipped: {_e(skip.get('reason'))}</p>\n")
            continue
        best = data.best.get(seq, {})
        w("<table class=\"cmp\">\n<tr><th class=\"l\">tracker</th><th class=\"l\">configuration</th>")
        for key, label, hb, _ in metrics:
            w(f"<th>{_e(label)} {'↑' if hb else '↓'}</th>")
        w("<th>frames</th></tr>\n")
        for r in rows:
            name = str(r.get("tracker"))
            cls = " class=\"ref\"" if name == data.reference else ""
            folder = r.get("folder") or ""
            link = _e(name)
            if folder and r.get("status") == "ok":
                rel = _relative(str(folder), data)
                link = f"<a href=\"{_e(rel)}\">{_e(name)}</a>"
            if r.get("status") != "ok":
                w(f"<tr class=\"err\"><td class=\"l\">{link}</td><td class=\"l\">"
                  f"{_e(labels.get(name, name))}</td><td class=\"l\" colspan=\"{len(metrics) + 1}\">"
                  f"error: {_e(r.get('message'))}</td></tr>\n")
                continue
            w(f"<tr{cls}><td class=\"l\">{link}</td><td class=\"l\">{_e(labels.get(name, name))}</td>")
            for key, _, _, _ in metrics:
                b = best.get(key)
                is_best = b is not None and name in b.get("trackers", ())
                td = "<td class=\"best\">" if is_best else "<td>"
                w(f"{td}{_e(_cell(key, r.get(key)))}</td>")
            w(f"<td>{_e(_fmt(r.get('frames')))}</td></tr>\n")
        w("</table>\n")

    w(f"<h2 id=\"wins\">Where {_e(data.reference)} wins and loses</h2>\n")
    if data.summary_text:
        among = ("every other tracker" if data.compare_with is None
                 else ", ".join(data.compare_with))
        w("<p class=\"note\">Computed from the table: per sequence, the metrics where the "
          f"reference tracker has the best value among itself and {_e(among)} (with the "
          "runner-up) and those where one of them is better (with the best one).</p>\n<ul>\n")
        for t in data.summary_text:
            w(f"<li>{_e(t)}</li>\n")
        w("</ul>\n")
    else:
        w(f"<p class=\"note\">The reference tracker {_e(data.reference)} has no scored run.</p>\n")
    if data.versus:
        label = {m[0]: m[1] for m in metrics}
        seqs = [s for s, _, _ in data.sequences if s in data.versus]
        others = list(dict.fromkeys(o for s in seqs for o in data.versus[s]))
        w(f"<h3>{_e(data.reference)} against each other tracker</h3>\n<table>\n"
          "<tr><th class=\"l\">other tracker</th>")
        for s in seqs:
            w(f"<th class=\"l\">{_e(s)}</th>")
        w("</tr>\n")
        for o in others:
            w(f"<tr><td class=\"l\">{_e(o)}</td>")
            for s in seqs:
                d = data.versus[s].get(o)
                if d is None:
                    w("<td class=\"l\">—</td>")
                    continue
                parts = [f"{word}: {', '.join(label.get(k, k) for k in d.get(word, ()))}"
                         for word in ("better", "equal", "worse") if d.get(word)]
                w(f"<td class=\"l\">{'<br>'.join(_e(p) for p in parts) or '—'}</td>")
            w("</tr>\n")
        w(f"</table>\n<p class=\"note\">Metrics where {_e(data.reference)} is better than, "
          "equal to, or worse than the other tracker on each sequence.</p>\n")

    w("<h2 id=\"errors\">Failed runs</h2>\n")
    errs = [r for r in data.rows if r.get("status") != "ok"]
    if errs:
        w("<table>\n<tr><th class=\"l\">sequence</th><th class=\"l\">tracker</th>"
          "<th class=\"l\">message</th></tr>\n")
        for r in errs:
            w(f"<tr class=\"err\"><td class=\"l\">{_e(r.get('sequence'))}</td><td class=\"l\">"
              f"{_e(r.get('tracker'))}</td><td class=\"l\">{_e(r.get('message'))}</td></tr>\n")
        w("</table>\n<p class=\"note\">The traceback is in the run folder's error.txt.</p>\n")
    else:
        w("<p class=\"note\">none</p>\n")

    notes = [r for r in data.rows if r.get("status") == "ok" and r.get("message")]
    if notes:
        w("<h2 id=\"warnings\">Notes on scored runs</h2>\n<table>\n<tr><th class=\"l\">"
          "sequence</th><th class=\"l\">tracker</th><th class=\"l\">note</th></tr>\n")
        for r in notes:
            w(f"<tr><td class=\"l\">{_e(r.get('sequence'))}</td><td class=\"l\">"
              f"{_e(r.get('tracker'))}</td><td class=\"l\">{_e(r.get('message'))}</td></tr>\n")
        w("</table>\n<p class=\"note\">Scoring warnings (also in the run's report and "
          "benchmark.json).</p>\n")

    w("<h2 id=\"skipped\">Skipped sequences</h2>\n")
    if data.skipped:
        w("<table>\n<tr><th class=\"l\">sequence</th><th class=\"l\">spec</th>"
          "<th class=\"l\">reason</th></tr>\n")
        for s in data.skipped:
            w(f"<tr><td class=\"l\">{_e(s.get('sequence'))}</td><td class=\"l\"><code>"
              f"{_e(s.get('spec'))}</code></td><td class=\"l\">{_e(s.get('reason'))}</td></tr>\n")
        w("</table>\n")
    else:
        w("<p class=\"note\">none</p>\n")

    if figures:
        charts = _charts(data)
        if charts:
            w("<h2 id=\"figures\">Figures</h2>\n")
            for seq, uri in charts:
                w(f"<figure><img alt=\"scores on {_e(seq)}\" src=\"{uri}\"><figcaption>"
                  f"{_e(seq)}: MOTA, IDF1, HOTA per tracker (higher is better).</figcaption>"
                  "</figure>\n")

    w("<h2 id=\"definitions\">Metrics</h2>\n<table>\n<tr><th class=\"l\">column</th>"
      "<th class=\"l\">better</th><th class=\"l\">definition</th></tr>\n")
    for key, label, hb, desc in metrics:
        w(f"<tr><td class=\"l\">{_e(label)}</td><td class=\"l\">{'higher' if hb else 'lower'}"
          f"</td><td class=\"l\">{_e(desc)}</td></tr>\n")
    w("</table>\n<p class=\"note\">Definitions of the measures: docs/evaluation.md.</p>\n")
    if data.evaluation:
        w("<h3>Evaluation settings</h3>\n<table>\n")
        for k, v in sorted(data.evaluation.items()):
            w(f"<tr><td class=\"l\">{_e(k)}</td><td class=\"l\">{_e(v)}</td></tr>\n")
        w("</table>\n")
    w("</body>\n</html>\n")
    return "".join(out)


def _relative(folder: str, data: BenchmarkReport) -> str:
    """Link to a run's report relative to the benchmark folder (runs/SEQ/TRACKER/report.html)."""
    p = Path(folder)
    parts = p.parts
    if "runs" in parts:
        i = len(parts) - 1 - parts[::-1].index("runs")
        return Path(*parts[i:], "report.html").as_posix()
    return (p / "report.html").as_posix()


def _charts(data: BenchmarkReport) -> list[tuple[str, str]]:
    from hmtt.reports import plots

    out = []
    for seq, _, _ in data.sequences:
        rows = [r for r in data.rows if r.get("sequence") == seq and r.get("status") == "ok"]
        if not rows:
            continue
        keys = [k for k in ("MOTA", "IDF1", "HOTA") if any(k == m[0] for m in data.metrics)]
        out.append((seq, plots.comparison_bars(
            [str(r["tracker"]) for r in rows],
            {k: [r.get(k) if isinstance(r.get(k), (int, float)) else None for r in rows]
             for k in keys})))
    return out


def write_benchmark_report(path: str | os.PathLike[str], data: BenchmarkReport, *,
                           figures: bool = True) -> Path:
    """Render :func:`render_benchmark_report` and write it atomically to ``path``."""
    out = Path(path)
    atomic_write_text(out, render_benchmark_report(data, figures=figures))
    return out
