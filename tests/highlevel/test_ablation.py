"""The Table 6.7 ablation switches of HighLevelConfig each change ABT on a constructed case,
and the motion cue must support an ABT estimate that no partner can hide (§5.5.6.3).

The case: a learnt target (an upright ellipse, red top over blue bottom) on a grey
background; in the next frame it has moved right, and a red distracter patch (the target's
top colour, not moving: no foreground) lies to its left. ABT starts at the previous
position.
"""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.geometry import Ellipse
from hmtt.highlevel.appearance import ModelPool
from hmtt.highlevel.config import HighLevelConfig
from hmtt.highlevel.target_model import target_histograms
from hmtt.highlevel.tracker import HighLevelTracker, Mode, _HLT

W, H = 160, 120
TRUE_X, COPY_X = 77.0, 62.0  # the target's new centre, the look-alike's centre
GREY, RED, BLUE = (128, 128, 128), (200, 30, 30), (30, 30, 200)


def _person(img, fg, e):
    ys, xs = np.mgrid[0:H, 0:W]
    inside = e.contains(xs, ys)
    img[inside & (ys < e.cy)] = RED
    img[inside & (ys >= e.cy)] = BLUE
    if fg is not None:
        fg |= inside


def _case(background_has_red: bool = False, copy: bool = False):
    e0 = Ellipse(70.0, 60.0, 50, 20, np.pi / 2)
    first = np.full((H, W, 3), GREY, np.uint8)
    _person(first, None, e0)
    e1 = Ellipse(TRUE_X, 60.0, 50, 20, np.pi / 2)
    frame = np.full((H, W, 3), GREY, np.uint8)
    fg = np.zeros((H, W), bool)
    if copy:  # a motionless look-alike (no foreground) to the left of the start
        _person(frame, None, Ellipse(COPY_X, 60.0, 50, 20, np.pi / 2))
    else:  # a motionless patch of the target's top colour
        frame[36:60, 56:66] = RED
    _person(frame, fg, e1)
    bg = np.full((H, W, 3), GREY, np.uint8)
    if background_has_red:
        bg[30:62, 52:88] = RED  # the learnt background is red where the target was: red bins weigh less
    return e0, first, frame, fg, bg


def _abt(cfg: HighLevelConfig, *, background_has_red=False, copy=False, n_learn=3):
    e0, first, frame, fg, bg = _case(background_has_red, copy)
    t = HighLevelTracker(cfg)
    t._roi = np.ones((H, W), bool)
    t._roi_border = t._roi
    h = _HLT(1, False, e0, e0.bounding_box(), 0, pool=ModelPool(cfg.appearance))
    hists = target_histograms(first, e0, cfg=cfg.appearance)
    ratios = np.linspace(1.0, 0.0, hists.shape[0])  # a fixed ranking: features 0..5 in the pool
    h.pool.select(ratios)
    for _ in range(n_learn):  # identical updates: self-similarity distance 0
        h.pool.update({f: hists[f] for f in h.pool.features})
    t._hlts[1] = h
    t._frame = 1
    n_before = {f: m.n_updates for f, m in h.pool.models.items()}
    t._appearance_track(h, frame, fg, bg)
    return h, n_before


def test_abt_tracks_the_moving_target_with_all_cues():
    h, _ = _abt(HighLevelConfig())
    assert h.mode == Mode.ABT and h.tracked
    assert h.ellipse.cx == pytest.approx(TRUE_X, abs=1.5)
    assert h.ellipse.cy == pytest.approx(60.0, abs=1.5)


def test_motion_cues_switch_changes_the_estimate():
    with_cues, _ = _abt(HighLevelConfig(), copy=True)
    without, _ = _abt(HighLevelConfig(motion_cues=False), copy=True)
    # the foreground weighting pulls the estimate to the moving target, away from the
    # motionless look-alike; without it the estimate stays between the two
    assert with_cues.ellipse.cx == pytest.approx(TRUE_X, abs=1.5)
    assert without.ellipse.cx < with_cues.ellipse.cx - 3.0


def test_bin_weighting_switch_changes_the_estimate():
    # motion cues off to isolate the bin weighting; the learnt background is red under the
    # start position, so red bins are weighted down (eqs. 5.45-5.49) and the blue bottom
    # leads the mean-shift: a different estimate from the unweighted model
    weighted, _ = _abt(HighLevelConfig(motion_cues=False), background_has_red=True)
    plain, _ = _abt(HighLevelConfig(motion_cues=False, bin_weighting=False),
                    background_has_red=True)
    assert plain.ellipse.cx == pytest.approx(TRUE_X, abs=1.5)
    d = np.hypot(weighted.ellipse.cx - plain.ellipse.cx, weighted.ellipse.cy - plain.ellipse.cy)
    assert d > 1.0
    assert weighted.ellipse.cy > plain.ellipse.cy + 1.0  # towards the blue bottom


def test_abt_updating_switch_changes_the_models():
    on, before_on = _abt(HighLevelConfig())
    off, before_off = _abt(HighLevelConfig(abt_updating=False))
    assert on.updating and not off.updating
    assert any(m.n_updates > before_on[f] for f, m in on.pool.models.items())
    assert all(m.n_updates == before_off[f] for f, m in off.pool.models.items())


def test_the_motion_cue_must_support_an_estimate_no_partner_can_hide():
    # §5.5.6.3: the same case with no foreground at all (the target is not segmented). Alone,
    # the estimate is refused (the ABT is not confident: the target is lost). Inside the
    # box of the group it is grouped in, a partner may hide it: accepted. A partner
    # elsewhere, or an occluded flag, does not excuse an estimate in plain view.
    from hmtt.highlevel.interactions import InteractionState

    def run(partner=None, occluded=False, group_box=None):
        cfg = HighLevelConfig()
        e0, first, frame, _, bg = _case()
        t = HighLevelTracker(cfg)
        t._roi = t._roi_border = np.ones((H, W), bool)
        h = _HLT(1, False, e0, e0.bounding_box(), 0, pool=ModelPool(cfg.appearance))
        hists = target_histograms(first, e0, cfg=cfg.appearance)
        h.pool.select(np.linspace(1.0, 0.0, hists.shape[0]))
        for _ in range(3):
            h.pool.update({f: hists[f] for f in h.pool.features})
        t._hlts[1] = h
        if partner is not None:
            t._hlts[2] = _HLT(2, False, partner, partner.bounding_box(), 0)
            h.interaction = InteractionState(grouping=frozenset({2}))
        if group_box is not None:
            t._hlts[3] = _HLT(3, True, e0, group_box, 0)
            h.interaction = InteractionState(group=3, grouped_with=frozenset({2}))
        h.occluded = occluded
        t._frame = 1
        t._appearance_track(h, frame, np.zeros((H, W), bool), bg)
        return h

    from hmtt.geometry import Box

    assert not run().tracked
    assert not run(occluded=True).tracked
    away = Ellipse(20.0, 60.0, 60, 30, np.pi / 2)
    assert not run(partner=away).tracked
    assert not run(partner=away, occluded=True).tracked
    assert run(partner=away, group_box=Box(50, 20, 50, 80)).tracked  # inside its group's box
    assert not run(partner=away, group_box=Box(100, 20, 50, 80)).tracked


def test_a_target_may_be_hidden_only_inside_a_partner_or_its_group():
    from hmtt.geometry import Box
    from hmtt.highlevel.interactions import InteractionState

    t = HighLevelTracker()
    up = np.pi / 2
    h = _HLT(1, False, Ellipse(50.0, 50.0, 40, 16, up), Box(42, 30, 16, 40), 0)
    t._hlts = {1: h, 2: _HLT(2, False, Ellipse(80.0, 50.0, 40, 16, up), Box(72, 30, 16, 40), 0),
               3: _HLT(3, True, Ellipse(65.0, 50.0, 40, 40, 0.0), Box(40, 30, 50, 40), 0),
               4: _HLT(4, True, Ellipse(110.0, 50.0, 40, 40, 0.0), Box(92, 30, 26, 40), 0)}
    at = lambda x: Ellipse(x, 50.0, 40, 16, up)  # noqa: E731
    assert not t._may_be_hidden(h, at(80.0))  # no partners at all
    h.interaction = InteractionState(grouping=frozenset({2}))
    assert t._may_be_hidden(h, at(80.0)) and t._may_be_hidden(h, at(73.0))  # in 2's ellipse
    assert not t._may_be_hidden(h, at(71.0))  # 9 px left of 2's centre: outside its 8 px half-width
    h.interaction = InteractionState(group=3, grouped_with=frozenset({2}))
    # in its own group's box only: group 4's box holds x = 95, but it is not grouped there
    assert t._may_be_hidden(h, at(45.0)) and not t._may_be_hidden(h, at(95.0))
    # a group dropped this frame (its id left in the state): only the partners' ellipses
    h.interaction = InteractionState(group=99, grouped_with=frozenset({2}))
    assert not t._may_be_hidden(h, at(45.0)) and t._may_be_hidden(h, at(80.0))
