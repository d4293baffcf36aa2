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
