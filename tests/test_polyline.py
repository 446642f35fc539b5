"""The polyline path (designer/geometry/polyline.py): against closed forms and independent second methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.geometry import Polyline
from shape_cases import LOOP, OPEN, SPACE, assert_round_trip


def test_polyline_length_points_tangents():
    assert OPEN.length == 12.0 and LOOP.length == 12.0 and SPACE.length == 6.0
    assert not OPEN.closed and LOOP.closed and SPACE.dim == 3
    s = np.array([0.0, 1.5, 3.0, 5.0, 7.0, 9.5, 12.0])
    np.testing.assert_allclose(OPEN.point(s), [[0, 0], [1.5, 0], [3, 0], [3, 2], [3, 4], [4.5, 6], [6, 8]], atol=1e-14)
    tangents = OPEN.tangent(np.array([1.0, 2.9, 4.0, 6.9, 8.0]))
    np.testing.assert_allclose(tangents, [[1, 0], [1, 0], [0, 1], [0, 1], [0.6, 0.8]], atol=1e-15)
    np.testing.assert_array_equal(OPEN.curvature(s), 0.0)
    # clamped beyond the ends (open), wrapped (closed)
    np.testing.assert_allclose(OPEN.point(np.array([-2.0, 15.0])), [[0, 0], [6, 8]])
    for sv in (-5.0, 1.0, 8.5, 13.0, 30.0):
        np.testing.assert_allclose(LOOP.point(sv), LOOP.point(sv % 12.0), atol=1e-13)
    np.testing.assert_allclose(LOOP.point(9.5), [1.5, 2.0], atol=1e-14)  # on the closing edge
    np.testing.assert_allclose(LOOP.tangent(10.0), [-0.6, -0.8], atol=1e-15)
    np.testing.assert_allclose(LOOP.samples(13)[-1], LOOP.samples(13)[0])  # start repeated at the end
    np.testing.assert_allclose(SPACE.point(4.5), [1.0, 2.0, 0.5], atol=1e-14)
    np.testing.assert_allclose(SPACE.tangent(1.0), [1 / 3, 2 / 3, 2 / 3], atol=1e-15)
    assert OPEN.point(np.zeros((2, 3))).shape == (2, 3, 2)
    np.testing.assert_array_equal(LOOP.vertex_arclengths, [0, 3, 7, 12])


@settings(max_examples=200)
@given(s=st.floats(0.0, 12.0), line=st.sampled_from([OPEN, LOOP]))
def test_polyline_tangent_unit_and_closest_arclength_inverts_point(s, line):
    t = line.tangent(s)
    assert np.linalg.norm(t) == pytest.approx(1.0, rel=1e-15)
    assert_round_trip(line, s, line.closest_arclength(line.point(s)), 1e-12)
    # constant on a segment: a small step forward inside the same segment keeps the tangent
    k = np.searchsorted(line.vertex_arclengths, s, side="right") - 1
    if k < len(line.vertex_arclengths) - 1 and s + 1e-3 < line.vertex_arclengths[k + 1]:
        np.testing.assert_array_equal(line.tangent(s + 1e-3), t)
        np.testing.assert_allclose((line.point(s + 1e-3) - line.point(s)) / 1e-3, t, atol=1e-9)


@given(s=st.floats(0.0, 6.0), off=st.floats(-0.3, 0.3))
def test_polyline_3d_closest_arclength(s, off):
    p = SPACE.point(s)
    assert SPACE.closest_arclength(p) == pytest.approx(s, abs=1e-12)
    if 0.5 < s < 2.5:  # move perpendicular to the first segment: same arc length
        q = p + off * np.array([2.0, -1.0, 0.0]) / math.sqrt(5.0)
        assert SPACE.closest_arclength(q) == pytest.approx(s, abs=1e-12)


def test_polyline_rejections():
    for args, msg in [
        ((((0, 0),),), "fewer than 2"),
        ((((0, 0), (1, 0)), True), "fewer than 3"),
        ((((0, 0), (1, 0), (1, 0)),), "points 1 and 2 coincide"),
        ((((0, 0), (1, 0), (1, 1), (0, 0)), True), "repeats the first"),
        ((((0, 0), (1, 0, 0)),), "equally long|coordinates"),
    ]:
        with pytest.raises(ValueError, match=msg):
            Polyline(*args)


# --------------------------------------------------------------------------- NLP form


@given(s=st.floats(-20.0, 40.0), line=st.sampled_from([OPEN, LOOP]))
def test_segment_at_holds_the_point(s, line):
    if not line.closed:
        s = min(max(s, 0.0), line.length)
    pts, units, lens, cum = line.segment_table
    for at_start in (True, False):
        k, w = line.segment_at(s, at_start)
        t = s - w * line.length - cum[k]
        assert -1e-9 <= t <= lens[k] + 1e-9
        np.testing.assert_allclose(pts[k] + units[k] * t, line.point(s), atol=1e-9)


def test_segment_at_a_vertex_and_arc_segments():
    assert OPEN.segment_at(3.0, True) == (1, 0)  # an arc starting at the vertex leaves along segment 1
    assert OPEN.segment_at(3.0, False) == (0, 0)  # an arc ending there arrives along segment 0
    assert LOOP.segment_at(12.0 + 3.0, True) == (1, 1)  # the second lap
    assert OPEN.arc_segments([0.0, 3.0], [3.0, 4.0]) == ((0, 0, 0, 0), (1, 0, 1, 0))
    assert OPEN.arc_segments([0.0, 5.0], 2.0) == ((0, 0, 0, 0), (1, 0, 1, 0))
    assert OPEN.max_curvature() == 0.0
