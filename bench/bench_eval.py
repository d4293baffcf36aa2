"""Benchmark: scoring time of hmtt.evaluate against py-motmetrics alone and TrackEval alone.

Cases: TUD-Campus (py-motmetrics' gt/test pair, when the real data is present: ``--shared-data
DIR``, else ``$SHARED_DATA``, else ../shared/data; skipped with a line on stderr) and a seeded
synthetic 1000-frame × 20-target case. For each case, on the same boxes:

* ``hmtt score (all)``   — :func:`hmtt.evaluate.score`: CLEAR, identity, HOTA and every thesis
  measure, from Annotations (IoU computation included);
* ``hmtt standard only`` — matching + CLEAR + identity + HOTA, without the thesis measures;
* ``hmtt, motmetrics backend`` — the same with CLEAR/identity by motmetrics' accumulator;
* ``motmetrics alone``  — ``MOTAccumulator.update`` per frame (distances 1 − IoU computed
  with numpy, since ``mm.distances.iou_matrix`` is broken on numpy 2) + ``mh.compute`` of
  ``motchallenge_metrics``;
* ``trackeval alone``   — the preprocessed data dict (its ``_calculate_box_ious``) + HOTA,
  CLEAR and Identity ``eval_sequence``.

Then peak Python memory (tracemalloc) of ``score`` for growing numbers of frames, to show it
is linear in the number of records. Run::

    /work/venv/bin/python bench/bench_eval.py [--repeat 3] [--frames 1000] [--targets 20] [--shared-data DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TUD = Path("tud_campus") / "motmetrics"  # in the real data


def _rows_from_annotation(ann) -> np.ndarray:
    return np.array([(r.frame, r.target_id, *r.region_box().xywh) for r in ann.records], float)


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _by_frame(rows: np.ndarray, frames: np.ndarray) -> list[np.ndarray]:
    order = np.argsort(rows[:, 0], kind="stable")
    rows = rows[order]
    start = np.searchsorted(rows[:, 0], frames, "left")
    end = np.searchsorted(rows[:, 0], frames, "right")
    return [rows[a:b] for a, b in zip(start, end)]


def run_motmetrics(gt: np.ndarray, pred: np.ndarray) -> dict:
    import motmetrics as mm

    from hmtt.geometry import iou_boxes

    frames = np.union1d(gt[:, 0], pred[:, 0])
    acc = mm.MOTAccumulator(auto_id=False)
    for f, g, p in zip(frames, _by_frame(gt, frames), _by_frame(pred, frames)):
        d = 1.0 - iou_boxes(g[:, 2:6], p[:, 2:6])
        d[d > 0.5] = np.nan
        acc.update(g[:, 1].astype(int).tolist(), p[:, 1].astype(int).tolist(), d, frameid=int(f))
    mh = mm.metrics.create()
    s = mh.compute(acc, metrics=mm.metrics.motchallenge_metrics, name="x")
    return {"MOTA": float(s.loc["x", "mota"]), "IDF1": float(s.loc["x", "idf1"])}


def run_trackeval(gt: np.ndarray, pred: np.ndarray) -> dict:
    with contextlib.redirect_stdout(io.StringIO()):
        import trackeval
        from trackeval.datasets._base_dataset import _BaseDataset

        frames = np.arange(1, int(max(gt[:, 0].max(), pred[:, 0].max())) + 1)
        gl, gi = np.unique(gt[:, 1], return_inverse=True)
        pl, pi = np.unique(pred[:, 1], return_inverse=True)
        gt2 = np.column_stack([gt, gi])
        pr2 = np.column_stack([pred, pi])
        data = {"gt_ids": [], "tracker_ids": [], "similarity_scores": []}
        for g, p in zip(_by_frame(gt2, frames), _by_frame(pr2, frames)):
            data["gt_ids"].append(g[:, 6].astype(int))
            data["tracker_ids"].append(p[:, 6].astype(int))
            data["similarity_scores"].append(
                _BaseDataset._calculate_box_ious(g[:, 2:6], p[:, 2:6], box_format="xywh"))
        data.update(num_timesteps=len(frames), num_gt_ids=len(gl), num_tracker_ids=len(pl),
                    num_gt_dets=len(gt), num_tracker_dets=len(pred))
        cfg = {"THRESHOLD": 0.5, "PRINT_CONFIG": False}
        h = trackeval.metrics.HOTA().eval_sequence(data)
        c = trackeval.metrics.CLEAR(cfg).eval_sequence(data)
        i = trackeval.metrics.Identity(cfg).eval_sequence(data)
    return {"HOTA": float(np.mean(h["HOTA"])), "MOTA": float(c["MOTA"]), "IDF1": float(i["IDF1"])}


def run_hmtt(gt_ann, pred_ann, *, thesis: bool = True, backend: str = "native") -> dict:
    from hmtt.evaluate import EvalConfig, build_frames, score
    from hmtt.evaluate.clear import clear_motmetrics, clear_native
    from hmtt.evaluate.hota import hota

    cfg = EvalConfig(backend=backend)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if thesis:
            s = score(gt_ann, pred_ann, cfg).summary()
            return {"HOTA": s["HOTA"], "MOTA": s["MOTA"], "IDF1": s["IDF1"]}
        fd = build_frames(gt_ann, pred_ann, cfg)
        c = (clear_native if backend == "native" else clear_motmetrics)(fd, cfg)
        h = hota(fd, cfg.alphas)
    return {"HOTA": h.mean("HOTA"), "MOTA": c.MOTA, "IDF1": c.IDF1}


def bench_case(name: str, gt_ann, pred_ann, repeat: int) -> list[tuple]:
    gt = _rows_from_annotation(gt_ann)
    pred = _rows_from_annotation(pred_ann)
    runs = [
        ("hmtt score (all metrics + thesis)", lambda: run_hmtt(gt_ann, pred_ann)),
        ("hmtt standard only (CLEAR+ID+HOTA)", lambda: run_hmtt(gt_ann, pred_ann, thesis=False)),
        ("hmtt, motmetrics backend (all)", lambda: run_hmtt(gt_ann, pred_ann, backend="motmetrics")),
        ("motmetrics alone (CLEAR+ID)", lambda: run_motmetrics(gt, pred)),
        ("trackeval alone (HOTA+CLEAR+ID)", lambda: run_trackeval(gt, pred)),
    ]
    rows = []
    for label, fn in runs:
        values = fn()
        t = _best(fn, repeat)
        rows.append((name, label, len(gt), len(pred), t, values))
    return rows


def memory_scaling(targets: int, frames_list=(250, 500, 1000, 2000)) -> list[tuple]:
    from hmtt.evaluate import score
    from hmtt.evaluate._cases import random_case

    out = []
    for n in frames_list:
        g, p = random_case(7, n_frames=n, n_targets=targets, persistent=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tracemalloc.start()
            score(g, p)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
        out.append((n, len(g.records) + len(p.records), peak))
    return out


def main(argv=None) -> int:
    sys.path.insert(0, str(ROOT))
    from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir
    from hmtt.evaluate._cases import random_case

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions (best is shown)")
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--targets", type=int, default=20)
    ap.add_argument("--no-memory", action="store_true", help="skip the memory scaling table")
    ap.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    args = ap.parse_args(argv)
    tud = shared_data_dir(args.shared_data, root=ROOT) / TUD

    rows = []
    if (tud / "gt.txt").exists():
        from hmtt.datasets.formats import load_annotation

        rows += bench_case("TUD-Campus", load_annotation(tud / "gt.txt", "mot"),
                           load_annotation(tud / "test.txt", "mot"), args.repeat)
    else:
        print(f"TUD-Campus: skipped, {absent_reason(tud / 'gt.txt')}", file=sys.stderr)
    g, p = random_case(2026, n_frames=args.frames, n_targets=args.targets, persistent=True)
    rows += bench_case(f"synthetic {args.frames}x{args.targets}", g, p, args.repeat)

    print(f"{'case':<22} {'engine':<36} {'gt':>6} {'pred':>6} {'seconds':>9}  values")
    for case, label, ng, np_, t, vals in rows:
        v = " ".join(f"{k}={x:.6f}" for k, x in vals.items())
        print(f"{case:<22} {label:<36} {ng:>6} {np_:>6} {t:>9.4f}  {v}")
    if not args.no_memory:
        print()
        print(f"{'frames':>7} {'records':>8} {'peak MiB':>9} {'bytes/record':>13}")
        for n, recs, peak in memory_scaling(args.targets):
            print(f"{n:>7} {recs:>8} {peak / 2**20:>9.2f} {peak / recs:>13.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
