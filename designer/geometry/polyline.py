"""The polyline path: straight segments through listed points, open or closed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from designer.geometry.points import as_points, as_tuples, chain, wrap_closed
from designer.geometry.shapes import Path, SectionReader, read_through_points


@dataclass(frozen=True)
class Polyline(Path):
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
        p = chain(self.points, self.closed, who, "points")
        object.__setattr__(self, "points", as_tuples(p))
        object.__setattr__(self, "closed", bool(self.closed))

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Polyline":
        """``points`` (a list of points of 2 or 3 numbers) and ``closed`` (default false)."""
        return read_through_points(cls, section, "points")

    @cached_property
    def segment_table(self):
        """``(points, units, lengths, cumulative)``: the points (m + 1, p), a closed polyline's
        first repeated at the end; the segments' unit directions (m, p) and lengths (m,), metres;
        the arc length at each point (m + 1,), metres."""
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
        return float(self.segment_table[3][-1])

    @property
    def vertex_arclengths(self) -> np.ndarray:
        """Arc length at each point (and, for a closed polyline, at the return to the first)."""
        return self.segment_table[3].copy()

    def _wrap(self, s) -> np.ndarray:
        s = np.asarray(s, float)
        return wrap_closed(s, self.length) if self.closed else np.clip(s, 0.0, self.length)

    def _segment(self, s: np.ndarray) -> np.ndarray:
        cum = self.segment_table[3]
        return np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)

    def point(self, s: np.ndarray) -> np.ndarray:
        p, u, _, cum = self.segment_table
        s = self._wrap(s)
        k = self._segment(s)
        return p[k] + u[k] * (s - cum[k])[..., None]

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """Unit direction of the segment at ``s`` (the outgoing one at a vertex), shape (..., p)."""
        return self.segment_table[1][self._segment(self._wrap(s))].copy()

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """0 everywhere (the corners are not counted), shape of ``s``."""
        return np.zeros(np.shape(s))

    def curvature_vector(self, s: np.ndarray) -> np.ndarray:
        """d²point/ds², 1/metres, shape (..., p): 0 on the segments (the corners are not counted)."""
        return np.zeros(np.shape(s) + (self.dim,))

    def closest_arclength(self, point: np.ndarray) -> float:
        """Exact: the projection on the nearest segment (ties: the first)."""
        x = as_points(point, self.dim, "polyline").reshape(self.dim)
        p, u, lens, cum = self.segment_table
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

    def segment_at(self, value: float, at_start: bool) -> tuple[int, int]:
        """Segment index and wrap count of arc length ``value`` (m): at a vertex the segment
        leaving it for an arc's start, the one arriving at it for an arc's end."""
        cum = self.vertex_arclengths
        L = self.length
        w = math.floor(value / L) if self.closed else 0
        v = value - w * L
        if at_start:
            k = int(np.searchsorted(cum, v + 1e-12 * max(1.0, L), side="right") - 1)
        else:
            k = int(np.searchsorted(cum, v - 1e-12 * max(1.0, L), side="left") - 1)
        return int(np.clip(k, 0, len(cum) - 2)), int(w)

    def arc_segments(self, starts, deltas) -> tuple:
        """Per arc ``[s0, s0 + delta]``, the segment (and wrap) holding its start and its end, so
        that the NLP writes each end as a point of one straight segment (smooth; the kinks of the
        clamped :meth:`casadi_point` stall IPOPT)."""
        deltas = np.broadcast_to(np.asarray(deltas, float), (len(starts),))
        return tuple(self.segment_at(float(s0), True) + self.segment_at(float(s0 + d), False) for s0, d in zip(starts, deltas))

    def casadi_point(self, s):
        """``p_0 + Σ_k u_k · clamp(s − c_k, 0, l_k)``: exact and piecewise linear, shape (p, k);
        ``s`` wrapped by ``fmod`` (closed) or clamped (open)."""
        import casadi as ca

        from designer.geometry.casadi_forms import casadi_wrap

        p, u, lens, cum = self.segment_table
        s = casadi_wrap(s, self.length, self.closed)
        out = ca.repmat(ca.DM(p[0]), 1, s.shape[1])
        for k in range(len(lens)):
            out = out + ca.mtimes(ca.DM(u[k]), ca.fmin(ca.fmax(s - cum[k], 0.0), lens[k]))
        return out

    def casadi_tangent(self, s):
        """The segment's direction (piecewise constant via ``if_else``), shape (p, k)."""
        import casadi as ca

        from designer.geometry.casadi_forms import casadi_wrap

        _, u, lens, cum = self.segment_table
        s = casadi_wrap(s, self.length, self.closed)
        out = ca.repmat(ca.DM(u[-1]), 1, s.shape[1])
        for k in range(len(lens) - 2, -1, -1):
            on = s < cum[k + 1]
            out = ca.vertcat(*[ca.if_else(on, float(u[k][i]), out[i, :]) for i in range(len(u[k]))])
        return out
