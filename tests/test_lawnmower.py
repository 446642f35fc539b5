"""Lawn-mower sweeps (designer/geometry/lawnmower.py): against closed forms and independent second methods."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.geometry import Box, LawnMower, Polygon, Polyline
from shape_cases import HEXAGON, L_V, TRIANGLE_V


def line_pairs(path):
    """The sweep lines of a lawnmower: every other segment, starting with the first."""
    p = np.asarray(path.points)
    return [(p[i], p[i + 1]) for i in range(0, len(p) - 1, 2)]


@pytest.mark.parametrize(
    "lower, upper, spacing, direction",
    [
        ((0, 0), (20, 10), 3.0, "x"),
        ((0, 0), (20, 10), 2.5, "x"),  # divides exactly: 4 lines, margins 1.25
        ((-1, 2), (4, 3), 0.3, "y"),
        ((0, 0), (20, 10), 10.0, "x"),  # a single line
        ((0, 0), (20, 10), 15.0, "y"),
    ],
)
def test_lawnmower_over_rectangle(lower, upper, spacing, direction):
    path = LawnMower.over_rectangle(lower, upper, spacing, direction)
    box = Box(lower, upper)
    along = 0 if direction == "x" else 1
    width = upper[along] - lower[along]
    height = upper[1 - along] - lower[1 - along]
    n = math.ceil(height / spacing - 1e-9)
    assert isinstance(path, Polyline) and not path.closed
    assert path.length == pytest.approx(n * width + (n - 1) * spacing, rel=1e-13)
    assert box.contains(np.asarray(path.points)).all()
    lines = line_pairs(path)
    assert len(lines) == n
    offsets = [a[1 - along] for a, _ in lines]
    for a, b in lines:
        assert a[1 - along] == b[1 - along]  # parallel to the sweep direction
        assert abs(b[along] - a[along]) == pytest.approx(width)
    np.testing.assert_allclose(np.diff(offsets), spacing, rtol=1e-12)
    # centred: the strips of width `spacing` around the lines cover the site
    assert offsets[0] - lower[1 - along] == pytest.approx(upper[1 - along] - offsets[-1])
    assert offsets[0] - lower[1 - along] <= spacing / 2 + 1e-12


U_SHAPE = ((0, 0), (4, 0), (4, 4), (3, 4), (3, 1), (1, 1), (1, 4), (0, 4))


@pytest.mark.parametrize(
    "vertices, spacing, angle",
    [
        (HEXAGON, 0.5, 0.0),
        (HEXAGON, 0.37, 0.7),
        (TRIANGLE_V, 0.4, -1.2),
        (L_V, 0.35, 0.0),
        (L_V[::-1], 0.25, 0.5),
        (U_SHAPE, 0.5, 0.0),  # two pieces per line in the arms
        (U_SHAPE, 0.45, math.pi / 2),
    ],
)
def test_lawnmower_over_polygon_stays_inside(vertices, spacing, angle):
    path = LawnMower.over_polygon(vertices, spacing, angle)
    poly = Polygon(vertices)
    assert np.max(poly.signed_distance(path.samples(4000))) <= 1e-9
    assert np.max(poly.signed_distance(np.asarray(path.points))) <= 1e-9
    # sweep lines parallel to the angle, `spacing` apart across it, centred in the polygon's extent
    d = np.array([math.cos(angle), math.sin(angle)])
    across = np.array([-d[1], d[0]])
    pts = np.asarray(path.points)
    seg = np.diff(pts, axis=0)
    level = pts[:-1] @ across
    on_lines = np.abs(seg @ across) < 1e-9
    extent = np.asarray(vertices, float) @ across
    n = math.ceil((extent.max() - extent.min()) / spacing)
    first = extent.min() + (extent.max() - extent.min() - (n - 1) * spacing) / 2
    expected = first + spacing * np.arange(n)
    for y in expected:  # every sweep line is swept ...
        assert np.any(on_lines & (np.abs(level - y) < 1e-9))
    # ... and covers the whole chord of the polygon on that line (the dense samples on the line)
    on_sweep = on_lines & (np.min(np.abs(level[:, None] - expected[None, :]), axis=1) < 1e-9)
    line_len = float(np.sum(np.linalg.norm(seg[on_sweep], axis=1)))
    chords = 0.0
    for y in expected:
        t = np.linspace(-6.0, 6.0, 24001)
        probe = y * across + t[:, None] * d
        chords += np.count_nonzero(poly.contains(probe)) * (t[1] - t[0])
    assert line_len == pytest.approx(chords, abs=n * 1e-3)


def test_lawnmower_rejections():
    with pytest.raises(ValueError, match=r"lawnmower: spacing 30 larger than the site \(20 × 10\)"):
        LawnMower.over_rectangle((0, 0), (20, 10), 30)
    with pytest.raises(ValueError, match="larger than the site"):
        LawnMower.over_rectangle((0, 0), (20, 10), 12, direction="x")
    with pytest.raises(ValueError, match="larger than the site"):
        LawnMower.over_polygon(TRIANGLE_V, 5.0)
    with pytest.raises(ValueError, match="must be > 0"):
        LawnMower.over_rectangle((0, 0), (20, 10), 0.0)
    with pytest.raises(ValueError, match="intersect"):
        LawnMower.over_polygon(((0, 0), (1, 1), (1, 0), (0, 1)), 0.1)
    with pytest.raises(TypeError):
        LawnMower()
