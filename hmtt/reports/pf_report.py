"""Report of the §6.2 particle-filter reproduction: plots (matplotlib) and one self-contained
HTML file (inline CSS, figures as base64 PNG, no script, no network) with our Tables
6.1–6.3, the survival diagnostic and Fig. 6.2 beside the thesis's own numbers.

The thesis's numbers are quoted verbatim from the OCR text of the thesis
(``../shared/seed/thesis.txt``, §6.2): the ``THESIS_*_LINES`` constants are its lines, and
the numbers are parsed from them.
"""

from __future__ import annotations

import html
import json
import math
import os
from pathlib import Path
from typing import Iterable

from hmtt._io import atomic_write_all

__all__ = ["THESIS_TABLE_6_1_LINES", "THESIS_TABLE_6_2_LINES", "THESIS_TABLE_6_3_LINES",
           "THESIS_QUOTES", "thesis_tables", "plot_lost_samples", "plot_series", "render_html",
           "write_report", "json_clean"]

# Table 6.1: "Mean number of samples per target" (with the weight normalisation)
THESIS_TABLE_6_1_LINES = (
    "Run 1 49.5101 | 50.4899",
    "Run 2 49.6577 | 50.3423",
    "Run 3 50.4195 | 49.5805",
    "Run 4 49.9866 | 50.0134",
    "Run 5 50.3456 | 49.6544",
    "Run 6 50.0705 | 49.9295",
)
# Table 6.2: "Mean normalised error", (a) without and (b) with regularisation and speed feedback
THESIS_TABLE_6_2_LINES = (
    "Run 1 0.1163 0.1309 Run 1 0.0715 0.0716",
    "Run 2 3.8864 0.1182 Run 2 0.0849 0.1163",
    "Run 3 0.1222 0.1226 Run 3 0.0987 0.1289",
    "Run 4 0.0980 0.1038 Run 4 0.0645 0.0595",
    "Run 5 0.1612 0.1131 Run 5 0.0679 0.1173",
    "Run 6 0.1101 2.4679 Run 6 0.1233 0.0840",
    "Mean* | 0.1216 0.1177 Mean* 0.0851 0.0963",
)
# Table 6.3: "Sample survival rate" (on the real overtaking sequence, not the synthetic one)
THESIS_TABLE_6_3_LINES = (
    "Run 1 38.6 28.5",
    "Run 2 39.6 27.2",
    "Run 3 36.9 27.3",
    "Run 4 39.0 28.4",
    "Run 5 41.2 28.7",
    "Run 6 45.5 29.0",
    "Mean 40.1 28.2",
)
THESIS_QUOTES = {
    "table_6_1_without": ("In case of no-using it, one target is lost due to the lack of "
                          "samples in five of the runs. In the remaining one, at time ¢ = 300 "
                          "one target got 92 out of 100 samples."),
    "table_6_1_with": ("After the proposed weight normalisation, the mean number of samples "
                       "per agent fluctuates between 49.5 % and 50.5%, as seen in Table 6.1."),
    "table_6_2": ("* The mean is computed just for those non-lost targets. Thus, in Table (a) "
                  "the second run for target 1, and the sixth one for target 2 are not taken "
                  "into account."),
    "fig_6_2": ("After considering the regularisation, a significant sample loss reduction is "
                "observed: the number of lost samples is negligible, except for specific "
                "instants in which the target is over clutter"),
    "table_6_3": ("In the experiments carried out, the mean survival rate is 28.2% (values for "
                  "target 1 are biased since during the occlusion no"),
    "diagnostic": ("for the conventional particle filter [40] —given a 10-frame sequence with "
                   "two targets using 2000 samples— yields a value below 5%; the same "
                   "evaluation using Partition Sampling yields a value below 15%."),
}


def _numbers(line: str) -> list[float]:
    out = []
    for tok in line.replace("|", " ").split():
        try:
            out.append(float(tok))
        except ValueError:
            pass
    return out


def thesis_tables() -> dict:
    """The thesis's Tables 6.1–6.3 parsed from the quoted lines.

    Returns
    -------
    dict: ``table_6_1`` rows ``[t1, t2]`` (runs 1–6); ``table_6_2`` ``{"without": rows,
    "with": rows, "mean_star": {"without": [t1, t2], "with": [t1, t2]}}``; ``table_6_3``
    ``{"rows": rows, "mean": [t1, t2]}``.
    """
    t1 = [_numbers(l)[1:] for l in THESIS_TABLE_6_1_LINES]
    t2 = [_numbers(l) for l in THESIS_TABLE_6_2_LINES]
    runs2 = [(r[1:3], r[4:6]) for r in t2[:-1]]
    t3 = [_numbers(l) for l in THESIS_TABLE_6_3_LINES]
    return {
        "table_6_1": t1,
        "table_6_2": {"without": [a for a, _ in runs2], "with": [b for _, b in runs2],
                      "mean_star": {"without": t2[-1][0:2], "with": t2[-1][2:4]}},
        "table_6_3": {"rows": [r[1:] for r in t3[:-1]], "mean": t3[-1]},
    }


def json_clean(obj):
    """A copy with NaN/inf replaced by None (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    return obj


# --------------------------------------------------------------------------- plots

def _figure(width: float, height: float, ncols: int = 1):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=80, layout="constrained")
    FigureCanvasAgg(fig)  # per-figure Agg canvas: no global backend switch
    axes = [fig.add_subplot(1, ncols, i + 1) for i in range(ncols)]
    return fig, axes


def _png(fig) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def plot_series(result: dict, key: str, conditions: Iterable[str], *, ylabel: str,
                title: str, hline: float | None = None, sharey: bool = True) -> bytes:
    """PNG: one panel per condition, one line per (seed, target) of ``series[key]``."""
    conds = [c for c in conditions if c in result["runs"]]
    fig, axes = _figure(5.0 * max(len(conds), 1), 3.4, max(len(conds), 1))
    ymax = 0.0
    for ax, cond in zip(axes, conds):
        for run in result["runs"][cond]:
            for k, (tid, m) in enumerate(sorted(run["per_target"].items(), key=lambda kv: int(kv[0]))):
                s = m["series"]
                ys = [math.nan if v is None else v for v in s[key]]
                ax.plot(s["frame"], ys, lw=0.9, color=f"C{k}", alpha=0.75,
                        label=f"target {tid}" if run is result["runs"][cond][0] else None)
                finite = [v for v in ys if not math.isnan(v)]
                if finite:
                    ymax = max(ymax, max(finite))
        if hline is not None:
            ax.axhline(hline, color="k", ls="--", lw=0.8)
        ax.set_title(f"{title}: {cond}", fontsize=9)
        ax.set_xlabel("frame")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, loc="upper right")
    if sharey and ymax > 0:
        for ax in axes:
            ax.set_ylim(0, ymax * 1.05)
    return _png(fig)


def plot_lost_samples(result: dict) -> bytes:
    """Fig. 6.2: samples that lost their target over time, (a) without the regularisation
    and speed feedback, (b) with them (every seed and target; shared axes)."""
    return plot_series(result, "lost_samples", ("no-regularisation", "full"),
                       ylabel="lost samples", title="Fig. 6.2")


# --------------------------------------------------------------------------- HTML

_CSS = """
body{font-family:sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:0.6em 0 1.2em 0;font-size:13px}
th,td{border:1px solid #bbb;padding:3px 8px;text-align:right}
th{background:#eee} td.l,th.l{text-align:left}
.pair{display:flex;gap:2.5em;flex-wrap:wrap;align-items:flex-start}
.note{color:#555;font-size:13px;max-width:60em}
blockquote{color:#444;border-left:3px solid #ccc;margin:0.4em 0;padding-left:0.8em;font-size:13px}
img{max-width:100%}
"""


def _f(v, nd: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return html.escape(str(v))


def _table(title: str, columns: list[str], rows: list[list], note: str = "") -> str:
    head = "".join(f"<th{' class=l' if i == 0 else ''}>{html.escape(c)}</th>" for i, c in enumerate(columns))
    body = "".join("<tr>" + "".join(f"<td{' class=l' if i == 0 else ''}>{c}</td>" for i, c in enumerate(r))
                   + "</tr>" for r in rows)
    n = f"<p class=note>{note}</p>" if note else ""
    return f"<div><h4>{html.escape(title)}</h4><table><tr>{head}</tr>{body}</table>{n}</div>"


def _ids(rows: list[dict]) -> list[str]:
    return sorted({tid for r in rows for tid in r["targets"]}, key=int)


def _img(data: bytes, alt: str) -> str:
    import base64

    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{base64.b64encode(data).decode()}">'


def _closing_note(result: dict) -> list[str]:
    t = result["tables"]
    notes = []
    if "table_6_1" in t:
        vals = [v for r in t["table_6_1"]["with"] for v in r["targets"].values()]
        n_runs = t["table_6_1"]["runs"]
        lost = t["table_6_1"]["runs_losing_a_target_for_lack_of_samples"]
        finals = [max(r["final"].values()) for r in t["table_6_1"]["without"]]
        notes.append(
            f"Weight normalisation: with eq. 4.37 the mean number of samples per target ranged "
            f"{min(vals):.2f}–{max(vals):.2f} of N = {result['config']['n_samples']} (thesis: "
            f"49.5–50.5 of 100). Without it, {lost} of {n_runs} runs lost a target for lack of "
            f"samples (thesis: 5 of 6); the largest final share of one target was "
            f"{max(finals)} samples (thesis: 92 of 100 in the run that kept both).")
    if "table_6_2" in t:
        ms, lt = t["table_6_2"]["mean_star"], t["table_6_2"]["lost_targets"]
        notes.append(
            "Regularisation and speed feedback: Mean* normalised error "
            + ", ".join(f"target {k}: {_f(ms['without'].get(k))} → {_f(ms['with'].get(k))}"
                        for k in sorted(ms["with"], key=int))
            + f" (without → with; thesis 0.1216 → 0.0851 and 0.1177 → 0.0963); lost targets "
            f"{lt['without']} → {lt['with']} (thesis: 2 → 0).")
    if "lost_samples" in t and {"full", "no-regularisation"} <= set(t["lost_samples"]):
        a, b = t["lost_samples"]["no-regularisation"], t["lost_samples"]["full"]
        notes.append("Lost samples per frame (mean over frames and runs, Fig. 6.2): "
                     + ", ".join(f"target {k}: {_f(a.get(k), 1)} → {_f(b.get(k), 1)}"
                                 for k in sorted(b, key=int)) + " (without → with).")
    if "table_6_3" in t:
        notes.append("Survival rate (full filter): "
                     + ", ".join(f"target {k}: {_f(v, 1)} %" for k, v in sorted(
                         t["table_6_3"]["mean"].items(), key=lambda kv: int(kv[0])))
                     + " (thesis, on its real overtaking sequence: 40.1 % and 28.2 %); survival "
                     "diagnostic D: " + ", ".join(
                         f"target {k}: {_f(v, 1)} %" for k, v in sorted(
                             t["survival_diagnostic"]["mean"].items(), key=lambda kv: int(kv[0]))))
    return notes


def render_html(result: dict, figures: dict[str, bytes] | None = None, *,
                versions: dict[str, str] | None = None) -> str:
    """The report as one HTML string (``figures``: name → PNG bytes, embedded)."""
    cfg = result["config"]
    t = result["tables"]
    th = thesis_tables()
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>hmtt §6.2 particle-filter "
             f"reproduction</title><style>{_CSS}</style></head><body>",
             "<h1>Particle-filter experiment (thesis §6.2)</h1>",
             f"<p>Scene <b>{html.escape(cfg['scenario'])}</b>, seeds "
             f"<b>{', '.join(map(str, cfg['seeds']))}</b> (one run per seed), T = "
             f"{cfg['n_frames']} frames, N = {cfg['n_samples']} samples, a target is lost when "
             f"its normalised error exceeds {cfg['lost_threshold']} in the last frame.</p>",
             "<h2>Closing note</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in _closing_note(result)) + "</ul>"]

    if "table_6_1" in t:
        t61 = t["table_6_1"]
        ids = _ids(t61["with"])
        ours = _table("Ours — with normalisation: mean samples per target", ["seed", *[f"target {i}" for i in ids]],
                      [[r["seed"], *[_f(r["targets"].get(i)) for i in ids]] for r in t61["with"]])
        ours_wo = _table("Ours — without normalisation", ["seed", *[f"mean {i}" for i in ids],
                                                           *[f"final {i}" for i in ids], "out of samples"],
                         [[r["seed"], *[_f(r["targets"].get(i)) for i in ids],
                           *[_f(r["final"].get(i)) for i in ids],
                           html.escape(", ".join(r["out_of_samples"]) or "none")] for r in t61["without"]],
                         note=f"{t61['runs_losing_a_target_for_lack_of_samples']} of {t61['runs']} runs "
                              "lost a target for lack of samples.")
        thesis = _table("Thesis Table 6.1 (with normalisation)", ["run", "target 1", "target 2"],
                        [[f"Run {k + 1}", _f(a), _f(b)] for k, (a, b) in enumerate(th["table_6_1"])])
        parts.append("<h2>Table 6.1 — samples per target</h2><div class=pair>" + ours + ours_wo + thesis
                     + "</div><blockquote>" + html.escape(THESIS_QUOTES["table_6_1_without"]) + "<br>"
                     + html.escape(THESIS_QUOTES["table_6_1_with"]) + "</blockquote>")
        if figures and "samples" in figures:
            parts.append(_img(figures["samples"], "samples per target over time"))

    if "table_6_2" in t:
        t62 = t["table_6_2"]
        blocks = []
        for key, label, tk in (("without", "(a) without regularisation and speed feedback", "without"),
                               ("with", "(b) with regularisation and speed feedback", "with")):
            rows = t62[key]
            ids = _ids(rows)
            body = [[r["seed"], *[_f(r["targets"].get(i)) + (" (lost)" if i in r["lost"] else "") for i in ids],
                     *[_f(r["frames_lost"].get(i)) for i in ids]] for r in rows]
            body.append(["Mean*", *[_f(t62["mean_star"][key].get(i)) for i in ids], *["" for _ in ids]])
            blocks.append(_table(f"Ours {label}", ["seed", *[f"error {i}" for i in ids],
                                                    *[f"frames > {cfg['lost_threshold']} ({i})" for i in ids]], body))
            trows = [[f"Run {k + 1}", _f(a), _f(b)] for k, (a, b) in enumerate(th["table_6_2"][tk])]
            trows.append(["Mean*", *[_f(v) for v in th["table_6_2"]["mean_star"][tk]]])
            blocks.append(_table(f"Thesis {label}", ["run", "target 1", "target 2"], trows))
        parts.append("<h2>Table 6.2 — mean normalised position error</h2><div class=pair>"
                     + "".join(blocks) + "</div><p class=note>Mean*: over the targets not lost "
                     "(as the thesis).</p><blockquote>" + html.escape(THESIS_QUOTES["table_6_2"])
                     + "</blockquote>")
        if figures and "errors" in figures:
            parts.append(_img(figures["errors"], "normalised error over time"))

    if figures and "fig_6_2" in figures:
        parts.append("<h2>Fig. 6.2 — samples that lost their target</h2>"
                     + _img(figures["fig_6_2"], "lost samples over time")
                     + "<p class=note>A sample is lost when its own normalised error exceeds "
                     f"{cfg['lost_threshold']}; propagated samples before re-sampling.</p>"
                     "<blockquote>" + html.escape(THESIS_QUOTES["fig_6_2"]) + "</blockquote>")

    if "table_6_3" in t:
        t63, d = t["table_6_3"], t["survival_diagnostic"]
        ids = _ids(t63["rows"])
        ours = _table("Ours — sample survival rate (%)", ["seed", *[f"target {i}" for i in ids]],
                      [[r["seed"], *[_f(r["targets"].get(i), 1) for i in ids]] for r in t63["rows"]]
                      + [["Mean", *[_f(t63["mean"].get(i), 1) for i in ids]]],
                      note="Frames where the target was re-sampled (not occluded).")
        diag = _table("Ours — survival diagnostic D (% of the target's samples)",
                      ["seed", *[f"target {i}" for i in ids]],
                      [[r["seed"], *[_f(r["targets"].get(i), 1) for i in ids]] for r in d["rows"]]
                      + [["Mean", *[_f(d["mean"].get(i), 1) for i in ids]]])
        thesis = _table("Thesis Table 6.3 (overtaking sequence)", ["run", "target 1", "target 2"],
                        [[f"Run {k + 1}", _f(a, 1), _f(b, 1)] for k, (a, b) in enumerate(th["table_6_3"]["rows"])]
                        + [["Mean", *[_f(v, 1) for v in th["table_6_3"]["mean"]]]])
        parts.append("<h2>Table 6.3 — sample survival and the survival diagnostic</h2><div class=pair>"
                     + ours + diag + thesis + "</div><blockquote>" + html.escape(THESIS_QUOTES["table_6_3"])
                     + " …</blockquote><blockquote>" + html.escape(THESIS_QUOTES["diagnostic"]) + "</blockquote>")

    conds = cfg["conditions"]
    parts.append("<h2>Parameters</h2>" + _table("Conditions", ["condition", "description", "overrides"],
                 [[html.escape(c), html.escape(v["description"]), html.escape(json.dumps(v["overrides"]))]
                  for c, v in conds.items()]))
    parts.append(_table("Base filter configuration (PFConfig)", ["key", "value"],
                        [[html.escape(k), html.escape(json.dumps(v))] for k, v in cfg["base"].items()]))
    if versions:
        parts.append(_table("Software", ["package", "version"],
                            [[html.escape(k), html.escape(v)] for k, v in versions.items()]))
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(result: dict, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write ``results.json``, the PNG figures and ``pf_report.html`` into ``out_dir``.

    Every file is built in memory before any is written (each then atomically): a figure,
    JSON or HTML step that fails leaves a previous report in ``out_dir`` as it was.

    Returns
    -------
    dict name → path of every file written.
    """
    from hmtt.reports.html import software_versions

    out = Path(out_dir)
    figures = {"fig_6_2": plot_lost_samples(result)}
    if {"full", "no-normalisation"} <= set(result["runs"]):
        figures["samples"] = plot_series(result, "samples", ("full", "no-normalisation"),
                                         ylabel="samples", title="samples per target")
    figures["errors"] = plot_series(result, "error", [c for c in ("no-regularisation", "full",
                                                                  "no-normalisation") if c in result["runs"]],
                                    ylabel="normalised error", title="error",
                                    hline=result["config"]["lost_threshold"])
    # all rendered before any is written: a step that fails leaves the previous run's files
    # as they were, not new figures beside an old report
    paths = {name: out / f"{name}.png" for name in figures}
    paths["results"], paths["report"] = out / "results.json", out / "pf_report.html"
    data: dict[Path, bytes | str] = {paths[name]: png for name, png in figures.items()}
    data[paths["results"]] = json.dumps(json_clean(result), indent=1, sort_keys=True,
                                        allow_nan=False) + "\n"
    data[paths["report"]] = render_html(result, figures, versions=software_versions())
    atomic_write_all(data)
    return paths
