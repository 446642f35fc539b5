"""The half-space (designer/geometry/halfspace.py): against closed forms and independent second methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given

from designer.geometry import HalfSpace
from shape_cases import SLANT, coord


SURFACE = HalfSpace((0.0, 0.0, 1.0), 0.0)  # z ≥ 0


@given(x=coord, y=coord, z=coord)
def test_halfspace_3d(x, y, z):
    p = np.array([x, y, z])
    assert float(SURFACE.signed_distance(p)) == -z
    assert bool(SURFACE.contains(p)) == (z >= 0.0)
    np.testing.assert_array_equal(SURFACE.closest_boundary_point(p), [x, y, 0.0])
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    assert float(SLANT.signed_distance(p)) == pytest.approx(1.0 - n @ p, abs=1e-13)
    foot = SLANT.closest_boundary_point(p)
    np.testing.assert_allclose(foot, p - (n @ p - 1.0) * n, atol=1e-13)  # the orthogonal projection
    assert float(n @ foot) == pytest.approx(1.0, abs=1e-13)
    if abs(x + 2 * y + 2 * z - 3.0) > 1e-9:
        assert bool(SLANT.contains(p)) == (x + 2 * y + 2 * z >= 3.0)  # the same set as given


def test_halfspace_properties():
    assert SLANT.normal == pytest.approx((1 / 3, 2 / 3, 2 / 3)) and SLANT.offset == pytest.approx(1.0)
    assert SURFACE.inradius == math.inf and SURFACE.dim == 3
    np.testing.assert_array_equal(SURFACE.deepest_point(), [0.0, 0.0, 1.0])  # documented: 1 m in
    assert float(SLANT.signed_distance(SLANT.deepest_point())) == pytest.approx(-1.0)
    patch = SLANT.boundary_samples(30)
    assert patch.shape == (30, 3)
    np.testing.assert_allclose(SLANT.signed_distance(patch), 0.0, atol=1e-14)
    np.testing.assert_allclose(SLANT.inward_normal(patch), np.tile(np.array([1, 2, 2]) / 3, (30, 1)), atol=1e-15)
    line = HalfSpace((0.0, -2.0), 2.0)  # y ≤ −1
    np.testing.assert_allclose(line.boundary_samples(5)[:, 1], -1.0)
    assert line.patch_outline().shape == (4, 2)
    assert line.contains(line.patch_outline()).all()
    with pytest.raises(ValueError, match="non-zero"):
        HalfSpace((0.0, 0.0), 1.0)


# --------------------------------------------------------------------------- NLP form


@given(x=coord, y=coord, z=coord)
def test_halfspace_face_gives_the_depth(x, y, z):
    p = np.array([x, y, z])
    (n, o), = SLANT.faces()
    assert SLANT.nlp_kind == "faces"
    assert float(n @ p) - o == pytest.approx(-float(SLANT.signed_distance(p)), abs=1e-12)
