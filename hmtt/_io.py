"""Atomic file writing: a temporary file in the same folder, fsync, then rename.

A reader (or a process killed mid-write) sees either the old file or the new one, never a
partial file.

The folder of the file must exist: a missing one is a :class:`FileNotFoundError` naming it
(a mistyped output path must not leave a new folder tree behind); a path that is a folder
is an :class:`IsADirectoryError` naming it, before anything is written. Callers that write into
a folder of their own making create it themselves, or pass ``parents=True``.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_open", "sha256_file"]


def _parent(target: Path, parents: bool) -> None:
    folder = target.parent
    if parents:
        folder.mkdir(parents=True, exist_ok=True)
    elif not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise FileNotFoundError(f"cannot write {target}: the folder {folder} {what}")


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb", *,
                encoding: str | None = None, parents: bool = False) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success fsync it and rename it to ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched. The
    folder of ``path`` must exist (:class:`FileNotFoundError` naming it) unless
    ``parents`` asks to create it.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w'. Got {mode!r}.")
    target = Path(path)
    _parent(target, parents)
    if target.is_dir():  # checked before writing: os.replace would fail only at the end,
        # naming the temporary file
        raise IsADirectoryError(f"cannot write {target}: it is a folder")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        # mkstemp makes the file private (0600); a written file gets the usual 0666 & ~umask
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode, encoding=encoding if mode == "w" else None,
                       newline="" if mode == "w" else None) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        with contextlib.suppress(OSError):  # persist the rename itself
            dfd = os.open(target.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *,
                       parents: bool = False) -> None:
    """Write ``data`` to ``path`` atomically (its folder must exist unless ``parents``)."""
    with atomic_open(path, "wb", parents=parents) as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8", *,
                      parents: bool = False) -> None:
    """Write ``text`` to ``path`` atomically (no newline translation; its folder must exist
    unless ``parents``)."""
    atomic_write_bytes(path, text.encode(encoding), parents=parents)


def atomic_write_all(files, *, parents: bool = True) -> None:
    """Write several files, each atomically (``files``: path → bytes, or str written as
    UTF-8), their folders made unless ``parents`` is False. Build every output first and
    write them with this, so that a failing build leaves the earlier run's files as they
    were rather than a mix of two runs."""
    for path, data in files.items():
        atomic_write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data,
                           parents=parents)


def sha256_file(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's content."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()
