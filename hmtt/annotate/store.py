"""An annotation file on disk, edited safely: a lock, atomic saves, a journal, undo/redo.

``GT.xml`` is edited through :class:`AnnotationStore`::

    with AnnotationStore(path) as store:        # takes GT.xml.lock, recovers a crash
        ann = store.annotation
        store.commit(edits.swap(ann, 3, 4, 120), "swap 3 4 120")
        store.undo()

Files next to ``GT.xml``:

* ``GT.xml.lock`` — created with ``O_CREAT | O_EXCL``, holding ``pid host``; the owner
  also holds an ``flock`` on it, which the kernel releases when the owner dies. A lock
  whose flock is free and whose pid (same host) is not a live process is *stale* and is
  broken; any other lock raises :class:`~hmtt.errors.LockedError` naming the owner.
* ``GT.xml.journal`` — see :mod:`hmtt.annotate.journal`.

Every commit: (1) the new annotation is serialised (hmtt XML, lossless, in memory; any
other format is written to a temporary folder beside the file and read back, so the journal
describes exactly what is on disk, whatever the format holds);
(2) the journal entry is appended and fsynced; (3) the file is replaced atomically by
:func:`hmtt._io.atomic_write_bytes` (temporary file, fsync, rename, directory fsync).
A process killed at any moment leaves the old or the new valid file, and opening the
store again repairs the journal (see the journal module for the cases).

Targets waiting for a region: CAVIAR, PETS, MOTChallenge and CVAT hold a target only
through its records, so a target just added (or whose records were all deleted) cannot be
written. The entry that leaves such targets keeps them (``"pending"``, the targets as
:func:`~hmtt.annotate.codec.target_to_json` writes them), and opening the file adds them
back while the file is the one that entry wrote (its ``after`` digest): ``add-target``
then ``set-region`` works in every format, and the file's bytes stay those of its records.
An outside change of the file drops them (noted in :attr:`AnnotationStore.recovered`).
Each entry also records the file's ``"format"``, so a file whose content does not tell
it (an empty MOTChallenge file not named ``.txt``) reopens without one.
"""

from __future__ import annotations

import dataclasses

import contextlib
import datetime as _dt
import errno
import hashlib
import math
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

from hmtt._io import atomic_write_bytes, sha256_file
from hmtt.annotate.codec import (apply_diff, diff, diff_summary, invert_diff, target_from_json,
                                 target_to_json)
from hmtt.annotate.journal import JOURNAL_VERSION, Journal, undo_stacks
from hmtt.annotations import Annotation, Kind, Source, Target
from hmtt.errors import AnnotationError, LockedError

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

__all__ = ["FileLock", "AnnotationStore", "read_annotation", "JournalWarning", "journal_path",
           "lock_path", "describe_entry",
           "unsaved_summary"]

_STARTING_GRACE_S = 10.0  # an empty lock younger than this is being created, not stale


def journal_path(path: str | os.PathLike[str]) -> Path:
    return Path(str(path) + ".journal")


def lock_path(path: str | os.PathLike[str]) -> Path:
    return Path(str(path) + ".lock")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class FileLock:
    """Exclusive lock on an annotation file, as ``PATH.lock`` (see the module docstring)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.target = Path(path)
        self.path = lock_path(path)
        self._fd: int | None = None
        self._ino: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self, timeout: float = 0.0) -> None:
        """Take the lock, waiting up to ``timeout`` seconds for another owner; raises
        :class:`LockedError` naming the owner."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if self._break_stale():
                    continue
                if time.monotonic() >= deadline:
                    raise LockedError(self._owner_message()) from None
                time.sleep(0.05)
                continue
            except FileNotFoundError:
                raise AnnotationError(f"{self.target}: its folder does not exist.") from None
            except OSError as exc:
                raise AnnotationError(f"{self.target}: cannot create the lock file {self.path}: "
                                      f"{exc.strerror or exc}.") from None
            if fcntl is not None:
                # blocking: we created the file, so whoever holds its flock now is another
                # process's _break_stale looking at it for a moment (it finds the file new
                # and ownerless and lets go); a non-blocking flock failed then with EAGAIN
                fcntl.flock(fd, fcntl.LOCK_EX)
            os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
            os.fsync(fd)
            self._fd, self._ino = fd, os.fstat(fd).st_ino
            return

    def _read_owner(self) -> tuple[int | None, str | None]:
        try:
            text = self.path.read_text(errors="replace").split()
        except FileNotFoundError:
            return None, None
        if len(text) >= 2 and text[0].isdigit():
            return int(text[0]), text[1]
        return None, None

    def _owner_message(self) -> str:
        pid, host = self._read_owner()
        who = f"process {pid} on {host}" if pid is not None else "another process"
        return (f"{self.target} is being edited by {who} (lock file {self.path}); wait for "
                "it to finish, or delete the lock file if you are sure that process is gone.")

    def _break_stale(self) -> bool:
        """Remove a stale lock; True when the caller should retry creating it."""
        try:
            fd = os.open(self.path, os.O_RDWR)
        except FileNotFoundError:
            return True
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError as exc:
                    if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                        return False  # the owner is alive and holds it
                    raise
            try:
                st = os.stat(self.path)
            except FileNotFoundError:
                return True
            if st.st_ino != os.fstat(fd).st_ino:
                return True  # replaced meanwhile: look again
            pid, host = self._read_owner()
            if pid is None:
                if time.time() - st.st_mtime < _STARTING_GRACE_S:
                    return False  # its owner is still writing it
            elif host != socket.gethostname():
                return False  # cannot tell whether a process on another host lives
            elif fcntl is None and _pid_alive(pid):
                return False
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.path)
            return True
        finally:
            os.close(fd)

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            st = os.stat(self.path)
            if st.st_ino == self._ino:
                os.unlink(self.path)
        except FileNotFoundError:
            pass
        finally:
            os.close(self._fd)
            self._fd = self._ino = None

    def __enter__(self) -> "FileLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _write(path: Path, data: bytes) -> None:
    """Atomic write that keeps the file's permission bits (the temporary file of
    :mod:`hmtt._io` is created 0600); a new file gets the umask's default."""
    try:
        mode = os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        mode = _default_mode()
    atomic_write_bytes(path, data)
    with contextlib.suppress(OSError):
        os.chmod(path, mode)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _load(path: Path, fmt: str) -> Annotation:
    from hmtt.datasets.formats import load_annotation

    return load_annotation(path, format=fmt)


def _save(ann: Annotation, path: Path, fmt: str) -> list[str]:
    from hmtt.datasets.formats import save_annotation

    return list(save_annotation(ann, path, format=fmt) or [])


def _detect(path: Path, entries: list[dict[str, Any]], digest: str, *,
            option: str = "--format") -> str:
    """The format of the file at ``path``: the one the journal recorded when it wrote these
    very bytes (``after`` is their digest), else the one its content tells. Both told and
    different (a journal edited by hand) is an error: reading the file as the journal
    says would rewrite it in that format. ``option``: the command's format option, which
    the errors name."""
    from hmtt.datasets.formats import detect_format, format_names
    from hmtt.errors import FormatError

    recorded = next((e["format"] for e in reversed(entries)
                     if e.get("after") == digest and e.get("format") in format_names()), None)
    try:
        told = detect_format(path)
    except FormatError:
        told = None
    names = ", ".join(format_names())
    if recorded is None and told is None:
        raise AnnotationError(f"{path}: cannot tell its format from the content, and its journal "
                              f"does not record one; give it with {option} (one of {names}).")
    if recorded is not None and told is not None and recorded != told:
        raise AnnotationError(f"{path}: its journal records a {recorded} file, its content is "
                              f"{told}; give the format with {option} (one of {names}).")
    return recorded or told


def _pending(wanted: Annotation, saved: Annotation) -> tuple[Target, ...]:
    """The targets of ``wanted`` without any record that the file read back as ``saved``
    does not hold (a per-frame format holds a target only through its records)."""
    held = {t.key for t in saved.targets} | {r.key for r in wanted.records}
    return tuple(t for t in wanted.targets if t.key not in held)


def _check_pending_target(d: Any) -> None:
    """ValueError unless ``d`` is a target as :func:`target_to_json` writes it (a journal
    edited by hand must not become targets by coercion: ``1.7`` as 1, ``"7"`` as 7)."""
    def whole(x: Any) -> bool:
        return isinstance(x, int) and not isinstance(x, bool) and x >= 0

    if not isinstance(d, dict) or not set(d) <= {"id", "kind", "label", "members", "attrs"}:
        raise ValueError("not a target")
    if not whole(d.get("id")):
        raise ValueError(f"id must be a whole number >= 0. Got {d.get('id')!r}")
    if d.get("kind", "single") not in ("single", "group") or \
            not isinstance(d.get("label", ""), str):
        raise ValueError("bad kind or label")
    members, attributes = d.get("members", []), d.get("attrs", [])
    if not (isinstance(members, list) and all(whole(m) for m in members)):
        raise ValueError("members must be whole numbers >= 0")
    if not (isinstance(attributes, list) and all(
            isinstance(a, list) and len(a) == 2 and all(isinstance(x, str) for x in a)
            for a in attributes)):
        raise ValueError("attrs must be [name, value] text pairs")


def _pending_from(entry: dict[str, Any], where: str,
                  ann: Annotation | None = None) -> tuple[Target, ...]:
    """The targets an entry keeps (``"pending"``), checked as :func:`target_to_json`
    writes them; with ``ann``, also that a group's members are its targets or pending."""
    def bad(why: str) -> AnnotationError:
        return AnnotationError(f"{where}, entry {entry.get('n')}: bad 'pending' targets "
                               f"({why}); move the journal away to keep editing (the "
                               "annotation file itself is intact).")

    raw = entry.get("pending", [])
    try:
        if not isinstance(raw, list):
            raise ValueError("not a list")
        for d in raw:
            _check_pending_target(d)
        targets = tuple(target_from_json(d) for d in raw)
    except (KeyError, TypeError, ValueError) as exc:
        raise bad(str(exc)) from None
    keys = [t.key for t in targets]
    if len(set(keys)) != len(keys):
        raise bad("a target listed twice")
    if ann is not None:
        singles = {t.target_id for t in ann.targets + targets if t.kind.value == "single"}
        for t in targets:
            if not set(t.members) <= singles:
                raise bad(f"{t.kind.who(t.target_id)} has members that are no targets")
    return targets


def _with_pending(ann: Annotation, entry: dict[str, Any], journal: Path
                  ) -> tuple[Annotation, tuple[Target, ...]]:
    """``ann`` read from the file that ``entry`` wrote, with the targets that entry keeps
    waiting for a region (those the file does not hold), and those targets."""
    have = {t.key for t in ann.targets}
    pending = tuple(t for t in _pending_from(entry, str(journal), ann) if t.key not in have)
    return (ann.replace(targets=ann.targets + pending) if pending else ann), pending


def _markers_from_records(ann: Annotation) -> Annotation:
    """``ann`` without the CVAT outside markers of its targets (``cvat.outside``), which the
    CVAT writer completes from the records."""
    return ann.replace(targets=tuple(
        t if not any(k == "cvat.outside" for k, _ in t.attributes) else
        dataclasses.replace(t, attributes=tuple((k, v) for k, v in t.attributes
                                                if k != "cvat.outside"))
        for t in ann.targets))


_GEOMETRY_DIGITS = 6  # coordinates compared to 1e-6 px: a format's decimal round trip


def _comparable(rec):
    """``rec`` as far as a file can tell it apart: coordinates rounded to 1e-6 px,
    geometry that the rest of the record implies left out (a box's inscribed ellipse, a
    contour's bounding box and moment ellipse, an ellipse's bounding box), since a format
    that drops it loses nothing, and the confidence only of tracker-made records."""
    from hmtt.geometry import Box, Ellipse, Polygon

    def rb(b):
        return None if b is None else Box(*(round(v, _GEOMETRY_DIGITS) for v in b.xywh))

    def re(e):
        return None if e is None else Ellipse(
            round(e.cx, _GEOMETRY_DIGITS), round(e.cy, _GEOMETRY_DIGITS),
            round(e.major, _GEOMETRY_DIGITS), round(e.minor, _GEOMETRY_DIGITS),
            round(e.angle % math.pi, _GEOMETRY_DIGITS) % round(math.pi, _GEOMETRY_DIGITS))

    def rp(p):
        return Polygon(tuple((round(x, _GEOMETRY_DIGITS), round(y, _GEOMETRY_DIGITS))
                             for x, y in p.points))

    ellipse, box = rec.ellipse, rec.box
    if rec.contour is not None:
        if ellipse is not None and not rec.own_ellipse:
            ellipse = None
        if box is not None and rb(box) == rb(rec.contour.bounding_box()):
            box = None
    elif rec.mask_file is None and ellipse is not None and box is not None:
        if not rec.own_ellipse:
            ellipse = None
        elif rb(box) == rb(ellipse.bounding_box()):
            box = None
    return rec.replace(
        ellipse=re(ellipse), box=rb(box),
        # a manual record's "confidence" is a format's flag (MOT gt column 7), written with
        # a default where the record has none: only a tracker's confidence is information
        confidence=rec.confidence if rec.source == Source.TRACKER else None,
        contour=None if rec.contour is None else rp(rec.contour),
        occluded_regions=tuple(rp(p) for p in rec.occluded_regions),
        parts=tuple((n, round(x, _GEOMETRY_DIGITS), round(y, _GEOMETRY_DIGITS))
                    for n, x, y in rec.parts))


def _without_additions(saved: Annotation, wanted: Annotation) -> Annotation:
    """``saved`` without what its format added to ``wanted``: attributes (of the
    annotation, a target, a record) that ``wanted`` does not have, and the label of a
    target that had none (a first record's defaults: MOT's class column, CAVIAR's
    context and role, CVAT's label), and the names a CVAT task's label list
    (``cvat.labels``) gained. Adding is not losing."""
    def keep(a, b):  # b's attributes, less those a does not name
        names = {k for k, _ in a}
        return tuple((k, v) for k, v in b if k in names)

    targets = {t.key: t for t in wanted.targets}
    records = {(r.frame, r.kind, r.target_id): r for r in wanted.records}
    out_targets = []
    for t in saved.targets:
        w = targets.get(t.key)
        if w is not None:
            t = dataclasses.replace(t, attributes=keep(w.attributes, t.attributes),
                                    label=t.label if w.label else "")
        out_targets.append(t)
    out_records = []
    for r in saved.records:
        w = records.get((r.frame, r.kind, r.target_id))
        out_records.append(r if w is None else r.replace(
            attributes=keep(w.attributes, r.attributes)))
    attributes = keep(wanted.attributes, saved.attributes)
    had = dict(wanted.attributes).get("cvat.labels")
    if had is not None and set(had.split("\n")) <= set(
            dict(attributes).get("cvat.labels", "").split("\n")):
        # CVAT's task label list: the writer adds the names of new labels, removes none
        attributes = tuple((k, had if k == "cvat.labels" else v) for k, v in attributes)
    return saved.replace(targets=tuple(out_targets), records=tuple(out_records),
                         attributes=attributes)


def unsaved_summary(wanted: Annotation, saved: Annotation) -> str | None:
    """What of ``wanted`` a file could not keep, as :func:`diff_summary` words (None when
    it kept everything that matters): records compared by :func:`_comparable`, targets,
    events, sequence info and attributes exactly, except the CVAT outside markers of the
    targets (:func:`_markers_from_records`) and what the format only added
    (:func:`_without_additions`)."""
    if wanted == saved:
        return None
    # the outside markers a CVAT writer adds where an edit opened a gap are not a loss
    wanted, saved = _markers_from_records(wanted), _markers_from_records(saved)
    saved = _without_additions(saved, wanted)
    a = wanted.with_records(_comparable(r) for r in wanted.records)
    b = saved.with_records(_comparable(r) for r in saved.records)
    d = diff(a, b)
    return diff_summary(d) if d else None


class JournalWarning(UserWarning):
    """A journal that a command which only reads the annotation could not use (corrupt, or
    written by a newer hmtt): the file is read without it."""


def read_annotation(path: str | os.PathLike[str], format: str | None = None, *,
                    option: str = "--format") -> tuple[Annotation, tuple[Target, ...], str]:
    """An annotation file as the edit commands see it, for commands that only read it
    (``stats``, ``convert``, ``review``, ``masks``): ``(annotation, pending, format)``.

    The format is the one :class:`AnnotationStore` would use (``format``, else the one the
    journal recorded when it wrote these very bytes, else the content's), and the targets
    the journal's last entry keeps waiting for a region are added while the file is the one
    that entry wrote (``pending`` lists them). Nothing is locked or written: a journal that
    a crash left to repair is repaired by the next edit; one that cannot be read (a corrupt
    line, a newer version), which an edit refuses, is a :class:`JournalWarning`, and the file
    is read as its content says, without pending targets. ``option``: the command's format
    option, named when the format cannot be told."""
    import warnings

    p = Path(path)
    if not p.is_file():
        raise AnnotationError(f"{p}: no such annotation file.")
    journal = Journal(journal_path(p))

    def without_journal(exc: AnnotationError) -> None:  # the file itself is intact
        warnings.warn(f"{exc} {p} is read without it (no targets waiting for a region).",
                      JournalWarning, stacklevel=3)

    try:
        entries = journal.read()[0]
    except AnnotationError as exc:
        without_journal(exc)
        entries = []
    digest = sha256_file(p)
    fmt = format or _detect(p, entries, digest, option=option)
    ann = _load(p, fmt)
    if entries and entries[-1].get("after") == digest:
        try:
            ann, pending = _with_pending(ann, entries[-1], journal.path)
        except AnnotationError as exc:  # its pending list edited by hand
            without_journal(exc)
            return ann, (), fmt
        return ann, pending, fmt
    return ann, (), fmt


class AnnotationStore:
    """An annotation file opened for editing (use as a context manager).

    Parameters
    ----------
    path : path
        The annotation file (any format :mod:`hmtt.datasets.formats` reads and writes).
    format : str, optional
        Its format; detected from the content when None, and kept when saving.
    timeout : float
        Seconds to wait for another editor's lock before :class:`LockedError`.
    """

    def __init__(self, path: str | os.PathLike[str], *, format: str | None = None,
                 timeout: float = 0.0) -> None:
        self.path = Path(path)
        self.format = format
        self.timeout = timeout
        self.lock = FileLock(self.path)
        self.journal = Journal(journal_path(self.path))
        self._ann: Annotation | None = None
        self._digest: str | None = None
        self.last_losses: list[str] = []
        self.last_unsaved: str | None = None
        self.last_noop = False
        self.recovered: list[str] = []
        self.pending: tuple[Target, ...] = ()  # targets waiting for a region (journal-kept)

    # ------------------------------------------------------------------ lifecycle
    @classmethod
    def create(cls, path: str | os.PathLike[str], ann: Annotation, *, command: str,
               format: str | None = None, overwrite: bool = False) -> "AnnotationStore":
        """Write a new annotation file with a fresh journal (``init`` entry) and return
        the store, open and locked."""
        p = Path(path)
        store = cls(p, format=format)
        store.lock.acquire()
        try:
            if p.exists() and not overwrite:
                raise AnnotationError(f"{p} exists; use --force to replace it.")
            if store.format is None:
                from hmtt.datasets.formats import output_format

                store.format = output_format(p)
            canonical, data, losses, pending = store._serialise(ann)
            digest = hashlib.sha256(data).hexdigest()
            store.journal.rewrite([store._stamp({"v": JOURNAL_VERSION, "n": 1, "op": "init",
                                                 "command": command, "t": _now(),
                                                 "after": digest}, pending)])
            _write(p, data)
            store._ann, store._digest, store.last_losses = canonical, digest, losses
            store.pending = pending
        except BaseException:
            store.lock.release()
            raise
        return store

    def open(self) -> "AnnotationStore":
        """Take the lock, load the file and repair the journal after a crash."""
        if not self.lock.held:
            self.lock.acquire(self.timeout)
        try:
            if not self.path.is_file():
                raise AnnotationError(f"{self.path}: no such annotation file (create one with "
                                      "hmtt-annotate init).")
            self._cleanup_pending()
            self._digest = sha256_file(self.path)
            if self.format is None:
                self.format = _detect(self.path, self.journal.read()[0], self._digest)
            self._ann = _load(self.path, self.format)
            self._recover()
        except BaseException:
            self.lock.release()
            raise
        return self

    def close(self) -> None:
        self.lock.release()

    def __enter__(self) -> "AnnotationStore":
        if self._ann is None:
            self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ state
    @property
    def annotation(self) -> Annotation:
        if self._ann is None:
            raise AnnotationError(f"{self.path}: the store is not open.")
        return self._ann

    def entries(self) -> list[dict[str, Any]]:
        return self.journal.read()[0]

    def _cleanup_pending(self) -> None:
        prefix = f".{self.path.name}."
        for p in self.path.parent.glob(prefix + "*"):
            # ours: .GT.xml.pending.XXXX folders; hmtt._io: .GT.xml.XXXX.tmp files
            if p.name.startswith(prefix + "pending.") and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            elif p.name.endswith(".tmp") and p.is_file():
                with contextlib.suppress(OSError):
                    p.unlink()

    def _recover(self) -> None:
        entries, torn = self.journal.read()
        changed = torn
        if torn:
            self.recovered.append("dropped a journal line cut by a crash")
        if entries and entries[-1].get("after") != self._digest \
                and entries[-1].get("before") == self._digest:
            dropped = entries.pop()
            changed = True
            self.recovered.append(f"dropped journal entry {dropped['n']} "
                                  f"({dropped.get('command', dropped['op'])}): the file was "
                                  "never replaced")
        if changed:
            self.journal.rewrite(entries)
        if not entries:
            self.journal.append(self._stamp({"v": JOURNAL_VERSION, "n": 1, "op": "base",
                                             "command": f"open {self.path.name}", "t": _now(),
                                             "after": self._digest}))
        elif entries[-1].get("after") != self._digest:
            try:  # dropped: the file is no longer the one they were kept for
                lost = [t.kind.who(t.target_id)
                        for t in _pending_from(entries[-1], str(self.journal.path))]
            except AnnotationError:  # unreadable (edited by hand), dropped all the same
                lost = ["those its journal lists, unreadably"]
            self.journal.append(self._stamp({"v": JOURNAL_VERSION, "n": entries[-1]["n"] + 1,
                                             "op": "external",
                                             "command": "changed outside hmtt-annotate",
                                             "t": _now(), "before": entries[-1].get("after"),
                                             "after": self._digest}))
            self.recovered.append("the file changed outside the tool: undo stops here")
            if lost:
                self.recovered.append("dropped the target(s) still waiting for a region ("
                                      + ", ".join(lost) + "): add them again")
        else:  # the file is the one the last entry wrote: its targets without records too
            self._ann, self.pending = _with_pending(self._ann, entries[-1], self.journal.path)

    def _serialise(self, ann: Annotation
                   ) -> tuple[Annotation, bytes, list[str], tuple[Target, ...]]:
        """``(canonical annotation, bytes, losses, pending)``: ``ann`` as the store's format
        holds it, with the targets that wait for a region (``pending``, :func:`_pending`:
        the journal keeps them).

        hmtt XML is lossless (exact float round trip), so its bytes are made in memory and
        ``ann`` is already canonical; any other format is written into a temporary folder
        beside the file and read back."""
        if self.format == "hmtt":
            from hmtt.datasets.formats.hmtt_xml import to_bytes

            return ann, to_bytes(ann), [], ()
        tmpdir = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.pending.",
                                       dir=self.path.parent))
        try:
            tmp = tmpdir / self.path.name
            losses = _save(ann, tmp, self.format)
            data = tmp.read_bytes()
            canonical = _load(tmp, self.format)
        finally:
            shutil.rmtree(tmpdir, ignore_errors=True)
        from hmtt.datasets.formats import FORMATS

        # a group waits for a region only where a record could hold it (CAVIAR); in a
        # format without groups it is a loss like any other (the edit changes nothing)
        pending = tuple(t for t in _pending(ann, canonical)
                        if t.kind == Kind.SINGLE or FORMATS[self.format].groups)
        if pending:
            from hmtt.datasets.formats._common import recordless_targets

            # not lost: the journal keeps them (see the module docstring); only the other
            # targets without a record (a group in a format without groups) are lost
            waiting = {t.key for t in pending}
            whole = set(recordless_targets(ann))
            losses = [x for x in losses if x not in whole] + recordless_targets(
                ann.replace(targets=tuple(t for t in ann.targets if t.key not in waiting)))
            canonical = canonical.replace(targets=canonical.targets + pending)
        return canonical, data, losses, pending

    def _stamp(self, entry: dict[str, Any], pending: tuple[Target, ...] = ()) -> dict[str, Any]:
        """``entry`` with the file's format and the targets waiting for a region."""
        entry["format"] = self.format
        if pending:
            entry["pending"] = [target_to_json(t) for t in pending]
        return entry

    # ------------------------------------------------------------------ editing
    def commit(self, new: Annotation, command: str, *, op: str = "edit",
               ref: int | None = None) -> Annotation:
        """Save ``new`` as the next state (journalled, then atomically written); returns
        the annotation as it reads back from the file. When the format could not hold all
        of ``new``, :attr:`last_unsaved` summarises the difference (else None; geometry
        that only repeats the rest, like a box's inscribed ellipse, is not counted: see
        :func:`unsaved_summary`). An edit that changes nothing once saved is neither
        journalled nor written: :attr:`last_noop` says so."""
        old = self.annotation
        try:
            now = sha256_file(self.path)
        except OSError as exc:
            raise AnnotationError(f"{self.path}: cannot read it back before saving "
                                  f"({exc.strerror or exc}); nothing was saved.") from None
        if now != self._digest:  # another program wrote it while this command ran
            raise AnnotationError(f"{self.path}: changed by another program while this command "
                                  "ran; nothing was saved, the other program's version is kept "
                                  "(run the command again: that change becomes a barrier undo "
                                  "does not cross).")
        canonical, data, losses, pending = self._serialise(new)
        # what the file's format could not keep of this edit (e.g. ellipses in CAVIAR)
        self.last_unsaved = unsaved_summary(new, canonical) if op == "edit" else None
        # the no-change check is against the file as it reads now (accepting CVAT's
        # interpolated polygons changes the file, though not the state as written), and an
        # edit that changes nothing at all rewrites nothing
        if op == "edit" and (not diff(old, new) or not diff(old, canonical)):
            # nothing changes once saved (interpolate with nothing to fill, a point the
            # format does not keep): no journal entry, so undo never spends a step on it
            self.last_losses, self.last_noop = losses, True
            return canonical
        self.last_noop = False
        entries = self.entries()
        start = old
        if op == "edit" and self.format != "hmtt" and entries \
                and entries[-1]["op"] in ("base", "external"):
            # a file not written by this tool may read back otherwise once written (CVAT's
            # interpolated polygons become keyframes): the entry starts from the state as
            # written, which undo restores, so that redo finds what the entry removes
            start = self._serialise(old)[0]
        digest = hashlib.sha256(data).hexdigest()
        n = entries[-1]["n"] + 1 if entries else 1
        entry: dict[str, Any] = self._stamp({"v": JOURNAL_VERSION, "n": n, "op": op,
                                             "command": command, "t": _now(),
                                             "before": self._digest, "after": digest}, pending)
        if op == "edit":
            entry["diff"] = diff(start, canonical)
        else:
            entry["ref"] = ref
        try:
            self.journal.append(entry)   # (2) journalled first ...
        except OSError as exc:
            raise AnnotationError(f"{self.journal.path}: cannot write the journal "
                                  f"({exc.strerror or exc}); nothing was changed.") from None
        try:
            _write(self.path, data)  # (3) ... then the file is replaced
        except OSError as exc:
            try:
                self.journal.drop_last(n)
            except OSError:
                pass  # the next open drops it: its 'before' digest is the file's
            raise AnnotationError(f"{self.path}: cannot save ({exc.strerror or exc}); the file "
                                  "is unchanged.") from None
        self._ann, self._digest, self.last_losses = canonical, digest, losses
        self.pending = pending
        return canonical

    def edit(self, fn: Callable[[Annotation], Annotation], command: str) -> Annotation:
        """Apply a pure edit ``fn`` and commit it under the text ``command``."""
        return self.commit(fn(self.annotation), command)

    def undo(self, steps: int = 1) -> list[dict[str, Any]]:
        """Undo the last ``steps`` edits; returns the entries undone. Fewer than ``steps``
        available: :class:`AnnotationError` before anything changes."""
        self._check_steps(steps, undo=True)
        return [self._step(undo=True) for _ in range(steps)]

    def redo(self, steps: int = 1) -> list[dict[str, Any]]:
        """Redo the last ``steps`` undone edits; returns the entries redone (all or none,
        as :meth:`undo`)."""
        self._check_steps(steps, undo=False)
        return [self._step(undo=False) for _ in range(steps)]

    def _check_steps(self, steps: int, *, undo: bool) -> None:
        what = "undo" if undo else "redo"
        if steps < 1:
            raise AnnotationError(f"the number of steps to {what} must be >= 1. Got {steps}.")
        done, undone = undo_stacks(self.entries(), str(self.journal.path))
        available = len(done if undo else undone)
        if available and steps > available:
            raise AnnotationError(f"{self.path}: {steps} steps to {what} asked, only "
                                  f"{available} can be; nothing was changed.")

    def _step(self, *, undo: bool) -> dict[str, Any]:
        entries = self.entries()
        done, undone = undo_stacks(entries, str(self.journal.path))
        stack = done if undo else undone
        if not stack:
            last_barrier = next((e for e in reversed(entries)
                                 if e["op"] in ("init", "base", "external")), None)
            since = entries[entries.index(last_barrier) + 1:] if last_barrier else entries
            if not undo and any(e["op"] == "undo" for e in since):
                why = " (an edit since the last undo cleared what could be redone)"
            else:
                why = "" if last_barrier is None else (
                    f" (the journal starts over at entry {last_barrier['n']}: "
                    f"{last_barrier.get('command', last_barrier['op'])})")
            raise AnnotationError(f"{self.path}: nothing to {'undo' if undo else 'redo'}{why}.")
        k = stack[-1]
        target = next(e for e in entries if e["n"] == k)
        d = invert_diff(target["diff"]) if undo else target["diff"]
        try:
            new = apply_diff(self.annotation, d)
        except AnnotationError as exc:
            raise AnnotationError(f"{self.path}: cannot {'undo' if undo else 'redo'} entry {k}: "
                                  f"{exc}") from None
        self.commit(new, target["command"], op="undo" if undo else "redo", ref=k)
        return target


def describe_entry(e: dict[str, Any]) -> str:
    """One line of ``hmtt-annotate log``."""
    op = e["op"]
    cmd = e.get("command", "")
    first = cmd.splitlines()[0] if cmd else ""
    more = f" (+{len(cmd.splitlines()) - 1} lines)" if cmd.count("\n") else ""
    if op in ("undo", "redo"):
        return f"{e['n']:>4}  {op:<8} entry {e['ref']}: {first}{more}"
    return f"{e['n']:>4}  {op:<8} {first}{more}"

