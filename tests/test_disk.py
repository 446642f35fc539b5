"""The disk (designer/geometry/disk.py) against closed forms and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from designer.geometry import Disk

DISK = Disk((0.5, -1.0), 2.0)

coord = st.floats(-50.0, 50.0, allow_nan=False)


@pytest.mark.parametrize(
    "point, distance",
    [
        ((0.5, -1.0), -2.0),  # the centre: depth = radius
        ((1.5, -1.0), -1.0),  # inside, 1 m from the centre
        ((2.5, -1.0), 0.0),  # on the boundary
        ((0.5, 3.0), 2.0),  # outside, 4 m from the centre
        ((3.5, 3.0), 3.0),  # (3, 4) from the centre: 5 − 2
    ],
)
def test_disk_signed_distance_closed_form(point, distance):
    assert float(DISK.signed_distance(np.array(point))) == pytest.approx(distance, abs=1e-14)
    assert bool(DISK.contains(np.array(point))) == (distance <= 0.0)


@given(x=coord, y=coord)
def test_disk_distance_contains_and_projection(x, y):
    p = np.array([x, y])
    dx, dy = x - 0.5, y + 1.0
    r = math.hypot(dx, dy)
    assert float(DISK.signed_distance(p)) == pytest.approx(r - 2.0, abs=1e-12)
    if abs(r - 2.0) > 1e-9:
        assert bool(DISK.contains(p)) == (r < 2.0)
    b = DISK.closest_boundary_point(p)
    assert math.hypot(b[0] - 0.5, b[1] + 1.0) == pytest.approx(2.0, rel=1e-12)
    if r > 1e-9:
        # the nearest boundary point lies on the ray from the centre through p, distance |r − R| away
        np.testing.assert_allclose(b, [0.5 + 2.0 * dx / r, -1.0 + 2.0 * dy / r], atol=1e-12)
        assert math.hypot(b[0] - x, b[1] - y) == pytest.approx(abs(r - 2.0), abs=1e-10)
        # brute force over the boundary: no boundary point is nearer
        a = np.linspace(0.0, 2 * np.pi, 3601)
        ring = np.stack([0.5 + 2.0 * np.cos(a), -1.0 + 2.0 * np.sin(a)], axis=1)
        assert math.hypot(b[0] - x, b[1] - y) <= np.min(np.hypot(ring[:, 0] - x, ring[:, 1] - y)) + 1e-12
        # inward normal: unit, points at the centre
        nrm = DISK.inward_normal(b)
        assert np.linalg.norm(nrm) == pytest.approx(1.0, rel=1e-12)
        np.testing.assert_allclose(nrm, [-dx / r, -dy / r], atol=1e-12)
        # moving a little along it goes inside
        assert float(DISK.signed_distance(b + 1e-3 * nrm)) == pytest.approx(-1e-3, abs=1e-12)


def test_disk_centre_maps_to_plus_x_and_vectorises():
    b = DISK.closest_boundary_point(np.array([0.5, -1.0]))
    np.testing.assert_allclose(b, [2.5, -1.0], atol=1e-15)  # documented choice for the centre
    pts = np.array([[[0.5, -1.0], [0.5, 5.0]], [[-3.5, -1.0], [0.5, -1.5]]])
    assert DISK.signed_distance(pts).shape == (2, 2)
    np.testing.assert_allclose(DISK.signed_distance(pts), [[-2.0, 4.0], [2.0, -1.5]], atol=1e-14)
    np.testing.assert_array_equal(DISK.contains(pts), [[True, False], [False, True]])
    np.testing.assert_allclose(DISK.closest_boundary_point(pts)[0, 1], [0.5, 1.0], atol=1e-14)
    np.testing.assert_allclose(DISK.closest_boundary_point(pts)[1, 0], [-1.5, -1.0], atol=1e-14)
    assert DISK.dim == 2 and DISK.inradius == 2.0


# --------------------------------------------------------------------------- NLP form


def test_disk_nlp_kind_and_support():
    assert DISK.nlp_kind == "disk" and Disk((0.0, 0.0, 0.0), 1.0).nlp_kind == "other"
    for n in (np.array([1.0, 0.0]), np.array([-0.3, 0.7])):
        dense = DISK.boundary_samples(100_000) @ n
        assert DISK.support(n) == pytest.approx(float(np.max(dense)), abs=1e-8)
    with pytest.raises(TypeError, match="not an intersection of half-spaces"):
        DISK.faces()


@pytest.mark.parametrize("center, radius", [((1.0, -3.0), 5.0), ((9.0, 0.0), 1.5), ((0.5, -1.0), 4.0)])
def test_disk_path_distances_closed_form_against_sampling(center, radius):
    from designer.geometry import Circle
    from designer.geometry.shapes import Region

    circle = Circle(center, radius)
    exact = DISK.path_distances(circle, 0.3)
    sampled = Region.path_distances(DISK, circle, 0.3)  # the default: dense samples, less half their spacing
    spacing = circle.length / 4000
    for e, s in zip(exact, sampled):
        assert s <= e + 1e-12 and e - s <= spacing
    assert exact[1] == pytest.approx(exact[0] + 0.3, abs=1e-14)
    # by hand: the nearest and farthest path points lie on the line through the centres
    dc = math.dist(center, DISK.center)
    assert exact[0] == pytest.approx(abs(dc - radius) - DISK.radius, abs=1e-14)
    assert exact[2] == pytest.approx(dc + radius - DISK.radius, abs=1e-14)
