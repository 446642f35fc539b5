"""A polyline with its corners rounded by circular blends: the path a vehicle under ``a_max`` flies.

A sharp corner makes the reference's velocity turn in no time (infinite acceleration). Each interior
vertex of the user's :class:`~designer.geometry.polyline.Polyline` is replaced by the circular arc
of radius ``r`` tangent to both of its segments (a fillet): the path stays G¹ (its tangent is
continuous), its curvature is ``1/r`` on the arcs and 0 on the straight pieces, so the reference's
normal acceleration ``ṡ²κ`` is bounded by ``ṡ²/r``.

At a vertex turning by ``θ`` (the angle between the segments' directions) the arc touches each
segment at the tangent distance ``d = r·tan(θ/2)`` from the vertex, spans ``r·θ`` of arc, and
passes ``r·(1/cos(θ/2) − 1)`` from the vertex: that is the largest distance of the user's polyline
from the path flown (the deviation reported). A segment shared by two rounded vertices gives each
at most half of itself, the first and last segments of an open polyline all of themselves, so a
corner whose segments are too short for ``r`` gets the largest radius that fits (and the fitted radius is reported).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from designer.geometry.points import as_points, wrap_closed
from designer.geometry.polyline import Polyline

#: Turns smaller than this (radians) are straight: no blend.
STRAIGHT = 1e-9
#: Turns closer than this to π (radians) are reversals, which no blend of positive radius rounds.
REVERSAL = 1e-6


@dataclass(frozen=True)
class Corner:
    """One rounded vertex.

    vertex : int, index of the polyline's point
    turn : float, radians, the angle between the incoming and outgoing directions
    radius : float, m, the radius fitted (at most the one asked for)
    deviation : float, m, distance from the vertex to the arc, ``radius·(1/cos(turn/2) − 1)``
    """

    vertex: int
    turn: float
    radius: float
    deviation: float


@dataclass(frozen=True)
class RoundedPolyline:
    """``polyline`` with every interior vertex (all of them when closed) rounded by a circular arc
    of radius ``radius`` (m, > 0), or the largest that fits there (module docstring).

    Arc length starts at the polyline's first point (open) or at the end of the blend of vertex 0
    (closed). Follows the path protocol of designer.geometry.
    """

    polyline: Polyline
    radius: float

    def __post_init__(self):
        if not (isinstance(self.radius, (int, float)) and math.isfinite(self.radius) and self.radius > 0.0):
            raise ValueError(f"corner_radius must be a finite number > 0 m, got {self.radius!r}")
        object.__setattr__(self, "radius", float(self.radius))
        self.pieces  # noqa: B018 — build (and check) the pieces now, so a bad polyline fails here

    @property
    def dim(self) -> int:
        return self.polyline.dim

    @property
    def closed(self) -> bool:
        return self.polyline.closed

    @cached_property
    def corners(self) -> tuple[Corner, ...]:
        """The rounded vertices, in the order of the path."""
        return self._layout[0]

    @cached_property
    def pieces(self) -> dict:
        """Arrays describing the pieces in order (k of them): ``start`` (k,) arc length at each
        piece's start, m; ``length`` (k,), m; ``radius`` (k,), m (``inf`` on a straight piece);
        ``origin`` (k, p) the piece's first point; ``e1``, ``e2`` (k, p): on an arc the unit vector
        from the centre to the first point and the unit tangent there (a piece at arc length σ
        from its start is ``origin + r(cos(σ/r) − 1)e1 + r sin(σ/r) e2``); on a straight piece
        ``e2`` is the direction and ``e1`` is 0."""
        return self._layout[1]

    @cached_property
    def _layout(self):
        pts, units, lens, _ = self.polyline.segment_table
        m = len(lens)  # segments
        closed = self.closed
        inner = range(m) if closed else range(1, m)  # vertices that turn (index into pts)
        share = 0.5 * lens  # a segment between two rounded vertices gives each half of itself
        if not closed:
            share[0], share[-1] = lens[0], lens[-1]
        d_at = np.zeros(m + 1)  # tangent distance at each vertex
        corners = []
        arcs = {}
        for v in inner:
            u_in, u_out = units[v - 1], units[v % m]
            turn = math.acos(float(np.clip(u_in @ u_out, -1.0, 1.0)))
            if turn < STRAIGHT:
                continue
            if turn > math.pi - REVERSAL:
                raise ValueError(f"polyline: the path reverses at point {v}; no corner of positive radius rounds a "
                                 "reversal (add a point beside it)")
            fit = min(share[v - 1], share[v % m]) / math.tan(turn / 2.0)
            r = min(self.radius, fit)
            d = r * math.tan(turn / 2.0)
            d_at[v] = d
            normal = u_out - math.cos(turn) * u_in
            normal /= np.linalg.norm(normal)
            arcs[v] = (pts[v] - d * u_in, -normal, u_in, r * turn, r)
            corners.append(Corner(v, turn, r, r * (1.0 / math.cos(turn / 2.0) - 1.0)))
        if closed:
            d_at[m] = d_at[0]
        rows = []  # (origin, e1, e2, length, radius)
        zero = np.zeros(self.dim)
        for k in range(m):
            a, b = pts[k] + d_at[k] * units[k], pts[k + 1] - d_at[k + 1] * units[k]
            if np.linalg.norm(b - a) > 1e-12 * max(1.0, float(lens[k])):
                rows.append((a, zero, units[k], float(np.linalg.norm(b - a)), math.inf))
            v = (k + 1) % m if closed else k + 1
            if v in arcs:
                o, e1, e2, length, r = arcs[v]
                rows.append((o, e1, e2, length, r))
        length = np.array([r[3] for r in rows])
        table = {
            "start": np.concatenate([[0.0], np.cumsum(length)[:-1]]), "length": length,
            "radius": np.array([r[4] for r in rows]), "origin": np.array([r[0] for r in rows]),
            "e1": np.array([r[1] for r in rows]), "e2": np.array([r[2] for r in rows]),
        }
        return tuple(corners), table

    @property
    def length(self) -> float:
        t = self.pieces
        return float(t["start"][-1] + t["length"][-1])

    @property
    def deviation(self) -> float:
        """Largest distance of the user's polyline from this path, m (0 without corners)."""
        return max((c.deviation for c in self.corners), default=0.0)

    @property
    def least_radius(self) -> float:
        """Smallest fitted corner radius, m (``inf`` without corners)."""
        return min((c.radius for c in self.corners), default=math.inf)

    def summary(self) -> dict:
        """What the run reports of the rounding: radius asked (m), least radius fitted (m), corners
        rounded, largest deviation from the user's polyline (m), lengths of both paths (m)."""
        return {"corner_radius": self.radius, "least_radius": self.least_radius, "corners": len(self.corners),
                "deviation": self.deviation, "length": self.length, "polyline_length": self.polyline.length}

    def max_curvature(self) -> float:
        """``1 / least_radius``, 1/m (exact: the curvature is constant on every piece)."""
        return 1.0 / self.least_radius

    def arc_segments(self, starts, deltas) -> None:
        """None: the path is smooth (G¹), so the NLP writes its arc ends with :meth:`casadi_point`."""
        return None

    def _local(self, s):
        """Piece index (...), arc length within it (...) and the table, for arc lengths ``s``."""
        s = np.asarray(s, float)
        s = wrap_closed(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        t = self.pieces
        k = np.clip(np.searchsorted(t["start"], s, side="right") - 1, 0, len(t["start"]) - 1)
        return k, np.clip(s - t["start"][k], 0.0, t["length"][k]), t

    def point(self, s: np.ndarray) -> np.ndarray:
        k, sig, t = self._local(s)
        r = t["radius"][k]
        arc = np.isfinite(r)
        rr = np.where(arc, r, 1.0)
        c = np.where(arc, rr * (np.cos(sig / rr) - 1.0), 0.0)
        w = np.where(arc, rr * np.sin(sig / rr), sig)
        return t["origin"][k] + c[..., None] * t["e1"][k] + w[..., None] * t["e2"][k]

    def tangent(self, s: np.ndarray) -> np.ndarray:
        k, sig, t = self._local(s)
        r = t["radius"][k]
        arc = np.isfinite(r)
        phi = np.where(arc, sig / np.where(arc, r, 1.0), 0.0)
        return -np.sin(phi)[..., None] * t["e1"][k] + np.cos(phi)[..., None] * t["e2"][k]

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """1/r on the blends, 0 on the straight pieces (right-continuous at their joints), 1/m."""
        k, _, t = self._local(s)
        return 1.0 / t["radius"][k]

    def curvature_vector(self, s: np.ndarray) -> np.ndarray:
        """d²point/ds², 1/m, shape (..., p): towards the centre, of length 1/r, on a blend; 0 on a line."""
        k, sig, t = self._local(s)
        r = t["radius"][k]
        arc = np.isfinite(r)
        rr = np.where(arc, r, 1.0)
        phi = sig / rr
        scale = np.where(arc, 1.0 / rr, 0.0)
        return -(scale * np.cos(phi))[..., None] * t["e1"][k] - (scale * np.sin(phi))[..., None] * t["e2"][k]

    def curvature_breaks(self) -> np.ndarray:
        """Arc lengths where the curvature jumps (the ends of the blends), m, sorted."""
        t = self.pieces
        ends = []
        for k in np.flatnonzero(np.isfinite(t["radius"])):
            ends += [t["start"][k], t["start"][k] + t["length"][k]]
        return np.unique(np.array(ends, float))

    def closest_arclength(self, point: np.ndarray) -> float:
        """Exact: the nearest point of every piece (a line's clamped projection, an arc's clamped
        angle), the closest of them (ties: the first)."""
        x = as_points(point, self.dim, "rounded polyline").reshape(self.dim)
        t = self.pieces
        best_s, best_d = 0.0, math.inf
        for k in range(len(t["start"])):
            o, e1, e2, ln, r = t["origin"][k], t["e1"][k], t["e2"][k], t["length"][k], t["radius"][k]
            if math.isfinite(r):
                centre = o - r * e1
                phi = math.atan2(float((x - centre) @ e2), float((x - centre) @ e1))
                candidates = [float(np.clip(phi * r, 0.0, ln)), 0.0, ln]
            else:
                candidates = [float(np.clip((x - o) @ e2, 0.0, ln))]
            for sig in candidates:
                d = float(np.linalg.norm(self.point(t["start"][k] + sig) - x))
                if d < best_d - 1e-15:
                    best_s, best_d = float(t["start"][k] + sig), d
        if self.closed and best_s >= self.length:
            return 0.0
        return min(best_s, self.length)

    def samples(self, n: int) -> np.ndarray:
        return self.point(np.linspace(0.0, self.length, n))

    def casadi_point(self, s):
        """``first point + Σ_k piece_k(clamp(s − start_k, 0, length_k)) − origin_k``: exact and C¹
        (each clamp's kink is where the next piece takes over with the same tangent), shape (p, k)."""
        return self._casadi_sum(s, derivative=False)

    def casadi_tangent(self, s):
        """``tangent_0 + Σ_k (tangent_k(σ_k) − tangent_k(0))``, which telescopes (the path is G¹) to
        the tangent of the piece holding ``s``, shape (p, k)."""
        return self._casadi_sum(s, derivative=True)

    def _casadi_sum(self, s, derivative: bool):
        import casadi as ca

        from designer.geometry.casadi_forms import casadi_wrap

        t = self.pieces
        s = casadi_wrap(s, self.length, self.closed)
        first = t["e2"][0] if derivative else t["origin"][0]
        out = ca.repmat(ca.DM(first), 1, s.shape[1])
        for k in range(len(t["start"])):
            sig = ca.fmin(ca.fmax(s - t["start"][k], 0.0), t["length"][k])
            e1, e2, r = ca.DM(t["e1"][k]), ca.DM(t["e2"][k]), t["radius"][k]
            if not math.isfinite(r):
                if not derivative:  # a line's tangent is constant: it adds nothing to the telescoping sum
                    out = out + ca.mtimes(e2, sig)
            elif derivative:
                out = out + ca.mtimes(e1, -ca.sin(sig / r)) + ca.mtimes(e2, ca.cos(sig / r) - 1.0)
            else:
                out = out + ca.mtimes(e1, r * (ca.cos(sig / r) - 1.0)) + ca.mtimes(e2, r * ca.sin(sig / r))
        return out


def default_corner_radius(v_max: float, a_max: float) -> float:
    """``v_max² / a_max``, m: the radius a turn at full speed needs to stay within ``a_max``."""
    return v_max**2 / a_max
