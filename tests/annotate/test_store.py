"""Annotation store: lock, journal, undo/redo, crash recovery (hmtt XML files)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from hmtt.annotate import edits
from hmtt.annotate.codec import annotation_from_json, annotation_to_json, apply_diff, diff, invert_diff
from hmtt.annotate.journal import Journal, undo_stacks
from hmtt.annotate.store import AnnotationStore, FileLock, journal_path, lock_path
from hmtt.datasets.formats import load_annotation
from hmtt.errors import AnnotationError, LockedError


def test_json_codec_and_diff_roundtrip(small):
    a2 = edits.set_part(edits.set_occluded(small, 1, (2, 3), regions=[
        __import__("hmtt.geometry", fromlist=["Polygon"]).Polygon(((0, 0), (1, 0), (1, 1)))]),
        1, 2, "head", 1.5, 2.25)
    a2 = edits.set_attribute(edits.swap(a2, 1, 2, 5), "k", "v", target_id=2)
    assert annotation_from_json(json.loads(json.dumps(annotation_to_json(a2)))) == a2
    d = json.loads(json.dumps(diff(small, a2)))
    assert apply_diff(small, d) == a2
    assert apply_diff(a2, invert_diff(d)) == small
    with pytest.raises(AnnotationError, match="does not match"):
        apply_diff(small, invert_diff(d))


def test_commit_undo_redo_log(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init test") as st:
        st.commit(edits.swap(st.annotation, 1, 2, 6), "swap 1 2 6")
        st.commit(edits.relabel(st.annotation, 2, "kid"), "relabel 2 kid")
        assert load_annotation(gt).target(2).label == "kid"
        st.undo()
        assert load_annotation(gt) == edits.swap(small, 1, 2, 6)
        st.undo()
        assert load_annotation(gt) == small
        with pytest.raises(AnnotationError, match="nothing to undo .*entry 1: init test"):
            st.undo()
        st.redo()
        assert load_annotation(gt) == edits.swap(small, 1, 2, 6)
        st.commit(edits.delete_records(st.annotation, 1, (0, 0)), "delete 1 0")
        with pytest.raises(AnnotationError, match="nothing to redo"):
            st.redo()                     # a new edit clears the redo stack
    entries = Journal(journal_path(gt)).read()[0]
    assert [(e["op"], e.get("ref")) for e in entries] == [
        ("init", None), ("edit", None), ("edit", None), ("undo", 3), ("undo", 2), ("redo", 2),
        ("edit", None)]
    assert undo_stacks(entries) == ([2, 7], [])
    # every entry's after digest chains into the next entry's before digest
    for a, b in zip(entries, entries[1:]):
        assert a["after"] == b["before"]
    assert not lock_path(gt).exists()


def test_lock_excludes_a_second_editor_and_breaks_stale_locks(small, tmp_path):
    gt = tmp_path / "GT.xml"
    AnnotationStore.create(gt, small, command="init").close()
    with AnnotationStore(gt):
        with pytest.raises(LockedError, match=f"process {os.getpid()} on"):
            AnnotationStore(gt).open()
    # a lock left by a dead process (same host) is stale
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    lock_path(gt).write_text(f"{dead} {socket.gethostname()}\n")
    with AnnotationStore(gt) as st:
        assert st.annotation == small
    # a lock held by a live process in another interpreter is respected
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from hmtt.annotate.store import FileLock; "
        f"l = FileLock({str(gt)!r}); l.acquire(); print('ok', flush=True); time.sleep(30)")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ok"
        with pytest.raises(LockedError, match=f"process {holder.pid}"):
            FileLock(gt).acquire(timeout=0.2)
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    lock = FileLock(gt)
    lock.acquire()  # its flock died with it: stale, broken
    assert lock_path(gt).read_text().split()[0] == str(os.getpid())
    lock.release()


def test_recovery_after_a_crash_between_journal_and_file(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        st.commit(edits.relabel(st.annotation, 1, "a"), "relabel 1 a")
    j = Journal(journal_path(gt))
    entries, _ = j.read()
    # simulate: a journal entry written, the file never replaced
    ghost = dict(entries[-1], n=3, before=entries[-1]["after"], after="0" * 64,
                 command="relabel 1 b")
    j.append(ghost)
    # and a torn line after it
    with open(journal_path(gt), "ab") as fh:
        fh.write(b'{"v":1,"n":4,"op":"ed')
    with AnnotationStore(gt) as st:
        assert st.annotation.target(1).label == "a"
        assert len(st.recovered) == 2
        assert [e["n"] for e in st.entries()] == [1, 2]
        st.undo()
        assert st.annotation == small


def test_external_change_is_a_barrier(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        st.commit(edits.relabel(st.annotation, 1, "a"), "relabel 1 a")
    from hmtt.datasets.formats import save_annotation
    save_annotation(edits.relabel(small, 1, "z"), gt)
    with AnnotationStore(gt) as st:
        assert st.entries()[-1]["op"] == "external"
        with pytest.raises(AnnotationError, match="nothing to undo"):
            st.undo()


def test_corrupt_journal_middle_line_is_reported(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        st.commit(edits.relabel(st.annotation, 1, "a"), "relabel 1 a")
    lines = journal_path(gt).read_bytes().split(b"\n")
    journal_path(gt).write_bytes(b"\n".join([b"garbage"] + lines[1:]))
    with pytest.raises(AnnotationError, match="line 1: corrupt journal entry"):
        AnnotationStore(gt).open()
    assert not lock_path(gt).exists()  # a failed open releases the lock


def test_a_failed_save_leaves_file_and_journal_as_they_were(small, tmp_path, monkeypatch):
    import hmtt.annotate.store as store_mod

    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        before = gt.read_bytes()
        entries = st.entries()

        def full_disk(path, data):  # noqa: ARG001
            raise OSError(28, "No space left on device")

        monkeypatch.setattr(store_mod, "atomic_write_bytes", full_disk)
        with pytest.raises(AnnotationError, match="cannot save .No space left on device.; the "
                                                  "file is unchanged"):
            st.commit(edits.relabel(st.annotation, 1, "x"), "relabel 1 x")
        assert gt.read_bytes() == before and st.entries() == entries
        monkeypatch.undo()
        st.commit(edits.relabel(st.annotation, 1, "y"), "relabel 1 y")
        st.undo()
        assert load_annotation(gt) == small


def test_only_one_of_several_processes_gets_the_lock(small, tmp_path):
    """Four processes try at the same moment; the winner holds the lock until all have
    answered, so exactly one gets it whatever the start-up delays."""
    import time

    gt = tmp_path / "GT.xml"
    AnnotationStore.create(gt, small, command="init").close()
    release = tmp_path / "release"
    code = ("import os, sys, time; from hmtt.annotate.store import FileLock\n"
            "from hmtt.errors import LockedError\n"
            "l = FileLock(sys.argv[1])\n"
            "time.sleep(max(0.0, float(sys.argv[2]) - time.time()))\n"
            "try:\n    l.acquire(); print('got', flush=True)\n"
            "except LockedError:\n    print('locked', flush=True); sys.exit(0)\n"
            "while not os.path.exists(sys.argv[3]):\n    time.sleep(0.02)\n"
            "l.release()\n")
    start = time.time() + 1.5
    procs = [subprocess.Popen([sys.executable, "-c", code, str(gt), str(start), str(release)],
                              stdout=subprocess.PIPE, text=True) for _ in range(4)]
    try:
        outs = [p.stdout.readline().strip() for p in procs]
    finally:
        release.touch()
        for p in procs:
            p.wait(timeout=30)
            p.stdout.close()
    assert sorted(outs) == ["got", "locked", "locked", "locked"]
    assert not lock_path(gt).exists()


@pytest.mark.skipif(sys.platform == "win32", reason="flock is POSIX")
def test_the_creator_waits_for_a_process_that_looks_at_its_new_lock_file(small, tmp_path,
                                                                        monkeypatch):
    # the race behind a flaky test_only_one_of_several_processes_gets_the_lock: between
    # creating the lock file and flocking it, another process's stale-lock check holds the
    # flock for a moment. The creator must wait for it, not fail with BlockingIOError
    import fcntl
    import threading

    gt = tmp_path / "GT.xml"
    AnnotationStore.create(gt, small, command="init").close()
    real_open = os.open
    held = []

    def open_then_someone_looks(path, flags, *mode):
        fd = real_open(path, flags, *mode)
        if flags & os.O_EXCL and not held:
            other = real_open(path, os.O_RDWR)
            fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
            held.append(other)
            threading.Timer(0.3, os.close, (other,)).start()  # it lets go
        return fd

    monkeypatch.setattr(os, "open", open_then_someone_looks)
    lock = FileLock(gt)
    lock.acquire()
    monkeypatch.undo()
    assert held and lock.held
    lock.release()
    assert not lock_path(gt).exists()


def test_edits_keep_the_file_permissions(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        os.chmod(gt, 0o640)
        st.commit(edits.relabel(st.annotation, 1, "x"), "relabel 1 x")
    assert os.stat(gt).st_mode & 0o777 == 0o640


def test_a_newer_journal_is_refused(small, tmp_path):
    gt = tmp_path / "GT.xml"
    AnnotationStore.create(gt, small, command="init").close()
    Journal(journal_path(gt)).append({"v": 99, "n": 2, "op": "edit"})
    with pytest.raises(AnnotationError, match="journal version 99 is newer"):
        AnnotationStore(gt).open()


def test_undo_more_steps_than_there_are_changes_nothing(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        for k in range(2):
            st.commit(edits.relabel(st.annotation, 1, f"x{k}"), f"relabel 1 x{k}")
        before, n_entries = gt.read_bytes(), len(st.entries())
        with pytest.raises(AnnotationError, match="3 steps to undo asked, only 2 can be"):
            st.undo(3)
        assert gt.read_bytes() == before and len(st.entries()) == n_entries
        st.undo(2)
        with pytest.raises(AnnotationError, match="must be >= 1"):
            st.redo(0)
        st.commit(edits.relabel(st.annotation, 1, "y"), "relabel 1 y")
        with pytest.raises(AnnotationError, match="an edit since the last undo cleared"):
            st.redo()


def test_a_change_by_another_program_during_a_command_is_not_overwritten(small, tmp_path):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        theirs = gt.read_bytes().replace(b'version="1"', b'version="1" ', 1)
        gt.write_bytes(theirs)  # written while this store had the file open
        with pytest.raises(AnnotationError, match="changed by another program"):
            st.commit(edits.relabel(st.annotation, 1, "x"), "relabel 1 x")
        assert gt.read_bytes() == theirs and [e["op"] for e in st.entries()] == ["init"]
    with AnnotationStore(gt) as st:  # reopened: the change is a barrier, then edits go on
        assert [e["op"] for e in st.entries()] == ["init", "external"]
        st.commit(edits.relabel(st.annotation, 1, "x"), "relabel 1 x")


@pytest.mark.parametrize("drop", ["n", "diff"])
def test_a_journal_entry_missing_a_key_names_the_journal_and_line(small, tmp_path, drop):
    gt = tmp_path / "GT.xml"
    with AnnotationStore.create(gt, small, command="init") as st:
        st.commit(edits.relabel(st.annotation, 1, "x"), "relabel 1 x")
        st.commit(edits.relabel(st.annotation, 1, "y"), "relabel 1 y")
    jp = journal_path(gt)
    lines = jp.read_text().splitlines()
    e = json.loads(lines[1])
    del e[drop]
    lines[1] = json.dumps(e)
    jp.write_text("\n".join(lines) + "\n")
    with pytest.raises(AnnotationError, match=rf"line 2: corrupt journal entry .*'{drop}'"):
        AnnotationStore(gt).open()
