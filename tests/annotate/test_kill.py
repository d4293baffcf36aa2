"""SIGKILL a process in the middle of many saves, many times: the annotation file is always
a valid file equal to a journalled state, and the journal still undoes."""

from __future__ import annotations

import signal
import subprocess
import sys

import numpy as np

from hmtt.annotate.journal import Journal
from hmtt.annotate.store import AnnotationStore, journal_path
from hmtt.annotations import Annotation, SequenceInfo, TargetRecord
from hmtt.datasets.formats import load_annotation
from hmtt._io import sha256_file
from hmtt.geometry import Box

CHILD = r"""
import sys
from hmtt.annotate import edits
from hmtt.annotate.store import AnnotationStore
from hmtt.geometry import Box
store = AnnotationStore(sys.argv[1], timeout=5.0).open()
print("ready", flush=True)
i = 0
while True:
    i += 1
    ann = store.annotation
    store.commit(edits.set_region(ann, i % 5, i % 200, box=Box(i % 97, 3.0, 10.0 + i % 7, 20.0)),
                 f"set-region {i % 5} {i % 200} box {i % 97} 3 {10 + i % 7} 20")
    if i % 3 == 0:
        store.undo()
"""


def test_sigkill_during_saves_never_leaves_an_invalid_file(tmp_path):
    gt = tmp_path / "GT.xml"
    records = [TargetRecord(f, t, box=Box(f, t * 10.0, 8.0, 16.0)) for f in range(200)
               for t in range(5)]
    ann = Annotation(SequenceInfo("kill", 320, 240, 25.0, 0, 200), records=tuple(records))
    AnnotationStore.create(gt, ann, command="init").close()
    rng = np.random.default_rng(6)
    kills = 0
    for _ in range(12):
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(gt)], stdout=subprocess.PIPE,
                                 text=True)
        try:
            assert child.stdout.readline().strip() == "ready"
            try:
                child.wait(timeout=float(rng.uniform(0.02, 0.4)))
            except subprocess.TimeoutExpired:
                child.send_signal(signal.SIGKILL)
                kills += 1
            child.wait()
        finally:
            child.stdout.close()
        # the file is valid and is exactly one of the journalled states
        load_annotation(gt)
        digest = sha256_file(gt)
        entries, _torn = Journal(journal_path(gt)).read()
        assert digest in {e["after"] for e in entries}
        with AnnotationStore(gt) as st:  # breaks the stale lock, repairs the journal
            assert not any("outside the tool" in r for r in st.recovered)
            assert st.entries()[-1]["after"] == sha256_file(gt)
    assert kills == 12
    # the whole history still undoes back to the initial annotation
    with AnnotationStore(gt) as st:
        from hmtt.annotate.journal import undo_stacks
        done, _ = undo_stacks(st.entries())
        st.undo(len(done))
        assert st.annotation == ann
