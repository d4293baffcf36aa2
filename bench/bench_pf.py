"""Particle-filter speed on the pf-crossing scene (frames pre-rendered, so only the filter
is timed): frames per second for each likelihood and sample count.

    /work/venv/bin/python bench/bench_pf.py [--frames 100]
"""

from __future__ import annotations

import argparse
import time

from hmtt.annotations import Kind
from hmtt.datasets.synth import generate
from hmtt.pf import PFConfig, run_filter
from hmtt.pf.experiment import _FrozenSequence


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=100)
    args = ap.parse_args()
    scene = _FrozenSequence(generate("pf-crossing", seed=0, n_frames=args.frames), args.frames)
    init = list(scene.ground_truth().records_at(0, Kind.SINGLE))
    for lik in ("colour", "grey"):
        for n in (100, 200):
            cfg = PFConfig(likelihood=lik, n_samples=n, histogram_parts=3 if lik == "colour" else 1)
            t0 = time.perf_counter()
            run_filter(scene, cfg, init=init)
            dt = time.perf_counter() - t0
            print(f"{lik:6s} N={n:3d}: {args.frames / dt:6.1f} fps ({scene.width}x{scene.height}, 2 targets)")


if __name__ == "__main__":
    main()
