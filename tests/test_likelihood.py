"""Tests of designer.mapping.likelihood: the LML against a Gaussian density, its gradient against central
differences, the data-driven start."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from designer.mapping.hyperparameters import HyperparameterBounds
from designer.mapping.kernels import se_kernel
from designer.mapping.likelihood import initial_guess, log_marginal_likelihood
from gpcases import random_data


def test_lml_is_the_gaussian_log_density_of_the_targets():
    X, y = random_data(25, 2, seed=30)
    extra = np.random.default_rng(31).uniform(0.0, 0.2, 25)
    amp, ell, noise = 1.4, 0.9, 0.15
    K = se_kernel(X, X, amp, ell) + np.diag(noise**2 + extra)
    lml, _ = log_marginal_likelihood(np.log([amp, ell, noise]), X, y, extra_noise_var=extra)
    assert lml == pytest.approx(multivariate_normal(np.zeros(25), K).logpdf(y), rel=1e-10)


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 9),
    p=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
    log_amp=st.floats(np.log(0.1), np.log(10.0)),
    log_ell=st.floats(np.log(0.2), np.log(5.0)),
    log_noise=st.floats(np.log(0.05), np.log(2.0)),
    heteroscedastic=st.booleans(),
)
def test_lml_gradient_matches_central_differences(m, p, seed, log_amp, log_ell, log_noise, heteroscedastic):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, (m, p))
    y = rng.normal(0.0, 2.0, m)
    extra = rng.uniform(0.0, 0.5, m) if heteroscedastic else None
    log_theta = np.array([log_amp, log_ell, log_noise])
    _, grad = log_marginal_likelihood(log_theta, X, y, extra_noise_var=extra)
    h = 1e-5
    fd = np.array(
        [
            (
                log_marginal_likelihood(log_theta + h * e, X, y, extra_noise_var=extra)[0]
                - log_marginal_likelihood(log_theta - h * e, X, y, extra_noise_var=extra)[0]
            )
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    scale = 1.0 + np.max(np.abs(fd))
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6 * scale)


def test_data_driven_start_is_clipped_into_bounds():
    b = HyperparameterBounds().as_array()
    lo, hi = b[:, 0], b[:, 1]
    X = np.random.default_rng(25).uniform(0.0, 1e4, (20, 2))  # extent 1e4 m: beta guess too long
    for scale in (1e-9, 1e9):  # std(y) below and above the amplitude/noise bounds
        y = scale * np.random.default_rng(26).standard_normal(20)
        start = initial_guess(X, y, lo, hi)
        assert np.all(start >= lo) and np.all(start <= hi)
        assert start[1] == hi[1]


def test_bad_log_theta_is_named():
    X, y = random_data(10, 2, seed=24)
    with pytest.raises(ValueError, match="log_theta"):
        log_marginal_likelihood(np.zeros(2), X, y)
