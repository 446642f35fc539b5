"""Tests of designer.mapping.kernels: the SE kernel against scikit-learn, the jittered Cholesky factor against
its definition."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

from designer.mapping.kernels import as_inputs, cho_solve, cholesky_with_jitter, se_kernel, sqdist
from gpcases import assert_rel


def test_se_kernel_matches_sklearn():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(5, 3))
    kernel = ConstantKernel(1.7**2) * RBF(0.9)
    assert_rel(se_kernel(a, b, 1.7, 0.9), kernel(a, b), 1e-13)


def test_sqdist_is_exactly_zero_on_the_diagonal_and_keeps_small_distances():
    X = np.array([[1e8, 1e8], [1e8 + 1e-3, 1e8]])
    d2 = sqdist(X, X)
    assert d2[0, 0] == d2[1, 1] == 0.0
    # Full relative precision (the |a|^2 + |b|^2 - 2 a.b expansion is off by ~|a|^2 * 1e-16 = 1e0 here);
    # the difference of the two x's is exact in floating point (Sterbenz).
    assert d2[0, 1] == pytest.approx((X[1, 0] - X[0, 0]) ** 2, rel=1e-14)


def test_cholesky_without_jitter_is_the_plain_factor():
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 2, (12, 2))
    K, noise = se_kernel(X, X, 1.3, 0.8), np.full(12, 0.04)
    L, jitter = cholesky_with_jitter(K, noise)
    assert jitter == 0.0
    np.testing.assert_allclose(L, np.linalg.cholesky(K + np.diag(noise)), rtol=1e-12, atol=1e-14)
    b = rng.standard_normal(12)
    np.testing.assert_allclose(cho_solve(L, b), np.linalg.solve(K + np.diag(noise), b), rtol=1e-10)


def test_cholesky_adds_the_least_jitter_that_factorises_a_singular_matrix():
    X = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.5]])  # a repeated input: K is singular
    K = se_kernel(X, X, 1.0, 1.0)
    L, jitter = cholesky_with_jitter(K, np.zeros(3))
    assert 0.0 < jitter <= 1e-6 * np.mean(np.diag(K))
    np.testing.assert_allclose(L @ L.T, K + jitter * np.eye(3), atol=1e-15)
    with pytest.raises(ValueError, match="not positive definite"):
        cholesky_with_jitter(-np.eye(3), np.zeros(3))


@pytest.mark.parametrize(
    ("X", "p", "what"),
    [(np.zeros(3), None, "2-D"), (np.zeros((0, 2)), None, "at least one row"), (np.zeros((3, 2)), 3, "3 columns"),
     (np.array([[0.0, np.nan]]), None, "finite")],
)
def test_bad_inputs_name_the_argument(X, p, what):
    with pytest.raises(ValueError, match=f"Xs must .*{what}"):
        as_inputs(X, "Xs", p=p)
    assert as_inputs([[1, 2]], "Xs").dtype == float
