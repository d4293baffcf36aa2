"""Appearance association (§5.5.8) and top-down pathways (§5.5.9) on constructed cases."""

import numpy as np
import pytest
from scipy.stats import chi2

from hmtt.highlevel.association import (AssociationConfig, Candidate, LostTracker,
                                        associate_appearance, corresponding_llt,
                                        shape_distance2, validate_group_observation)

RED = np.array([0.8, 0.2, 0.0, 0.0])
BLUE = np.array([0.0, 0.0, 0.3, 0.7])


def cand(hid, hist, shape=(60.0, 20.0, 1.57), colliding=()):
    return Candidate(hid, shape, np.diag([25.0, 9.0, 0.04]), lambda f: hist, frozenset(colliding))


def test_shape_distance_wraps_angle():
    cov = np.diag([1.0, 1.0, 0.01])
    assert shape_distance2((10, 5, 0.05), (10, 5, np.pi - 0.05), cov) == pytest.approx(1.0)


def test_identity_recovered_by_appearance():
    lost = [LostTracker(1, (58.0, 21.0, 1.6), {3: (RED, 0.05, 0.02)}),
            LostTracker(2, (61.0, 19.0, 1.5), {3: (BLUE, 0.05, 0.02)})]
    out = associate_appearance([cand(10, BLUE), cand(11, RED)], lost)
    assert out == {10: 2, 11: 1}


def test_gates_shape_appearance_collision():
    lost = [LostTracker(1, (58.0, 21.0, 1.6), {3: (RED, 0.05, 0.02)})]
    assert associate_appearance([cand(10, BLUE)], lost) == {}  # appearance gate
    assert associate_appearance([cand(10, RED, shape=(120.0, 20.0, 1.57))], lost) == {}  # shape
    assert associate_appearance([cand(10, RED, colliding={1})], lost) == {}  # collides
    assert associate_appearance([], lost) == {}


def test_validation_algorithm_6():
    # two targets under a blob that both a group LLT (2 members) and a target LLT gate
    assert validate_group_observation(2, [4, 7], {7: 2}, True) == [7]
    assert validate_group_observation(3, [4, 7], {7: 2}, True) == [4, 7]  # counts differ
    assert validate_group_observation(1, [4, 7], {7: 2}, True) == [4]  # not for the group
    assert validate_group_observation(1, [4, 7], {7: 2}, False) == [4, 7]


def test_multiple_llt_correspondence():
    S = np.diag([4.0, 4.0, 9.0, 4.0, 0.01])
    z = np.array([100.0, 50.0, 60.0, 20.0, 1.57])
    others = {1: z + [1.0, 1.0, 2.0, 0.0, 0.0], 2: z + [40.0, 0, 0, 0, 0]}
    assert corresponding_llt(z, S, others, {1: 11, 2: 12}, lambda h: 0) == 11
    assert corresponding_llt(z, S, others, {1: 11, 2: 12}, lambda h: 1) is None
    assert corresponding_llt(z, S, {2: others[2]}, {2: 12}, lambda h: 0) is None
    d2 = (1 / 4 + 1 / 4 + 4 / 9)
    assert d2 < chi2.ppf(0.99, 5)
