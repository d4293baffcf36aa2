"""Scene events and occlusion inference (§5.5.7.2–3) rule by rule."""

import numpy as np

from hmtt.geometry import Mask
from hmtt.highlevel.scene import (SceneConfig, SceneStatus, next_scene_status, occlusion_status,
                                  region_fractions)

S = SceneStatus


def test_region_fractions():
    roi = np.zeros((20, 20), bool)
    roi[:, :10] = True
    border = np.zeros((20, 20), bool)
    border[:, :12] = True
    target = Mask(8, 0, np.ones((2, 6), bool))  # columns 8..13: 2 in ROI, 4 in ROI+border
    assert region_fractions(target, roi, border) == (2 / 6, 4 / 6)
    assert region_fractions(Mask(18, 0, np.ones((1, 4), bool)), roi, border) == (0.0, 0.0)
    # a target sticking out above and left of the image: 2x2 of its 3x4 pixels are inside
    assert region_fractions(Mask(-2, -1, np.ones((3, 4), bool)), roi, border) == (4 / 12, 4 / 12)
    assert region_fractions(Mask(25, 3, np.ones((2, 2), bool)), roi, border) == (0.0, 0.0)


def test_scene_status_lifecycle():
    assert next_scene_status(None, 0.3, 0.8) == S.ENTERING
    assert next_scene_status(None, 1.0, 1.0) == S.INSIDE
    assert next_scene_status(None, 0.5, 1.0, from_split=True) == S.APPEARING
    assert next_scene_status(S.ENTERING, 0.9, 1.0) == S.ENTERING
    assert next_scene_status(S.ENTERING, 1.0, 1.0) == S.INSIDE
    cfg = SceneConfig(appearing_frames=3)
    assert next_scene_status(S.APPEARING, 1.0, 1.0, confident_updates=2, cfg=cfg) == S.APPEARING
    assert next_scene_status(S.APPEARING, 1.0, 1.0, confident_updates=3, cfg=cfg) == S.INSIDE
    assert next_scene_status(S.INSIDE, 0.9, 1.0) == S.INSIDE  # still within the border
    assert next_scene_status(S.INSIDE, 0.5, 0.7) == S.EXITING
    assert next_scene_status(S.EXITING, 1.0, 1.0) == S.INSIDE  # came back
    assert next_scene_status(S.EXITING, 0.0, 0.0) == S.REMOVED
    assert next_scene_status(S.EXITING, 0.2, 0.6, low_confidence_abt=True) == S.REMOVED


def test_occlusion_inference_and_hysteresis():
    cfg = SceneConfig(significant_collision=0.1, likelihood_fall=2.0, min_sigma=0.0)
    # significant collision and a fall beyond μ + 2σ = 0.2
    assert occlusion_status(False, 0.3, 0.25, 0.1, 0.05, can_update=False, cfg=cfg)
    assert not occlusion_status(False, 0.05, 0.25, 0.1, 0.05, can_update=False, cfg=cfg)
    assert not occlusion_status(False, 0.3, 0.15, 0.1, 0.05, can_update=True, cfg=cfg)
    # holds while ambiguous: collision gone but likelihood still low
    assert occlusion_status(True, 0.0, 0.3, 0.1, 0.05, can_update=False, cfg=cfg)
    assert occlusion_status(True, 0.3, 0.1, 0.1, 0.05, can_update=True, cfg=cfg)
    assert not occlusion_status(True, 0.0, 0.1, 0.1, 0.05, can_update=True, cfg=cfg)


def test_thin_ellipse_inside_the_image_is_not_exiting():
    # a far person, 34 x 6 px: its rasterised pixels fall ~5 % short of π·a·b, which read as
    # "sticks out of the image" and fired a spurious exiting event (CAVIAR frame 147)
    from hmtt.geometry import Ellipse
    from hmtt.highlevel.tracker import HighLevelTracker

    roi = np.ones((288, 384), bool)
    t = HighLevelTracker(roi=roi)
    e = Ellipse(203.443, 102.811, 34.109, 6.820, 1.5789)  # HLT 2 there
    m = e.to_mask(384, 288)
    assert m.area < 0.97 * e.area  # the discretisation shortfall the old rule tripped on
    assert t._fractions(e, m) == (1.0, 1.0)
    # its box 1 px over the left border, 175 of its 177 raster pixels inside (98.9 %, over
    # the 97 % of "sticks out"), 175 < 0.97 π·a·b: inside too
    edge = Ellipse(2.4, 102.811, 34.109, 6.820, 1.5789)
    shifted = Ellipse(12.4, 102.811, 34.109, 6.820, 1.5789)  # 10 px right: same sampling
    assert edge.bounding_box().x < 0
    assert (edge.to_mask(384, 288).area, shifted.to_mask(384, 288).area) == (175, 177)
    assert 175 < 0.97 * edge.area
    silhouette = Mask(3, 90, np.ones((20, 4), bool))  # not touching the border itself
    assert t._fractions(edge, silhouette) == (1.0, 1.0)
    # an ellipse half out of the image still counts as partly outside
    out = Ellipse(2.0, 100.0, 34.0, 6.0, 0.0)
    assert t._fractions(out, out.to_mask(384, 288))[1] < 0.7
