"""Decode speed of the frame sources (prints figures; not a test).

Usage::

    python bench/bench_decode.py [--shared-data DIR] [--repeat 3]

Measures, for the CAVIAR EnterExitCrossingPaths1front JPEG folder and its MPEG video,
the time to open, streaming decode fps (iteration), random-access fps (a seeded random
permutation of indices, cold cache), and for the folder the strict verification pass. Both
are read from the real data (``--shared-data DIR``, else ``$SHARED_DATA``, else
../shared/data); exit 1 with a line on stderr when they are absent.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from hmtt.datasets.sequences import ImageFolderSequence, VideoSequence
from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir

ROOT = Path(__file__).resolve().parents[1]
CAVIAR = "caviar_EnterExitCrossingPaths1front"


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench(name: str, make, repeat: int, n_random: int) -> None:
    t_open = _best(make, repeat)
    seq = make()
    n = seq.n_frames

    def stream():
        for _ in seq:
            pass

    t_stream = _best(stream, repeat)
    rng = np.random.default_rng(0)
    order = rng.permutation(n)[:n_random]

    def random_access():
        s = make()  # fresh: nothing cached yet
        for i in order:
            s[int(i)]

    t_random = _best(random_access, max(1, repeat // 2)) - t_open
    extra = ""
    if isinstance(seq, VideoSequence):
        extra = (f"  container claims {seq.container_frames} frames, counting pass "
                 f"{'ran' if seq.count_verified else 'not needed'}, seeking "
                 f"{'frame-accurate' if seq.seekable else 'inaccurate: decode-forward fallback'}")
    print(f"{name}: {n} frames {seq.width}x{seq.height}{extra}")
    print(f"  open            {t_open * 1e3:8.1f} ms")
    print(f"  streaming       {n / t_stream:8.1f} fps")
    print(f"  random access   {len(order) / max(t_random, 1e-9):8.1f} fps "
          f"({len(order)} random indices, cold cache)")
    if isinstance(seq, ImageFolderSequence):
        def verify():
            for i in range(n):
                seq.decode(i)

        print(f"  verify (strict) {n / _best(verify, repeat):8.1f} fps")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--random", type=int, default=60, help="random accesses per run")
    args = p.parse_args(argv)
    data = shared_data_dir(args.shared_data, root=ROOT)
    folder = data / CAVIAR / "frames"
    video = data / CAVIAR / "EnterExitCrossingPaths1front.mpg"
    for path in (folder, video):
        if not path.exists():
            print(f"CAVIAR: nothing to measure, {absent_reason(path)}", file=sys.stderr)
            return 1
    bench("CAVIAR JPEG folder", lambda: ImageFolderSequence(folder), args.repeat, args.random)
    bench("CAVIAR MPEG video", lambda: VideoSequence(video), args.repeat, args.random)
    return 0


if __name__ == "__main__":
    sys.exit(main())
