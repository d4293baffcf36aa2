"""The particle filter on the real sequences of ../shared/data, initialised from the first
annotated frame of their ground truth (the PF never adds targets later, §4.7.2): frames per
second and MOTA / IDF1 / HOTA (box IoU 0.5).

    /work/venv/bin/python bench/bench_pf_real.py [--parts 3] [--shared-data DIR]

A sequence whose frames are absent is skipped with a line on stderr (exit 1 when none ran).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hmtt.datasets import open_sequence
from hmtt.datasets.formats import load_annotation
from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir
from hmtt.evaluate import score
from hmtt.pf import PFConfig, run_tracker

ROOT = Path(__file__).resolve().parents[1]


def sequences(data: Path) -> dict[str, tuple[Path, Path]]:
    """name -> (frames, ground truth) of the real sequences under ``data``."""
    return {
        "caviar_EnterExitCrossingPaths1front": (data / "caviar_EnterExitCrossingPaths1front" / "frames",
                                                data / "caviar_EnterExitCrossingPaths1front" / "feecp1gt.xml"),
        "tud_campus": (data / "tud_campus", data / "tud_campus" / "gt" / "gt.txt"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", type=int, default=3, help="histogram bands (1 = thesis)")
    ap.add_argument("--samples", type=int, default=200, help="N (the thesis used 200 on real sequences)")
    ap.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    args = ap.parse_args(argv)
    ran = 0
    for name, (frames, gt_path) in sequences(shared_data_dir(args.shared_data, root=ROOT)).items():
        if not frames.is_dir():
            print(f"{name}: skipped, {absent_reason(frames)}", file=sys.stderr)
            continue
        ran += 1
        seq = open_sequence(frames)
        gt = load_annotation(gt_path)
        cfg = PFConfig(n_samples=args.samples, histogram_parts=args.parts)
        t0 = time.perf_counter()
        pred = run_tracker(seq, cfg, init=gt, quiet=True)
        dt = time.perf_counter() - t0
        s = score(gt, pred).summary()
        n = len(pred.frames())
        print(f"{name}: {n} frames tracked, {n / dt:.1f} fps, targets {pred.target_ids()}, "
              f"MOTA {s['MOTA']:.3f} IDF1 {s['IDF1']:.3f} HOTA {s['HOTA']:.3f} "
              f"FP {s['FP']} FN {s['FN']} IDSW {s['IDSW']}")
    return 0 if ran else 1


if __name__ == "__main__":
    sys.exit(main())
