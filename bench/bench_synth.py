"""Synthetic-scene speed (prints figures; not a test).

Usage::

    python bench/bench_synth.py [--size 384x288] [--frames 300] [--write]

For each scenario: time to generate the plan, to render every frame (streaming), to
render 50 frames in random order (random access), to derive the exact ground truth
(masks, ellipses, events), and with ``--write`` to write the PNG folder and gt.xml.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from hmtt.datasets.synth import SCENARIOS, generate, write_scene


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", default="384x288")
    p.add_argument("--frames", type=int, default=None)
    p.add_argument("--write", action="store_true")
    args = p.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    print(f"size {w}x{h}")
    for name in sorted(SCENARIOS):
        t0 = time.perf_counter()
        scene = generate(name, size=(w, h), n_frames=args.frames)
        t1 = time.perf_counter()
        for _ in scene:
            pass
        t2 = time.perf_counter()
        order = np.random.default_rng(0).permutation(scene.n_frames)[:50]
        for i in order:
            scene[int(i)]
        t3 = time.perf_counter()
        ann = scene.ground_truth()
        t4 = time.perf_counter()
        line = (f"{name:12s} frames {scene.n_frames}  plan {t1 - t0:5.2f}s  "
                f"render {t2 - t1:5.2f}s ({scene.n_frames / (t2 - t1):6.1f} fps)  "
                f"random {50 / (t3 - t2):6.1f} fps  ground truth {t4 - t3:5.2f}s "
                f"({len(ann.records)} records, {len(ann.events)} events)")
        if args.write:
            with tempfile.TemporaryDirectory() as tmp:
                t5 = time.perf_counter()
                write_scene(scene, tmp, quiet=True)
                line += f"  write {time.perf_counter() - t5:5.2f}s"
        print(line)


if __name__ == "__main__":
    main()
