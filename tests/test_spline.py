"""The spline path (designer/geometry/spline.py): against closed forms and independent second methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.geometry import Spline
from shape_cases import LOOP_SPLINE, OPEN_SPLINE, SPACE_SPLINE, WAYPOINTS, assert_round_trip
R = 3.0
_ANGLES = np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
RING = Spline(tuple(zip(1.0 + R * np.cos(_ANGLES), -2.0 + R * np.sin(_ANGLES))), closed=True)
SPLINES = [OPEN_SPLINE, LOOP_SPLINE, SPACE_SPLINE]


@pytest.mark.parametrize("spline", SPLINES + [RING])
def test_spline_through_waypoints_and_unit_speed(spline):
    np.testing.assert_allclose(spline.point(spline.waypoint_arclengths), np.asarray(spline.waypoints), atol=1e-12)
    s = np.linspace(0.0, spline.length, 400)[1:-1]
    h = 1e-6
    speed = np.linalg.norm((spline.point(s + h) - spline.point(s - h)) / (2 * h), axis=-1)
    np.testing.assert_allclose(speed, 1.0, atol=1e-6)  # parametrised by arc length
    tan = spline.tangent(s)
    np.testing.assert_allclose(np.linalg.norm(tan, axis=-1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(tan, (spline.point(s + h) - spline.point(s - h)) / (2 * h), atol=1e-6)
    # curvature = ‖d tangent / ds‖
    dt = np.linalg.norm((spline.tangent(s + 1e-5) - spline.tangent(s - 1e-5)) / 2e-5, axis=-1)
    np.testing.assert_allclose(spline.curvature(s), dt, rtol=1e-5, atol=1e-6)
    # the length against a dense chord sum (relative 1e-6 asked; much better in fact)
    dense = spline.point(np.linspace(0.0, spline.length, 100001))
    assert np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1)) == pytest.approx(spline.length, rel=1e-8)


def test_spline_on_a_circle():
    assert RING.length == pytest.approx(2 * math.pi * R, rel=1e-6)
    np.testing.assert_allclose(RING.curvature(np.linspace(0, RING.length, 500)), 1 / R, rtol=2e-3)
    pts = RING.samples(500)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 2.0), R, rtol=1e-6)


@pytest.mark.parametrize("spline", [LOOP_SPLINE, RING])
def test_closed_spline_is_periodic(spline):
    L = spline.length
    np.testing.assert_allclose(spline.point(0.0), spline.point(L), atol=1e-14)
    np.testing.assert_allclose(spline.point(-0.3), spline.point(L - 0.3), atol=1e-12)
    np.testing.assert_allclose(spline.point(L + 0.7), spline.point(0.7), atol=1e-12)
    np.testing.assert_allclose(spline.tangent(L - 1e-9), spline.tangent(0.0), atol=1e-7)  # C¹ across the join
    assert float(spline.curvature(L - 1e-9)) == pytest.approx(float(spline.curvature(0.0)), rel=1e-6)
    samples = spline.samples(50)
    np.testing.assert_allclose(samples[0], samples[-1], atol=1e-14)


@settings(max_examples=60)
@given(u=st.floats(0.0, 1.0), k=st.sampled_from([0, 1, 2]))
def test_spline_closest_arclength_inverts_point(u, k):
    spline = SPLINES[k]
    s = u * spline.length
    assert_round_trip(spline, s, spline.closest_arclength(spline.point(s)), 1e-6)


def test_spline_basics_and_rejections():
    line = Spline(((0.0, 0.0), (3.0, 4.0)))  # two waypoints: the straight segment
    assert line.length == pytest.approx(5.0, rel=1e-14)
    np.testing.assert_allclose(line.point(2.5), [1.5, 2.0], atol=1e-13)
    np.testing.assert_allclose(line.curvature(np.array([1.0, 4.0])), 0.0, atol=1e-12)
    np.testing.assert_allclose(OPEN_SPLINE.point(np.array([-1.0, 1e3])), [WAYPOINTS[0], WAYPOINTS[-1]], atol=1e-12)
    assert OPEN_SPLINE.point(np.zeros((4, 2))).shape == (4, 2, 2) and SPACE_SPLINE.dim == 3
    for args, msg in [
        ((((0, 0),),), "fewer than 2"),
        ((((0, 0), (1, 0)), True), "fewer than 3"),
        ((((0, 0), (1, 0), (1, 0), (2, 1)),), "waypoints 1 and 2 coincide"),
        ((((0, 0), (1, 0), (1, 1), (0, 0)), True), "repeats the first"),
    ]:
        with pytest.raises(ValueError, match=msg):
            Spline(*args)


def test_spline_max_curvature_and_no_segments():
    dense = RING.curvature(np.linspace(0.0, RING.length, 100_001))
    assert RING.max_curvature() == pytest.approx(float(np.max(dense)), rel=1e-3)
    assert RING.max_curvature() == pytest.approx(1 / R, rel=1e-3)
    assert OPEN_SPLINE.arc_segments([0.0], 1.0) is None
