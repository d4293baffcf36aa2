"""Propagation accuracy of the annotation tool's trackers (not a test).

For each start record, propagate N frames with the confidence stop disabled and report the
mean box IoU against the ground truth, per tracker. Synthetic `groups` (exact ground
truth) and CAVIAR EnterExitCrossingPaths1front (when the real data holds it: ``--shared-data
DIR``, else ``$SHARED_DATA``, else ../shared/data; skipped with a line on stderr).

    python bench/bench_propagate.py [--frames 20] [--shared-data DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from hmtt.annotate.propagate import PropagationConfig, propagate
from hmtt.datasets import open_sequence
from hmtt.datasets.formats import load_annotation
from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir
from hmtt.annotations import Kind, Source
from hmtt.geometry import iou_box

ROOT = Path(__file__).resolve().parents[1]
CAVIAR = "caviar_EnterExitCrossingPaths1front"  # in the real data


def mean_iou(gt, seq, starts, n, tracker):
    cfg = PropagationConfig(min_confidence=0.0, tracker=tracker)
    ious = []
    for tid, frame in starts:
        # delete the frames to re-propose (propagation stops at an existing keyframe)
        holed = gt.with_records([r for r in gt.records if not (
            r.target_id == tid and r.kind == Kind.SINGLE and frame < r.frame <= frame + n)])
        prop = propagate(holed, seq, tid, frame, n, config=cfg)
        for r in prop.records:
            if r.source != Source.TRACKER or r.target_id != tid:
                continue
            g = next((x for x in gt.records_at(r.frame) if x.target_id == tid and x.kind == r.kind), None)
            if g is not None:
                ious.append(iou_box(r.region_box(), g.region_box()))
    return float(np.mean(ious)) if ious else float("nan"), len(ious)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    args = ap.parse_args()
    caviar = shared_data_dir(args.shared_data, root=ROOT) / CAVIAR
    cases = []
    seq = open_sequence("synth:groups:0")
    cases.append(("synth:groups", seq, seq.ground_truth(), [(3, 40), (4, 60), (1, 90), (2, 100), (5, 160)]))
    if caviar.is_dir():
        cseq = open_sequence(str(caviar / "frames"))
        cgt = load_annotation(caviar / "feecp1gt.xml")
        cases.append(("caviar EnterExit", cseq, cgt, [(2, 150), (2, 200), (3, 200), (3, 300), (0, 2)]))
    else:
        print(f"caviar EnterExit: skipped, {absent_reason(caviar)}", file=sys.stderr)
    print(f"{'sequence':20s} {'tracker':12s} {'mean IoU':>9s} {'records':>8s} {'seconds':>8s}")
    for name, s, gt, starts in cases:
        for tracker in ("appearance", "meanshift"):
            t0 = time.perf_counter()
            m, k = mean_iou(gt, s, starts, args.frames, tracker)
            print(f"{name:20s} {tracker:12s} {m:9.3f} {k:8d} {time.perf_counter() - t0:8.1f}")


if __name__ == "__main__":
    main()
