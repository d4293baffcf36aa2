"""Speed of the detection level + low-level trackers (prints figures; not a test).

Usage::

    python bench/bench_detection.py [--frames 150] [--repeat 3] [--shared-data DIR]

On one core (OpenCV and BLAS limited to one thread), for the CAVIAR
EnterExitCrossingPaths1front frames (in the real data: ``--shared-data DIR``, else
``$SHARED_DATA``, else ../shared/data; exit 1 with a line on stderr when they are absent)
at 384×288 and upscaled to 768×576, side by side:

* decode only: ``cv2.imdecode`` of the frames' JPEG bytes (+ BGR→RGB);
* MOG2 + CC: ``cv2.BackgroundSubtractorMOG2`` (shadow detection on) and
  ``cv2.connectedComponentsWithStats`` of its foreground;
* segmentation: our class map + fused foreground (eq. 5.13) alone;
* detection: segmentation + background updating + blobs + regions (Detector.update);
* detection + LLT: the above and the Kalman bank (LowLevelTracker.update) with the ghost
  monitor (GhostMonitor.step).

The three-way comparison (decode only, MOG2 + CC, ours = detection + LLT) is printed as
time-per-frame ratios, with the issue's targets (≥ 200 fps at 384×288, ≥ 50 at 768×576).

Times are the process's CPU time (``--wall`` for wall-clock time), best of the runs.
Frames are decoded once before timing (except for the decode row); the background model
is trained before timing. The minimum blob area scales with the image area (120 px at
384×288, 480 px at 768×576). Reported: frames per second (best of ``--repeat`` runs) and
the ratio of our segmentation time to MOG2 + CC's.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from hmtt.detection.config import DetectionConfig  # noqa: E402
from hmtt.detection.detector import Detector  # noqa: E402
from hmtt.detection.segmentation import _segment  # noqa: E402
from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir  # noqa: E402
from hmtt.lowlevel.ghosts import GhostMonitor  # noqa: E402
from hmtt.lowlevel.tracker import LowLevelTracker  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CAVIAR = Path("caviar_EnterExitCrossingPaths1front") / "frames"  # in the real data


TARGET_FPS = {"384x288": 200, "768x576": 50}  # issue 3: detection + LLT on one core

CLOCK = time.process_time  # CPU time of this (single-threaded) process: robust on a shared machine


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = CLOCK()
        fn()
        best = min(best, CLOCK() - t0)
    return best


def _jpegs(folder: Path, size: tuple[int, int], n: int) -> list[bytes]:
    files = sorted(folder.glob("*.jpg"))
    if len(files) < n:
        raise SystemExit(f"need {n} CAVIAR frames in {folder}, found {len(files)}")
    out = []
    for f in files[:n]:
        if size == (384, 288):
            out.append(f.read_bytes())
        else:
            img = cv2.imread(str(f), cv2.IMREAD_COLOR)
            img = cv2.resize(img, size, interpolation=cv2.INTER_LINEAR)
            ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])
            out.append(buf.tobytes())
    return out


def _decode(data: bytes) -> np.ndarray:
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR),
                        cv2.COLOR_BGR2RGB)


def bench(folder: Path, size: tuple[int, int], n: int, repeat: int) -> dict:
    """The figures of ``n`` frames of the JPEG ``folder`` at ``size``."""
    jpegs = _jpegs(folder, size, n)
    frames = [_decode(j) for j in jpegs]
    # the minimum blob area is in pixels: scale it with the image area so that the
    # upscaled frames give the same blobs (and the LLT bank the same load)
    base = DetectionConfig()
    cfg = replace(base, min_blob_area=int(base.min_blob_area * size[0] * size[1] / (384 * 288)))
    det0 = Detector(cfg)
    det0.fit(frames)  # trained once (needs 70 frames), outside the timings
    model = det0.model

    def decode():
        for j in jpegs:
            _decode(j)

    def mog2():
        sub = cv2.createBackgroundSubtractorMOG2(history=500, varThreshold=16, detectShadows=True)
        for f in frames:
            fg = sub.apply(f)
            cv2.connectedComponentsWithStats((fg == 255).astype(np.uint8), connectivity=8)

    def segmentation():
        prev = None
        for f in frames:
            _, internals = _segment(f, model, prev, cfg.frame_diff_threshold)
            prev = internals.intensity

    def detection(with_llt: bool):
        def run():
            d = Detector(cfg)
            d._set_model(model)  # same trained model, fresh updater state
            llt = LowLevelTracker()
            ghosts = GhostMonitor()
            for f in frames:
                r = d.update(f)
                if with_llt:
                    ghosts.step(d, f, r, llt.update(r.observations), llt)
        return run

    times = {"decode": _best(decode, repeat), "mog2_cc": _best(mog2, repeat),
             "segmentation": _best(segmentation, repeat),
             "detection": _best(detection(False), repeat),
             "detection_llt": _best(detection(True), repeat)}
    fps = {k: round(n / v, 1) for k, v in times.items()}
    return {"size": f"{size[0]}x{size[1]}", "frames": n, "fps": fps,
            "segmentation_time_over_mog2_cc": round(times["segmentation"] / times["mog2_cc"], 3),
            "detection_llt_time_over_mog2_cc": round(times["detection_llt"] / times["mog2_cc"], 3),
            "detection_llt_time_over_decode": round(times["detection_llt"] / times["decode"], 3),
            "mog2_cc_time_over_decode": round(times["mog2_cc"] / times["decode"], 3),
            "target_fps": TARGET_FPS.get(f"{size[0]}x{size[1]}")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=150, help="frames per run (>= 70)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (best kept)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--wall", action="store_true", help="wall-clock instead of CPU time")
    ap.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    a = ap.parse_args(argv)
    frames = shared_data_dir(a.shared_data, root=ROOT) / CAVIAR
    if not frames.is_dir():
        print(f"CAVIAR: nothing to measure, {absent_reason(frames)}", file=sys.stderr)
        return 1
    global CLOCK
    if a.wall:
        CLOCK = time.perf_counter
    if a.frames < 70:
        ap.error("--frames must be >= 70 (training + threshold windows)")
    cv2.setNumThreads(1)
    rows = [bench(frames, (384, 288), a.frames, a.repeat),
            bench(frames, (768, 576), a.frames, a.repeat)]
    if a.json:
        print(json.dumps(rows, indent=2))
        return 0
    keys = ["decode", "mog2_cc", "segmentation", "detection", "detection_llt"]
    print("frames per second (one core, " + ("wall" if a.wall else "CPU") + " time, best of "
          f"{a.repeat} runs of {a.frames} frames)")
    print(f"{'size':>9} " + " ".join(f"{k:>14}" for k in keys))
    for r in rows:
        print(f"{r['size']:>9} " + " ".join(f"{r['fps'][k]:>10.1f} fps" for k in keys))
    print("\nthree-way comparison: time per frame relative to MOG2 + CC and to decoding only")
    print(f"{'size':>9} {'ours':>14} {'ours/MOG2+CC':>13} {'ours/decode':>12} "
          f"{'seg/MOG2+CC':>12} {'MOG2+CC/decode':>15} {'target':>7} {'met':>4}")
    for r in rows:
        target = TARGET_FPS.get(r["size"])
        ours = r["fps"]["detection_llt"]
        print(f"{r['size']:>9} {ours:>10.1f} fps {r['detection_llt_time_over_mog2_cc']:>13.2f} "
              f"{r['detection_llt_time_over_decode']:>12.2f} "
              f"{r['segmentation_time_over_mog2_cc']:>12.2f} "
              f"{r['mog2_cc_time_over_decode']:>15.2f} {target or '-':>7} "
              f"{('yes' if target and ours >= target else 'no') if target else '-':>4}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
