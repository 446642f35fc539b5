"""The axis-aligned box (designer/geometry/box.py): against closed forms and independent second methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from designer.geometry import Box
from shape_cases import BOX, BOX3, check_projection, coord, dense_boundary


@pytest.mark.parametrize(
    "point, sd",
    [
        ((5.0, 1.0), 1.0),  # outside, beside the face x = 4
        ((2.0, -0.5), 0.5),  # below the face y = 0
        ((5.0, 3.0), math.sqrt(2.0)),  # outside the corner (4, 2)
        ((-3.0, -4.0), 5.0),  # outside the corner (0, 0): (3, 4)
        ((1.0, 0.5), -0.5),  # inside: min(1, 3, 0.5, 1.5)
        ((2.0, 1.0), -1.0),  # the centre: inradius
        ((4.0, 2.0), 0.0),  # a corner
        ((3.0, 2.0), 0.0),  # on a face
    ],
)
def test_box_signed_distance_closed_form(point, sd):
    assert float(BOX.signed_distance(np.array(point))) == pytest.approx(sd, abs=1e-14)
    assert bool(BOX.contains(np.array(point))) == (sd <= 0.0)


def test_box_contains_closed_set_and_basics():
    assert BOX.contains(np.array([[0.0, 0.0], [4.0, 1.0], [2.0, 2.0]])).all()
    assert not BOX.contains(np.array([4.0 + 1e-12, 1.0]))
    assert not BOX.contains(np.array([2.0, -1e-300]))
    assert BOX.dim == 2 and BOX.inradius == 1.0 and BOX3.inradius == 0.5
    np.testing.assert_array_equal(BOX.deepest_point(), [2.0, 1.0])
    np.testing.assert_array_equal(BOX.patch_outline(), [[0, 0], [4, 0], [4, 2], [0, 2]])
    assert BOX.signed_distance(np.zeros((3, 5, 2))).shape == (3, 5)
    for bad, msg in [
        (((0, 0), (0, 1)), "zero or negative extent"),
        (((0, 0), (1, 1, 1)), "lower has 2"),
        (((0,), (1,)), "must have 2 or 3"),
        (((0, 0), (1, math.nan)), "finite"),
    ]:
        with pytest.raises(ValueError, match=msg):
            Box(*bad)
    assert Box([0, 0], np.array([1, 2])).upper == (1.0, 2.0)  # stored as tuples of floats


@given(x=coord, y=coord)
def test_box_distance_against_closed_forms(x, y):
    p = np.array([x, y])
    sd = float(BOX.signed_distance(p))
    if 0.0 <= x <= 4.0 and 0.0 <= y <= 2.0:
        assert sd == pytest.approx(-min(x, 4.0 - x, y, 2.0 - y), abs=1e-14)  # depth = nearest face
        assert BOX.contains(p)
    else:
        assert sd == pytest.approx(math.hypot(x - min(max(x, 0), 4), y - min(max(y, 0), 2)), abs=1e-14)
        assert not BOX.contains(p)
    check_projection(BOX, p, dense_boundary(BOX.corners(), 500), tol=1e-12)


@pytest.mark.parametrize(
    "point, boundary",
    [
        ((1.0, 0.5), (1.0, 0.0)),  # inside: onto the nearest face
        ((3.5, 1.2), (4.0, 1.2)),
        ((6.0, 5.0), (4.0, 2.0)),  # outside a corner: the corner
        ((2.0, 7.0), (2.0, 2.0)),  # outside a face: the foot
        ((2.0, 0.0), (2.0, 0.0)),  # on the boundary: itself
    ],
)
def test_box_closest_boundary_point(point, boundary):
    np.testing.assert_allclose(BOX.closest_boundary_point(np.array(point)), boundary, atol=1e-15)


@pytest.mark.parametrize(
    "point, sd",
    [
        ((0.0, 2.0, 1.5), -0.5),  # inside, nearest faces z = 1 / z = 2 at 0.5
        ((0.5, 2.0, 1.5), -0.5),
        ((0.9, 2.0, 1.5), -0.1),  # face x = 1
        ((3.0, 2.0, 1.5), 2.0),  # outside a face
        ((3.0, 6.0, 1.5), math.sqrt(8.0)),  # outside an edge
        ((2.0, 6.0, 4.0), 3.0),  # outside a corner: (1, 2, 2)
    ],
)
def test_box_3d(point, sd):
    p = np.array(point)
    assert float(BOX3.signed_distance(p)) == pytest.approx(sd, abs=1e-14)
    check_projection(BOX3, p, tol=1e-13)
    samples = BOX3.boundary_samples(200)
    assert samples.shape == (200, 3)
    np.testing.assert_allclose(BOX3.signed_distance(samples), 0.0, atol=1e-14)


def test_box_inward_normals_and_corner_bisector():
    pts = np.array([[4.0, 1.0], [2.0, 0.0], [0.0, 2.0], [4.0, 0.0]])
    n = BOX.inward_normal(pts)
    r = 1 / math.sqrt(2.0)
    np.testing.assert_allclose(n, [[-1, 0], [0, 1], [r, -r], [-r, r]], atol=1e-15)
    assert BOX.contains(pts + 1e-6 * n).all() and (BOX.signed_distance(pts + 1e-6 * n) < 0).all()
    corner3 = BOX3.inward_normal(np.array([1.0, 4.0, 2.0]))
    np.testing.assert_allclose(corner3, -np.ones(3) / math.sqrt(3.0), atol=1e-15)
    samples = BOX.boundary_samples(12)
    np.testing.assert_allclose(BOX.signed_distance(samples), 0.0, atol=1e-15)
    np.testing.assert_allclose(samples[:3], [[0, 0], [1, 0], [2, 0]], atol=1e-15)  # perimeter 12, from lower


# --------------------------------------------------------------------------- NLP form


@given(x=st.floats(0.0, 4.0), y=st.floats(0.0, 2.0))
def test_box_faces_give_the_depth_inside(x, y):
    p = np.array([x, y])
    assert BOX.nlp_kind == "faces"
    depth = min(float(n @ p) - o for n, o in BOX.faces())
    assert depth == pytest.approx(-float(BOX.signed_distance(p)), abs=1e-14)


def test_box_faces_and_support():
    normals = [tuple(n) for n, _ in BOX3.faces()]
    assert normals == [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    assert [o for _, o in BOX3.faces()] == [-1.0, -1.0, 0.0, -4.0, 1.0, -2.0]
    for n in (np.array([1.0, 0.0, 0.0]), np.array([-0.3, 0.7, 0.2])):
        assert BOX3.support(n) == pytest.approx(float(np.max(BOX3.corners() @ n)), abs=1e-14)
