"""The circle path (designer/geometry/circle.py) against closed forms and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.geometry import Circle

CIRCLE = Circle((1.0, -3.0), 1.5)


def test_circle_length_and_curvature():
    assert CIRCLE.length == pytest.approx(2 * math.pi * 1.5, rel=1e-15)
    np.testing.assert_allclose(CIRCLE.curvature(np.array([0.0, 1.0, 7.0])), 1 / 1.5, rtol=1e-15)
    assert CIRCLE.closed and CIRCLE.dim == 2


def test_circle_start_and_direction():
    # arc length measured counter-clockwise from the +x point (docstring)
    np.testing.assert_allclose(CIRCLE.point(0.0), [2.5, -3.0], atol=1e-15)
    np.testing.assert_allclose(CIRCLE.point(CIRCLE.length / 4), [1.0, -1.5], atol=1e-14)
    np.testing.assert_allclose(CIRCLE.tangent(0.0), [0.0, 1.0], atol=1e-15)


s_values = st.floats(0.0, 2 * math.pi * 1.5, allow_nan=False, exclude_max=True)


@given(s=st.floats(-100.0, 100.0, allow_nan=False))
def test_circle_point_and_tangent(s):
    p = CIRCLE.point(s)
    assert math.hypot(p[0] - 1.0, p[1] + 3.0) == pytest.approx(1.5, rel=1e-13)
    a = s / 1.5
    np.testing.assert_allclose(p, [1.0 + 1.5 * math.cos(a), -3.0 + 1.5 * math.sin(a)], atol=1e-12)
    tan = CIRCLE.tangent(s)
    assert np.linalg.norm(tan) == pytest.approx(1.0, rel=1e-13)
    h = 1e-6
    fd = (CIRCLE.point(s + h) - CIRCLE.point(s - h)) / (2 * h)
    np.testing.assert_allclose(tan, fd, atol=1e-8)
    # curvature = ‖d tangent/ds‖ by finite differences
    dtan = (CIRCLE.tangent(s + 1e-5) - CIRCLE.tangent(s - 1e-5)) / 2e-5
    assert np.linalg.norm(dtan) == pytest.approx(float(CIRCLE.curvature(s)), rel=1e-7)


def test_circle_vectorised_shapes():
    s = np.linspace(0.0, 5.0, 12).reshape(3, 4)
    assert CIRCLE.point(s).shape == (3, 4, 2)
    assert CIRCLE.tangent(s).shape == (3, 4, 2)
    assert CIRCLE.curvature(s).shape == (3, 4)
    pts = CIRCLE.samples(9)
    assert pts.shape == (9, 2)
    np.testing.assert_allclose(pts[0], pts[-1], atol=1e-14)  # evenly spaced over the closed loop
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 3.0), 1.5, rtol=1e-14)


@settings(max_examples=300)
@given(s=s_values)
def test_closest_arclength_inverts_point(s):
    L = CIRCLE.length
    back = CIRCLE.closest_arclength(CIRCLE.point(s))
    assert 0.0 <= back < L  # documented range [0, length)
    gap = abs(back - s)
    assert min(gap, L - gap) < 1e-11  # equal modulo the length


@given(s=s_values, k=st.floats(0.05, 5.0))
def test_closest_arclength_of_off_path_points(s, k):
    # a point on the ray from the centre through point(s), inside or outside: same arc length
    p = np.array([1.0, -3.0]) + k * (CIRCLE.point(s) - np.array([1.0, -3.0]))
    back = CIRCLE.closest_arclength(p)
    gap = abs(back - s)
    assert min(gap, CIRCLE.length - gap) < 1e-9


@pytest.mark.parametrize("dy", [-1e-17, -1e-300])
def test_closest_arclength_just_below_the_start_is_in_range(dy):
    # A point a hair below the +x point: its arc length is ≈ L (or 0), but the documented range is
    # [0, length); arctan2(...) % 2π rounds up to exactly 2π here.
    c = Circle((0.0, 0.0), 2.0)
    back = c.closest_arclength(np.array([2.0, dy]))
    assert 0.0 <= back < c.length


def test_circle_max_curvature_is_the_sampled_one():
    from designer.geometry.shapes import Path

    assert CIRCLE.max_curvature() == 1 / 1.5
    assert Path.max_curvature(CIRCLE) == pytest.approx(1 / 1.5, rel=1e-15)
    assert CIRCLE.arc_segments([0.0, 1.0], 0.5) is None
