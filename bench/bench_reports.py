"""Time of the evaluation outputs of a 1000-frame sequence: scoring, metrics files, HTML
report and rerun recording (prints figures; not a test).

Usage::

    python bench/bench_reports.py [--frames 1000] [--targets 20] [--seed 0] [--shared-data DIR]

The annotations are the seeded random 1000-frame × 20-target case of the scoring benchmark
(:func:`hmtt.evaluate._cases.random_case`: jittered ground-truth boxes with misses, false
positives, identity swaps and hand-overs), standing in for a tracker's output; the frames
are written once as JPEG files (640×480, a smooth texture with mild noise, scrolling) into a
temporary folder and read back through :func:`hmtt.datasets.open_sequence`, so the
recording pays the real decode + re-encode cost. Then the recording of the real CAVIAR
sequence with its ground truth, when the real data holds it (``--shared-data DIR``, else
``$SHARED_DATA``, else ../shared/data; skipped with a line on stderr otherwise).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from hmtt.datasets.shared_data import SHARED_DATA_HELP, shared_data_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--targets", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shared-data", type=Path, metavar="DIR",
                    help=SHARED_DATA_HELP + "; for the CAVIAR recording")
    args = ap.parse_args()

    import cv2

    from hmtt.cli.eval_run import evaluate_run
    from hmtt.datasets import open_sequence
    from hmtt.evaluate._cases import random_case

    gt, pred = random_case(args.seed, n_frames=args.frames, n_targets=args.targets,
                           persistent=True)
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        frames = Path(tmp) / "frames"
        frames.mkdir()
        # smooth texture plus mild pixel noise: compresses like surveillance footage
        coarse = rng.integers(0, 255, (30, 40, 3), dtype=np.uint8)
        base = cv2.resize(coarse, (640, 480), interpolation=cv2.INTER_CUBIC)
        base = np.clip(base + rng.integers(-4, 5, base.shape), 0, 255).astype(np.uint8)
        t0 = time.perf_counter()
        for f in range(1, args.frames + 1):
            img = np.roll(base, f, axis=1)
            cv2.imwrite(str(frames / f"{f:06d}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 85])
        print(f"setup: wrote {args.frames} JPEG frames in {time.perf_counter() - t0:.2f} s")
        seq = open_sequence(frames)
        print(f"sequence {seq.n_frames} frames {seq.width}x{seq.height}, first {seq.first_frame}; "
              f"{len(gt.records)} ground-truth and {len(pred.records)} result records")
        for label, kw in (("everything", {}), ("no recording", {"recording": False}),
                          ("tables only (no figures, no recording)",
                           {"recording": False, "figures": False})):
            out = Path(tmp) / "out"
            t0 = time.perf_counter()
            res = evaluate_run(out, gt=gt, result=pred, sequence=seq, sequence_name="bench",
                               tracker="random-case", inputs={"frames": frames}, **kw)
            total = time.perf_counter() - t0
            parts = "  ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
            sizes = "  ".join(f"{k} {p.stat().st_size / 1e6:.1f} MB" for k, p in res.files.items())
            print(f"{label}: total {total:.2f} s  ({parts})")
            print(f"    {sizes}")
    bench_caviar(shared_data_dir(args.shared_data, root=ROOT))


def bench_caviar(data: Path) -> None:
    """The recording of a real sequence: CAVIAR EnterExitCrossingPaths1front (383 frames,
    384×288 JPEG) with its ground truth as the overlay."""
    from hmtt.datasets import open_sequence
    from hmtt.datasets.formats import load_annotation
    from hmtt.datasets.shared_data import absent_reason
    from hmtt.reports.recording import write_recording

    folder = data / "caviar_EnterExitCrossingPaths1front"
    if not folder.is_dir():
        print(f"caviar: skipped, {absent_reason(folder)}", file=sys.stderr)
        return
    seq = open_sequence(folder / "frames")
    gt = load_annotation(folder / "feecp1gt.xml")
    with tempfile.TemporaryDirectory() as tmp:
        s = write_recording(Path(tmp) / "r.rrd", sequence=seq, gt=gt)
        size = s.path.stat().st_size / 1e6
    print(f"caviar recording: {s.n_frames} frames in {s.seconds:.2f} s "
          f"({s.n_frames / s.seconds:.0f} frames/s), {size:.1f} MB")


if __name__ == "__main__":
    main()
