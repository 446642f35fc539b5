"""The quintic blend (designer.planning.quintic) against closed forms and dense sampling."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from designer.planning import quintic
from designer.planning.trajectory import smoother_step

finite = st.floats(-5.0, 5.0, allow_nan=False)


def _data(values, p=2):
    """Six boundary vectors of ``p`` coordinates from a flat list of 6·p numbers."""
    a = np.asarray(values, float).reshape(6, p)
    return tuple(a)


@pytest.mark.parametrize("derivative", range(3))
def test_the_basis_interpolates_its_boundary_data(derivative):
    # H_j^(k)(0) is 1 exactly for (j, k) = (0,0), (1,1), (2,2), and H_j^(k)(1) for (3,0), (4,1), (5,2).
    at0 = np.array(quintic.basis(0.0, derivative))
    at1 = np.array(quintic.basis(1.0, derivative))
    np.testing.assert_allclose(at0, np.eye(6)[derivative], atol=1e-12)
    np.testing.assert_allclose(at1, np.eye(6)[3 + derivative], atol=1e-12)


def test_the_position_basis_is_the_smoother_step_and_its_complement():
    rho = np.linspace(0.0, 1.0, 101)
    H = quintic.basis(rho)
    np.testing.assert_allclose(H[3], smoother_step(rho), atol=1e-14)
    np.testing.assert_allclose(H[0], 1.0 - smoother_step(rho), atol=1e-14)
    # Closed forms of the velocity and acceleration bases (Hermite quintic, derived by hand).
    np.testing.assert_allclose(H[1], rho * (1.0 - rho) ** 3 * (1.0 + 3.0 * rho), atol=1e-14)
    np.testing.assert_allclose(H[4], -(rho**3) * (1.0 - rho) * (4.0 - 3.0 * rho), atol=1e-14)
    np.testing.assert_allclose(H[2], 0.5 * rho**2 * (1.0 - rho) ** 3, atol=1e-14)
    np.testing.assert_allclose(H[5], 0.5 * rho**3 * (1.0 - rho) ** 2, atol=1e-14)


@given(st.lists(finite, min_size=12, max_size=12))
def test_a_blend_meets_its_boundary_values(values):
    data = _data(values)
    for k in range(3):
        ends = quintic.blend(data, np.array([0.0, 1.0]), k)
        np.testing.assert_allclose(ends[0], data[k], atol=1e-10)
        np.testing.assert_allclose(ends[1], data[3 + k], atol=1e-10)


@given(st.lists(finite, min_size=12, max_size=12))
def test_finite_differences_of_the_position_give_the_velocity_and_acceleration(values):
    data = _data(values)
    h = 1e-4
    rho = np.linspace(0.1, 0.9, 9)
    x = [quintic.blend(data, rho + d * h) for d in (-1, 0, 1)]
    np.testing.assert_allclose((x[2] - x[0]) / (2 * h), quintic.blend(data, rho, 1), atol=1e-5)
    np.testing.assert_allclose((x[2] - 2 * x[1] + x[0]) / h**2, quintic.blend(data, rho, 2), atol=2e-3)


def test_at_rest_at_both_ends_the_blend_is_the_smoother_step():
    a, b, z = np.array([1.0, -2.0]), np.array([4.0, 2.0]), np.zeros(2)
    rho = np.linspace(0.0, 1.0, 51)
    np.testing.assert_allclose(quintic.blend((a, z, z, b, z, z), rho), a + smoother_step(rho)[:, None] * (b - a), atol=1e-12)


def test_bernstein_coefficients_reproduce_the_polynomials():
    rho = np.linspace(0.0, 1.0, 17)
    n = 5
    B = np.array([[math.comb(n, j) * r**j * (1 - r) ** (n - j) for j in range(n + 1)] for r in rho])
    np.testing.assert_allclose(B @ quintic.VALUE_BERNSTEIN.T, np.array(quintic.basis(rho)).T, atol=1e-12)
    # A known case: S′ = 30ρ²(1 − ρ)² = 5·B_2^4 (Bernstein coefficients 0, 0, 5, 0, 0).
    S1 = quintic.bernstein(quintic.derivative_coefficients(quintic.HERMITE[3], 1))
    np.testing.assert_allclose(S1[0], [0, 0, 5, 0, 0], atol=1e-12)


@given(st.lists(finite, min_size=12, max_size=12))
def test_the_peak_bound_holds_against_dense_sampling_and_is_tight(values):
    data = _data(values)
    rho = np.linspace(0.0, 1.0, 20001)
    for k in (1, 2):
        dense = float(np.max(np.linalg.norm(quintic.blend(data, rho, k), axis=1)))
        bound = quintic.peak_bound(data, k)
        assert bound >= dense - 1e-12
        # Tight: above the dense peak by at most the lemma's margin, h²/8 times the coefficients' spread.
        table = quintic.THIRD_BERNSTEIN if k == 1 else quintic.FOURTH_BERNSTEIN
        spread = float(np.abs(table).sum(axis=1) @ np.linalg.norm(np.asarray(data), axis=1))
        assert bound <= dense + quintic.GRID_WEIGHT * spread + 1e-12


@given(st.lists(finite, min_size=12, max_size=12))
def test_the_peak_bound_is_the_lemmas_sum_computed_another_way(values):
    # The samples' peak plus (1/32)²/8 times the largest control point of x‴ (or x⁗): the derivative
    # by numpy.polynomial, its Bernstein coefficients by solving the interpolation system at a few
    # points (not the Farouki–Rajan matrix).
    data = np.asarray(_data(values))
    x = [np.polynomial.Polynomial(quintic.HERMITE.T @ data[:, j]) for j in range(2)]  # coordinate j, power basis
    for k in (1, 2):
        curve = [c.deriv(k + 2) for c in x]
        n = 3 - k  # degree of x‴ (2) or x⁗ (1)
        rho = np.linspace(0.0, 1.0, n + 1)
        bern = np.array([[math.comb(n, i) * r**i * (1 - r) ** (n - i) for i in range(n + 1)] for r in rho])
        control = np.linalg.solve(bern, np.array([c(rho) for c in curve]).T)  # (n + 1, 2)
        peak = max(float(np.hypot(*[c.deriv(k)(r) for c in x])) for r in quintic.GRID)
        expect = peak + (1.0 / 32.0) ** 2 / 8.0 * float(np.max(np.linalg.norm(control, axis=1)))
        assert quintic.peak_bound(tuple(data), k) == pytest.approx(expect, rel=1e-9, abs=1e-9)


def test_the_smoother_steps_peak_bound_is_within_one_percent():
    a, b, z = np.zeros(1), np.ones(1), np.zeros(1)
    bound = quintic.peak_bound((a, z, z, b, z, z), 1)
    assert 15 / 8 <= bound <= 15 / 8 * 1.01  # margin h²/8 · 120 = 0.015


def test_the_basis_is_symbolic_as_well():
    r = ca.SX.sym("r")
    f = ca.Function("H", [r], quintic.basis(r, 1))
    np.testing.assert_allclose([float(v) for v in f(0.3)], quintic.basis(0.3, 1), atol=1e-14)


@pytest.mark.parametrize("bad", [-1, 6, 2.5])
def test_a_derivative_out_of_range_is_refused(bad):
    with pytest.raises(ValueError, match="derivative"):
        quintic.basis(0.5, bad)


@pytest.mark.parametrize("bad", [0, 3])
def test_the_peak_bound_is_for_velocity_and_acceleration_only(bad):
    z = np.zeros(1)
    with pytest.raises(ValueError, match="derivative must be 1 or 2"):
        quintic.peak_bound((z, z, z, z, z, z), bad)
