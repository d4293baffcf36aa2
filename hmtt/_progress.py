"""Progress bars on stderr for long work; silenced by ``--quiet``."""

from __future__ import annotations

import sys
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")

__all__ = ["progress"]


def progress(iterable: Iterable[T], *, total: int | None = None, desc: str = "",
             quiet: bool = False, unit: str = "frame") -> Iterator[T]:
    """Wrap ``iterable`` in a tqdm bar on stderr unless ``quiet``."""
    if quiet:
        yield from iterable
        return
    from tqdm import tqdm  # imported lazily: the tracking core never needs it

    yield from tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr,
                    leave=False, dynamic_ncols=True, disable=None)
