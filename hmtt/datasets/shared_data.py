"""Where the read-only real sequences (CAVIAR, TUD-Campus, ...) live: one rule for the
benchmark suite, the tests and the ``bench/`` scripts.

The folder is, first found: a path given explicitly (``--shared-data DIR``), the environment
variable ``SHARED_DATA``, else ``shared/data`` beside the project root
(``<root>/../shared/data``). Nothing here checks that it exists: callers do, and say so
(``absent_reason``) when they skip the cases that need it.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["SHARED_DATA_ENV", "SHARED_DATA_HELP", "absent_reason", "package_root",
           "shared_data_dir"]

SHARED_DATA_ENV = "SHARED_DATA"

# --help text of every --shared-data option that follows this rule
SHARED_DATA_HELP = (f"folder of the real sequences (default: environment variable "
                    f"{SHARED_DATA_ENV}, else ../shared/data beside the checkout)")


def package_root() -> Path:
    """The folder holding the ``hmtt`` package folder.

    In a checkout (or an editable install, whose package is the checkout's) that is the
    project root. In a regular install it is ``site-packages``, beside which no
    ``shared/data`` exists.
    """
    return Path(__file__).resolve().parents[2]


def shared_data_dir(explicit: str | os.PathLike[str] | None = None, *,
                    root: str | os.PathLike[str] | None = None) -> Path:
    """The folder of the real sequences: ``explicit``, else ``$SHARED_DATA``, else
    ``<root>/../shared/data``.

    Parameters
    ----------
    explicit : path, optional
        A folder given by the user (``--shared-data DIR``); returned as given.
    root : path, optional
        The project root whose sibling ``shared/data`` is the default: what a caller knows
        best (a suite's root, the checkout a test or bench script belongs to). Default:
        :func:`package_root`, the folder holding the imported ``hmtt`` package: the
        checkout for a source or editable install; for a regular ``pip install`` (no
        checkout) it is ``site-packages`` and the default names a folder that does not
        exist, so set ``SHARED_DATA`` or pass the folder.

    Returns
    -------
    pathlib.Path
        Possibly absent (an empty ``SHARED_DATA`` counts as unset): check before use.
    """
    if explicit is not None:
        return Path(explicit)
    env = os.environ.get(SHARED_DATA_ENV)
    if env:
        return Path(env)
    base = Path(root) if root is not None else package_root()
    return base.parent / "shared" / "data"


def absent_reason(path: str | os.PathLike[str], *, option: str | None = "--shared-data DIR") -> str:
    """Why the cases needing ``path`` (inside the real data) are skipped, and how to point at
    the real data (``option`` first, when the caller has one)."""
    first = f"{option}, else " if option else ""
    return (f"{path} is absent (the real sequences: {first}environment variable "
            f"{SHARED_DATA_ENV}, else ../shared/data beside the checkout)")
