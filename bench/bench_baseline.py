"""Baseline (MOG2 + blobs + SORT) on the real sequences of ../shared/data: frames per
second and MOTA / IDF1 / HOTA against their ground truth (box IoU 0.5).

    /work/venv/bin/python bench/bench_baseline.py [--subtractor mog2|knn]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hmtt.baseline import BaselineConfig, run_tracker
from hmtt.datasets import open_sequence

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
SEQUENCES = {
    # the clock overlay in the top-left corner of CAVIAR frames changes every frame
    "caviar_EnterExitCrossingPaths1front": (DATA / "caviar_EnterExitCrossingPaths1front",
                                            DATA / "caviar_EnterExitCrossingPaths1front" / "feecp1gt.xml",
                                            ((0.0, 0.0, 110.0, 22.0),)),
    "tud_campus": (DATA / "tud_campus", DATA / "tud_campus" / "gt" / "gt.txt", ()),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--subtractor", default="mog2", choices=("mog2", "knn"))
    args = ap.parse_args()
    from hmtt.datasets.formats import load_annotation
    from hmtt.evaluate import score

    for name, (folder, gt_path, ignore) in SEQUENCES.items():
        seq = open_sequence(folder / "frames" if (folder / "frames").is_dir() and name.startswith("caviar") else folder)
        gt = load_annotation(gt_path)
        cfg = BaselineConfig(subtractor=args.subtractor, ignore_boxes=ignore)
        t0 = time.perf_counter()
        pred = run_tracker(seq, cfg, quiet=True)
        dt = time.perf_counter() - t0
        s = score(gt, pred)
        summary = s.summary() if hasattr(s, "summary") else s
        print(f"{name}: {seq.n_frames} frames, {seq.n_frames / dt:.1f} fps, "
              f"tracks {len(pred.target_ids())}, {summary}")


if __name__ == "__main__":
    main()
