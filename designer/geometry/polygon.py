"""The simple polygon (convex or not) in 2-D."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from designer.geometry.points import MAX_VERTICES, REL_TOL, as_points, as_tuples, check_count, perimeter_samples, point_array, unit
from designer.geometry.segments import cross2, overlap_count, overlapping_pairs, segments_meet
from designer.geometry.shapes import Region, SectionReader, built


@dataclass(frozen=True)
class Polygon(Region):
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
        v = point_array(self.vertices, "polygon", "vertices", dims=(2,))
        n = len(v)
        scale = max(1.0, float(np.max(np.ptp(v, axis=0))))
        lens = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        for k in range(n):
            if lens[k] <= REL_TOL * scale:
                if k == n - 1:
                    raise ValueError(
                        f"polygon: the last vertex repeats the first (vertices {n - 1} and 0 coincide); "
                        "list each vertex once"
                    )
                raise ValueError(f"polygon: vertices {k} and {k + 1} coincide")
        if np.linalg.svd(v - v.mean(axis=0), compute_uv=False)[-1] <= REL_TOL * scale:
            raise ValueError("polygon: zero area (all vertices on one line)")
        tol = REL_TOL * scale**2
        a, b = v, np.roll(v, -1, axis=0)
        for i in range(n):
            # adjacent edges i and i+1 share vertex i+1: they overlap if the edge folds back
            j = (i + 1) % n
            s, p, q = b[i], a[i], b[j]
            if abs(float(cross2(p - s, q - s))) <= tol and float(np.dot(p - s, q - s)) > 0.0:
                lo, hi = sorted((i, j))
                raise ValueError(f"polygon: edges {lo} and {hi} overlap (the outline folds back at vertex {j})")
        if n > 3:
            first = None  # the least crossing pair (i, j), i < j, as an all-pairs scan would find first
            lo, hi = np.minimum(a, b) - math.sqrt(tol), np.maximum(a, b) + math.sqrt(tol)
            # sweep along the axis on which fewer edge extents overlap; prune by the other one
            axis = int(np.argmin([overlap_count(lo[:, k], hi[:, k]) for k in range(2)]))
            other = 1 - axis
            for ii, jj in overlapping_pairs(lo[:, axis], hi[:, axis], lo[:, axis], hi[:, axis], True):
                ii, jj = np.minimum(ii, jj), np.maximum(ii, jj)
                keep = (jj - ii >= 2) & ~((ii == 0) & (jj == n - 1))  # adjacent edges share a vertex
                keep &= (lo[ii, other] <= hi[jj, other]) & (lo[jj, other] <= hi[ii, other])
                ii, jj = ii[keep], jj[keep]
                hit = segments_meet(a[ii], b[ii], a[jj], b[jj], tol)
                if np.any(hit):
                    k = int(np.lexsort((jj[hit], ii[hit]))[0])
                    pair = (int(ii[hit][k]), int(jj[hit][k]))
                    first = pair if first is None else min(first, pair)
            if first is not None:
                raise ValueError(f"polygon: edges {first[0]} and {first[1]} intersect")
        if abs(0.5 * float(np.sum(cross2(v, np.roll(v, -1, axis=0))))) <= tol:  # a guard; simple outlines have area
            raise ValueError("polygon: zero area")
        object.__setattr__(self, "vertices", as_tuples(v))

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Polygon":
        """``vertices``: a list of at least 3 points of 2 numbers."""
        vertices = section.points("vertices", (2,), 3)
        return built(section, lambda: cls(vertices), "vertices")

    # ---- derived data (counter-clockwise)

    @cached_property
    def ccw_vertices(self) -> np.ndarray:
        """The vertices counter-clockwise, shape (k, 2), read-only."""
        v = np.asarray(self.vertices, float)
        area = 0.5 * float(np.sum(cross2(v, np.roll(v, -1, axis=0))))
        v = v if area > 0.0 else v[::-1].copy()
        v.flags.writeable = False
        return v

    @cached_property
    def _edges(self):
        a = self.ccw_vertices
        d = np.roll(a, -1, axis=0) - a
        lens = np.linalg.norm(d, axis=1)
        normals = np.stack([-d[:, 1], d[:, 0]], axis=1) / lens[:, None]  # left of a CCW edge = inside
        return a, d, lens, normals

    @cached_property
    def scale(self) -> float:
        """The polygon's size for tolerances: the larger bounding-box side, at least 1 m."""
        return max(1.0, float(np.max(np.ptp(self.ccw_vertices, axis=0))))

    @property
    def dim(self) -> int:
        return 2

    @property
    def area(self) -> float:
        v = self.ccw_vertices
        return 0.5 * float(np.sum(cross2(v, np.roll(v, -1, axis=0))))

    @cached_property
    def is_convex(self) -> bool:
        v = self.ccw_vertices
        turn = cross2(np.roll(v, -1, axis=0) - v, np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0))
        return bool(np.all(turn >= -REL_TOL * self.scale**2))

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
        x = as_points(points, 2, "polygon")
        flat = x.reshape(-1, 2)
        d2, _, _, inside = self._nearest_edges(flat)
        dist = np.sqrt(d2)
        return np.where(inside, -dist, dist).reshape(x.shape[:-1])

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True inside or within ``1e-12 × size`` of the boundary (the closed set), shape (...)."""
        return self.signed_distance(points) <= REL_TOL * self.scale

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """The projection on the nearest edge (ties: the lowest counter-clockwise edge), (..., 2)."""
        x = as_points(points, 2, "polygon")
        flat = x.reshape(-1, 2)
        _, k, t, _ = self._nearest_edges(flat)
        a, d, _, _ = self._edges
        return (a[k] + t[:, None] * d[k]).reshape(x.shape)

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        """Unit inward normal of the nearest edge; at a vertex (within 1e-9 × size) the normalised
        bisector of the two edges' inward normals (it points inside at convex and reflex vertices
        alike). Shape (..., 2)."""
        x = as_points(boundary_points, 2, "polygon")
        flat = x.reshape(-1, 2)
        _, k, t, _ = self._nearest_edges(flat)
        a, d, lens, normals = self._edges
        E = len(a)
        tol = 1e-9 * self.scale
        at_start = t * lens[k] <= tol
        at_end = (1.0 - t) * lens[k] <= tol
        n = normals[k].copy()
        prev = normals[(k - 1) % E]
        nxt = normals[(k + 1) % E]
        n = np.where(at_start[:, None], n + prev, np.where(at_end[:, None], n + nxt, n))
        return unit(n).reshape(x.shape)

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
        v = self.ccw_vertices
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
        return perimeter_samples(self.ccw_vertices, check_count(n, "polygon"))

    def patch_outline(self) -> np.ndarray:
        """The vertices, counter-clockwise, shape (k, 2)."""
        return np.array(self.ccw_vertices)

    def support(self, n: np.ndarray) -> float:
        """``max n · x`` over the polygon (at a vertex)."""
        return float(np.max(self.ccw_vertices @ n))

    def meets_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A segment meets the polygon where it holds an end or crosses an edge, (k,)."""
        hit = self.contains(a) | self.contains(b)
        v = np.asarray(self.vertices, float)
        e1, e2 = v, np.roll(v, -1, axis=0)
        lo1, hi1 = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
        for i, j in overlapping_pairs(lo1, hi1, np.minimum(e1[:, 0], e2[:, 0]), np.maximum(e1[:, 0], e2[:, 0]), False):
            meet = segments_meet(a[i], b[i], e1[j], e2[j], 0.0)
            hit[i[meet]] = True
        return hit

    # ---- NLP form

    @property
    def nlp_kind(self) -> str:
        """"faces" when convex; a non-convex polygon is "other"."""
        return "faces" if self.is_convex else "other"

    def faces(self) -> list[tuple[np.ndarray, float]]:
        """One per counter-clockwise edge: its inward unit normal and offset (convex polygons)."""
        a, _, _, normals = self._edges
        return [(np.asarray(nk, float), float(nk @ ak)) for nk, ak in zip(normals, a)]

    def casadi_depth(self, x):
        """For a convex polygon, ``min_k n_k · (x − a_k)`` over the edges' inward unit normals,
        shape (1, k): the exact depth inside, piecewise smooth. A non-convex polygon raises
        ``NotImplementedError`` (no single smooth expression; use projections instead)."""
        if not self.is_convex:
            raise NotImplementedError(
                "polygon: casadi_depth needs a convex polygon; this one is non-convex - constrain with "
                "projections (closest_boundary_point / inward_normal) instead"
            )
        from designer.geometry.casadi_forms import casadi_columns, fmin_all

        x = casadi_columns(x, 2, "polygon")
        a, _, _, normals = self._edges
        terms = [float(nk[0]) * x[0, :] + float(nk[1]) * x[1, :] - float(nk @ ak) for nk, ak in zip(normals, a)]
        return fmin_all(terms)
