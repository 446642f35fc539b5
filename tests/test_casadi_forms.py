"""The shapes' CasADi forms (designer/geometry/casadi_forms.py and the casadi_* methods): against closed forms and independent second methods."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.geometry import Circle, Disk, HalfSpace, Polygon, Polyline, Spline
from shape_cases import BOX, BOX3, HEXAGON, LOOP, LOOP_SPLINE, L_SHAPE, OPEN, OPEN_SPLINE, SLANT, SPACE, SPACE_SPLINE, TRIANGLE, TRIANGLE_R


inside_unit = st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0))


def ca_eval(expr_fn, x, dim):
    """Evaluate a CasADi helper numerically and through an SX and an MX function."""
    direct = float(expr_fn(ca.DM(x)))
    for sym in (ca.SX, ca.MX):
        v = sym.sym("v", dim, 1)
        f = ca.Function("f", [v], [expr_fn(v)])
        assert float(f(x)) == pytest.approx(direct, abs=1e-15)
    return direct


@settings(max_examples=40)
@given(uv=inside_unit)
def test_casadi_depth_equals_depth_inside(uv):
    a, b = uv
    disk = Disk((1.0, -1.0), 2.0)
    # a point of the disk at radius 0.1..2 (away from the centre, where ε matters most)
    r, th = 0.1 + 1.9 * a, 2 * math.pi * b
    p = np.array([1.0 + r * math.cos(th), -1.0 + r * math.sin(th)])
    assert ca_eval(disk.casadi_depth, p, 2) == pytest.approx(-float(disk.signed_distance(p)), abs=1e-10)
    assert float(disk.casadi_depth(np.array([1.0, -1.0]))) == pytest.approx(2.0, abs=2e-6)  # centre: √ε
    p = np.array([4.0 * a, 2.0 * b])
    assert ca_eval(BOX.casadi_depth, p, 2) == pytest.approx(-float(BOX.signed_distance(p)), abs=1e-14)
    p3 = np.array([-1.0 + 2 * a, 4.0 * b, 1.0 + a * b])
    assert ca_eval(BOX3.casadi_depth, p3, 3) == pytest.approx(-float(BOX3.signed_distance(p3)), abs=1e-14)
    q = np.array([5 * a - 2, 5 * b - 2, 3 * a])
    assert ca_eval(SLANT.casadi_depth, q, 3) == pytest.approx(-float(SLANT.signed_distance(q)), abs=1e-13)
    # convex polygons: the triangle (points of the unit square folded into it) and the hexagon
    p = np.array([3.0 * a * (1 - b), 4.0 * b])
    for pg in (TRIANGLE, TRIANGLE_R):
        assert ca_eval(pg.casadi_depth, p, 2) == pytest.approx(-float(pg.signed_distance(p)), abs=1e-13)
    hexagon = Polygon(HEXAGON)
    p = np.array([2.0 * (a - 0.5), 2.0 * (b - 0.5)])
    assert ca_eval(hexagon.casadi_depth, p, 2) == pytest.approx(-float(hexagon.signed_distance(p)), abs=1e-13)


def test_casadi_depth_columns_and_refusals():
    pts = np.array([[0.5, 0.2], [1.0, 1.0], [3.9, 1.0]]).T
    np.testing.assert_allclose(np.array(BOX.casadi_depth(ca.DM(pts))).ravel(), -BOX.signed_distance(pts.T), atol=1e-15)
    assert float(HalfSpace((0.0, 1.0), 1.0).casadi_depth(np.array([0.0, 0.0]))) == -1.0  # outside: negative
    with pytest.raises(NotImplementedError, match="non-convex"):
        L_SHAPE.casadi_depth(ca.SX.sym("x", 2))


CA_PATHS = [Circle((1.0, -3.0), 1.5), OPEN, LOOP, SPACE, OPEN_SPLINE, LOOP_SPLINE, SPACE_SPLINE]


@pytest.mark.parametrize("path", CA_PATHS, ids=lambda p: type(p).__name__ + ("_closed" if p.closed else ""))
def test_casadi_point_equals_point(path):
    s = np.linspace(-0.5 * path.length, 1.5 * path.length, 301)  # wraps (closed) / clamps (open)
    got = np.array(path.casadi_point(ca.DM(s[None, :]))).T
    np.testing.assert_allclose(got, path.point(s), atol=1e-6)
    tol = 1e-5 if isinstance(path, Spline) else 1e-12
    inner = s
    if isinstance(path, Polyline):  # away from the vertices, where the tangent jumps
        wrapped = s % path.length if path.closed else np.clip(s, 0.0, path.length)
        inner = s[np.min(np.abs(wrapped[:, None] - path.vertex_arclengths[None, :]), axis=1) > 1e-6]
    got_t = np.array(path.casadi_tangent(ca.DM(inner[None, :]))).T
    np.testing.assert_allclose(got_t, path.tangent(inner), atol=tol)
    # symbolic: an SX function of a scalar arc length
    v = ca.SX.sym("s")
    f = ca.Function("f", [v], [path.casadi_point(v)])
    np.testing.assert_allclose(np.array(f(0.37 * path.length)).ravel(), path.point(0.37 * path.length), atol=1e-6)


def test_casadi_loads_only_for_an_nlp():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]  # this tree's designer, not the installed one
    for module in ("designer.geometry", "designer.mission.model", "designer.planning.heuristic"):
        code = f"import sys, {module}; print('casadi' in sys.modules)"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root).stdout
        assert out.strip() == "False", module
