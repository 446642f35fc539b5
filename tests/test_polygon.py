"""The simple polygon (designer/geometry/polygon.py): against closed forms and independent second methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.geometry import MAX_VERTICES, Polygon
from designer.geometry.points import REL_TOL
from designer.geometry.segments import segments_meet
from shape_cases import L_SHAPE, L_SHAPE_R, L_V, TRIANGLE, TRIANGLE_R, TRIANGLE_V, brute_polygon_sd, check_projection, coord, dense_boundary


DENSE = {TRIANGLE_V: dense_boundary(TRIANGLE_V), L_V: dense_boundary(L_V)}
polygons = st.sampled_from([(TRIANGLE_V, TRIANGLE, TRIANGLE_R), (L_V, L_SHAPE, L_SHAPE_R)])


@settings(max_examples=150)
@given(shape=polygons, x=coord, y=coord)
def test_polygon_signed_distance_against_brute_force(shape, x, y):
    vertices, poly, reversed_poly = shape
    p = np.array([x, y])
    sd = float(poly.signed_distance(p))
    expected = brute_polygon_sd(vertices, x, y)
    assert abs(sd) == pytest.approx(abs(expected), abs=1e-12)
    if abs(expected) > 1e-9:
        assert (sd < 0) == (expected < 0)
        assert bool(poly.contains(p)) == (expected < 0)
    # the dense sampling bounds the distance from above (spacing 2.5e-4)
    gap = np.min(np.linalg.norm(DENSE[vertices] - p, axis=1))
    assert abs(sd) - 1e-12 <= gap <= abs(sd) + 2e-4
    check_projection(poly, p, tol=1e-12)
    # orientation independence
    assert float(reversed_poly.signed_distance(p)) == pytest.approx(sd, abs=1e-14)
    check_projection(reversed_poly, p, tol=1e-12)


@settings(max_examples=100)
@given(shape=polygons, t=st.floats(0.0, 1.0, exclude_max=True), step=st.floats(1e-6, 1e-3))
def test_polygon_inward_normal_points_inside(shape, t, step):
    _, poly, reversed_poly = shape
    for pg in (poly, reversed_poly):
        b = pg.boundary_samples(1000)[int(t * 1000)]
        n = pg.inward_normal(b)
        assert np.linalg.norm(n) == pytest.approx(1.0, rel=1e-14)
        assert float(pg.signed_distance(b + step * n)) < 0.0
        assert float(pg.signed_distance(b - step * n)) > 0.0 or not pg.is_convex


def test_polygon_inward_normal_at_vertices_is_the_bisector():
    r = 1 / math.sqrt(2.0)
    for pg in (L_SHAPE, L_SHAPE_R):
        n = pg.inward_normal(np.array(L_V))
        np.testing.assert_allclose(n[0], [r, r], atol=1e-14)  # convex corner (0, 0)
        np.testing.assert_allclose(n[3], [-r, -r], atol=1e-14)  # reflex corner (1, 1): points into the L
        assert (pg.signed_distance(np.array(L_V) + 1e-6 * n) < 0).all()
    # the triangle's corner (3, 0): bisector of (0, 1) and the hypotenuse's inward normal (−4, −3)/5
    m = np.array([0.0, 1.0]) + np.array([-0.8, -0.6])
    np.testing.assert_allclose(TRIANGLE.inward_normal(np.array([3.0, 0.0])), m / np.linalg.norm(m), atol=1e-14)


def test_polygon_closest_boundary_point_examples():
    for pg in (L_SHAPE, L_SHAPE_R):
        np.testing.assert_allclose(pg.closest_boundary_point(np.array([1.5, 0.9])), [1.5, 1.0], atol=1e-15)
        np.testing.assert_allclose(pg.closest_boundary_point(np.array([1.6, 1.5])), [1.6, 1.0], atol=1e-15)
        np.testing.assert_allclose(pg.closest_boundary_point(np.array([0.8, 0.7])), [1.0, 1.0], atol=1e-15)
        assert float(pg.signed_distance(np.array([0.8, 0.7]))) == pytest.approx(-math.sqrt(0.13), rel=1e-14)
        np.testing.assert_allclose(pg.closest_boundary_point(np.array([-1.0, 3.0])), [0.0, 2.0], atol=1e-15)
        assert float(pg.signed_distance(np.array([-1.0, 3.0]))) == pytest.approx(math.sqrt(2.0), rel=1e-14)
    # distance from (3, 4) to the hypotenuse 4x + 3y = 12: (12 + 12 − 12) / 5
    assert float(TRIANGLE.signed_distance(np.array([3.0, 4.0]))) == pytest.approx(12 / 5, rel=1e-14)


def test_polygon_deepest_point_and_inradius():
    # triangle 3-4-5: inradius = area / semi-perimeter = 1, incentre (1, 1)
    for pg in (TRIANGLE, TRIANGLE_R):
        assert pg.is_convex
        np.testing.assert_allclose(pg.deepest_point(), [1.0, 1.0], atol=1e-9)
        assert pg.inradius == pytest.approx(1.0, abs=1e-9)
        assert pg.area == pytest.approx(6.0)
    # the L: the largest disk sits in the corner square, touching x = 0, y = 0 and the reflex vertex
    r = math.sqrt(2.0) / (1.0 + math.sqrt(2.0))
    for pg in (L_SHAPE, L_SHAPE_R):
        assert not pg.is_convex
        np.testing.assert_allclose(pg.deepest_point(), [r, r], atol=1e-6)
        assert pg.inradius == pytest.approx(r, abs=1e-7)
    np.testing.assert_allclose(L_SHAPE.signed_distance(L_SHAPE.boundary_samples(50)), 0.0, atol=1e-15)
    outline = L_SHAPE_R.patch_outline()
    assert outline.shape == (6, 2)
    assert 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1]) > 0


@pytest.mark.parametrize(
    "vertices, message",
    [
        (((0, 0), (1, 1), (1, 0), (0, 1)), "edges 0 and 2 intersect"),  # bow-tie
        (((0, 0), (2, 0), (2, 2), (1, -1), (0, 2)), "intersect"),
        (((0, 0), (4, 0), (4, 2), (2, 0), (0, 2)), "intersect"),  # a vertex touching an edge
        (((0, 0), (1, 0)), "fewer than 3 vertices"),
        ((), "fewer than 3 vertices"),
        (((0, 0), (1, 0), (1, 0), (0, 1)), "vertices 1 and 2 coincide"),
        (((0, 0), (1, 0), (1, 1), (0, 0)), "repeats the first"),
        (((0, 0), (1, 1), (2, 2)), "zero area"),
        (((0, 0), (2, 0), (1, 0), (1, 1)), "overlap"),  # folds back along itself
        (((0, 0, 0), (1, 0, 0), (0, 1, 0)), "2 coordinates"),
    ],
)
def test_polygon_rejections(vertices, message):
    with pytest.raises(ValueError, match=message):
        Polygon(vertices)


# ---- simplicity: the sweep against the all-pairs scan


def _all_pairs_simple(v: np.ndarray, tol: float) -> bool:
    """The former O(n²) test: no two non-adjacent edges meet."""
    n = len(v)
    a, b = v, np.roll(v, -1, axis=0)
    ii, jj = np.triu_indices(n, k=2)
    keep = ~((ii == 0) & (jj == n - 1))
    return not np.any(segments_meet(a[ii[keep]], b[ii[keep]], a[jj[keep]], b[jj[keep]], tol))


@settings(max_examples=200)
@given(st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=4, max_size=12, unique=True))
def test_polygon_simplicity_agrees_with_the_all_pairs_scan(points):
    v = np.array(points, float)
    try:
        Polygon(tuple(map(tuple, v)))
        accepted = True
    except ValueError as exc:
        accepted = False
        message = str(exc)
    scale = max(1.0, float(np.max(np.ptp(v, axis=0))))
    if accepted:
        assert _all_pairs_simple(v, REL_TOL * scale**2)
    elif "intersect" in message:
        assert not _all_pairs_simple(v, REL_TOL * scale**2)


def test_the_first_crossing_pair_is_named_as_before():
    with pytest.raises(ValueError, match="edges 0 and 2 intersect"):
        Polygon(((0, 0), (2, 2), (2, 0), (0, 2)))


def test_a_polygon_at_the_vertex_limit_is_checked_quickly_and_one_more_refused():
    theta = np.linspace(0, 2 * np.pi, MAX_VERTICES, endpoint=False)
    r = 1 + 0.3 * np.sin(7 * theta)
    Polygon(tuple(map(tuple, np.column_stack([r * np.cos(theta), r * np.sin(theta)]))))
    with pytest.raises(ValueError, match="more than designer allows"):
        Polygon(tuple((float(np.cos(t)), float(np.sin(t))) for t in np.linspace(0, 6, MAX_VERTICES + 1)))


# --------------------------------------------------------------------------- NLP form


@settings(max_examples=60)
@given(u=st.floats(0.0, 1.0), v=st.floats(0.0, 1.0))
def test_convex_polygon_faces_give_the_depth_inside(u, v):
    p = np.array([3.0 * u * (1 - v), 4.0 * v])  # the unit square folded into the triangle
    for pg in (TRIANGLE, TRIANGLE_R):
        assert pg.nlp_kind == "faces"
        depth = min(float(n @ p) - o for n, o in pg.faces())
        assert depth == pytest.approx(-brute_polygon_sd(TRIANGLE_V, *p), abs=1e-12)


def test_non_convex_polygon_is_other_and_support_is_the_farthest_vertex():
    assert L_SHAPE.nlp_kind == "other"
    for n in (np.array([1.0, 0.0]), np.array([-0.3, 0.7])):
        assert L_SHAPE.support(n) == pytest.approx(float(np.max(dense_boundary(L_V) @ n)), abs=1e-12)
