"""Segment helpers (designer/geometry/segments.py) against all-pairs scans."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from designer.geometry import segments
from designer.geometry.segments import overlapping_pairs

coord = st.floats(-5, 5, allow_nan=False)


@given(st.lists(st.tuples(coord, coord), min_size=1, max_size=40), st.lists(st.tuples(coord, coord), min_size=1, max_size=40),
       st.booleans(), st.sampled_from([1, 7, 10**6]))
def test_sweep_and_prune_finds_exactly_theoverlapping_pairs(first, second, same, chunk):
    if same:
        second = first
    lo1, hi1 = np.array([min(p) for p in first]), np.array([max(p) for p in first])
    lo2, hi2 = np.array([min(p) for p in second]), np.array([max(p) for p in second])
    old, segments.PAIR_CHUNK = segments.PAIR_CHUNK, chunk
    try:
        found = [(int(i), int(j)) for ii, jj in overlapping_pairs(lo1, hi1, lo2, hi2, same) for i, j in zip(ii, jj)]
    finally:
        segments.PAIR_CHUNK = old
    if same:
        assert len(found) == len(set(found)) and all(i != j for i, j in found)
        found = {tuple(sorted(p)) for p in found}
        expected = {(i, j) for i in range(len(lo1)) for j in range(i + 1, len(lo1)) if lo1[i] <= hi1[j] and lo1[j] <= hi1[i]}
    else:
        assert len(found) == len(set(found))
        found = set(found)
        expected = {(i, j) for i in range(len(lo1)) for j in range(len(lo2)) if lo1[i] <= hi2[j] and lo2[j] <= hi1[i]}
    assert found == expected
