"""The scalar field of eq. (33) (designer/mission/scalarfield.py): its values against the paper's field
written out, and its slice on a plane against the 3-D field there."""

from __future__ import annotations

import numpy as np

from designer.mission.scalarfield import Field
from factories import mission, paper_field


def test_the_papers_field_has_the_papers_values():
    points = np.random.default_rng(0).uniform(-5, 5, (200, 2))
    np.testing.assert_allclose(mission().field.value(points), paper_field(points), rtol=1e-13, atol=0)
    # Wider points (the state) use their first p components; any leading shape is kept.
    wide = np.hstack([points, np.ones((200, 1))]).reshape(10, 20, 3)
    np.testing.assert_allclose(mission().field.value(wide), paper_field(points).reshape(10, 20), rtol=1e-13, atol=0)


def test_a_slice_is_the_3d_field_on_its_plane():
    field = Field(((0.0, 1.0, -1.0, 2.0), (1.5, -0.5, 0.5, -1.0)), 0.7, ((-2, 2), (-2, 2), (-3, 1)), "K")
    flat = field.slice(2, 0.25)
    xy = np.random.default_rng(1).uniform(-2, 2, (100, 2))
    on_plane = np.hstack([xy, np.full((100, 1), 0.25)])
    np.testing.assert_allclose(flat.value(xy), field.value(on_plane), rtol=1e-13, atol=1e-15)
    assert flat.dim == 2 and flat.domain == ((-2, 2), (-2, 2))


def test_field_units_default_empty_and_kept_through_a_slice():
    assert mission().field.units == ""
    field = mission(field__units=" µg/m³ ").field
    assert field.units == "µg/m³"
    assert Field(((0.0, 0.0, 0.0, 1.0),), 1.0, ((0, 1),) * 3, "K").slice(2, 0.5).units == "K"
