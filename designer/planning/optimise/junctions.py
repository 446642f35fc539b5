"""The constraint groups of a cycle whose junctions move (``design.junctions: free``).

The speeds ``u_in`` (U1 → U2) and ``u_out`` (U2 → U3) are decision variables, ≥ 0, along the
path's tangent there. U1, U2 and U3 become the quintic blends of designer.planning.quintic (A stays
the rest-to-rest smoother step); the boundary data are written here exactly as
designer.planning.trajectory samples them, so the NLP and the reference agree. Every bound is
conservative for the whole blend, not only at its samples:

- ``v_max`` / ``a_max``: the samples on ``quintic.GRID`` plus the margin of quintic's lemma, its
  ``max ‖f″‖`` bounded by a p-norm of the norms of the Bernstein coefficients (≥ their maximum);
- U2's progress is monotone (its derivative's Bernstein coefficients ``m0, m0, 5δ − 2m0 − 2m1,
  m1, m1`` are ≥ 0), so it stays on ``[s, s + δ]``;
- U1 stays beyond the supporting line of X_a at the exit (outside X_a, a convex member): every
  Bernstein control point of the curve lies beyond it.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from designer.planning import quintic
from designer.planning.optimise.constraints import EPS_M, MARGIN, Cycle, norm

#: Gauss–Legendre nodes and weights on [0, 1] (5 points: exact for the degree-8 ‖x′‖²).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(5)
GAUSS_RHO, GAUSS_W = 0.5 * (_NODES + 1.0), 0.5 * _WEIGHTS

#: Samples of the a_max rows: finer than quintic.GRID (65 points, width 1/64), since the margin of
#: U2's normal part grows with κ times the spread of σ′² (at 1/32 it would add up to 13 % on the
#: paper's circle, at 1/64 a quarter of that).
ACCEL_GRID = np.linspace(0.0, 1.0, 65)
ACCEL_WEIGHT = (ACCEL_GRID[1] - ACCEL_GRID[0]) ** 2 / 8.0

#: Bernstein tables of the Hermite basis's derivatives 0 … 4 (quintic.bernstein).
TABLES = [quintic.bernstein(quintic.derivative_coefficients(quintic.HERMITE, k)) for k in range(5)]


def absolute(x):
    """|x| smoothed by :data:`EPS_M` (never smaller than |x|)."""
    return ca.sqrt(x**2 + EPS_M**2)


def data(c: Cycle, t_q, k_q, t_r, k_r) -> dict:
    """The boundary data of U1, U2 (its progress, scalar) and U3 (designer.planning.trajectory's
    ``junction_data``): velocity·T along the tangent, acceleration·T² along the curvature vector."""
    zero = ca.SX.zeros(c.exit.shape[0], 1)
    m1, c1 = c.T_U1 * c.u_in * t_q, (c.T_U1 * c.u_in) ** 2 * k_q
    m3, c3 = c.T_U3 * c.u_out * t_r, (c.T_U3 * c.u_out) ** 2 * k_r
    return {"U1": ((c.exit, zero, zero, c.q, m1, c1), c.T_U1),
            "U2": ((ca.SX(0.0), c.T_U2 * c.u_in, ca.SX(0.0), c.delta, c.T_U2 * c.u_out, ca.SX(0.0)), c.T_U2),
            "U3": ((c.r, m3, c3, c.cushion, zero, zero), c.T_U3)}


def _value(d, rho: float, derivative: int):
    return quintic.combine(quintic.basis(rho, derivative), d)


#: Exponent of the smooth maximum over Bernstein coefficients: ‖n‖_p ≥ max n, and at most
#: 3^(1/8) = 1.15 times it for a quintic's three coefficients of x‴ (a plain sum could be 3 times).
SMOOTH_MAX_POWER = 8


def _spread(d, derivative: int, magnitude) -> ca.SX:
    """The p-norm (:data:`SMOOTH_MAX_POWER`) of ``magnitude`` over the Bernstein coefficients of the
    blend's ``derivative``-th derivative: at least its largest value on [0, 1]. Written as
    ``s·‖n/s‖_p`` with ``s = Σ n`` (> 0: the magnitudes are smoothed) so that no power overflows."""
    norms = quintic.control_norms(TABLES[derivative], d, magnitude)
    total = sum(norms)
    return total * sum((n / total) ** SMOOTH_MAX_POWER for n in norms) ** (1.0 / SMOOTH_MAX_POWER)


def speed(c: Cycle, d: dict) -> list:
    """v_max on U1, U2, U3: ‖x′(ρ_k)‖ + h²/8 · max‖x‴ coefficients‖ ≤ v_max · T (the max as
    :func:`_spread`'s p-norm), in seconds."""
    rows = []
    for name, (dd, T) in d.items():
        magnitude = absolute if name == "U2" else norm
        margin = quintic.GRID_WEIGHT * _spread(dd, 3, magnitude)
        peaks = [magnitude(_value(dd, float(r), 1)) + margin for r in quintic.GRID]
        rows.append((f"v_max_{name}", ca.vertcat(*peaks) * (1.0 + MARGIN) / c.v_max - T, -math.inf, 0.0, "s"))
    return rows


def acceleration(c: Cycle, d: dict, kappa: float) -> list:
    """a_max on U1, U3 (‖x″‖/T²) and U2 (‖(σ″, κσ′²)‖/T² with κ the path's largest curvature, which
    bounds the tangential and normal parts together), each with the lemma's margin on
    :data:`ACCEL_GRID`; written
    ``√(bound / a_max) ≤ T`` in seconds."""
    rows = []
    for name, (dd, T) in d.items():
        if name == "U2":
            M = [_spread(dd, k, absolute) for k in range(1, 5)]
            # ‖w″‖ for w = (σ″, κσ′²): |σ⁗| + κ·2(σ″² + σ′σ‴), each factor at most its bound.
            margin = ACCEL_WEIGHT * (M[3] + 2.0 * kappa * (M[1] ** 2 + M[0] * M[2]))
            peaks = [ca.sqrt(_value(dd, float(r), 2) ** 2 + (kappa * _value(dd, float(r), 1) ** 2) ** 2 + EPS_M**2)
                     for r in ACCEL_GRID]
        else:
            margin = ACCEL_WEIGHT * _spread(dd, 4, norm)
            peaks = [norm(_value(dd, float(r), 2)) for r in ACCEL_GRID]
        need = ca.sqrt((ca.vertcat(*peaks) + margin) * (1.0 + MARGIN) / c.a_max)
        rows.append((f"a_max_{name}", need - T, -math.inf, 0.0, "s"))
    return rows


def geometry(c: Cycle, d: dict, outward) -> list:
    """U2's progress monotone (m), and, when ``outward`` (the unit normal of X_a's supporting
    line at the exit) is given, U1's control points beyond that line (m)."""
    rows = [("U2_monotone", 5.0 * c.delta - 2.0 * c.T_U2 * (c.u_in + c.u_out), 0.0, math.inf, "m")]
    if outward is not None:
        dd = d["U1"][0]
        points = quintic.control_norms(TABLES[0], dd, lambda v: ca.dot(v - c.exit, outward))
        rows.append(("U1_beyond_exit", ca.vertcat(*points[3:]), 0.0, math.inf, "m"))
    return rows


def energy(c: Cycle, d: dict):
    """∫‖ẋ̄_d‖² dt over U1, U2, U3 (Gauss–Legendre, exact for these polynomials), m²/s."""
    out = 0
    for dd, T in d.values():
        out = out + sum(float(w) * ca.sumsqr(_value(dd, float(r), 1)) for r, w in zip(GAUSS_RHO, GAUSS_W)) / T
    return out
