"""GPS regions and measurement paths.

A region is the set ``X_a`` where the agent has GPS; a path is the arc-length parametrised curve
``x_d(s)`` in ``X_u`` along which it measures the field. Every function is vectorised over the
leading axes of its point arguments.

Regions (:class:`Disk`, :class:`Box`, :class:`Polygon`, :class:`HalfSpace`, :class:`Union`) share
one protocol:

    dim                          number of position components p (2 or 3)
    inradius                     depth of the deepest interior point, metres (``math.inf`` for a
                                 half-space)
    signed_distance(points)      (..., p) -> (...): exact Euclidean distance to the boundary,
                                 negative inside, positive outside
    contains(points)             (..., p) -> bool (...): the closed set
    closest_boundary_point(pts)  (..., p) -> (..., p): the nearest boundary point (eq. 27), for
                                 points inside or outside
    inward_normal(bpts)          (..., p) -> (..., p): unit normal into the region at boundary
                                 points (at a polygon or box corner: the normalised bisector of the
                                 faces' normals)
    deepest_point()              (p,): a point of maximal depth
    boundary_samples(n)          (n, p): points on the boundary, for plots and checks
    patch_outline()              (k, 2) outline for 2-D plots (a list of them for a union)
    casadi_depth(x)              CasADi expression of the depth (positive inside) at the columns of
                                 x, (p, k) -> (1, k), for ``depth >= d`` constraints (a non-convex
                                 polygon and a union raise NotImplementedError: use projections)

Paths (:class:`Circle`, :class:`Polyline`, :class:`Spline`; :class:`LawnMower` builds polylines)
share another:

    dim, closed, length
    point(s), tangent(s), curvature(s)   s of any shape -> (..., p), (..., p), (...)
    closest_arclength(point)             float in [0, length) (closed) or [0, length] (open)
    samples(n)                           (n, p), evenly spaced in arc length, both ends included
                                         (a closed path repeats its start at the end)
    casadi_point(s), casadi_tangent(s)   CasADi expressions, s scalar or a (1, k) row -> (p, k)

Arc length outside ``[0, length]`` wraps for a closed path and is clamped for an open one.
Constructors of the new shapes take coordinates in any sequence form, store them as tuples of
floats and raise ``ValueError`` naming the problem on invalid input (:class:`Disk` and
:class:`Circle` keep their fields as given and do not validate, as before).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

#: Relative tolerance (of a shape's size) under which two points count as the same point.
_REL_TOL = 1e-12
#: Added under the square root of the disk's CasADi depth, m²: keeps its gradient finite at the centre.
CASADI_SQRT_EPS = 1e-12
#: How far inside the plane :meth:`HalfSpace.deepest_point` is placed, metres (its depth is unbounded).
HALFSPACE_DEEPEST_DEPTH = 1.0
#: Most vertices of a polygon and points of a polyline (a lawn mower's sweep included): the
#: simplicity and path-against-region tests compare pairs of segments.
MAX_VERTICES = 10_000
#: Most segment pairs compared at once (bounds the memory of the pairwise tests: about 200 bytes a pair).
_PAIR_CHUNK = 1_000_000


# --------------------------------------------------------------------------- helpers


def _points(points, dim: int, who: str) -> np.ndarray:
    """``points`` as a float array whose last axis has length ``dim``."""
    x = np.asarray(points, float)
    if x.ndim == 0 or x.shape[-1] != dim:
        raise ValueError(f"{who}: points must have shape (..., {dim}), got {x.shape}")
    return x


def _vector(values, who: str, name: str, dims=(2, 3)) -> tuple[float, ...]:
    """A finite coordinate tuple of allowed length."""
    try:
        v = np.asarray(values, float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {name} must be a sequence of numbers, got {values!r}") from None
    if v.ndim != 1 or len(v) not in dims:
        allowed = " or ".join(str(d) for d in dims)
        raise ValueError(f"{who}: {name} must have {allowed} coordinates, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{who}: {name} must be finite, got {tuple(v.tolist())}")
    return tuple(float(c) for c in v)


def _point_list(values, who: str, name: str, dims=(2, 3)) -> np.ndarray:
    """An (m, p) finite array of points, p in ``dims``."""
    try:
        arr = np.asarray(values, float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {name} must be a sequence of equally long coordinate tuples") from None
    if arr.ndim != 2 or arr.shape[1] not in dims:
        allowed = " or ".join(str(d) for d in dims)
        raise ValueError(f"{who}: {name} must be points with {allowed} coordinates, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{who}: {name} must be finite")
    return arr


def _chain(values, closed: bool, who: str, noun: str) -> np.ndarray:
    """The points of a polyline or spline, checked: enough of them, no two consecutive ones equal,
    and (closed) the last not repeating the first. Shape (k, p)."""
    pts = _point_list(values, who, noun)
    need = 3 if closed else 2
    if len(pts) < need:
        raise ValueError(f"{who}: fewer than {need} {noun} (got {len(pts)})")
    if len(pts) > MAX_VERTICES:
        raise ValueError(f"{who}: {len(pts)} {noun}, more than designer allows ({MAX_VERTICES})")
    scale = max(1.0, float(np.max(np.ptp(pts, axis=0))))
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    for k in np.flatnonzero(gaps <= _REL_TOL * scale):
        raise ValueError(f"{who}: {noun} {k} and {k + 1} coincide")
    if closed and np.linalg.norm(pts[-1] - pts[0]) <= _REL_TOL * scale:
        raise ValueError(f"{who}: the last {noun[:-1]} repeats the first; list each once (closed=True joins them)")
    return pts


def _as_tuples(arr: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(c) for c in row) for row in arr)


def _ca(x):
    """A CasADi matrix from a symbol or numbers (a 1-D array becomes a column)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, float))


def _ca_columns(x, dim: int, who: str):
    x = _ca(x)
    if x.shape[0] != dim:
        raise ValueError(f"{who}: casadi_depth needs a ({dim}, k) point, got {x.shape}")
    return x


def _fmin_all(terms):
    out = terms[0]
    for t in terms[1:]:
        out = ca.fmin(out, t)
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0.0, n, 1.0)


def _fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly evenly spread unit vectors in R^3."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _perimeter_samples(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced along the closed polygon ``vertices`` (start at vertex 0, end excluded)."""
    closed = np.vstack([vertices, vertices[:1]])
    seg = np.diff(closed, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    s = np.linspace(0.0, cum[-1], n, endpoint=False)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lens) - 1)
    return closed[k] + seg[k] * ((s - cum[k]) / lens[k])[:, None]


def _overlapping_pairs(lo1, hi1, lo2, hi2, same: bool):
    """Index pairs ``(i, j)`` of intervals ``[lo1[i], hi1[i]]`` and ``[lo2[j], hi2[j]]`` that
    overlap, in chunks of about :data:`_PAIR_CHUNK` pairs (sweep and prune: sort the second set by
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
        r1 = max(r0 + 1, int(np.searchsorted(ends, base + _PAIR_CHUNK, side="right")))
        c = counts[r0:r1]
        pos = np.repeat(first[r0:r1], c) + np.arange(int(c.sum())) - np.repeat(ends[r0:r1] - c - base, c)
        i, j = np.repeat(rows[r0:r1], c), order[pos]
        if not same:
            keep = hi2[j] >= lo1[i]
            i, j = i[keep], j[keep]
        yield i, j
        r0 = r1


def _overlap_count(lo: np.ndarray, hi: np.ndarray) -> int:
    """How many unordered pairs of the intervals ``[lo, hi]`` overlap."""
    starts = np.sort(lo)
    return int(np.sum(np.searchsorted(starts, hi, side="right")) - len(lo) * (len(lo) + 1) // 2)


def segments_meet_region(region, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether each closed segment ``a[k] b[k]`` (arrays (k, p), metres) shares a point with the
    closed ``region``: exact up to rounding, no sampling (a half-space and a disk or ball by their
    distance to the segment, a box by clipping the segment to its slabs, a polygon by its
    containing an end or an edge crossing the segment; a union member by member)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if isinstance(region, Union):
        return np.any([segments_meet_region(m, a, b) for m in region.regions], axis=0)
    if isinstance(region, HalfSpace):  # linear along the segment: its least is at an end
        return region.contains(a) | region.contains(b)
    if isinstance(region, Disk):
        c = np.asarray(region.center, float)
        d = b - a
        dd = np.einsum("ij,ij->i", d, d)
        t = np.clip(np.einsum("ij,ij->i", c - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        return np.linalg.norm(a + t[:, None] * d - c, axis=1) <= region.radius
    if isinstance(region, Box):
        lo, hi = np.asarray(region.lower), np.asarray(region.upper)
        d = b - a
        t0, t1 = np.zeros(len(a)), np.ones(len(a))
        with np.errstate(divide="ignore", invalid="ignore"):
            for k in range(a.shape[1]):
                flat = d[:, k] == 0.0
                u, v = (lo[k] - a[:, k]) / d[:, k], (hi[k] - a[:, k]) / d[:, k]
                enter, leave = np.minimum(u, v), np.maximum(u, v)
                inside = (a[:, k] >= lo[k]) & (a[:, k] <= hi[k])
                t0 = np.where(flat, np.where(inside, t0, 2.0), np.maximum(t0, enter))
                t1 = np.where(flat, np.where(inside, t1, -1.0), np.minimum(t1, leave))
        return t0 <= t1
    if isinstance(region, Polygon):
        hit = region.contains(a) | region.contains(b)
        v = np.asarray(region.vertices, float)
        e1, e2 = v, np.roll(v, -1, axis=0)
        lo1, hi1 = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
        for i, j in _overlapping_pairs(lo1, hi1, np.minimum(e1[:, 0], e2[:, 0]), np.maximum(e1[:, 0], e2[:, 0]), False):
            meet = _segments_meet(a[i], b[i], e1[j], e2[j], 0.0)
            hit[i[meet]] = True
        return hit
    raise TypeError(f"no segment test for {type(region).__name__}")


def _check_count(n, who: str) -> int:
    if int(n) != n or n < 1:
        raise ValueError(f"{who}: the number of samples must be a positive integer, got {n!r}")
    return int(n)


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _segments_meet(p1, p2, q1, q2, tol: float) -> np.ndarray:
    """True where closed segments p1p2 and q1q2 (broadcast arrays (..., 2)) share a point.

    ``tol`` is the tolerance on the orientation determinants (an area, m²).
    """
    d1 = _cross2(p2 - p1, q1 - p1)
    d2 = _cross2(p2 - p1, q2 - p1)
    d3 = _cross2(q2 - q1, p1 - q1)
    d4 = _cross2(q2 - q1, p2 - q1)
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


# --------------------------------------------------------------------------- regions


@dataclass(frozen=True)
class Disk:
    """A disk-shaped GPS region.

    Parameters
    ----------
    center : tuple of float, length p, metres
    radius : float, metres, > 0
    """

    center: tuple[float, ...]
    radius: float

    @property
    def dim(self) -> int:
        return len(self.center)

    @property
    def inradius(self) -> float:
        """Depth of the deepest interior point, metres (bounds the cushion depth)."""
        return self.radius

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the boundary, metres: negative inside, positive outside.

        points : ndarray, shape (..., p), metres.  Returns shape (...).
        """
        d = np.asarray(points, float) - np.asarray(self.center)
        return np.linalg.norm(d, axis=-1) - self.radius

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where the point lies in the closed region. Shape (...)."""
        return self.signed_distance(points) <= 0.0

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """The point of the boundary nearest each point (eq. 27), shape (..., p).

        The centre itself has every boundary point at the same distance; it maps to the point in +x.
        """
        c = np.asarray(self.center)
        d = np.asarray(points, float) - c
        r = np.linalg.norm(d, axis=-1, keepdims=True)
        e = np.zeros_like(d)
        e[..., 0] = 1.0
        direction = np.where(r > 0.0, d / np.where(r > 0.0, r, 1.0), e)
        return c + self.radius * direction

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        """Unit normal pointing into the region at boundary points, shape (..., p)."""
        d = np.asarray(self.center) - np.asarray(boundary_points, float)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def deepest_point(self) -> np.ndarray:
        """The centre, shape (p,)."""
        return np.asarray(self.center, float).copy()

    def boundary_samples(self, n: int) -> np.ndarray:
        """``n`` points on the boundary, shape (n, p): evenly spaced angles from the +x point
        (end excluded) in 2-D, a Fibonacci lattice on the sphere in 3-D."""
        n = _check_count(n, "disk")
        c = np.asarray(self.center, float)
        if self.dim == 2:
            a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
            return c + self.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
        if self.dim == 3:
            return c + self.radius * _fibonacci_sphere(n)
        raise ValueError(f"disk: boundary samples exist in 2-D and 3-D, this disk has dim {self.dim}")

    def patch_outline(self, k: int = 256) -> np.ndarray:
        """The boundary as a ``k``-gon for 2-D plots, shape (k, 2)."""
        if self.dim != 2:
            raise ValueError(f"disk: patch_outline is for 2-D regions, this one has dim {self.dim}")
        return self.boundary_samples(k)

    def casadi_depth(self, x):
        """``R − sqrt(‖x − c‖² + ε)`` at the columns of ``x`` (p, k), shape (1, k).

        ``ε`` = :data:`CASADI_SQRT_EPS` keeps the expression smooth at the centre; it lowers the depth
        by at most ``√ε`` (1e-6 m) there and by ``ε / (2‖x − c‖)`` elsewhere.
        """
        x = _ca_columns(x, self.dim, "disk")
        d = x - ca.repmat(ca.DM(self.center), 1, x.shape[1])
        return self.radius - ca.sqrt(ca.sum1(d**2) + CASADI_SQRT_EPS)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box (a rectangle in 2-D), the closed set ``lower ≤ x ≤ upper``.

    Parameters
    ----------
    lower, upper : tuple of float, length 2 or 3, metres, ``lower < upper`` componentwise
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        lo = _vector(self.lower, "box", "lower")
        hi = _vector(self.upper, "box", "upper")
        if len(lo) != len(hi):
            raise ValueError(f"box: lower has {len(lo)} coordinates but upper has {len(hi)}")
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                raise ValueError(f"box: lower[{i}] = {a:g} must be < upper[{i}] = {b:g} (zero or negative extent)")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def dim(self) -> int:
        return len(self.lower)

    @cached_property
    def _center(self) -> np.ndarray:
        return (np.asarray(self.lower) + np.asarray(self.upper)) / 2.0

    @cached_property
    def _half(self) -> np.ndarray:
        return (np.asarray(self.upper) - np.asarray(self.lower)) / 2.0

    @property
    def inradius(self) -> float:
        """Half the smallest side, metres."""
        return float(np.min(self._half))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance to the boundary, metres, shape (...)."""
        x = _points(points, self.dim, "box")
        q = np.abs(x - self._center) - self._half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        inside = np.minimum(np.max(q, axis=-1), 0.0)
        return outside + inside

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where ``lower ≤ x ≤ upper`` (exact at the boundary), shape (...)."""
        x = _points(points, self.dim, "box")
        return np.all((x >= np.asarray(self.lower)) & (x <= np.asarray(self.upper)), axis=-1)

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """Nearest boundary point, shape (..., p): the clipped point from outside, the projection on
        the nearest face from inside (ties: the lowest axis, then the upper face)."""
        x = _points(points, self.dim, "box")
        c, h = self._center, self._half
        q = np.abs(x - c) - h
        inside = np.all(q <= 0.0, axis=-1, keepdims=True)
        clipped = np.clip(x, np.asarray(self.lower), np.asarray(self.upper))
        axis = np.argmax(q, axis=-1)[..., None]  # the nearest face's axis, (..., 1)
        side = np.where(np.take_along_axis(x - c, axis, axis=-1) < 0.0, -1.0, 1.0)
        face = x.copy()
        np.put_along_axis(face, axis, c[axis] + side * h[axis], axis=-1)
        return np.where(inside, face, clipped)

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        """Unit inward normal, shape (..., p): the face's normal, or at an edge or corner the
        normalised sum of the normals of the faces that meet there (their bisector). Points off the
        boundary are first projected onto it."""
        y = self.closest_boundary_point(boundary_points)
        tol = 1e-9 * float(np.max(self._half))
        n = np.where(np.abs(y - np.asarray(self.lower)) <= tol, 1.0, 0.0)
        n = n - np.where(np.abs(y - np.asarray(self.upper)) <= tol, 1.0, 0.0)
        return _unit(n)

    def deepest_point(self) -> np.ndarray:
        """The centre, shape (p,)."""
        return self._center.copy()

    def corners(self) -> np.ndarray:
        """The 2^p corners, shape (2^p, p); in 2-D counter-clockwise from ``lower``."""
        lo, hi = self.lower, self.upper
        if self.dim == 2:
            return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        grid = np.array(np.meshgrid(*zip(lo, hi), indexing="ij"))
        return grid.reshape(self.dim, -1).T

    def boundary_samples(self, n: int) -> np.ndarray:
        """``n`` boundary points, shape (n, p): evenly spaced along the perimeter from ``lower``
        counter-clockwise (end excluded) in 2-D; a Fibonacci sphere projected radially from the
        centre onto the faces in 3-D (not evenly spaced)."""
        n = _check_count(n, "box")
        if self.dim == 2:
            return _perimeter_samples(self.corners(), n)
        d = _fibonacci_sphere(n)
        t = 1.0 / np.max(np.abs(d) / self._half, axis=1)
        return self._center + d * t[:, None]

    def patch_outline(self) -> np.ndarray:
        """The four corners, shape (4, 2) (2-D only)."""
        if self.dim != 2:
            raise ValueError(f"box: patch_outline is for 2-D regions, this one has dim {self.dim}")
        return self.corners()

    def casadi_depth(self, x):
        """The least distance to the faces' planes, ``min_i min(x_i − lower_i, upper_i − x_i)``,
        shape (1, k): piecewise smooth, equal to the depth inside, negative outside."""
        x = _ca_columns(x, self.dim, "box")
        terms = []
        for i in range(self.dim):
            terms.append(x[i, :] - self.lower[i])
            terms.append(self.upper[i] - x[i, :])
        return _fmin_all(terms)


@dataclass(frozen=True)
class Polygon:
    """A simple polygon in 2-D, convex or not, the closed set bounded by its edges.

    Parameters
    ----------
    vertices : tuple of (x, y), metres, at least 3, in either orientation, each listed once (do not
        repeat the first at the end). Edge ``k`` joins vertex ``k`` to vertex ``k + 1`` (the last
        edge joins the last vertex to the first); error messages count edges this way.

    Self-intersecting outlines (also edges that touch or overlap), zero area and repeated
    consecutive vertices are rejected. Results do not depend on the orientation; internally the
    vertices are kept counter-clockwise.
    """

    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self):
        try:
            count = len(self.vertices)
        except TypeError:
            raise ValueError("polygon: vertices must be a sequence of (x, y) pairs") from None
        if count < 3:
            raise ValueError(f"polygon: fewer than 3 vertices (got {count})")
        if count > MAX_VERTICES:
            raise ValueError(f"polygon: {count} vertices, more than designer allows ({MAX_VERTICES}); simplify the outline")
        v = _point_list(self.vertices, "polygon", "vertices", dims=(2,))
        n = len(v)
        scale = max(1.0, float(np.max(np.ptp(v, axis=0))))
        lens = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        for k in range(n):
            if lens[k] <= _REL_TOL * scale:
                if k == n - 1:
                    raise ValueError(
                        f"polygon: the last vertex repeats the first (vertices {n - 1} and 0 coincide); "
                        "list each vertex once"
                    )
                raise ValueError(f"polygon: vertices {k} and {k + 1} coincide")
        if np.linalg.svd(v - v.mean(axis=0), compute_uv=False)[-1] <= _REL_TOL * scale:
            raise ValueError("polygon: zero area (all vertices on one line)")
        tol = _REL_TOL * scale**2
        a, b = v, np.roll(v, -1, axis=0)
        for i in range(n):
            # adjacent edges i and i+1 share vertex i+1: they overlap if the edge folds back
            j = (i + 1) % n
            s, p, q = b[i], a[i], b[j]
            if abs(float(_cross2(p - s, q - s))) <= tol and float(np.dot(p - s, q - s)) > 0.0:
                lo, hi = sorted((i, j))
                raise ValueError(f"polygon: edges {lo} and {hi} overlap (the outline folds back at vertex {j})")
        if n > 3:
            first = None  # the least crossing pair (i, j), i < j, as an all-pairs scan would find first
            lo, hi = np.minimum(a, b) - math.sqrt(tol), np.maximum(a, b) + math.sqrt(tol)
            # sweep along the axis on which fewer edge extents overlap; prune by the other one
            axis = int(np.argmin([_overlap_count(lo[:, k], hi[:, k]) for k in range(2)]))
            other = 1 - axis
            for ii, jj in _overlapping_pairs(lo[:, axis], hi[:, axis], lo[:, axis], hi[:, axis], True):
                ii, jj = np.minimum(ii, jj), np.maximum(ii, jj)
                keep = (jj - ii >= 2) & ~((ii == 0) & (jj == n - 1))  # adjacent edges share a vertex
                keep &= (lo[ii, other] <= hi[jj, other]) & (lo[jj, other] <= hi[ii, other])
                ii, jj = ii[keep], jj[keep]
                hit = _segments_meet(a[ii], b[ii], a[jj], b[jj], tol)
                if np.any(hit):
                    k = int(np.lexsort((jj[hit], ii[hit]))[0])
                    pair = (int(ii[hit][k]), int(jj[hit][k]))
                    first = pair if first is None else min(first, pair)
            if first is not None:
                raise ValueError(f"polygon: edges {first[0]} and {first[1]} intersect")
        if abs(0.5 * float(np.sum(_cross2(v, np.roll(v, -1, axis=0))))) <= tol:  # a guard; simple outlines have area
            raise ValueError("polygon: zero area")
        object.__setattr__(self, "vertices", _as_tuples(v))

    # ---- derived data (counter-clockwise)

    @cached_property
    def _ccw(self) -> np.ndarray:
        v = np.asarray(self.vertices, float)
        area = 0.5 * float(np.sum(_cross2(v, np.roll(v, -1, axis=0))))
        v = v if area > 0.0 else v[::-1].copy()
        v.flags.writeable = False
        return v

    @cached_property
    def _edges(self):
        a = self._ccw
        d = np.roll(a, -1, axis=0) - a
        lens = np.linalg.norm(d, axis=1)
        normals = np.stack([-d[:, 1], d[:, 0]], axis=1) / lens[:, None]  # left of a CCW edge = inside
        return a, d, lens, normals

    @cached_property
    def _scale(self) -> float:
        return max(1.0, float(np.max(np.ptp(self._ccw, axis=0))))

    @property
    def dim(self) -> int:
        return 2

    @property
    def area(self) -> float:
        v = self._ccw
        return 0.5 * float(np.sum(_cross2(v, np.roll(v, -1, axis=0))))

    @cached_property
    def is_convex(self) -> bool:
        v = self._ccw
        turn = _cross2(np.roll(v, -1, axis=0) - v, np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0))
        return bool(np.all(turn >= -_REL_TOL * self._scale**2))

    # ---- distance

    def _nearest_edges(self, x: np.ndarray):
        """For points (m, 2): squared distance, nearest edge index, its parameter t, inside flag."""
        a, d, lens, _ = self._edges
        dd = lens**2
        E = len(a)
        m = len(x)
        d2 = np.empty(m)
        k = np.empty(m, dtype=int)
        t = np.empty(m)
        inside = np.empty(m, dtype=bool)
        b = a + d
        chunk = max(1, 2_000_000 // E)
        for lo in range(0, m, chunk):
            p = x[lo : lo + chunk]
            rel = p[:, None, :] - a[None, :, :]
            tt = np.clip(np.einsum("mek,ek->me", rel, d) / dd, 0.0, 1.0)
            diff = rel - tt[..., None] * d
            dist2 = np.einsum("mek,mek->me", diff, diff)
            kk = np.argmin(dist2, axis=1)
            rows = np.arange(len(p))
            d2[lo : lo + chunk] = dist2[rows, kk]
            k[lo : lo + chunk] = kk
            t[lo : lo + chunk] = tt[rows, kk]
            # even-odd rule
            py = p[:, 1][:, None]
            ay, by = a[:, 1][None, :], b[:, 1][None, :]
            straddle = (ay > py) != (by > py)
            dy = np.where(by != ay, by - ay, 1.0)
            xint = a[:, 0][None, :] + (py - ay) * d[:, 0][None, :] / dy
            crossings = np.sum(straddle & (p[:, 0][:, None] < xint), axis=1)
            inside[lo : lo + chunk] = crossings % 2 == 1
        return d2, k, t, inside

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance (the nearest edge, sign by the even-odd rule), shape (...)."""
        x = _points(points, 2, "polygon")
        flat = x.reshape(-1, 2)
        d2, _, _, inside = self._nearest_edges(flat)
        dist = np.sqrt(d2)
        return np.where(inside, -dist, dist).reshape(x.shape[:-1])

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True inside or within ``1e-12 × size`` of the boundary (the closed set), shape (...)."""
        return self.signed_distance(points) <= _REL_TOL * self._scale

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """The projection on the nearest edge (ties: the lowest counter-clockwise edge), (..., 2)."""
        x = _points(points, 2, "polygon")
        flat = x.reshape(-1, 2)
        _, k, t, _ = self._nearest_edges(flat)
        a, d, _, _ = self._edges
        return (a[k] + t[:, None] * d[k]).reshape(x.shape)

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        """Unit inward normal of the nearest edge; at a vertex (within 1e-9 × size) the normalised
        bisector of the two edges' inward normals (it points inside at convex and reflex vertices
        alike). Shape (..., 2)."""
        x = _points(boundary_points, 2, "polygon")
        flat = x.reshape(-1, 2)
        _, k, t, _ = self._nearest_edges(flat)
        a, d, lens, normals = self._edges
        E = len(a)
        tol = 1e-9 * self._scale
        at_start = t * lens[k] <= tol
        at_end = (1.0 - t) * lens[k] <= tol
        n = normals[k].copy()
        prev = normals[(k - 1) % E]
        nxt = normals[(k + 1) % E]
        n = np.where(at_start[:, None], n + prev, np.where(at_end[:, None], n + nxt, n))
        return _unit(n).reshape(x.shape)

    # ---- depth

    @cached_property
    def _deepest(self) -> np.ndarray:
        if self.is_convex:
            from scipy.optimize import linprog

            a, _, _, normals = self._edges
            # maximise r subject to normals_k · (x − a_k) ≥ r
            A = np.hstack([-normals, np.ones((len(a), 1))])
            bvec = -np.einsum("ek,ek->e", normals, a)
            free = (None, None)
            res = linprog([0.0, 0.0, -1.0], A_ub=A, b_ub=bvec, bounds=[free, free, (0.0, None)], method="highs")
            if res.status == 0:
                return np.asarray(res.x[:2], float)
        # non-convex (or a failed LP): grid search over the bounding box, then zoom in
        v = self._ccw
        lo, hi = v.min(axis=0), v.max(axis=0)
        best = v[0]
        nx = 161
        gx = np.linspace(lo[0], hi[0], nx)
        gy = np.linspace(lo[1], hi[1], nx)
        cell = (hi - lo) / (nx - 1)
        for _ in range(7):
            pts = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
            sd = self.signed_distance(pts)
            best = pts[int(np.argmin(sd))]
            span = 2.0 * cell
            gx = np.linspace(best[0] - span[0], best[0] + span[0], 21)
            gy = np.linspace(best[1] - span[1], best[1] + span[1], 21)
            cell = 2.0 * span / 20
        return np.asarray(best, float)

    def deepest_point(self) -> np.ndarray:
        """A point of maximal depth, shape (2,): the Chebyshev centre by linear programming
        (scipy.optimize.linprog) for a convex polygon; for a non-convex one a grid search
        (161 × 161 over the bounding box, then six zooms), accurate to about 1e-6 of the size
        unless two distant local maxima of the depth nearly tie."""
        return self._deepest.copy()

    @cached_property
    def inradius(self) -> float:
        """Depth of :meth:`deepest_point`, metres."""
        return float(-self.signed_distance(self._deepest))

    def boundary_samples(self, n: int) -> np.ndarray:
        """``n`` points evenly spaced along the perimeter, counter-clockwise from the first
        counter-clockwise vertex (end excluded), shape (n, 2)."""
        return _perimeter_samples(self._ccw, _check_count(n, "polygon"))

    def patch_outline(self) -> np.ndarray:
        """The vertices, counter-clockwise, shape (k, 2)."""
        return np.array(self._ccw)

    def casadi_depth(self, x):
        """For a convex polygon, ``min_k n_k · (x − a_k)`` over the edges' inward unit normals,
        shape (1, k): the exact depth inside, piecewise smooth. A non-convex polygon raises
        ``NotImplementedError`` (no single smooth expression; use projections instead)."""
        if not self.is_convex:
            raise NotImplementedError(
                "polygon: casadi_depth needs a convex polygon; this one is non-convex - constrain with "
                "projections (closest_boundary_point / inward_normal) instead"
            )
        x = _ca_columns(x, 2, "polygon")
        a, _, _, normals = self._edges
        terms = [float(nk[0]) * x[0, :] + float(nk[1]) * x[1, :] - float(nk @ ak) for nk, ak in zip(normals, a)]
        return _fmin_all(terms)


@dataclass(frozen=True)
class HalfSpace:
    """The half-space ``{x : normal · x ≥ offset}`` in 2-D or 3-D (e.g. GPS only at the surface,
    ``z ≥ 0``, for an underwater agent: ``HalfSpace((0, 0, 1), 0)``).

    ``normal`` is normalised in ``__post_init__`` and ``offset`` divided by the same norm, so the
    set is unchanged: ``HalfSpace((0, 0, 2), 2)`` becomes ``HalfSpace((0, 0, 1), 1)``, i.e. z ≥ 1.
    """

    normal: tuple[float, ...]
    offset: float

    def __post_init__(self):
        n = np.asarray(_vector(self.normal, "halfspace", "normal"))
        norm = float(np.linalg.norm(n))
        if not norm > 0.0:
            raise ValueError("halfspace: normal must be non-zero")
        try:
            off = float(self.offset)
        except (TypeError, ValueError):
            raise ValueError(f"halfspace: offset must be a number, got {self.offset!r}") from None
        if not math.isfinite(off):
            raise ValueError(f"halfspace: offset must be finite, got {off}")
        object.__setattr__(self, "normal", tuple(float(c) for c in n / norm))
        object.__setattr__(self, "offset", off / norm)

    @property
    def dim(self) -> int:
        return len(self.normal)

    @property
    def inradius(self) -> float:
        return math.inf

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """``offset − n · x``, shape (...)."""
        x = _points(points, self.dim, "halfspace")
        return self.offset - x @ np.asarray(self.normal)

    def contains(self, points: np.ndarray) -> np.ndarray:
        x = _points(points, self.dim, "halfspace")
        return x @ np.asarray(self.normal) >= self.offset

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """The orthogonal projection on the plane, shape (..., p)."""
        x = _points(points, self.dim, "halfspace")
        return x + self.signed_distance(x)[..., None] * np.asarray(self.normal)

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        x = _points(boundary_points, self.dim, "halfspace")
        return np.broadcast_to(np.asarray(self.normal), x.shape).copy()

    @property
    def foot(self) -> np.ndarray:
        """The point of the plane closest to the origin, shape (p,)."""
        return self.offset * np.asarray(self.normal)

    def deepest_point(self) -> np.ndarray:
        """The depth is unbounded, so there is no deepest point. By convention: the plane's point
        closest to the origin pushed :data:`HALFSPACE_DEEPEST_DEPTH` (1 m) inside, shape (p,)."""
        return self.foot + HALFSPACE_DEEPEST_DEPTH * np.asarray(self.normal)

    def _plane_basis(self) -> np.ndarray:
        """Orthonormal vectors spanning the plane, shape (p − 1, p)."""
        n = np.asarray(self.normal)
        if self.dim == 2:
            return np.array([[-n[1], n[0]]])
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        u = _unit(np.cross(n, helper))
        return np.array([u, np.cross(n, u)])

    def boundary_samples(self, n: int, half_width: float = 5.0) -> np.ndarray:
        """``n`` points of the plane around :attr:`foot`, shape (n, p): evenly spaced on a segment of
        half-length ``half_width`` in 2-D; in 3-D the first ``n`` points of a ⌈√n⌉ × ⌈√n⌉ grid on the
        square patch ``[−half_width, half_width]²``."""
        n = _check_count(n, "halfspace")
        basis = self._plane_basis()
        if self.dim == 2:
            t = np.linspace(-half_width, half_width, n)
            return self.foot + t[:, None] * basis[0]
        m = math.ceil(math.sqrt(n))
        g = np.linspace(-half_width, half_width, m)
        uu, vv = np.meshgrid(g, g, indexing="ij")
        uv = np.stack([uu.ravel(), vv.ravel()], axis=1)[:n]
        return self.foot + uv @ basis

    def patch_outline(self, half_width: float = 5.0) -> np.ndarray:
        """A rectangle of the region for 2-D plots, shape (4, 2): ``2·half_width`` along the line
        around :attr:`foot` and ``2·half_width`` deep."""
        if self.dim != 2:
            raise ValueError(f"halfspace: patch_outline is for 2-D regions, this one has dim {self.dim}")
        u = self._plane_basis()[0]
        n = np.asarray(self.normal)
        f = self.foot
        w = half_width
        return np.array([f - w * u, f + w * u, f + w * u + 2 * w * n, f - w * u + 2 * w * n])

    def casadi_depth(self, x):
        """``n · x − offset``, shape (1, k) (linear: exact depth inside and outside)."""
        x = _ca_columns(x, self.dim, "halfspace")
        return ca.mtimes(ca.DM(self.normal).T, x) - self.offset


def _flatten(region) -> list:
    if isinstance(region, Union):
        out = []
        for r in region.regions:
            out.extend(_flatten(r))
        return out
    return [region]


def _max_along(region, n: np.ndarray) -> float:
    """max over the (bounded) region of n · x."""
    if isinstance(region, Disk):
        return float(np.dot(n, region.center) + region.radius * np.linalg.norm(n))
    if isinstance(region, Box):
        return float(np.dot(n, region._center) + np.sum(np.abs(n) * region._half))
    if isinstance(region, Polygon):
        return float(np.max(region._ccw @ n))
    raise TypeError


def _as_polygon(region):
    if isinstance(region, Box) and region.dim == 2:
        return Polygon(_as_tuples(region.corners()))
    return region


def _disjoint(a, b) -> bool:
    """Whether two closed regions are disjoint (exact for Disk, Box, Polygon, HalfSpace; sampling
    for anything else)."""
    if isinstance(b, HalfSpace) and not isinstance(a, HalfSpace):
        a, b = b, a
    if isinstance(a, HalfSpace):
        na = np.asarray(a.normal)
        if isinstance(b, HalfSpace):
            nb = np.asarray(b.normal)
            return bool(np.allclose(na, -nb, atol=1e-12) and a.offset + b.offset > 0.0)
        if isinstance(b, (Disk, Box, Polygon)):
            return _max_along(b, na) < a.offset
    if isinstance(a, Disk) and isinstance(b, Disk):
        return float(np.linalg.norm(np.subtract(a.center, b.center))) > a.radius + b.radius
    if isinstance(b, Disk) and isinstance(a, (Box, Polygon)):
        a, b = b, a
    if isinstance(a, Disk) and isinstance(b, (Box, Polygon)):
        return float(b.signed_distance(np.asarray(a.center, float))) > a.radius
    if isinstance(a, Box) and isinstance(b, Box):
        return bool(np.any((np.asarray(a.upper) < b.lower) | (np.asarray(b.upper) < a.lower)))
    pa, pb = _as_polygon(a), _as_polygon(b)
    if isinstance(pa, Polygon) and isinstance(pb, Polygon):
        if np.any(pb.signed_distance(pa._ccw) <= 0.0) or np.any(pa.signed_distance(pb._ccw) <= 0.0):
            return False
        ea, eb = pa._ccw, pb._ccw
        a1, a2 = ea[:, None, :], np.roll(ea, -1, axis=0)[:, None, :]
        b1, b2 = eb[None, :, :], np.roll(eb, -1, axis=0)[None, :, :]
        tol = _REL_TOL * max(pa._scale, pb._scale) ** 2
        return not bool(np.any(_segments_meet(a1, a2, b1, b2, tol)))
    # fallback for other region types: boundary samples and deepest points of each outside the other
    for r, s in ((a, b), (b, a)):
        pts = np.vstack([r.boundary_samples(2000), r.deepest_point()[None, :]])
        if np.any(s.signed_distance(pts) <= 0.0):
            return False
    return True


@dataclass(frozen=True)
class Union:
    """Several GPS regions of the same dimension, which must be pairwise disjoint (checked: exactly
    for Disk, Box, Polygon, HalfSpace and nested unions of them; by boundary sampling otherwise).
    Touching members are rejected too.

    The signed distance is the least of the members' signed distances. For overlapping members
    that would be wrong inside the overlap (the boundary there is not the union's); for disjoint
    members it is exact everywhere: outside, the nearest member is the nearest point of the union;
    inside member k, the others lie beyond k's boundary, which is therefore the nearest.
    """

    regions: tuple

    def __post_init__(self):
        try:
            regions = tuple(self.regions)
        except TypeError:
            raise ValueError("union: regions must be a sequence of regions") from None
        if not regions:
            raise ValueError("union: no regions")
        for i, r in enumerate(regions):
            if not (hasattr(r, "signed_distance") and hasattr(r, "closest_boundary_point") and hasattr(r, "dim")):
                raise ValueError(f"union: member {i} ({type(r).__name__}) is not a region")
        dims = {r.dim for r in regions}
        if len(dims) != 1:
            raise ValueError(f"union: members have different dimensions {sorted(dims)}")
        flat = [(i, leaf) for i, r in enumerate(regions) for leaf in _flatten(r)]
        for x in range(len(flat)):
            for y in range(x + 1, len(flat)):
                (i, a), (j, b) = flat[x], flat[y]
                if i == j:
                    continue  # the same nested union, already checked
                if not _disjoint(a, b):
                    raise ValueError(f"union: regions {i} and {j} overlap or touch; members must be pairwise disjoint")
        object.__setattr__(self, "regions", regions)

    @property
    def dim(self) -> int:
        return self.regions[0].dim

    @property
    def inradius(self) -> float:
        return max(float(r.inradius) for r in self.regions)

    def _all_sd(self, points) -> np.ndarray:
        x = _points(points, self.dim, "union")
        return np.stack([r.signed_distance(x) for r in self.regions])

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """The least of the members' signed distances (exact for disjoint members), shape (...)."""
        return np.min(self._all_sd(points), axis=0)

    def contains(self, points: np.ndarray) -> np.ndarray:
        x = _points(points, self.dim, "union")
        return np.any(np.stack([r.contains(x) for r in self.regions]), axis=0)

    def member(self, points: np.ndarray) -> np.ndarray:
        """Index of the nearest member (the containing one inside), int array of shape (...)."""
        return np.argmin(self._all_sd(points), axis=0)

    def _select(self, points, method: str) -> np.ndarray:
        x = _points(points, self.dim, "union")
        k = self.member(x)
        per = np.stack([getattr(r, method)(x) for r in self.regions])  # (M, ..., p)
        return np.take_along_axis(per, k[None, ..., None], axis=0)[0]

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """That of the nearest member, shape (..., p)."""
        return self._select(points, "closest_boundary_point")

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        """That of the nearest member, shape (..., p)."""
        return self._select(boundary_points, "inward_normal")

    def deepest_point(self) -> np.ndarray:
        """The deepest point of the member with the largest inradius (the first on ties)."""
        k = int(np.argmax([float(r.inradius) for r in self.regions]))
        return self.regions[k].deepest_point()

    def boundary_samples(self, n: int) -> np.ndarray:
        """``n`` boundary points, shared out as evenly as possible among the members, in order."""
        n = _check_count(n, "union")
        M = len(self.regions)
        counts = [n // M + (1 if i < n % M else 0) for i in range(M)]
        parts = [r.boundary_samples(c) for r, c in zip(self.regions, counts) if c > 0]
        return np.vstack(parts)

    def patch_outline(self) -> list:
        """One outline per member (nested unions flattened), a list of (k, 2) arrays."""
        out = []
        for r in self.regions:
            o = r.patch_outline()
            out.extend(o if isinstance(o, list) else [o])
        return out

    def casadi_depth(self, x):
        raise NotImplementedError(
            "union: no casadi_depth (the depth is a max over members, a discrete choice); "
            "constrain with projections (closest_boundary_point / inward_normal) or a fixed member"
        )


# --------------------------------------------------------------------------- paths


def _wrap_closed(s: np.ndarray, length: float) -> np.ndarray:
    w = np.mod(s, length)
    return np.where(w >= length, 0.0, w)  # the modulo can round a tiny negative s up to the length


def _ca_wrap(s, length: float, closed: bool):
    s = _ca(s)
    if closed:
        return ca.fmod(ca.fmod(s, length) + length, length)
    return ca.fmin(ca.fmax(s, 0.0), length)


@dataclass(frozen=True)
class Circle:
    """A closed circular path, arc length measured counter-clockwise from the +x point.

    Parameters
    ----------
    center : tuple of float, length 2, metres
    radius : float, metres, > 0
    """

    center: tuple[float, ...]
    radius: float

    closed = True

    @property
    def dim(self) -> int:
        return len(self.center)

    @property
    def length(self) -> float:
        """Arc length of the whole path, metres."""
        return 2.0 * np.pi * self.radius

    def point(self, s: np.ndarray) -> np.ndarray:
        """Position at arc length ``s`` (metres, any shape), shape (..., 2)."""
        a = np.asarray(s, float) / self.radius
        return np.asarray(self.center) + self.radius * np.stack([np.cos(a), np.sin(a)], axis=-1)

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """Unit tangent d point / d s at arc length ``s``, shape (..., 2)."""
        a = np.asarray(s, float) / self.radius
        return np.stack([-np.sin(a), np.cos(a)], axis=-1)

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Curvature, 1/metres, shape of ``s``."""
        return np.full(np.shape(s), 1.0 / self.radius)

    def curvature_vector(self, s: np.ndarray) -> np.ndarray:
        """d²point/ds² = d tangent/ds, 1/metres, shape (..., 2): towards the centre, length 1/radius."""
        return (np.asarray(self.center) - self.point(s)) / self.radius**2

    def closest_arclength(self, point: np.ndarray) -> float:
        """Arc length of the path point nearest ``point`` (shape (2,)), in [0, length)."""
        d = np.asarray(point, float) - np.asarray(self.center)
        s = float(np.arctan2(d[1], d[0]) % (2.0 * np.pi) * self.radius)
        return 0.0 if s >= self.length else s  # the modulo can round a tiny negative angle up to 2π

    def samples(self, n: int) -> np.ndarray:
        """``n`` points evenly spaced in arc length, shape (n, 2) (for plots and checks)."""
        return self.point(np.linspace(0.0, self.length, n))

    def casadi_point(self, s):
        """Position at arc length ``s`` (scalar or a (1, k) row), shape (2, k). No wrapping needed:
        cos and sin are periodic."""
        a = _ca(s) / self.radius
        return ca.vertcat(self.center[0] + self.radius * ca.cos(a), self.center[1] + self.radius * ca.sin(a))

    def casadi_tangent(self, s):
        """Unit tangent at ``s``, shape (2, k)."""
        a = _ca(s) / self.radius
        return ca.vertcat(-ca.sin(a), ca.cos(a))


@dataclass(frozen=True)
class Polyline:
    """Straight segments through ``points`` (2-D or 3-D), open or closed, arc length from the first.

    Parameters
    ----------
    points : tuple of points, metres; at least 2 (open) or 3 (closed), consecutive ones distinct; a
        closed polyline joins the last point to the first, so do not repeat the first at the end.
    closed : bool

    The curvature is 0 on the segments; at a vertex the tangent jumps (it is the outgoing segment's
    there: right-continuous; at the very end of an open polyline the last segment's). The
    reference's progress along the path is a smoother step over each arc ``s_i → s_i + δ_i``, so
    it comes to rest only at the ends of the arcs: a vertex strictly inside an arc makes the
    reference velocity jump in direction there (ẋ̄_d is discontinuous). Put arc ends at vertices
    (the trajectory then stops at joints), or use :class:`Spline` for a smooth path.
    """

    points: tuple[tuple[float, ...], ...]
    closed: bool = False

    def __post_init__(self):
        who = "closed polyline" if self.closed else "polyline"
        p = _chain(self.points, self.closed, who, "points")
        object.__setattr__(self, "points", _as_tuples(p))
        object.__setattr__(self, "closed", bool(self.closed))

    @cached_property
    def _geom(self):
        p = np.asarray(self.points, float)
        if self.closed:
            p = np.vstack([p, p[:1]])
        seg = np.diff(p, axis=0)
        lens = np.linalg.norm(seg, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(lens)])
        return p, seg / lens[:, None], lens, cum

    @property
    def dim(self) -> int:
        return len(self.points[0])

    @property
    def length(self) -> float:
        return float(self._geom[3][-1])

    @property
    def vertex_arclengths(self) -> np.ndarray:
        """Arc length at each point (and, for a closed polyline, at the return to the first)."""
        return self._geom[3].copy()

    def _wrap(self, s) -> np.ndarray:
        s = np.asarray(s, float)
        return _wrap_closed(s, self.length) if self.closed else np.clip(s, 0.0, self.length)

    def _segment(self, s: np.ndarray) -> np.ndarray:
        cum = self._geom[3]
        return np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)

    def point(self, s: np.ndarray) -> np.ndarray:
        p, u, _, cum = self._geom
        s = self._wrap(s)
        k = self._segment(s)
        return p[k] + u[k] * (s - cum[k])[..., None]

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """Unit direction of the segment at ``s`` (the outgoing one at a vertex), shape (..., p)."""
        return self._geom[1][self._segment(self._wrap(s))].copy()

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """0 everywhere (the corners are not counted), shape of ``s``."""
        return np.zeros(np.shape(s))

    def curvature_vector(self, s: np.ndarray) -> np.ndarray:
        """d²point/ds², 1/metres, shape (..., p): 0 on the segments (the corners are not counted)."""
        return np.zeros(np.shape(s) + (self.dim,))

    def closest_arclength(self, point: np.ndarray) -> float:
        """Exact: the projection on the nearest segment (ties: the first)."""
        x = _points(point, self.dim, "polyline").reshape(self.dim)
        p, u, lens, cum = self._geom
        a = p[:-1]
        t = np.clip(np.einsum("ek,ek->e", x - a, u), 0.0, lens)
        dist2 = np.sum((a + u * t[:, None] - x) ** 2, axis=1)
        k = int(np.argmin(dist2))
        s = float(cum[k] + t[k])
        if self.closed and s >= self.length:
            return 0.0
        return min(s, self.length)

    def samples(self, n: int) -> np.ndarray:
        return self.point(np.linspace(0.0, self.length, n))

    def casadi_point(self, s):
        """``p_0 + Σ_k u_k · clamp(s − c_k, 0, l_k)``: exact and piecewise linear, shape (p, k);
        ``s`` wrapped by ``fmod`` (closed) or clamped (open)."""
        p, u, lens, cum = self._geom
        s = _ca_wrap(s, self.length, self.closed)
        out = ca.repmat(ca.DM(p[0]), 1, s.shape[1])
        for k in range(len(lens)):
            out = out + ca.mtimes(ca.DM(u[k]), ca.fmin(ca.fmax(s - cum[k], 0.0), lens[k]))
        return out

    def casadi_tangent(self, s):
        """The segment's direction (piecewise constant via ``if_else``), shape (p, k)."""
        _, u, lens, cum = self._geom
        s = _ca_wrap(s, self.length, self.closed)
        out = ca.repmat(ca.DM(u[-1]), 1, s.shape[1])
        for k in range(len(lens) - 2, -1, -1):
            on = s < cum[k + 1]
            out = ca.vertcat(*[ca.if_else(on, float(u[k][i]), out[i, :]) for i in range(len(u[k]))])
        return out


class LawnMower:
    """Boustrophedon sweeps, built as open :class:`Polyline` objects by the two factories below
    (the class itself is not instantiated).

    Sweep lines are ``spacing`` apart; with ``H`` the extent across the lines there are
    ``n = ⌈H / spacing⌉`` of them, centred in the site (so each covers a strip ``spacing`` wide and
    the strips cover the site), joined end to end alternately, starting at the lowest line.
    ``spacing`` larger than ``H`` is rejected.
    """

    def __new__(cls, *args, **kwargs):
        raise TypeError("LawnMower is a factory: use LawnMower.over_rectangle(...) or LawnMower.over_polygon(...)")

    @staticmethod
    def _line_offsets(extent: float, spacing: float) -> np.ndarray:
        lines = extent / spacing
        if not lines <= MAX_VERTICES // 2:
            raise ValueError(f"lawnmower: spacing {spacing:g} m gives {lines:.3g} sweep lines over {extent:g} m, "
                             f"more than designer allows ({MAX_VERTICES // 2}); raise spacing")
        n = max(1, math.ceil(lines - 1e-9))
        margin = (extent - (n - 1) * spacing) / 2.0
        return margin + spacing * np.arange(n)

    @staticmethod
    def _check_spacing(spacing, width: float, height: float, across: float) -> float:
        try:
            spacing = float(spacing)
        except (TypeError, ValueError):
            raise ValueError(f"lawnmower: spacing must be a number, got {spacing!r}") from None
        if not (math.isfinite(spacing) and spacing > 0.0):
            raise ValueError(f"lawnmower: spacing must be > 0, got {spacing:g}")
        if spacing > across:
            raise ValueError(f"lawnmower: spacing {spacing:g} larger than the site ({width:g} × {height:g})")
        return spacing

    @staticmethod
    def over_rectangle(lower, upper, spacing: float, direction: str = "x") -> Polyline:
        """Sweep the rectangle ``lower ≤ x ≤ upper`` (2-D) with lines parallel to the x axis
        (``direction="x"``) or the y axis (``"y"``), each running the full width, the first from the
        ``lower`` side. Length ``n·W + (n − 1)·spacing`` (W the length of a line)."""
        box = Box(_vector(lower, "lawnmower", "lower", dims=(2,)), _vector(upper, "lawnmower", "upper", dims=(2,)))
        if direction not in ("x", "y"):
            raise ValueError(f'lawnmower: direction must be "x" or "y", got {direction!r}')
        along = 0 if direction == "x" else 1
        across = 1 - along
        lo, hi = np.asarray(box.lower), np.asarray(box.upper)
        ext = hi - lo
        spacing = LawnMower._check_spacing(spacing, ext[0], ext[1], ext[across])
        pts = []
        for k, off in enumerate(LawnMower._line_offsets(ext[across], spacing)):
            ends = (lo[along], hi[along]) if k % 2 == 0 else (hi[along], lo[along])
            for e in ends:
                q = np.empty(2)
                q[along], q[across] = e, lo[across] + off
                pts.append(q)
        return Polyline(_as_tuples(np.array(pts)), closed=False)

    @staticmethod
    def over_polygon(vertices, spacing: float, angle: float = 0.0) -> Polyline:
        """Sweep a simple polygon with lines at ``angle`` (radians, counter-clockwise from +x),
        clipped to the polygon.

        A convex polygon gives one piece per line, swept alternately forwards and backwards. For a
        non-convex one a line can cross the polygon several times; the pieces are grouped into
        cells (runs of pieces on consecutive lines that overlap along the lines, taking the first
        overlapping piece where the polygon splits), each cell swept back and forth in turn, the
        next cell starting on the lowest line with unswept pieces, at the end nearest the current
        position. Consecutive pieces are joined by a straight segment where it stays in the
        polygon, otherwise along the polygon's boundary (the shorter way round), so the path always
        stays in the closed polygon; it is not the shortest such sweep. A sweep line that runs
        exactly along an edge parallel to it counts that edge as outside (the half-open crossing
        rule). The site size in the error message is the bounding box in the rotated frame
        (along × across the lines).
        """
        poly = Polygon(vertices)
        c, s_ = math.cos(angle), math.sin(angle)
        rot = np.array([[c, -s_], [s_, c]])  # rotated frame → world
        v = np.asarray(poly.vertices, float) @ rot  # world → rotated frame (rows)
        lo, hi = v.min(axis=0), v.max(axis=0)
        ext = hi - lo
        spacing = LawnMower._check_spacing(spacing, ext[0], ext[1], ext[1])
        local = Polygon(_as_tuples(v))
        scale = local._scale
        a, b = v, np.roll(v, -1, axis=0)
        E = len(v)
        lines = []  # per sweep line, its pieces inside the polygon, left to right: (x0, x1, edge0, edge1, y)
        for off in LawnMower._line_offsets(ext[1], spacing):
            y = lo[1] + off
            straddle = ((a[:, 1] <= y) & (b[:, 1] > y)) | ((b[:, 1] <= y) & (a[:, 1] > y))
            idx = np.flatnonzero(straddle)
            xs = a[idx, 0] + (y - a[idx, 1]) * (b[idx, 0] - a[idx, 0]) / (b[idx, 1] - a[idx, 1])
            order = np.argsort(xs)
            xs, idx = xs[order], idx[order]
            lines.append(
                [
                    (xs[j], xs[j + 1], int(idx[j]), int(idx[j + 1]), y)
                    for j in range(0, len(xs) - 1, 2)
                    if xs[j + 1] - xs[j] > 1e-9 * scale
                ]
            )
        if not any(lines):
            raise ValueError("lawnmower: no sweep line crosses the polygon")

        # Cells: runs of pieces on consecutive lines that overlap along the lines, swept in turn.
        pieces = []  # (start, end, start_edge, end_edge) in the rotated frame, in sweep order
        visited = [[False] * len(line) for line in lines]
        pos = None
        while True:
            k = next((i for i, line in enumerate(visited) if not all(line)), None)
            if k is None:
                break
            choices = [(j, fwd) for j, done in enumerate(visited[k]) if not done for fwd in (True, False)]
            if pos is None:
                j, forward = choices[0]
            else:
                def start_of(c):
                    x0, x1, _, _, y = lines[k][c[0]]
                    return math.hypot((x0 if c[1] else x1) - pos[0], y - pos[1])

                j, forward = min(choices, key=start_of)
            while True:
                x0, x1, e0, e1, y = lines[k][j]
                visited[k][j] = True
                piece = ((x0, y), (x1, y), e0, e1) if forward else ((x1, y), (x0, y), e1, e0)
                pieces.append(piece)
                pos = piece[1]
                if k + 1 >= len(lines):
                    break
                nxt = [
                    i for i, (u0, u1, _, _, _) in enumerate(lines[k + 1])
                    if not visited[k + 1][i] and min(u1, x1) - max(u0, x0) > 1e-9 * scale
                ]
                if not nxt:
                    break
                k, j, forward = k + 1, nxt[0], not forward

        def inside_segment(p, q) -> bool:
            d = q - p
            den = _cross2(d[None, :], b - a)
            ok = np.abs(den) > _REL_TOL * scale**2
            t = np.where(ok, _cross2(a - p, b - a) / np.where(ok, den, 1.0), -1.0)
            u = np.where(ok, _cross2(a - p, d[None, :]) / np.where(ok, den, 1.0), -1.0)
            hit = ok & (t > 0.0) & (t < 1.0) & (u >= 0.0) & (u <= 1.0)
            ts = np.concatenate([[0.0, 1.0], t[hit]])
            ts.sort()
            mids = p + ((ts[:-1] + ts[1:]) / 2.0)[:, None] * d
            return bool(np.all(local.signed_distance(mids) <= 1e-9 * scale))

        def boundary_walk(p, ep, q, eq):
            if ep == eq:
                return [q]
            fwd = [p] + [v[(ep + 1 + m) % E] for m in range((eq - ep) % E)] + [q]
            bwd = [p] + [v[(ep - m) % E] for m in range((ep - eq) % E)] + [q]
            length = lambda w: float(np.sum(np.linalg.norm(np.diff(np.array(w), axis=0), axis=1)))  # noqa: E731
            return (fwd if length(fwd) <= length(bwd) else bwd)[1:]

        route = [np.asarray(pieces[0][0], float), np.asarray(pieces[0][1], float)]
        for (_, end, _, e_end), (start, stop, e_start, _) in zip(pieces[:-1], pieces[1:]):
            p, q = np.asarray(end, float), np.asarray(start, float)
            if inside_segment(p, q):
                route.append(q)
            else:
                route.extend(boundary_walk(p, e_end, q, e_start))
            route.append(np.asarray(stop, float))
        pts = np.array(route) @ rot.T  # back to the world frame
        keep = [0]
        for i in range(1, len(pts)):
            if np.linalg.norm(pts[i] - pts[keep[-1]]) > 1e-9 * scale:
                keep.append(i)
        return Polyline(_as_tuples(pts[keep]), closed=False)


_SPLINE_SUBDIVISIONS = 32  # initial arc-length nodes per waypoint interval
_SPLINE_TOL = 1e-10  # target error of |d point/ds| − 1 and of the inverse map (relative to the length)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(8)


class _ZeroSpeed(Exception):
    def __init__(self, u: float):
        self.u = u


def _arclength_inverse(cs, u_knots: np.ndarray):
    """Nodes ``u_j``, arc lengths ``s_j`` and the inverse map ``u(s)`` of the spline ``cs``.

    ``s`` is integrated by 8-point Gauss–Legendre on each sub-interval; ``u(s)`` is the quintic
    Hermite interpolant (``BPoly.from_derivatives``) with ``du/ds = 1/|C'|`` and
    ``d²u/ds² = −(C'·C'')/|C'|⁴``. Sub-intervals where, at their midpoint, the interpolant misses
    ``u`` or ``|C'|·du/ds`` misses 1 by more than :data:`_SPLINE_TOL` are halved, up to 12 times.
    """
    from scipy.interpolate import BPoly

    K = _SPLINE_SUBDIVISIONS
    ug = np.concatenate(
        [np.linspace(u_knots[i], u_knots[i + 1], K, endpoint=False) for i in range(len(u_knots) - 1)] + [u_knots[-1:]]
    )

    def seg_lengths(a, b):
        half = (b - a) / 2.0
        q = ((a + b) / 2.0)[:, None] + half[:, None] * _GAUSS_X[None, :]
        sp = np.linalg.norm(cs(q, 1), axis=-1)
        return half * (sp @ _GAUSS_W), sp

    for rounds in range(13):
        ds, sp_q = seg_lengths(ug[:-1], ug[1:])
        d1, d2 = cs(ug, 1), cs(ug, 2)
        speed = np.linalg.norm(d1, axis=-1)
        typical = float(np.mean(sp_q))
        low = min(float(np.min(sp_q)), float(np.min(speed)))
        if low <= 1e-6 * typical:
            j = int(np.argmin(speed))
            raise _ZeroSpeed(float(ug[j]))
        sg = np.concatenate([[0.0], np.cumsum(ds)])
        inv = BPoly.from_derivatives(sg, np.stack([ug, 1.0 / speed, -np.sum(d1 * d2, axis=-1) / speed**4], axis=1))
        # check at the midpoints in u
        um = (ug[:-1] + ug[1:]) / 2.0
        sm = sg[:-1] + seg_lengths(ug[:-1], um)[0]
        sp_m = np.linalg.norm(cs(um, 1), axis=-1)
        err = np.maximum(np.abs(inv(sm) - um) * sp_m / max(sg[-1], 1e-300), np.abs(inv(sm, 1) * sp_m - 1.0))
        bad = err > _SPLINE_TOL
        if not np.any(bad) or rounds == 12:
            break
        ug = np.sort(np.concatenate([ug, um[bad]]))
    return ug, sg, inv


@dataclass(frozen=True)
class Spline:
    """A C² cubic spline through ``waypoints`` (2-D or 3-D), parametrised by arc length.

    Parameters
    ----------
    waypoints : tuple of points, metres; at least 2 (open) or 3 (closed), consecutive ones
        distinct; a closed spline returns to the first, so do not repeat it at the end.
    closed : bool — periodic end conditions if closed, natural ones otherwise.

    The spline ``C(u)`` (scipy ``CubicSpline``) is parametrised by cumulative chord length ``u``;
    the arc length ``s(u)`` is integrated with 8-point Gauss–Legendre on sub-intervals (32 per
    waypoint interval, halved where needed), and the inverse map ``u(s)`` is the quintic Hermite
    interpolant of those nodes with the exact derivatives ``du/ds = 1/|C'|`` and
    ``d²u/ds² = −(C'·C'')/|C'|⁴``, refined until ``|d point/ds| = 1`` to about 1e-10 at the
    sub-intervals' midpoints. A curve that (nearly) stops — a cusp between badly spaced
    waypoints — is rejected. ``point(s) = C(u(s))``; the tangent is ``C'/|C'|`` (exactly
    unit) and the curvature ``|C' × C''| / |C'|³`` (unsigned).
    """

    waypoints: tuple[tuple[float, ...], ...]
    closed: bool = False

    def __post_init__(self):
        from scipy.interpolate import CubicSpline

        who = "closed spline" if self.closed else "spline"
        w = _chain(self.waypoints, self.closed, who, "waypoints")
        object.__setattr__(self, "waypoints", _as_tuples(w))
        object.__setattr__(self, "closed", bool(self.closed))

        knots_pts = np.vstack([w, w[:1]]) if self.closed else w
        u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(knots_pts, axis=0), axis=1))])
        cs = CubicSpline(u, knots_pts, bc_type="periodic" if self.closed else "natural", axis=0)
        try:
            ug, sg, inv = _arclength_inverse(cs, u)
        except _ZeroSpeed as exc:
            k = int(np.clip(np.searchsorted(u, exc.u, side="right") - 1, 0, len(w) - 1))
            nxt = (k + 1) % len(w) if self.closed else k + 1
            raise ValueError(
                f"{who}: the curve stops (zero speed) between waypoints {k} and {nxt}; space the waypoints more evenly"
            ) from None
        s_knots = sg[np.searchsorted(ug, u)]
        object.__setattr__(self, "_cs", cs)
        object.__setattr__(self, "_inv", inv)
        object.__setattr__(self, "_s_nodes", sg)
        object.__setattr__(self, "_p_nodes", cs(ug))
        object.__setattr__(self, "_s_waypoints", s_knots[:-1].copy() if self.closed else s_knots)

    @property
    def dim(self) -> int:
        return len(self.waypoints[0])

    @property
    def length(self) -> float:
        return float(self._s_nodes[-1])

    @property
    def waypoint_arclengths(self) -> np.ndarray:
        """Arc length at each waypoint, shape (m,)."""
        return self._s_waypoints.copy()

    def _u(self, s) -> np.ndarray:
        s = np.asarray(s, float)
        s = _wrap_closed(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        return self._inv(s)

    def point(self, s: np.ndarray) -> np.ndarray:
        return self._cs(self._u(s))

    def tangent(self, s: np.ndarray) -> np.ndarray:
        return _unit(self._cs(self._u(s), 1))

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Unsigned curvature ``|C' × C''| / |C'|³``, 1/metres, shape of ``s``."""
        u = self._u(s)
        d1, d2 = self._cs(u, 1), self._cs(u, 2)
        n1 = np.sum(d1 * d1, axis=-1)
        cross2 = np.maximum(n1 * np.sum(d2 * d2, axis=-1) - np.sum(d1 * d2, axis=-1) ** 2, 0.0)
        return np.sqrt(cross2) / n1**1.5

    def curvature_vector(self, s: np.ndarray) -> np.ndarray:
        """d²point/ds² = C''·u'² + C'·u'' with u' = 1/|C'|, u'' = −(C'·C'')/|C'|⁴, 1/metres,
        shape (..., p): the part of C'' normal to C', over |C'|²."""
        u = self._u(s)
        d1, d2 = self._cs(u, 1), self._cs(u, 2)
        n1 = np.sum(d1 * d1, axis=-1)[..., None]
        return d2 / n1 - d1 * np.sum(d1 * d2, axis=-1)[..., None] / n1**2

    def closest_arclength(self, point: np.ndarray) -> float:
        """The nearest of the dense arc-length nodes, refined by a bounded scalar search around the
        four nearest nodes; in [0, length) for closed splines, [0, length] for open ones."""
        from scipy.optimize import minimize_scalar

        x = _points(point, self.dim, "spline").reshape(self.dim)
        sg = self._s_nodes
        d2 = np.sum((self._p_nodes - x) ** 2, axis=1)
        best_s, best_d = float(sg[int(np.argmin(d2))]), float(np.min(d2))
        for j in np.argsort(d2)[:4]:
            lo = sg[j - 1] if j > 0 else (sg[j] - (sg[-1] - sg[-2]) if self.closed else sg[0])
            hi = sg[j + 1] if j + 1 < len(sg) else (sg[j] + (sg[1] - sg[0]) if self.closed else sg[-1])
            res = minimize_scalar(
                lambda t: float(np.sum((self.point(t) - x) ** 2)),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-12 * max(1.0, self.length)},
            )
            if res.fun < best_d:
                best_s, best_d = float(res.x), float(res.fun)
        if self.closed:
            return float(_wrap_closed(np.asarray(best_s), self.length))
        return float(np.clip(best_s, 0.0, self.length))

    def samples(self, n: int) -> np.ndarray:
        return self.point(np.linspace(0.0, self.length, n))

    def casadi_point(self, s):
        """A CasADi cubic B-spline interpolant of ``point`` over arc length (an adaptive grid: within
        1e-8 × max(1, length) of :meth:`point`), shape (p, k); ``s`` wrapped by ``fmod`` (closed) or
        clamped (open). Built once per spline (cached)."""
        return _spline_interpolants(self)[0](_ca_wrap(s, self.length, self.closed))

    def casadi_tangent(self, s):
        """A B-spline interpolant of ``tangent`` on the same grid (within 1e-6 of :meth:`tangent`,
        so unit only to that accuracy), shape (p, k)."""
        return _spline_interpolants(self)[1](_ca_wrap(s, self.length, self.closed))


@lru_cache(maxsize=32)
def _spline_interpolants(spline: Spline):
    """CasADi B-spline interpolants of ``point`` and ``tangent`` over arc length.

    The grid starts from the arc-length nodes and 257 uniform points, and is refined where, at the
    midpoints, the point misses by more than 1e-8 × max(1, length) or the tangent by more than 1e-6.
    """
    L = spline.length
    grid = np.unique(np.concatenate([spline._s_nodes, np.linspace(0.0, L, 257)]))
    tag = f"{id(spline):x}"
    for rounds in range(8):
        grid = grid[np.concatenate([[True], np.diff(grid) > 1e-9 * max(1.0, L)])]  # drop near-duplicates
        grid[-1] = L
        point = ca.interpolant(f"spline_point_{tag}", "bspline", [grid], spline.point(grid).ravel(order="C"))
        tangent = ca.interpolant(f"spline_tangent_{tag}", "bspline", [grid], spline.tangent(grid).ravel(order="C"))
        mid = (grid[:-1] + grid[1:]) / 2.0
        row = ca.DM(mid[None, :])
        e_p = np.linalg.norm(np.array(point(row)).T - spline.point(mid), axis=1)
        e_t = np.linalg.norm(np.array(tangent(row)).T - spline.tangent(mid), axis=1)
        bad = (e_p > 1e-8 * max(1.0, L)) | (e_t > 1e-6)
        if not np.any(bad) or rounds == 7:
            break
        a, b, m = grid[:-1][bad], grid[1:][bad], mid[bad]
        grid = np.sort(np.concatenate([grid, m, (a + m) / 2.0, (m + b) / 2.0]))
    return point, tangent
