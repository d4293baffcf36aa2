"""Geometry: conversions and overlaps against hand-computed values and properties."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hmtt.geometry import (Box, Ellipse, Mask, Polygon, ellipse_from_mask, ellipse_from_moments,
                           iou_box, iou_boxes, iou_ellipse, iou_ellipses, iou_mask)


def test_box_conversions():
    b = Box.from_centre(10, 20, 4, 6)
    assert b.xywh == (8.0, 17.0, 4.0, 6.0)
    assert b.xyxy == (8.0, 17.0, 12.0, 23.0)
    assert b.centre == (10.0, 20.0)
    assert Box.from_xyxy(*b.xyxy) == b
    e = b.to_ellipse()
    assert (e.major, e.minor, e.angle) == (6.0, 4.0, math.pi / 2)
    assert b.clip(11, 100) == Box(8.0, 17.0, 3.0, 6.0)
    # contains: edges included (x in [8, 12], y in [17, 23])
    assert b.contains(8, 17) and b.contains(12, 23) and b.contains(10.5, 20)
    assert not b.contains(7.99, 20) and not b.contains(10, 23.01)


def test_box_rejects_negative_and_nan():
    with pytest.raises(ValueError, match="w >= 0"):
        Box(0, 0, -1, 2)
    with pytest.raises(ValueError, match="finite"):
        Box(float("nan"), 0, 1, 1)


def test_iou_boxes_hand_computed():
    # overlap 5x5=25, union 100+100-25=175
    m = iou_boxes([[0, 0, 10, 10]], [[5, 5, 10, 10], [20, 20, 1, 1], [0, 0, 10, 10]])
    np.testing.assert_allclose(m, [[25 / 175, 0.0, 1.0]])
    assert iou_boxes(np.zeros((0, 4)), [[0, 0, 1, 1]]).shape == (0, 1)
    assert iou_box(Box(0, 0, 0, 0), Box(0, 0, 0, 0)) == 0.0


def test_iou_boxes_exact_for_decimal_coordinates():
    # areas from the corner differences, like the intersection: (0.3 + 0.6) - 0.3 is
    # 0.6000000000000001, so w * h made this identical pair's IoU 1.0000000000000002
    assert iou_boxes([[0.3, 0, 0.6, 1]], [[0.3, 0, 0.6, 1]])[0, 0] == 1.0
    # a box half of the other: TrackEval and motmetrics give 0.5000000000000001, so a
    # match at the 0.5 threshold (w * h gave 0.49999999999999944, no match)
    assert iou_boxes([[12.6, 58.7, 11.2, 2.4]], [[12.6, 58.7, 5.6, 2.4]])[0, 0] >= 0.5


def test_ellipse_make_normalises():
    e = Ellipse.make(0, 0, 2, 6, 0.0)
    assert (e.major, e.minor) == (6.0, 2.0)
    assert e.angle == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match="major >= minor"):
        Ellipse(0, 0, 2, 6, 0)


def test_ellipse_bounding_box_axis_aligned_and_rotated():
    e = Ellipse(10, 10, 20, 10, 0.0)
    assert e.bounding_box() == Box(0.0, 5.0, 20.0, 10.0)
    bb = Ellipse(0, 0, 20, 10, math.pi / 2).bounding_box()
    assert (bb.w, bb.h) == pytest.approx((10.0, 20.0))
    # 45°: half-width sqrt((a c)^2 + (b s)^2) = sqrt(50 + 12.5)
    bb = Ellipse(0, 0, 20, 10, math.pi / 4).bounding_box()
    assert bb.w == pytest.approx(2 * math.sqrt(62.5))


def test_iou_ellipse_hand_computed():
    a = Ellipse(0, 0, 20, 20, 0)
    assert iou_ellipse(a, a) == pytest.approx(1.0, abs=1e-6)
    # concentric circles, radii 10 and 5: IoU = 25/100
    assert iou_ellipse(a, Ellipse(0, 0, 10, 10, 0)) == pytest.approx(0.25, rel=2e-3)
    assert iou_ellipse(a, Ellipse(100, 0, 10, 10, 0)) == 0.0
    m = iou_ellipses([a], [a, Ellipse(100, 0, 10, 10, 0)])
    np.testing.assert_allclose(m, [[1.0, 0.0]], atol=1e-6)


def test_ellipse_mask_area_and_moments_round_trip():
    e = Ellipse(60.3, 40.7, 50, 20, 0.4)
    m = e.to_mask(200, 100)
    assert m.area == pytest.approx(e.area, rel=0.02)
    f = ellipse_from_mask(m)
    assert (f.cx, f.cy) == pytest.approx((e.cx, e.cy), abs=0.1)
    assert f.major == pytest.approx(e.major, rel=0.02)
    assert f.minor == pytest.approx(e.minor, rel=0.03)
    assert f.angle == pytest.approx(e.angle, abs=0.01)


def test_ellipse_from_moments_circle():
    # a filled circle of radius r has variance r^2/4 on each axis: full axes 2r
    e = ellipse_from_moments(1.0, 3.0, 4.0, 25 / 4, 0.0, 25 / 4)
    assert (e.major, e.minor) == pytest.approx((10.0, 10.0))
    with pytest.raises(ValueError):
        ellipse_from_moments(0.0, 0, 0, 1, 0, 1)


def test_degenerate_masks():
    assert ellipse_from_mask(np.zeros((5, 5), bool)) is None
    one = np.zeros((5, 5), bool)
    one[2, 3] = True
    e = ellipse_from_mask(one)
    assert (e.cx, e.cy) == (3.0, 2.0) and e.minor > 0


def test_mask_set_operations_and_iou():
    a = Mask(2, 3, np.ones((4, 4), bool))
    b = Mask(4, 5, np.ones((4, 4), bool))
    assert a.intersection(b).area == 4
    assert a.union(b).area == 28
    assert a.difference(b).area == 12
    assert iou_mask(a, b) == pytest.approx(4 / 28)
    full = a.to_full(10, 10)
    assert full.sum() == 16 and full[3, 2] and not full[2, 2]
    assert Mask.from_full(full) == a
    assert a.bits.flags.writeable is False
    assert iou_mask(Mask.empty(), Mask.empty()) == 0.0


def test_polygon_area_mask_contains():
    p = Box(1, 1, 4, 3).to_polygon()
    assert p.area == 12.0
    assert p.contains(2, 2) and not p.contains(10, 10)
    m = Polygon(((0, 0), (9, 0), (9, 9), (0, 9))).to_mask(20, 20)
    assert 81 <= m.area <= 100
    assert Polygon(((0, 0), (1, 1))).to_mask(5, 5).area == 0


boxes = st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(0.1, 40), st.floats(0.1, 40))


@settings(max_examples=80, deadline=None)
@given(st.lists(boxes, min_size=1, max_size=5), st.lists(boxes, min_size=1, max_size=5))
def test_iou_boxes_properties(a, b):
    m = iou_boxes(a, b)
    assert m.shape == (len(a), len(b))
    assert np.all((m >= 0) & (m <= 1 + 1e-12))
    np.testing.assert_allclose(m, iou_boxes(b, a).T)
    np.testing.assert_allclose(np.diag(iou_boxes(a, a)), 1.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(-20, 20), st.floats(-20, 20), st.floats(2, 30), st.floats(0.2, 1.0),
       st.floats(0, math.pi))
def test_ellipse_polygon_and_iou_agree_with_masks(cx, cy, major, ratio, angle):
    e = Ellipse(cx, cy, major, major * ratio, angle)
    assert e.to_polygon(256).area == pytest.approx(e.area, rel=1e-3)
    shifted = Ellipse(cx + 3, cy, major, major * ratio, angle)
    exact = iou_ellipse(e, shifted)
    assert 0.0 <= exact <= 1.0
    assert iou_ellipse(shifted, e) == pytest.approx(exact, abs=1e-6)


def test_mask_never_freezes_the_callers_array():
    full = np.zeros((4, 4), bool)
    m = Mask(0, 0, full)
    full[1, 1] = True  # still writeable
    assert m.bits.flags.writeable is False


def test_mask_window_and_clipped_cut_at_the_image_border():
    m = Mask(-2, 1, np.ones((3, 4), bool))  # columns -2..1, rows 1..3
    win = m.window(0, 0, 3, 3)  # 3x3 window: columns 0..1 of rows 1..2 are set
    np.testing.assert_array_equal(win, [[0, 0, 0], [1, 1, 0], [1, 1, 0]])
    c = m.clipped(10, 3)  # the part inside a 10x3 image: columns 0..1, rows 1..2
    assert (c.x0, c.y0, c.bits.shape, c.area) == (0, 1, (2, 2), 4)
    assert m.clipped(10, 3).to_full(10, 3).sum() == m.to_full(10, 3).sum()
    assert Mask(20, 20, np.ones((2, 2), bool)).clipped(10, 10).area == 0


def test_a_polygon_wider_than_the_float_range_is_refused():
    # its bounding box would be Box(0, -1e300, 5, inf): CVAT's polygon-track test raised a
    # bare ValueError from the writer (found by test_format_properties in the full suite)
    with pytest.raises(ValueError, match="Polygon needs a finite extent"):
        Polygon(((0.0, 1.7976931348623157e308), (0.0, -1e300), (5.0, 5.0)))
    big = Polygon(((0.0, 1e308), (0.0, -1e307), (5.0, 5.0)))  # wide but representable
    assert big.bounding_box().h == pytest.approx(1.1e308)
