"""The half-space (a half-plane in 2-D): GPS on one side of a line or plane."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.geometry.points import as_points, check_count, unit, vector
from designer.geometry.shapes import Region, SectionReader, built

#: How far inside the plane :meth:`HalfSpace.deepest_point` is placed, metres (its depth is unbounded).
HALFSPACE_DEEPEST_DEPTH = 1.0


@dataclass(frozen=True)
class HalfSpace(Region):
    """The half-space ``{x : normal · x ≥ offset}`` in 2-D or 3-D (e.g. GPS only at the surface,
    ``z ≥ 0``, for an underwater agent: ``HalfSpace((0, 0, 1), 0)``).

    ``normal`` is normalised in ``__post_init__`` and ``offset`` divided by the same norm, so the
    set is unchanged: ``HalfSpace((0, 0, 2), 2)`` becomes ``HalfSpace((0, 0, 1), 1)``, i.e. z ≥ 1.
    """

    normal: tuple[float, ...]
    offset: float

    def __post_init__(self):
        n = np.asarray(vector(self.normal, "halfspace", "normal"))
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

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "HalfSpace":
        """``normal`` (2 or 3 numbers, non-zero) and ``offset`` (default 0)."""
        normal = section.vector("normal")
        if len(normal) not in (2, 3):
            section.fail(f"must have 2 or 3 numbers, got {len(normal)}", "normal")
        offset = section.number("offset", 0.0)
        return built(section, lambda: cls(normal, offset), "normal")

    @property
    def dim(self) -> int:
        return len(self.normal)

    @property
    def inradius(self) -> float:
        return math.inf

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """``offset − n · x``, shape (...)."""
        x = as_points(points, self.dim, "halfspace")
        return self.offset - x @ np.asarray(self.normal)

    def contains(self, points: np.ndarray) -> np.ndarray:
        x = as_points(points, self.dim, "halfspace")
        return x @ np.asarray(self.normal) >= self.offset

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """The orthogonal projection on the plane, shape (..., p)."""
        x = as_points(points, self.dim, "halfspace")
        return x + self.signed_distance(x)[..., None] * np.asarray(self.normal)

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        x = as_points(boundary_points, self.dim, "halfspace")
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
        u = unit(np.cross(n, helper))
        return np.array([u, np.cross(n, u)])

    def boundary_samples(self, n: int, half_width: float = 5.0) -> np.ndarray:
        """``n`` points of the plane around :attr:`foot`, shape (n, p): evenly spaced on a segment of
        half-length ``half_width`` in 2-D; in 3-D the first ``n`` points of a ⌈√n⌉ × ⌈√n⌉ grid on the
        square patch ``[−half_width, half_width]²``."""
        n = check_count(n, "halfspace")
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

    def meets_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The depth is linear along a segment, so its least is at an end, (k,)."""
        return self.contains(a) | self.contains(b)

    # ---- NLP form

    @property
    def nlp_kind(self) -> str:
        return "faces"

    def faces(self) -> list[tuple[np.ndarray, float]]:
        """The one face ``n · x ≥ offset``."""
        return [(np.asarray(self.normal, float), float(self.offset))]

    def casadi_depth(self, x):
        """``n · x − offset``, shape (1, k) (linear: exact depth inside and outside)."""
        import casadi as ca

        from designer.geometry.casadi_forms import casadi_columns

        x = casadi_columns(x, self.dim, "halfspace")
        return ca.mtimes(ca.DM(self.normal).T, x) - self.offset
