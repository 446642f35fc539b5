"""The spline path: a C² cubic spline through waypoints, parametrised by arc length."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from designer.geometry.points import as_points, as_tuples, chain, unit, wrap_closed
from designer.geometry.shapes import Path, SectionReader, read_through_points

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
class Spline(Path):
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
        w = chain(self.waypoints, self.closed, who, "waypoints")
        object.__setattr__(self, "waypoints", as_tuples(w))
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

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Spline":
        """``waypoints`` (a list of points of 2 or 3 numbers) and ``closed`` (default false)."""
        return read_through_points(cls, section, "waypoints")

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
        s = wrap_closed(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        return self._inv(s)

    def point(self, s: np.ndarray) -> np.ndarray:
        return self._cs(self._u(s))

    def tangent(self, s: np.ndarray) -> np.ndarray:
        return unit(self._cs(self._u(s), 1))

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

        x = as_points(point, self.dim, "spline").reshape(self.dim)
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
            return float(wrap_closed(np.asarray(best_s), self.length))
        return float(np.clip(best_s, 0.0, self.length))

    def samples(self, n: int) -> np.ndarray:
        return self.point(np.linspace(0.0, self.length, n))

    def casadi_point(self, s):
        """A CasADi cubic B-spline interpolant of ``point`` over arc length (an adaptive grid: within
        1e-8 × max(1, length) of :meth:`point`), shape (p, k); ``s`` wrapped by ``fmod`` (closed) or
        clamped (open). Built once per spline (cached)."""
        from designer.geometry.casadi_forms import casadi_wrap

        return _spline_interpolants(self)[0](casadi_wrap(s, self.length, self.closed))

    def casadi_tangent(self, s):
        """A B-spline interpolant of ``tangent`` on the same grid (within 1e-6 of :meth:`tangent`,
        so unit only to that accuracy), shape (p, k)."""
        from designer.geometry.casadi_forms import casadi_wrap

        return _spline_interpolants(self)[1](casadi_wrap(s, self.length, self.closed))


@lru_cache(maxsize=32)
def _spline_interpolants(spline: Spline):
    """CasADi B-spline interpolants of ``point`` and ``tangent`` over arc length.

    The grid starts from the arc-length nodes and 257 uniform points, and is refined where, at the
    midpoints, the point misses by more than 1e-8 × max(1, length) or the tangent by more than 1e-6.
    """
    import casadi as ca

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
