"""Shapes and independent helpers shared by the tests of designer.geometry's modules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import strategies as st

from designer.geometry import Box, HalfSpace, Polygon, Polyline, Spline

coord = st.floats(-3.0, 6.0, allow_nan=False)


def brute_polygon_sd(vertices, x, y):
    """Signed distance by a plain loop: nearest edge, sign from the winding number (angle sum)."""
    n = len(vertices)
    best = math.inf
    winding = 0.0
    for k in range(n):
        (ax, ay), (bx, by) = vertices[k], vertices[(k + 1) % n]
        ex, ey = bx - ax, by - ay
        t = max(0.0, min(1.0, ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)))
        best = min(best, math.hypot(x - (ax + t * ex), y - (ay + t * ey)))
        a1 = math.atan2(ay - y, ax - x)
        a2 = math.atan2(by - y, bx - x)
        winding += (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
    inside = abs(winding) > math.pi  # ±2π inside, 0 outside
    return -best if inside else best


def dense_boundary(vertices, per_unit=4000):
    v = np.asarray(vertices, float)
    out = []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        m = max(2, int(per_unit * np.linalg.norm(b - a)))
        t = np.linspace(0.0, 1.0, m, endpoint=False)[:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


def check_projection(region, p, dense=None, tol=1e-10):
    """The closest boundary point lies on the boundary, achieves |signed distance| and no densely
    sampled boundary point is nearer."""
    sd = float(region.signed_distance(p))
    b = region.closest_boundary_point(p)
    assert abs(float(region.signed_distance(b))) <= tol
    assert np.linalg.norm(b - p) == pytest.approx(abs(sd), abs=tol)
    if dense is not None:
        assert np.min(np.linalg.norm(dense - p, axis=1)) >= abs(sd) - tol


def assert_round_trip(path, s: float, back: float, tol: float) -> None:
    """closest_arclength(point(s)) returns s (modulo the length on a closed path), within tol."""
    if path.closed:
        assert 0.0 <= back < path.length
        gap = abs(back - s)
        assert min(gap, path.length - gap) < tol
    else:
        assert 0.0 <= back <= path.length
        assert back == pytest.approx(s, abs=tol)


BOX = Box((0.0, 0.0), (4.0, 2.0))
BOX3 = Box((-1.0, 0.0, 1.0), (1.0, 4.0, 2.0))
TRIANGLE_V = ((0.0, 0.0), (3.0, 0.0), (0.0, 4.0))
L_V = ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0))  # non-convex, reflex at (1, 1)
TRIANGLE, TRIANGLE_R = Polygon(TRIANGLE_V), Polygon(TRIANGLE_V[::-1])
L_SHAPE, L_SHAPE_R = Polygon(L_V), Polygon(L_V[::-1])
SLANT = HalfSpace((1.0, 2.0, 2.0), 3.0)  # (1, 2, 2)·x ≥ 3, normalised to n = (1, 2, 2)/3, offset 1
OPEN = Polyline(((0.0, 0.0), (3.0, 0.0), (3.0, 4.0), (6.0, 8.0)))  # lengths 3, 4, 5
LOOP = Polyline(((0.0, 0.0), (3.0, 0.0), (3.0, 4.0)), closed=True)  # lengths 3, 4, 5
SPACE = Polyline(((0.0, 0.0, 0.0), (1.0, 2.0, 2.0), (1.0, 2.0, -1.0)))  # lengths 3, 3
HEXAGON = tuple((3 * math.cos(a), 2 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 6, endpoint=False))
WAYPOINTS = ((0.0, 0.0), (1.0, 2.0), (3.0, 1.5), (4.0, 4.0), (6.0, 3.0))
OPEN_SPLINE = Spline(WAYPOINTS)
LOOP_SPLINE = Spline(((0.0, 0.0), (2.0, -0.5), (4.0, 1.0), (3.0, 3.0), (0.5, 2.5)), closed=True)
SPACE_SPLINE = Spline(((0.0, 0.0, 0.0), (1.0, 2.0, 1.0), (3.0, 1.0, 0.0), (4.0, 4.0, 2.0)))
