"""Straight segments in the plane: whether two meet, and which pairs of many can meet."""

from __future__ import annotations

import math

import numpy as np

#: Most segment pairs compared at once (bounds the memory of the pairwise tests: about 200 bytes a pair).
PAIR_CHUNK = 1_000_000


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The 2-D cross product ``a_x b_y − a_y b_x`` over the last axis, shape (...)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segments_meet(p1, p2, q1, q2, tol: float) -> np.ndarray:
    """True where closed segments p1p2 and q1q2 (broadcast arrays (..., 2)) share a point.

    ``tol`` is the tolerance on the orientation determinants (an area, m²).
    """
    d1 = cross2(p2 - p1, q1 - p1)
    d2 = cross2(p2 - p1, q2 - p1)
    d3 = cross2(q2 - q1, p1 - q1)
    d4 = cross2(q2 - q1, p2 - q1)
    proper = (((d1 > tol) & (d2 < -tol)) | ((d1 < -tol) & (d2 > tol))) & (
        ((d3 > tol) & (d4 < -tol)) | ((d3 < -tol) & (d4 > tol))
    )

    def on_segment(a, b, c, d):  # c collinear with ab (|d| ≤ tol) and within its bounding box
        lo = np.minimum(a, b) - math.sqrt(tol)
        hi = np.maximum(a, b) + math.sqrt(tol)
        return (np.abs(d) <= tol) & np.all((c >= lo) & (c <= hi), axis=-1)

    touching = on_segment(p1, p2, q1, d1) | on_segment(p1, p2, q2, d2)
    touching |= on_segment(q1, q2, p1, d3) | on_segment(q1, q2, p2, d4)
    return proper | touching


def overlapping_pairs(lo1, hi1, lo2, hi2, same: bool):
    """Index pairs ``(i, j)`` of intervals ``[lo1[i], hi1[i]]`` and ``[lo2[j], hi2[j]]`` that
    overlap, in chunks of about :data:`PAIR_CHUNK` pairs (sweep and prune: sort the second set by
    its starts; an interval meets only those starting before it ends). With ``same`` the two sets
    are one and each unordered pair comes once, as ``i`` before ``j`` in that order. Yields pairs
    of index arrays; every overlapping pair is in one of them (pairs of segments that can cross
    have overlapping x extents)."""
    order = np.argsort(lo2, kind="stable")
    starts_sorted = lo2[order]
    if same:
        rows = order  # row r is interval order[r]; its candidates are the sorted positions after r
        first = np.arange(1, len(order) + 1)
        last = np.searchsorted(starts_sorted, hi1[order], side="right")
    else:
        rows = np.arange(len(lo1))
        first = np.zeros(len(lo1), int)
        last = np.searchsorted(starts_sorted, hi1, side="right")
    counts = np.maximum(last - first, 0)
    ends = np.cumsum(counts)
    r0 = 0
    while r0 < len(rows):
        base = ends[r0 - 1] if r0 else 0
        r1 = max(r0 + 1, int(np.searchsorted(ends, base + PAIR_CHUNK, side="right")))
        c = counts[r0:r1]
        pos = np.repeat(first[r0:r1], c) + np.arange(int(c.sum())) - np.repeat(ends[r0:r1] - c - base, c)
        i, j = np.repeat(rows[r0:r1], c), order[pos]
        if not same:
            keep = hi2[j] >= lo1[i]
            i, j = i[keep], j[keep]
        yield i, j
        r0 = r1


def overlap_count(lo: np.ndarray, hi: np.ndarray) -> int:
    """How many unordered pairs of the intervals ``[lo, hi]`` overlap."""
    starts = np.sort(lo)
    return int(np.sum(np.searchsorted(starts, hi, side="right")) - len(lo) * (len(lo) + 1) // 2)
