"""The field a mission maps: the scalar field of eq. (33), a sum of Gaussian sources."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Field:
    """The scalar field of eq. (33): a sum of Gaussian sources, in the p-D position space.

    sources : ((x, y, intensity), ...) in 2-D or ((x, y, z, intensity), ...) in 3-D, metres and
        field units
    gamma : float, 1/m², decay constant
    domain : ((x_min, x_max), (y_min, y_max)[, (z_min, z_max)]), metres, where the map is judged
    units : str, the field's unit for labels (e.g. "µg/m³"); "" when not given
    """

    sources: tuple[tuple[float, ...], ...]
    gamma: float
    domain: tuple[tuple[float, float], ...]
    units: str = ""

    @property
    def dim(self) -> int:
        """Number of position components the field depends on (2 or 3)."""
        return len(self.domain)

    def value(self, points: np.ndarray) -> np.ndarray:
        """Field value at ``points`` (shape (..., p) or wider: the first p columns are used); shape (...)."""
        p = self.dim
        xy = np.asarray(points, float)[..., :p]
        h = np.zeros(xy.shape[:-1])
        for source in self.sources:
            *centre, intensity = source
            d2 = (xy[..., 0] - centre[0]) ** 2
            for k in range(1, p):
                d2 = d2 + (xy[..., k] - centre[k]) ** 2
            h += intensity * np.exp(-self.gamma * d2)
        return h

    def slice(self, axis: int, value: float) -> "Field":
        """The field on the plane ``x[axis] = value`` as a (p − 1)-D field (a Gaussian source stays
        Gaussian on a plane: its intensity is scaled by ``exp(−γ (value − c_axis)²)``)."""
        keep = [k for k in range(self.dim) if k != axis]
        sources = tuple(
            tuple(s[k] for k in keep) + (s[-1] * math.exp(-self.gamma * (value - s[axis]) ** 2),) for s in self.sources
        )
        return Field(sources, self.gamma, tuple(self.domain[k] for k in keep), self.units)
