"""The edit journal kept next to an annotation file (``GT.xml`` → ``GT.xml.journal``).

One JSON object per line (JSON Lines), appended and fsynced *before* the annotation file
is replaced. Entries::

    {"v": 1, "n": 7, "op": "edit", "command": "swap 3 4 120", "t": "2026-…Z",
     "before": SHA256, "after": SHA256, "diff": {...}}

``op`` is one of

* ``init`` — the file was created by ``hmtt-annotate init`` (nothing to undo before it);
* ``base`` — an existing file was opened for editing for the first time;
* ``external`` — the file changed outside the tool since the last entry;
* ``edit`` — a command (or a whole script: ``command`` holds its lines) with ``diff``, the
  record-level difference (:func:`hmtt.annotate.codec.diff`) that undo inverts;
* ``undo`` / ``redo`` — ``ref`` is the ``n`` of the edit undone or redone.

``before``/``after`` are SHA-256 digests of the annotation file's bytes. ``init``, ``base``
and ``external`` are barriers: undo never goes past them. Entries written by this version
also hold ``format`` (the file's format, for a file whose content does not tell it) and,
when some target has no record that a per-frame format could hold, ``pending``: those
targets, which :mod:`hmtt.annotate.store` adds back while the file is the one the entry
wrote.

Robustness to a kill at any moment (see :mod:`hmtt.annotate.store`): the journal line is
written and fsynced, *then* the new file is written atomically. So after a crash either

* the last line is torn (no newline or invalid JSON): it is dropped, the file is the old one;
* the last entry's ``before`` is the file's digest: the file never got replaced, the entry
  is dropped;
* the last entry's ``after`` is the file's digest: the edit landed.

Anything else means the file was changed by another program: an ``external`` barrier is
appended.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hmtt._io import atomic_write_bytes
from hmtt.errors import AnnotationError

__all__ = ["Journal", "JOURNAL_VERSION", "BARRIERS", "undo_stacks"]

JOURNAL_VERSION = 1
BARRIERS = ("init", "base", "external")


@dataclass
class Journal:
    """Append-only JSON-lines journal at ``path``."""

    path: Path

    def read(self) -> tuple[list[dict[str, Any]], bool]:
        """``(entries, torn)``: the complete entries, and whether a torn last line (from a
        killed writer) was found and left out. A bad line elsewhere raises."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return [], False
        lines = data.split(b"\n")
        torn = False
        if lines and lines[-1] != b"":  # no newline at the end: the last write was cut
            torn = True
        body = lines[:-1]
        entries = []
        for i, line in enumerate(body, start=1):
            if not line.strip():
                continue
            try:
                e = json.loads(line)
                if not isinstance(e, dict) or "op" not in e:
                    raise ValueError("not a journal entry")
                if not (isinstance(e.get("v"), int) and e["v"] > JOURNAL_VERSION):
                    _check_entry(e)  # (a newer version is refused below, whatever it holds)
            except ValueError as exc:
                if i == len(body):  # a complete but garbled last line: also a cut write
                    torn = True
                    break
                raise AnnotationError(f"{self.path}, line {i}: corrupt journal entry ({exc}); "
                                      "move the journal away to keep editing (the annotation "
                                      "file itself is intact).") from None
            if isinstance(e.get("v"), int) and e["v"] > JOURNAL_VERSION:
                raise AnnotationError(f"{self.path}, line {i}: journal version {e['v']} is newer "
                                      f"than this hmtt reads ({JOURNAL_VERSION}); upgrade hmtt.")
            entries.append(e)
        return entries, torn

    def append(self, entry: dict[str, Any]) -> None:
        """Append one entry and fsync it."""
        line = json.dumps(entry, sort_keys=True, separators=(",", ":"), allow_nan=False)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        size = os.fstat(fd).st_size
        try:
            data = (line + "\n").encode()
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fsync(fd)
        except BaseException:
            try:  # leave no partial line behind (a full disk, an interrupt)
                os.ftruncate(fd, size)
            except OSError:
                pass
            raise
        finally:
            os.close(fd)

    def drop_last(self, n: int) -> None:
        """Remove the entry numbered ``n`` when it is the last one (a save that failed)."""
        entries, _ = self.read()
        if entries and entries[-1].get("n") == n:
            self.rewrite(entries[:-1])

    def rewrite(self, entries: list[dict[str, Any]]) -> None:
        """Replace the journal atomically (recovery only)."""
        text = "".join(json.dumps(e, sort_keys=True, separators=(",", ":"), allow_nan=False)
                       + "\n" for e in entries)
        atomic_write_bytes(self.path, text.encode())


def _check_entry(e: dict[str, Any]) -> None:
    """The keys every entry of its kind needs (ValueError naming the missing one)."""
    def need(key: str, kind: type) -> None:
        if not isinstance(e.get(key), kind) or isinstance(e.get(key), bool):
            raise ValueError(f"{e.get('op')!r} entry without a valid {key!r}")

    need("n", int)
    need("op", str)
    if e["op"] == "edit":
        need("diff", dict)
    elif e["op"] in ("undo", "redo"):
        need("ref", int)


def undo_stacks(entries: list[dict[str, Any]], where: str = "journal") -> tuple[list[int], list[int]]:
    """``(done, undone)``: the ``n`` of edits that undo would revert (last one last) and of
    those redo would re-apply (next one last), replaying the journal."""
    done: list[int] = []
    undone: list[int] = []
    for e in entries:
        op = e["op"]
        if op in BARRIERS:
            done, undone = [], []
        elif op == "edit":
            done.append(e["n"])
            undone = []
        elif op == "undo":
            if not done or done[-1] != e["ref"]:
                raise AnnotationError(f"{where}, entry {e['n']}: undo of {e['ref']} does not "
                                      "follow the edits; move the journal away to keep editing "
                                      "(the annotation file itself is intact).")
            undone.append(done.pop())
        elif op == "redo":
            if not undone or undone[-1] != e["ref"]:
                raise AnnotationError(f"{where}, entry {e['n']}: redo of {e['ref']} does not "
                                      "follow the undos; move the journal away to keep editing "
                                      "(the annotation file itself is intact).")
            done.append(undone.pop())
        else:
            raise AnnotationError(f"journal entry {e.get('n')}: unknown op {op!r}.")
    return done, undone
