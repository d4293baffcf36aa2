"""Baseline (MOG2 + blobs + SORT) on the real sequences of ../shared/data: frames per
second and MOTA / IDF1 / HOTA against their ground truth (box IoU 0.5).

    /work/venv/bin/python bench/bench_baseline.py [--subtractor mog2|knn] [--shared-data DIR]

A sequence whose folder is absent is skipped with a line on stderr (exit 1 when none ran).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hmtt.baseline import BaselineConfig, run_tracker
from hmtt.datasets import open_sequence
from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir

ROOT = Path(__file__).resolve().parents[1]


def sequences(data: Path) -> dict[str, tuple[Path, Path, tuple]]:
    """name -> (folder, ground truth, ignore boxes) of the real sequences under ``data``."""
    return {
        # the clock overlay in the top-left corner of CAVIAR frames changes every frame
        "caviar_EnterExitCrossingPaths1front": (data / "caviar_EnterExitCrossingPaths1front",
                                                data / "caviar_EnterExitCrossingPaths1front" / "feecp1gt.xml",
                                                ((0.0, 0.0, 110.0, 22.0),)),
        "tud_campus": (data / "tud_campus", data / "tud_campus" / "gt" / "gt.txt", ()),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--subtractor", default="mog2", choices=("mog2", "knn"))
    ap.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    args = ap.parse_args(argv)
    from hmtt.datasets.formats import load_annotation
    from hmtt.evaluate import score

    ran = 0
    for name, (folder, gt_path, ignore) in sequences(shared_data_dir(args.shared_data, root=ROOT)).items():
        if not folder.is_dir():
            print(f"{name}: skipped, {absent_reason(folder)}", file=sys.stderr)
            continue
        ran += 1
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
    return 0 if ran else 1


if __name__ == "__main__":
    sys.exit(main())
