"""The top-down validation hook of the LLT bank (§5.5.9.1, Algorithm 6)."""

import numpy as np

from hmtt.lowlevel.tracker import LowLevelTracker


def test_not_validated_observation_creates_a_new_track_instead():
    llt = LowLevelTracker()
    z = np.array([[100.0, 80.0, 60.0, 20.0, 1.57]])
    first = llt.update(z, frame=0)
    (tid,) = first.created
    r = llt.update(z + [1.0, 0, 0, 0, 0], frame=1)
    assert r.assignment == (tid,)  # inside its gate: associated
    r = llt.update(z + [2.0, 0, 0, 0, 0], frame=2, not_validated={0: [tid]})
    assert r.assignment[0] != tid and r.created == (r.assignment[0],)
    old = next(t for t in r.tracks if t.track_id == tid)
    assert old.observation is None and old.misses == 1  # propagated with zero gain


def test_not_validated_refers_to_the_callers_observations_when_fragments_merge():
    # a refused fragment of a merged pair refuses the union for that LLT
    from hmtt.detection.blobs import blob_from_mask

    def blobs(k, parts):
        out = []
        for top, bottom in parts:
            m = np.zeros((200, 300), bool)
            m[60 + top:60 + bottom, 100 + k:120 + k] = True
            out.append(blob_from_mask(m))
        return out

    llt = LowLevelTracker()
    for k in range(15):
        r = llt.update(blobs(k, [(0, 60)]))
    (tid,) = (t.track_id for t in r.tracks)
    r = llt.update(blobs(15, [(0, 36), (44, 60)]), not_validated={1: [tid]})
    assert tid not in r.assignment  # the union was refused: both fragments start LLTs
    assert len(r.created) >= 1


def test_a_refused_fragment_is_not_explained_by_a_coasting_llt():
    from hmtt.detection.blobs import blob_from_mask

    def blob(k, rows):
        m = np.zeros((200, 300), bool)
        m[60:60 + rows, 100 + k:120 + k] = True
        return blob_from_mask(m)

    llt = LowLevelTracker()
    for k in range(15):
        r = llt.update([blob(k, 60)])
    (tid,) = (t.track_id for t in r.tracks)
    r = llt.update([blob(15, 36)])  # the torso alone: explained while the LLT coasts
    assert r.created == () and r.assignment == (tid,)
    r = llt.update([blob(16, 36)], not_validated={0: [tid]})  # refused: a new LLT
    assert len(r.created) == 1 and r.assignment == r.created
