"""Helpers shared by test modules (importable as ``_shared``: pyproject puts tests/ on the
path). Fixtures live in conftest.py; plain functions and constants live here, because several
conftest.py files exist and ``from _shared import …`` would pick whichever loaded first."""

from __future__ import annotations

from pathlib import Path

import pytest

from hmtt.datasets.shared_data import shared_data_dir

ROOT = Path(__file__).resolve().parents[1]
# the real sequences: $SHARED_DATA, else ../shared/data beside this checkout
SHARED_DATA = shared_data_dir(root=ROOT)


def write_video(path: Path, n: int, size=(64, 48), fps=10.0, *, cut: float | None = None):
    """Write an MJPG AVI of ``n`` frames whose mean brightness is distinct and return the
    RGB frames; with ``cut``, keep only that fraction of the file's bytes (a truncated
    video whose container still announces ``n`` frames)."""
    import cv2
    import numpy as np

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    assert writer.isOpened()
    frames = []
    for i in range(n):
        rgb = np.zeros((size[1], size[0], 3), np.uint8)
        rgb[...] = (8 * i % 256, 100, 255 - 8 * i % 256)
        cv2.rectangle(rgb, (2 * i % size[0], 5), (2 * i % size[0] + 8, 20), (255, 255, 255), -1)
        frames.append(rgb)
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()
    if cut is not None:
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * cut)])
    return frames


def require(path: Path) -> Path:
    """Skip the calling test when ``path`` (inside the shared data) does not exist."""
    if not path.exists():
        pytest.skip(f"shared data file missing: {path}")
    return path


def never(what: str):
    """A stand-in for a step that must not run: it fails the test with ``what``."""
    def call(*args, **kwargs):
        raise AssertionError(what)
    return call


def file_in_the_way(tmp_path: Path) -> tuple[Path, tuple[Path, Path]]:
    """A file ``afile`` (holding "keep") and the two --out folders it blocks: itself and a
    folder under it."""
    afile = tmp_path / "afile"
    afile.write_text("keep")
    return afile, (afile, afile / "sub")


def write_previous(out: Path, names) -> dict[str, bytes]:
    """Files of an earlier run under ``out`` (each holding "previous NAME"), returned as
    name → bytes to compare with afterwards."""
    previous = {n: f"previous {n}\n".encode() for n in names}
    for n, data in previous.items():
        (out / n).parent.mkdir(parents=True, exist_ok=True)
        (out / n).write_bytes(data)
    return previous
