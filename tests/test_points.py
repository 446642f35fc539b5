"""Point helpers shared by the shapes (designer/geometry/points.py) against direct computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from designer.geometry.points import (
    MAX_VERTICES, as_points, chain, check_count, fibonacci_sphere, perimeter_samples, point_array, unit, vector, wrap_closed,
)


@given(st.floats(-1e6, 1e6), st.floats(1e-3, 1e3))
def test_wrap_closed_lands_in_the_period(s, length):
    w = float(wrap_closed(np.asarray(s), length))
    assert 0.0 <= w < length
    k = round((s - w) / length)  # s − w is a whole number of periods
    assert s - w == pytest.approx(k * length, abs=1e-9 * max(1.0, abs(s)))


def test_wrap_closed_of_a_tiny_negative_is_the_start():
    assert float(wrap_closed(np.asarray(-1e-17), 2.0)) == 0.0  # np.mod rounds it up to 2.0


def test_unit_and_fibonacci_sphere():
    np.testing.assert_allclose(unit(np.array([[3.0, 4.0], [0.0, 0.0]])), [[0.6, 0.8], [0.0, 0.0]])
    d = fibonacci_sphere(500)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-14)
    assert np.all(np.abs(d.mean(axis=0)) < 0.01)  # nearly evenly spread: the centroid near 0


def test_perimeter_samples_of_a_square():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    expected = [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1], [0.5, 1], [0, 1], [0, 0.5]]
    np.testing.assert_allclose(perimeter_samples(square, 8), expected, atol=1e-15)


def test_checks_name_the_shape_and_the_problem():
    assert vector([1, 2], "box", "lower") == (1.0, 2.0)
    with pytest.raises(ValueError, match=r"^box: lower must have 2 or 3 coordinates, got shape \(1,\)$"):
        vector([1], "box", "lower")
    with pytest.raises(ValueError, match=r"^box: lower must be finite, got \(1.0, inf\)$"):
        vector([1, math.inf], "box", "lower")
    with pytest.raises(ValueError, match=r"must be a sequence of numbers"):
        vector("ab", "box", "lower")
    with pytest.raises(ValueError, match=r"^polygon: vertices must be points with 2 coordinates"):
        point_array([[0, 0, 0]], "polygon", "vertices", dims=(2,))
    with pytest.raises(ValueError, match=r"^disk: points must have shape \(\.\.\., 2\), got \(3,\)$"):
        as_points([1, 2, 3], 2, "disk")
    with pytest.raises(ValueError, match="positive integer"):
        check_count(1.5, "disk")
    with pytest.raises(ValueError, match="positive integer"):
        check_count(0, "disk")


def test_chain_rejections():
    np.testing.assert_array_equal(chain([[0, 0], [1, 0]], False, "polyline", "points"), [[0, 0], [1, 0]])
    with pytest.raises(ValueError, match=r"^closed polyline: fewer than 3 points \(got 2\)$"):
        chain([[0, 0], [1, 0]], True, "closed polyline", "points")
    with pytest.raises(ValueError, match=r"^spline: waypoints 1 and 2 coincide$"):
        chain([[0, 0], [1, 0], [1, 0]], False, "spline", "waypoints")
    with pytest.raises(ValueError, match="the last point repeats the first"):
        chain([[0, 0], [1, 0], [1, 1], [0, 0]], True, "closed polyline", "points")
    with pytest.raises(ValueError, match="more than designer allows"):
        chain(np.arange(2 * (MAX_VERTICES + 1), dtype=float).reshape(-1, 2), False, "polyline", "points")
