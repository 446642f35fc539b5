"""The axis-aligned box (a rectangle in 2-D)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from designer.geometry.points import as_points, check_count, fibonacci_sphere, perimeter_samples, unit, vector
from designer.geometry.shapes import Region, SectionReader, built


@dataclass(frozen=True)
class Box(Region):
    """An axis-aligned box (a rectangle in 2-D), the closed set ``lower ≤ x ≤ upper``.

    Parameters
    ----------
    lower, upper : tuple of float, length 2 or 3, metres, ``lower < upper`` componentwise
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        lo = vector(self.lower, "box", "lower")
        hi = vector(self.upper, "box", "upper")
        if len(lo) != len(hi):
            raise ValueError(f"box: lower has {len(lo)} coordinates but upper has {len(hi)}")
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                raise ValueError(f"box: lower[{i}] = {a:g} must be < upper[{i}] = {b:g} (zero or negative extent)")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Box":
        """``lower`` and ``upper``, 2 or 3 numbers each, as many in both."""
        lower, upper = section.vector("lower"), section.vector("upper")
        for key, v in (("lower", lower), ("upper", upper)):
            if len(v) not in (2, 3):
                section.fail(f"must have 2 or 3 numbers, got {len(v)}", key)
        if len(lower) != len(upper):
            section.fail(f"must have as many numbers as lower ({len(lower)}), got {len(upper)}", "upper")
        return built(section, lambda: cls(lower, upper), "upper")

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
        x = as_points(points, self.dim, "box")
        q = np.abs(x - self._center) - self._half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        inside = np.minimum(np.max(q, axis=-1), 0.0)
        return outside + inside

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where ``lower ≤ x ≤ upper`` (exact at the boundary), shape (...)."""
        x = as_points(points, self.dim, "box")
        return np.all((x >= np.asarray(self.lower)) & (x <= np.asarray(self.upper)), axis=-1)

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """Nearest boundary point, shape (..., p): the clipped point from outside, the projection on
        the nearest face from inside (ties: the lowest axis, then the upper face)."""
        x = as_points(points, self.dim, "box")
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
        return unit(n)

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
        n = check_count(n, "box")
        if self.dim == 2:
            return perimeter_samples(self.corners(), n)
        d = fibonacci_sphere(n)
        t = 1.0 / np.max(np.abs(d) / self._half, axis=1)
        return self._center + d * t[:, None]

    def patch_outline(self) -> np.ndarray:
        """The four corners, shape (4, 2) (2-D only)."""
        if self.dim != 2:
            raise ValueError(f"box: patch_outline is for 2-D regions, this one has dim {self.dim}")
        return self.corners()

    def support(self, n: np.ndarray) -> float:
        """``max n · x`` over the box."""
        return float(np.dot(n, self._center) + np.sum(np.abs(n) * self._half))

    def meets_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """By clipping each segment to the box's slabs (Liang–Barsky), (k,)."""
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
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

    # ---- NLP form

    @property
    def nlp_kind(self) -> str:
        return "faces"

    def faces(self) -> list[tuple[np.ndarray, float]]:
        """``x_i ≥ lower_i`` and ``−x_i ≥ −upper_i`` per axis, in that order."""
        out = []
        for i in range(self.dim):
            e = np.zeros(self.dim)
            e[i] = 1.0
            out += [(e, float(self.lower[i])), (-e, -float(self.upper[i]))]
        return out

    def casadi_depth(self, x):
        """The least distance to the faces' planes, ``min_i min(x_i − lower_i, upper_i − x_i)``,
        shape (1, k): piecewise smooth, equal to the depth inside, negative outside."""
        from designer.geometry.casadi_forms import casadi_columns, fmin_all

        x = casadi_columns(x, self.dim, "box")
        terms = []
        for i in range(self.dim):
            terms.append(x[i, :] - self.lower[i])
            terms.append(self.upper[i] - x[i, :])
        return fmin_all(terms)
