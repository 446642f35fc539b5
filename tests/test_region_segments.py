"""Exact path-against-region and polygon-simplicity tests (designer.geometry) against independent
computations: all-pairs scans and dense sampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer import geometry
from designer.geometry import Box, Disk, HalfSpace, Polygon, Union, _overlapping_pairs, _segments_meet, segments_meet_region

coord = st.floats(-5, 5, allow_nan=False)


@given(st.lists(st.tuples(coord, coord), min_size=1, max_size=40), st.lists(st.tuples(coord, coord), min_size=1, max_size=40),
       st.booleans(), st.sampled_from([1, 7, 10**6]))
def test_sweep_and_prune_finds_exactly_the_overlapping_pairs(first, second, same, chunk):
    if same:
        second = first
    lo1, hi1 = np.array([min(p) for p in first]), np.array([max(p) for p in first])
    lo2, hi2 = np.array([min(p) for p in second]), np.array([max(p) for p in second])
    old, geometry._PAIR_CHUNK = geometry._PAIR_CHUNK, chunk
    try:
        found = [(int(i), int(j)) for ii, jj in _overlapping_pairs(lo1, hi1, lo2, hi2, same) for i, j in zip(ii, jj)]
    finally:
        geometry._PAIR_CHUNK = old
    if same:
        assert len(found) == len(set(found)) and all(i != j for i, j in found)
        found = {tuple(sorted(p)) for p in found}
        expected = {(i, j) for i in range(len(lo1)) for j in range(i + 1, len(lo1)) if lo1[i] <= hi1[j] and lo1[j] <= hi1[i]}
    else:
        assert len(found) == len(set(found))
        found = set(found)
        expected = {(i, j) for i in range(len(lo1)) for j in range(len(lo2)) if lo1[i] <= hi2[j] and lo2[j] <= hi1[i]}
    assert found == expected


def _all_pairs_simple(v: np.ndarray, tol: float) -> bool:
    """The former O(n²) test: no two non-adjacent edges meet."""
    n = len(v)
    a, b = v, np.roll(v, -1, axis=0)
    ii, jj = np.triu_indices(n, k=2)
    keep = ~((ii == 0) & (jj == n - 1))
    return not np.any(_segments_meet(a[ii[keep]], b[ii[keep]], a[jj[keep]], b[jj[keep]], tol))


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
        assert _all_pairs_simple(v, geometry._REL_TOL * scale**2)
    elif "intersect" in message:
        assert not _all_pairs_simple(v, geometry._REL_TOL * scale**2)


def test_the_first_crossing_pair_is_named_as_before():
    with pytest.raises(ValueError, match="edges 0 and 2 intersect"):
        Polygon(((0, 0), (2, 2), (2, 0), (0, 2)))


def test_a_polygon_at_the_vertex_limit_is_checked_quickly_and_one_more_refused():
    theta = np.linspace(0, 2 * np.pi, geometry.MAX_VERTICES, endpoint=False)
    r = 1 + 0.3 * np.sin(7 * theta)
    Polygon(tuple(map(tuple, np.column_stack([r * np.cos(theta), r * np.sin(theta)]))))
    with pytest.raises(ValueError, match="more than designer allows"):
        Polygon(tuple((float(np.cos(t)), float(np.sin(t))) for t in np.linspace(0, 6, geometry.MAX_VERTICES + 1)))


REGIONS = [
    Disk((0.0, 0.0), 1.0),
    Box((-1.0, -0.5), (1.0, 0.5)),
    HalfSpace((1.0, 1.0), 1.0),
    Polygon(((-1.0, -1.0), (1.0, -1.0), (0.0, 0.0), (1.0, 1.0), (-1.0, 1.0))),  # non-convex (a notch)
    Union((Disk((-2.0, 0.0), 0.5), Box((1.0, 1.0), (2.0, 2.0)))),
    Disk((0.0, 0.0, 0.0), 1.0),
    Box((-1.0, -1.0, -1.0), (1.0, 1.0, 0.0)),
    HalfSpace((0.0, 0.0, 1.0), 0.5),
]


@settings(max_examples=150)
@given(st.sampled_from(range(len(REGIONS))), st.data())
def test_segment_against_region_agrees_with_dense_sampling(k, data):
    region = REGIONS[k]
    p = region.dim
    a = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=p, max_size=p)))
    b = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=p, max_size=p)))
    meets = bool(segments_meet_region(region, a[None], b[None])[0])
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    sd = region.signed_distance(a + t * (b - a))
    step = np.linalg.norm(b - a) / 20000 + 1e-9  # and rounding at the boundary
    if np.min(sd) < -step:  # sampling sees the segment inside: it meets
        assert meets
    if np.min(sd) > step:  # sampling sees it clear by more than a step: it does not
        assert not meets


def test_a_long_segment_through_the_region_is_caught_where_sampling_missed_it():
    disk = Disk((0.0, 0.0), 1.0)
    a, b = np.array([[-4e7, 0.5]]), np.array([[4e7, 0.5]])
    assert segments_meet_region(disk, a, b)[0]
    samples = a + np.linspace(0, 1, 400_000)[:, None] * (b - a)  # the former check: 400,000 samples
    assert np.min(disk.signed_distance(samples)) > 0.0
    # touching counts as meeting (the path must lie in the open X_u)
    assert segments_meet_region(disk, np.array([[-2.0, 1.0]]), np.array([[2.0, 1.0]]))[0]
    assert segments_meet_region(Box((0, 0), (1, 1)), np.array([[1.0, 2.0]]), np.array([[1.0, 1.0]]))[0]
