"""A polyline with its corners rounded by clothoid blends: the path a vehicle under ``a_max`` flies.

A sharp corner makes the reference's velocity turn in no time (infinite acceleration); a circular
blend makes its acceleration jump by ``ṡ²/r`` where the arc meets the straight (infinite jerk).
Each interior vertex of the user's :class:`~designer.geometry.polyline.Polyline` is therefore
replaced by two mirrored clothoids (Euler spirals), tangent to both segments: the curvature rises
linearly in arc length from 0 to ``1/r`` at the corner's bisector and falls back to 0, so the path
is G² (tangent and curvature continuous), the reference's acceleration is continuous, and its
normal part ``ṡ²κ`` is at most ``ṡ²/r``. ``r`` (``path.corner_radius``) is the least radius of
curvature of the blend, as for a circular fillet.

At a vertex turning by ``θ`` each half turns ``θ/2`` over a length ``θ·r`` with curvature
``κ(σ) = σ/(θ r²)``; in the frame of its tangent point, direction ``u`` and inward normal ``n``,
the half is ``X(σ)·u + Y(σ)·n`` with the Fresnel forms ``X = ∫cos(cτ²/2)dτ``, ``Y = ∫sin(cτ²/2)dτ``,
``c = 1/(θ r²)``, summed as power series in ``u = cσ²/2 ≤ π/2`` (exact to rounding with 14
terms, and the same polynomial for numpy and CasADi). The tangent points lie ``d = X(θr) +
Y(θr)·tan(θ/2)`` from the vertex (so that the two halves meet on the bisector). A segment shared by
two rounded vertices gives each at most half of itself, the first and last segments of an open
polyline all of themselves, so a corner whose segments are too short for ``r`` gets the largest
radius that fits (``d`` is proportional to ``r``; the fitted radius is reported). The largest
distance of the user's polyline from the path flown (the deviation reported) is that of the vertex
from the blend's midpoint.
"""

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


#: Terms of the Fresnel power series: the k-th is u^k/k! ≤ (π/2)^k/k!, below 1e-17 from k = 27.
SERIES_TERMS = 28

LINE, ENTRY, EXIT = 0, 1, 2


def fresnel_xy(sigma, c):
    """``X(σ) = ∫₀^σ cos(cτ²/2) dτ`` and ``Y(σ) = ∫₀^σ sin(cτ²/2) dτ`` (m) by their power series in
    ``u = cσ²/2``: ``σ Σ_k (−1)^⌊k/2⌋ u^k / (k! (2k + 1))``, even k into X, odd into Y. Works on
    numbers, numpy arrays and CasADi expressions alike; exact to rounding for ``u ≤ π/2``."""
    u = c * sigma**2 / 2.0
    term, X, Y = 1.0 + 0.0 * u, 0.0, 0.0
    for k in range(SERIES_TERMS):
        if k:
            term = term * u / k
        sign = -1.0 if (k // 2) % 2 else 1.0
        if k % 2:
            Y = Y + sign * term / (2 * k + 1)
        else:
            X = X + sign * term / (2 * k + 1)
    return sigma * X, sigma * Y


def _blend_shape(turn: float) -> tuple[float, float, float]:
    """For a unit radius and a turn ``turn`` (rad): the half's end ``(X, Y)`` and the tangent distance
    ``d = X + Y tan(turn/2)``, all m per m of radius."""
    X, Y = fresnel_xy(turn, 1.0 / turn)
    return float(X), float(Y), float(X + Y * math.tan(turn / 2.0))


@dataclass(frozen=True)
class Corner:
    """One rounded vertex.

    vertex : int, index of the polyline's point
    turn : float, radians, the angle between the incoming and outgoing directions
    radius : float, m, the least radius of curvature fitted (at most the one asked for)
    deviation : float, m, distance from the vertex to the blend's midpoint
    """

    vertex: int
    turn: float
    radius: float
    deviation: float


@dataclass(frozen=True)
class RoundedPolyline:
    """``polyline`` with every interior vertex (all of them when closed) rounded by a clothoid blend
    of least radius of curvature ``radius`` (m, > 0), or the largest that fits there (module docstring).

    Arc length starts at the polyline's first point (open) or at the end of the blend of vertex 0
    (closed). Follows the path protocol of designer.geometry.
    """

    polyline: Polyline
    radius: float

    def __post_init__(self):
        if isinstance(self.radius, bool) or not (isinstance(self.radius, (int, float)) and math.isfinite(self.radius)
                                                and self.radius > 0.0):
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
        piece's start, m; ``length`` (k,), m; ``kind`` (k,) LINE, ENTRY or EXIT; ``c`` (k,) the
        clothoid's sharpness dκ/ds, 1/m² (0 on a line); ``origin``, ``u``, ``n`` (k, p). At arc
        length σ into a piece of length L: a line is ``origin + σ u``; an entry half
        ``origin + X(σ) u + Y(σ) n``; an exit half ``origin − X(L − σ) u + Y(L − σ) n`` (origin its
        last point, u the outgoing direction, n the normal towards the turn)."""
        return self._layout[1]

    @cached_property
    def _layout(self):
        pts, units, lens, _ = self.polyline.segment_table
        m = len(lens)
        inner = range(m) if self.closed else range(1, m)  # vertices that turn (index into pts)
        share = 0.5 * lens  # a segment between two rounded vertices gives each half of itself
        if not self.closed:
            share[0], share[-1] = lens[0], lens[-1]
        d_at, corners, blends = np.zeros(m + 1), [], {}
        for v in inner:
            u_in, u_out = units[v - 1], units[v % m]
            turn = math.acos(float(np.clip(u_in @ u_out, -1.0, 1.0)))
            if turn < STRAIGHT:
                continue
            if turn > math.pi - REVERSAL:
                raise ValueError(f"polyline: the path reverses at point {v}; no corner of positive radius rounds a "
                                 "reversal (add a point beside it)")
            X1, Y1, g = _blend_shape(turn)
            r = min(self.radius, min(share[v - 1], share[v % m]) / g)
            d_at[v] = g * r
            n_in = (u_out - math.cos(turn) * u_in) / math.sin(turn)
            n_out = (math.cos(turn) * u_out - u_in) / math.sin(turn)
            half, c = turn * r, 1.0 / (turn * r * r)
            blends[v] = [(ENTRY, pts[v] - g * r * u_in, u_in, n_in, c, half),
                         (EXIT, pts[v] + g * r * u_out, u_out, n_out, c, half)]
            corners.append(Corner(v, turn, r, r * math.hypot(X1 - g, Y1)))
        if self.closed:
            d_at[m] = d_at[0]
        rows = []  # (kind, origin, u, n, c, length)
        zero = np.zeros(self.dim)
        for k in range(m):
            a, b = pts[k] + d_at[k] * units[k], pts[k + 1] - d_at[k + 1] * units[k]
            if np.linalg.norm(b - a) > 1e-12 * max(1.0, float(lens[k])):
                rows.append((LINE, a, units[k], zero, 0.0, float(np.linalg.norm(b - a))))
            rows += blends.get((k + 1) % m if self.closed else k + 1, [])
        length = np.array([row[5] for row in rows])
        table = {"start": np.concatenate([[0.0], np.cumsum(length)[:-1]]), "length": length,
                 "kind": np.array([row[0] for row in rows]), "c": np.array([row[4] for row in rows])}
        for i, key in ((1, "origin"), (2, "u"), (3, "n")):
            table[key] = np.array([row[i] for row in rows])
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
        """``1 / least_radius``, 1/m (exact: each blend's curvature peaks at ``1/r`` on its bisector)."""
        return 1.0 / self.least_radius

    def arc_segments(self, starts, deltas) -> None:
        """None: the path is smooth (G²), so the NLP writes its arc ends with :meth:`casadi_point`."""
        return None

    def _local(self, s):
        """Per arc length of ``s``: the piece's table rows, the arc length into the piece σ and, for
        a clothoid half, the arc length from its straight end (σ, or L − σ for an exit half)."""
        s = np.asarray(s, float)
        s = wrap_closed(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        t = self.pieces
        k = np.clip(np.searchsorted(t["start"], s, side="right") - 1, 0, len(t["start"]) - 1)
        sig = np.clip(s - t["start"][k], 0.0, t["length"][k])
        kind = t["kind"][k]
        tau = np.where(kind == EXIT, t["length"][k] - sig, sig)
        return {key: value[k] for key, value in t.items()}, kind, sig, tau

    def point(self, s: np.ndarray) -> np.ndarray:
        t, kind, sig, tau = self._local(s)
        X, Y = fresnel_xy(tau, t["c"])
        X = np.where(kind == LINE, sig, np.where(kind == EXIT, -X, X))
        Y = np.where(kind == LINE, 0.0, Y)
        return t["origin"] + X[..., None] * t["u"] + Y[..., None] * t["n"]

    def tangent(self, s: np.ndarray) -> np.ndarray:
        t, kind, _, tau = self._local(s)
        phi = t["c"] * tau**2 / 2.0
        side = np.where(kind == EXIT, -1.0, 1.0)
        return np.cos(phi)[..., None] * t["u"] + (side * np.sin(phi))[..., None] * t["n"]

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """``c·τ`` on a clothoid half (τ from its straight end), 0 on a line, 1/m; continuous."""
        t, _, _, tau = self._local(s)
        return t["c"] * tau

    def curvature_vector(self, s: np.ndarray) -> np.ndarray:
        """d²point/ds², 1/m, shape (..., p): of length :meth:`curvature`, towards the turn."""
        t, kind, _, tau = self._local(s)
        phi = t["c"] * tau**2 / 2.0
        side = np.where(kind == EXIT, 1.0, -1.0)
        k = t["c"] * tau
        return (k * side * np.sin(phi))[..., None] * t["u"] + (k * np.cos(phi))[..., None] * t["n"]

    def closest_arclength(self, point: np.ndarray) -> float:
        """A line's clamped projection; on a clothoid half the nearest of 65 samples refined by a
        bounded scalar search between its neighbours; the closest of all pieces (ties: the first)."""
        from scipy.optimize import minimize_scalar

        x = as_points(point, self.dim, "rounded polyline").reshape(self.dim)
        t = self.pieces
        best_s, best_d = 0.0, math.inf
        dist = lambda q: float(np.linalg.norm(self.point(q) - x))  # noqa: E731
        for k in range(len(t["start"])):
            s0, ln = t["start"][k], t["length"][k]
            if t["kind"][k] == LINE:
                q = s0 + float(np.clip((x - t["origin"][k]) @ t["u"][k], 0.0, ln))
            else:
                grid = s0 + np.linspace(0.0, ln, 65)
                j = int(np.argmin(np.linalg.norm(self.point(grid) - x, axis=1)))
                lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, 64)]
                res = minimize_scalar(dist, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * max(1.0, ln)})
                q = min((float(res.x), float(grid[j])), key=dist)
            if dist(q) < best_d - 1e-15:
                best_s, best_d = q, dist(q)
        if self.closed and best_s >= self.length:
            return 0.0
        return min(best_s, self.length)

    def samples(self, n: int) -> np.ndarray:
        return self.point(np.linspace(0.0, self.length, n))

    def casadi_point(self, s):
        """``first point + Σ_k (piece_k(clamp(s − start_k, 0, L_k)) − piece_k(0))``: exact and C¹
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
        out = ca.repmat(ca.DM(self.tangent(0.0) if derivative else self.point(0.0)), 1, s.shape[1])
        for k in range(len(t["start"])):
            sig = ca.fmin(ca.fmax(s - t["start"][k], 0.0), t["length"][k])
            u, n, c, ln, kind = ca.DM(t["u"][k]), ca.DM(t["n"][k]), t["c"][k], t["length"][k], t["kind"][k]
            if kind == LINE:
                if not derivative:  # a line's tangent is constant: it adds nothing to the telescoping sum
                    out = out + ca.mtimes(u, sig)
                continue
            side = -1.0 if kind == EXIT else 1.0
            tau, tau0 = (ln - sig, ln) if kind == EXIT else (sig, 0.0)
            if derivative:
                phi, phi0 = c * tau**2 / 2.0, c * tau0**2 / 2.0
                out = out + ca.mtimes(u, ca.cos(phi) - math.cos(phi0)) + ca.mtimes(n, side * (ca.sin(phi) - math.sin(phi0)))
            else:
                X, Y = fresnel_xy(tau, c)
                X0, Y0 = fresnel_xy(tau0, c)
                out = out + ca.mtimes(u, side * (X - X0)) + ca.mtimes(n, Y - Y0)
        return out


def default_corner_radius(v_max: float, a_max: float) -> float:
    """``v_max² / a_max``, m: the least radius of curvature a turn at full speed needs to stay within ``a_max``."""
    return v_max**2 / a_max
