"""Quintic blends with free boundary velocity and acceleration (``design.junctions: free``).

A segment of duration ``T`` is written in its normalised time ρ = (t − t0)/T ∈ [0, 1] as the
quintic Hermite interpolant of its boundary data::

    x(ρ) = H0(ρ) p0 + H1(ρ) m0 + H2(ρ) c0 + H3(ρ) p1 + H4(ρ) m1 + H5(ρ) c1,

with ``p`` the positions, ``m = T·v`` the velocities and ``c = T²·a`` the accelerations at ρ = 0
and 1 (so ``ẋ = x′/T`` and ``ẍ = x″/T²``). ``H0 = 1 − S`` and ``H3 = S`` with the smoother step
``S`` (designer.planning.trajectory): with every boundary velocity and acceleration 0 the blend is
the rest-to-rest segment of the paper.

A quintic's speed can overshoot its boundary values, so the optimiser bounds it by
:func:`peak_bound`'s lemma: for a C² vector function ``f`` on an interval of width ``h``,
``max ‖f‖ ≤ max(‖f‖ at its two ends) + h²/8 · max ‖f″‖`` (``f`` minus its chord is the integral of
``f″`` against the Green's function of ``−d²/dρ²``, whose weight is at most ``h²/8``; the chord's
norm is at most its larger end by convexity). ``max ‖f″‖`` is in turn at most the largest norm of
``f″``'s Bernstein coefficients (a polynomial curve lies in the convex hull of its control points).
Both steps are exact inequalities, so rows written on :data:`GRID` with that margin are
conservative between the samples too.
"""

from __future__ import annotations

import math

import numpy as np

#: Power-basis coefficients (constant first) of H0 … H5: position, velocity·T, acceleration·T² at
#: ρ = 0, then the same at ρ = 1.
HERMITE = np.array([
    [1.0, 0.0, 0.0, -10.0, 15.0, -6.0],
    [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
    [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
    [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
    [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
])

#: Samples ρ of the optimiser's speed and acceleration rows: 33 even points (width 1/32).
GRID = np.linspace(0.0, 1.0, 33)

#: The lemma's weight h²/8 for :data:`GRID`.
GRID_WEIGHT = (GRID[1] - GRID[0]) ** 2 / 8.0


def derivative_coefficients(coefficients: np.ndarray, derivative: int) -> np.ndarray:
    """Power-basis coefficients (constant first, last axis) of the ``derivative``-th derivative."""
    out = np.asarray(coefficients, float)
    for _ in range(derivative):
        n = out.shape[-1]
        out = out[..., 1:] * np.arange(1, n)
    return out


def basis(rho, derivative: int = 0):
    """H0 … H5 (or their ``derivative``-th derivative, 0 … 5) at ``rho``: a list of six values of
    ``rho``'s type (numpy array of any shape, float, or a CasADi expression), by Horner's rule."""
    if derivative not in range(6):
        raise ValueError(f"derivative must be 0 … 5, got {derivative}")
    out = []
    for row in derivative_coefficients(HERMITE, derivative):
        value = 0.0 * rho + row[-1]
        for c in row[-2::-1]:
            value = value * rho + c
        out.append(value)
    return out


def bernstein(coefficients: np.ndarray) -> np.ndarray:
    """Bernstein coefficients on [0, 1] of the polynomials whose power-basis coefficients
    (constant first) are the rows of ``coefficients`` (shape (k, n + 1)): shape (k, n + 1).

    ``b_j = Σ_{i ≤ j} C(j, i)/C(n, i) · a_i`` (Farouki & Rajan 1988, eq. 10)."""
    a = np.atleast_2d(np.asarray(coefficients, float))
    n = a.shape[1] - 1
    M = np.array([[math.comb(j, i) / math.comb(n, i) if i <= j else 0.0 for i in range(n + 1)] for j in range(n + 1)])
    return a @ M.T


#: Bernstein coefficients of H0‴ … H5‴ (degree 2: shape (6, 3)) and H0⁗ … H5⁗ (degree 1: (6, 2)).
THIRD_BERNSTEIN = bernstein(derivative_coefficients(HERMITE, 3))
FOURTH_BERNSTEIN = bernstein(derivative_coefficients(HERMITE, 4))

#: Bernstein coefficients of H0 … H5 themselves (degree 5: shape (6, 6)).
VALUE_BERNSTEIN = bernstein(HERMITE)


def combine(weights, data):
    """Σ_j weights[j]·data[j]: six basis values (numbers, arrays of shape (k,) or CasADi scalars)
    with six boundary data (vectors of shape (p,), or CasADi columns). Returns shape (k, p) for
    arrays of weights, else the type of the data."""
    if isinstance(weights[0], np.ndarray) and weights[0].ndim == 1:
        return sum(np.outer(w, np.asarray(d, float)) for w, d in zip(weights, data))
    return sum(w * d for w, d in zip(weights, data))


def blend(data, rho: np.ndarray, derivative: int = 0) -> np.ndarray:
    """The blend of boundary ``data`` (p0, m0, c0, p1, m1, c1; each shape (p,), see the module
    docstring) or its ``derivative``-th derivative in ρ at ``rho`` (shape (k,), in [0, 1]): (k, p).
    Divide the first derivative by T and the second by T² for velocity and acceleration."""
    return combine(basis(np.asarray(rho, float), derivative), data)


def control_norms(table: np.ndarray, data, norm) -> list:
    """Norms (by ``norm``, e.g. numpy's or a smoothed CasADi one) of the Bernstein coefficient
    vectors ``Σ_j table[j, i]·data[j]`` for each column i of ``table`` (a Bernstein table above)."""
    return [norm(sum(float(table[j, i]) * data[j] for j in range(6))) for i in range(table.shape[1])]


def peak_bound(data, derivative: int, norm=None) -> float:
    """A proven bound on ``max_ρ ‖x^(derivative)(ρ)‖`` (derivative 1: velocity·T, 2:
    acceleration·T²) from samples on :data:`GRID` and the lemma of the module docstring, for
    numeric ``data`` (the optimiser writes the same rows symbolically, designer.planning.optimise)."""
    if derivative not in (1, 2):
        raise ValueError(f"derivative must be 1 or 2, got {derivative}")
    norm = norm or (lambda v: float(np.linalg.norm(v)))
    samples = blend(data, GRID, derivative)
    table = THIRD_BERNSTEIN if derivative == 1 else FOURTH_BERNSTEIN
    curvature = max(control_norms(table, [np.atleast_1d(np.asarray(d, float)) for d in data], norm))
    return float(np.max(np.linalg.norm(samples, axis=1))) + GRID_WEIGHT * curvature
