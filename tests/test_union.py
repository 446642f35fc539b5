"""The union of disjoint regions (designer/geometry/union.py): against closed forms and independent second methods."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given

from designer.geometry import Box, Disk, HalfSpace, Polygon, Union, union_members
from shape_cases import L_V, coord


U = Union((Disk((0.0, 0.0), 1.0), Disk((4.0, 0.0), 1.5), Box((-1.0, 3.0), (1.0, 4.0))))


@given(x=coord, y=coord)
def test_union_distance_membership(x, y):
    p = np.array([x, y])
    members = [Disk((0.0, 0.0), 1.0), Disk((4.0, 0.0), 1.5), Box((-1.0, 3.0), (1.0, 4.0))]
    sds = [float(m.signed_distance(p)) for m in members]
    assert float(U.signed_distance(p)) == min(sds)
    assert int(U.member(p)) == int(np.argmin(sds))
    assert bool(U.contains(p)) == any(bool(m.contains(p)) for m in members)
    k = int(np.argmin(sds))
    np.testing.assert_array_equal(U.closest_boundary_point(p), members[k].closest_boundary_point(p))
    # exact: no boundary point of any member is nearer than |sd| (also from inside a member)
    dense = np.vstack([m.boundary_samples(4000) for m in members])
    assert np.min(np.linalg.norm(dense - p, axis=1)) >= abs(min(sds)) - 1e-12


def test_union_basics_and_rejections():
    pts = np.array([[0.0, 0.0], [4.5, 0.0], [0.0, 3.5], [2.0, 2.0]])
    np.testing.assert_array_equal(U.member(pts), [0, 1, 2, 1])  # (2, 2): √8 − 1.5 < √2 < √8 − 1
    np.testing.assert_array_equal(U.contains(pts), [True, True, True, False])
    assert U.inradius == 1.5
    np.testing.assert_array_equal(U.deepest_point(), [4.0, 0.0])
    assert len(U.patch_outline()) == 3 and U.boundary_samples(10).shape == (10, 2)
    np.testing.assert_allclose(U.signed_distance(U.boundary_samples(99)), 0.0, atol=1e-14)
    boxes = Union((Box((0, 0), (1, 1)), Box((2, 0), (3, 1))))
    assert int(boxes.member(np.array([1.6, 0.5]))) == 1
    assert float(boxes.signed_distance(np.array([1.4, 0.5]))) == pytest.approx(0.4)
    for members in [
        (Disk((0, 0), 1.0), Disk((1.5, 0), 1.0)),  # overlapping disks
        (Disk((0, 0), 1.0), Disk((2, 0), 1.0)),  # touching
        (Box((0, 0), (2, 2)), Box((1, 1), (3, 3))),
        (Box((0, 0), (4, 4)), Disk((2, 2), 0.5)),  # nested
        (Polygon(L_V), Box((1.5, 0.5), (3, 3))),
        (Polygon(L_V), Polygon(((1.5, -1), (1.6, -1), (1.6, 3)))),  # edges cross, no vertex inside
        (HalfSpace((0, 1), 0.0), Disk((0, -0.5), 1.0)),
        (Union((Disk((0, 0), 1.0), Disk((5, 0), 1.0))), Disk((5, 1.5), 1.0)),  # nested union
    ]:
        with pytest.raises(ValueError, match="pairwise disjoint"):
            Union(members)
    Union((Polygon(L_V), Polygon(((1.5, 1.5), (3, 1.5), (3, 3)))))  # disjoint: beside the reflex corner
    Union((HalfSpace((0, 0, 1), 0.0), HalfSpace((0, 0, -1), 1.0), Box((0, 0, -0.9), (1, 1, -0.1))))
    with pytest.raises(ValueError, match="different dimensions"):
        Union((Disk((0, 0), 1.0), Box((3, 3, 3), (4, 4, 4))))
    with pytest.raises(NotImplementedError):
        U.casadi_depth(ca.SX.sym("x", 2))


def test_union_members_flattens_nested_unions_in_order():
    a, b, c = Disk((0.0, 0.0), 1.0), Disk((5.0, 0.0), 1.0), Box((-1.0, 3.0), (1.0, 4.0))
    nested = Union((Union((a, b)), c))
    assert union_members(nested) == [a, b, c]
    assert union_members(a) == [a]
    assert nested.nlp_kind == "other"
    with pytest.raises(TypeError):
        nested.faces()
