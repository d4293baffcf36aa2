"""Speed of the hierarchical tracker (issue 4): frames per second of the per-frame work of
the detection level + LLT bank ("motion-only") against the full tracker (+ HLT), on the
synthetic scenes with grouping and ABT periods, at 384x288 and 768x576.

Training the background model and rendering the synthetic frames are excluded (frames are
rendered into memory first). One thread (OpenCV and BLAS limited to one), the CPU time of
the process per stage, the fastest of ``--repeat`` runs (``--wall`` for wall-clock time):
on a shared machine CPU time is what one core gives; wall time adds other jobs' load.

    /work/venv/bin/python bench/bench_tracker.py                 # groups + pf-crossing, 384x288
    /work/venv/bin/python bench/bench_tracker.py --size 768x576 --frames 150
    /work/venv/bin/python bench/bench_tracker.py --json

With ``--quality`` it reports instead the tracking figures of issue 4 per scenario and seed
(identity: permanently / temporarily broken IDs; MOTA, IDF1, HOTA; the centre error of the
frames tracked by ABT per target, mean/std, also split into the ABT frames in which the
target was alone and those in which it was grouping, grouped or splitting; Table 6.4's x,
y, major and minor axis errors over the ABT frames and over all frames per target; event
offsets per kind):

    /work/venv/bin/python bench/bench_tracker.py --quality --seeds 0,1,2
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core: no BLAS threads (before numpy is imported)

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from hmtt.datasets.sequence import Sequence  # noqa: E402


class _Frames(Sequence):
    """A synthetic scene's frames rendered into memory (decoding out of the timing)."""

    def __init__(self, scene, n: int) -> None:
        self._scene = scene
        self._frames = [scene[i] for i in range(n)]
        self.name = scene.name
        self.n_frames = n
        self.width, self.height = scene.width, scene.height
        self.fps = scene.fps
        self.first_frame = scene.first_frame
        self.roi = scene.roi

    def _read(self, index: int):
        return self._frames[index]

    def ground_truth(self):
        return self._scene.ground_truth()


def _paired_ellipses(gt, result, per_target, abt_only: bool) -> dict:
    """Per ground-truth target: the (HLT ellipse, ground-truth ellipse, alone) triples of
    the frames in which its assigned HLT and its ground truth both have one (only the
    frames the HLT was in ABT with ``abt_only``); ``alone`` is True when the HLT's
    interaction state was single (no grouping, grouped or splitting partner)."""
    from hmtt.annotations import Kind

    gt_at = {(r.target_id, r.frame): r for r in gt.records if r.kind == Kind.SINGLE}
    out = {}
    for p in per_target:
        h = p.get("assigned_track")
        if h is None:
            continue
        pairs = []
        for r in result.records:
            if r.kind != Kind.SINGLE or r.target_id != h or r.ellipse is None:
                continue
            attributes = dict(r.attributes)
            if abt_only and attributes.get("mode") != "abt":
                continue
            g = gt_at.get((p["target"], r.frame))
            if g is not None and g.ellipse is not None:
                pairs.append((r.ellipse, g.ellipse, attributes.get("interaction") == "single"))
        if pairs:
            out[p["target"]] = pairs
    return out


def _mean_std_n(values) -> tuple[float, float, int] | None:
    import numpy as np

    if not values:
        return None
    return round(float(np.mean(values)), 2), round(float(np.std(values)), 2), len(values)


def _abt_centre_errors(gt, result, per_target, split: bool = False):
    """Per ground-truth target: (mean, std, n) of the centre distance, in pixels, over the
    frames in which its assigned HLT was tracked by ABT; with ``split``, a dict of those
    statistics for the ABT frames in which the HLT was alone and those in which it was
    grouping, grouped or splitting (None where there are none)."""
    import numpy as np

    out = {}
    for target, pairs in _paired_ellipses(gt, result, per_target, abt_only=True).items():
        d = [(float(np.hypot(e.cx - f.cx, e.cy - f.cy)), alone) for e, f, alone in pairs]
        if split:
            out[target] = {"alone": _mean_std_n([v for v, a in d if a]),
                           "interacting": _mean_std_n([v for v, a in d if not a])}
        else:
            out[target] = _mean_std_n([v for v, _ in d])
    return out


def _table_6_4(gt, result, per_target, abt_only: bool = False):
    """Per ground-truth target: Table 6.4's error statistics — mean and std of |Δx|, |Δy|,
    |Δ major axis|, |Δ minor axis| (pixels) between its assigned HLT's ellipse and its
    ground-truth ellipse, over every frame both exist (MBT and ABT; only ABT frames with
    ``abt_only``), and the frames."""
    import numpy as np

    out = {}
    for target, pairs in _paired_ellipses(gt, result, per_target, abt_only=abt_only).items():
        a = np.array([(abs(e.cx - f.cx), abs(e.cy - f.cy), abs(e.major - f.major),
                       abs(e.minor - f.minor)) for e, f, _ in pairs])
        out[target] = {k: (round(float(a[:, i].mean()), 2), round(float(a[:, i].std()), 2))
                       for i, k in enumerate(("x", "y", "major", "minor"))}
        out[target]["frames"] = len(pairs)
    return out


def quality(scenarios, seeds, as_json: bool, config=None) -> int:
    from hmtt.datasets import synth
    from hmtt.evaluate import score
    from hmtt.evaluate.config import EvalConfig
    from hmtt.pipeline import run_hmtt, with_low_level

    rows = []
    for name in scenarios:
        for seed in seeds:
            scene = synth.generate(name, seed=seed)
            out = run_hmtt(scene, quiet=True, config=config)
            gt = scene.ground_truth()
            d = score(gt, with_low_level(out.result, out.low_level), EvalConfig()).to_json_dict()
            tr = d["trajectory"]
            ev = d["events"]
            per_kind = {k: (v["matched"], v["annotated"], v["spurious"],
                            None if v["mean_abs_offset"] is None else round(v["mean_abs_offset"], 2))
                        for k, v in ev["per_kind"].items() if v["annotated"]}
            rows.append({"scenario": name, "seed": seed, "MOTA": round(d["MOTA"], 3),
                         "IDF1": round(d["IDF1"], 3), "HOTA": round(d["HOTA"], 3),
                         "IDSW": d["IDSW"], "FP": d["FP"], "FN": d["FN"],
                         "permanently_broken": tr["permanently_broken_ids"],
                         "temporarily_broken": tr["temporarily_broken_ids"],
                         "targets": tr["targets"], "hlt_targets": tr["hlt_targets"],
                         "hlt_groups": tr["hlt_groups"],
                         "per_target_ids": {p["target"]: p["result_ids"] for p in tr["per_target"]},
                         "abt_centre_error": _abt_centre_errors(gt, out.result, tr["per_target"]),
                         "abt_centre_error_alone_interacting": _abt_centre_errors(
                             gt, out.result, tr["per_target"], split=True),
                         "abt_table_6_4": _table_6_4(gt, out.result, tr["per_target"], abt_only=True),
                         "table_6_4": _table_6_4(gt, out.result, tr["per_target"]),
                         "events_matched_annotated_spurious_offset": per_kind,
                         "full_fps": out.summary["tracking_fps"]})
            r = rows[-1]
            if not as_json:
                print(f"{name} seed {seed}: perm {r['permanently_broken']} temp {r['temporarily_broken']} "
                      f"MOTA {r['MOTA']} IDF1 {r['IDF1']} HOTA {r['HOTA']} IDSW {r['IDSW']} "
                      f"HLTs {r['hlt_targets']}+{r['hlt_groups']}g for {r['targets']} people, "
                      f"{r['full_fps']} fps")
                print(f"  ids per target {r['per_target_ids']}")
                print(f"  ABT centre error per target (mean, std, frames) {r['abt_centre_error']}")
                print(f"  ABT centre error alone / interacting (mean, std, frames) "
                      f"{r['abt_centre_error_alone_interacting']}")
                print(f"  Table 6.4 errors per target, ABT frames (mean, std) {r['abt_table_6_4']}")
                print(f"  Table 6.4 errors per target, all frames (mean, std) {r['table_6_4']}")
                print(f"  events (matched, annotated, spurious, mean |offset|) {per_kind}", flush=True)
    if as_json:
        json.dump(rows, sys.stdout, indent=1)
        print()
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", default="groups,pf-crossing")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", default="384x288")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--json", action="store_true")
    p.add_argument("--quality", action="store_true", help="tracking figures instead of speed")
    p.add_argument("--seeds", default="0,1,2", help="seeds of --quality")
    p.add_argument("--repeat", type=int, default=3,
                   help="speed: runs per scenario, the fastest counts (default 3)")
    p.add_argument("--wall", action="store_true",
                   help="speed: wall-clock time instead of the process's CPU time")
    p.add_argument("--config", default=None,
                   help="a pipeline TOML ([detection], [lowlevel], [highlevel]) instead of the defaults")
    a = p.parse_args(argv)
    if a.repeat < 1:
        p.error("--repeat must be >= 1")
    if a.config:
        from hmtt.errors import ConfigError
        from hmtt.pipeline import _load_pipeline_config

        try:
            a.config = _load_pipeline_config(a.config)
        except (ConfigError, OSError) as e:
            p.error(f"--config: {e}")
    if a.quality:
        return quality(a.scenarios.split(","), [int(v) for v in a.seeds.split(",")], a.json,
                       a.config)
    from hmtt.datasets import synth
    import cv2

    from hmtt.pipeline import run_hmtt

    cv2.setNumThreads(1)  # one core
    w, h = (int(v) for v in a.size.split("x"))
    rows = []
    for name in a.scenarios.split(","):
        scene = synth.generate(name, seed=a.seed, size=(w, h), n_frames=a.frames)
        t = time.perf_counter()
        seq = _Frames(scene, a.frames)
        render = time.perf_counter() - t
        clock = time.perf_counter if a.wall else time.process_time
        runs = [run_hmtt(seq, quiet=True, clock=clock, config=a.config)
                for _ in range(max(a.repeat, 1))]
        out = min(runs, key=lambda o: sum(o.summary["stage_seconds"].values()))
        s = out.summary
        st = s["stage_seconds"]
        rows.append({"scenario": name, "size": a.size, "frames": s["frames"],
                     "motion_only_fps": s["motion_fps"], "full_fps": s["tracking_fps"],
                     "detection_ms": round(1000 * st["detection"] / s["frames"], 2),
                     "lowlevel_ms": round(1000 * st["lowlevel"] / s["frames"], 2),
                     "highlevel_ms": round(1000 * st["highlevel"] / s["frames"], 2),
                     "training_s": s["training_seconds"], "render_s": round(render, 2),
                     "hlt_targets": s["hlt_targets"], "hlt_groups": s["hlt_groups"]})
    if a.json:
        json.dump(rows, sys.stdout, indent=1)
        print()
    else:
        print(f"{'scenario':<12} {'size':<8} {'frames':>6} {'det+LLT fps':>11} {'full fps':>9} "
              f"{'det ms':>7} {'LLT ms':>7} {'HLT ms':>7}")
        for r in rows:
            print(f"{r['scenario']:<12} {r['size']:<8} {r['frames']:>6} {r['motion_only_fps']:>11} "
                  f"{r['full_fps']:>9} {r['detection_ms']:>7} {r['lowlevel_ms']:>7} {r['highlevel_ms']:>7}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
