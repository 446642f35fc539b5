"""The circle path: the paper's survey path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from designer.geometry.shapes import Path, SectionReader


@dataclass(frozen=True)
class Circle(Path):
    """A closed circular path, arc length measured counter-clockwise from the +x point.

    Parameters
    ----------
    center : tuple of float, length 2, metres
    radius : float, metres, > 0
    """

    center: tuple[float, ...]
    radius: float

    closed = True

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Circle":
        """``center`` (2 numbers, default the origin) and ``radius`` (> 0)."""
        center = section.vector("center", 2, [0.0, 0.0])
        return cls(center, section.number("radius", positive=True))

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

    def max_curvature(self) -> float:
        """``1 / radius``, 1/m."""
        return 1.0 / self.radius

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
        import casadi as ca

        from designer.geometry.casadi_forms import as_casadi

        a = as_casadi(s) / self.radius
        return ca.vertcat(self.center[0] + self.radius * ca.cos(a), self.center[1] + self.radius * ca.sin(a))

    def casadi_tangent(self, s):
        """Unit tangent at ``s``, shape (2, k)."""
        import casadi as ca

        from designer.geometry.casadi_forms import as_casadi

        a = as_casadi(s) / self.radius
        return ca.vertcat(-ca.sin(a), ca.cos(a))
