"""The disk (a ball in 3-D): the paper's GPS region."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from designer.geometry.circle import Circle
from designer.geometry.points import check_count, fibonacci_sphere
from designer.geometry.shapes import Region, SectionReader

#: Added under the square root of the disk's CasADi depth, m²: keeps its gradient finite at the centre.
CASADI_SQRT_EPS = 1e-12


@dataclass(frozen=True)
class Disk(Region):
    """A disk-shaped GPS region.

    Parameters
    ----------
    center : tuple of float, length p, metres
    radius : float, metres, > 0
    """

    center: tuple[float, ...]
    radius: float

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Disk":
        """``center`` (2 or 3 numbers, default the origin of the plane) and ``radius`` (> 0)."""
        center = section.vector("center", None, [0.0, 0.0])
        if len(center) not in (2, 3):
            section.fail(f"must have 2 or 3 numbers, got {len(center)}", "center")
        return cls(center, section.number("radius", positive=True))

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
        n = check_count(n, "disk")
        c = np.asarray(self.center, float)
        if self.dim == 2:
            a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
            return c + self.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
        if self.dim == 3:
            return c + self.radius * fibonacci_sphere(n)
        raise ValueError(f"disk: boundary samples exist in 2-D and 3-D, this disk has dim {self.dim}")

    def patch_outline(self, k: int = 256) -> np.ndarray:
        """The boundary as a ``k``-gon for 2-D plots, shape (k, 2)."""
        if self.dim != 2:
            raise ValueError(f"disk: patch_outline is for 2-D regions, this one has dim {self.dim}")
        return self.boundary_samples(k)

    def support(self, n: np.ndarray) -> float:
        """``max n · x`` over the disk."""
        return float(np.dot(n, self.center) + self.radius * np.linalg.norm(n))

    def meets_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """By the distance from the centre to each segment, (k,)."""
        c = np.asarray(self.center, float)
        d = b - a
        dd = np.einsum("ij,ij->i", d, d)
        t = np.clip(np.einsum("ij,ij->i", c - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        return np.linalg.norm(a + t[:, None] * d - c, axis=1) <= self.radius

    # ---- NLP form

    @property
    def nlp_kind(self) -> str:
        """"disk" in 2-D (the exit moves along the circle); a 3-D ball is "other"."""
        return "disk" if self.dim == 2 else "other"

    def path_distances(self, path, depth: float) -> tuple[float, float, float]:
        """In closed form for a circle path (from the distance between the centres); otherwise
        sampled (:meth:`Region.path_distances`)."""
        if not isinstance(path, Circle):
            return super().path_distances(path, depth)
        dc = float(np.linalg.norm(np.subtract(path.center, self.center)))
        nearest = abs(dc - path.radius)  # least distance of a path point from the disk's centre
        return nearest - self.radius, nearest - (self.radius - depth), dc + path.radius - self.radius

    def casadi_depth(self, x):
        """``R − sqrt(‖x − c‖² + ε)`` at the columns of ``x`` (p, k), shape (1, k).

        ``ε`` = :data:`CASADI_SQRT_EPS` keeps the expression smooth at the centre; it lowers the depth
        by at most ``√ε`` (1e-6 m) there and by ``ε / (2‖x − c‖)`` elsewhere.
        """
        import casadi as ca

        from designer.geometry.casadi_forms import casadi_columns

        x = casadi_columns(x, self.dim, "disk")
        d = x - ca.repmat(ca.DM(self.center), 1, x.shape[1])
        return self.radius - ca.sqrt(ca.sum1(d**2) + CASADI_SQRT_EPS)
