"""Frame sources, ground-truth formats and synthetic scenes (:mod:`hmtt.datasets`)."""

from __future__ import annotations

from hmtt.datasets.shared_data import shared_data_dir

__all__ = ["open_sequence", "shared_data_dir"]


def __getattr__(name: str):
    # Loaded on first use so that importing hmtt.datasets.formats does not pull in OpenCV.
    if name == "open_sequence":
        from hmtt.datasets.open import open_sequence

        return open_sequence
    raise AttributeError(f"module 'hmtt.datasets' has no attribute {name!r}")
