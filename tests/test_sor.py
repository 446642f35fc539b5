"""Tests of designer.mapping.sor: the subset-of-regressors GP against the exact one, its inducing points and
its fitting subset."""

from __future__ import annotations

import numpy as np
import pytest

from designer.mapping.gp import fit_gp
from designer.mapping.hyperparameters import Hyperparameters
from designer.mapping.sor import farthest_points, fitting_subset
from gpcases import circle_data, random_data


@pytest.mark.parametrize("heteroscedastic", [False, True])
def test_sor_with_all_points_inducing_equals_exact(heteroscedastic):
    # With u = X, Q_ff = K_ff, so the SoR mean and projected-process variance are exact.
    X, y = random_data(30, 2, seed=20)
    Xs = np.random.default_rng(21).uniform(-4, 4, (20, 2))
    extra = np.random.default_rng(22).uniform(0.0, 0.5, 30) ** 2 if heteroscedastic else None
    hp = Hyperparameters(1.5, 0.7, 0.1)
    exact = fit_gp(X, y, fixed=hp, approximation="exact", extra_noise_var=extra)
    sor = fit_gp(X, y, fixed=hp, approximation="sor", inducing=30, extra_noise_var=extra)
    assert sor.approximation_ == "sor" and sor.inducing_points_.shape == (30, 2)
    m_e, s_e = exact.predict(Xs)
    m_s, s_s = sor.predict(Xs)
    np.testing.assert_allclose(m_s, m_e, atol=1e-8 * np.ptp(y))
    np.testing.assert_allclose(s_s, s_e, atol=1e-6)
    assert sor.log_marginal_likelihood_ == pytest.approx(exact.log_marginal_likelihood_, rel=1e-8)


def test_sor_auto_prediction_error_against_exact():
    X, y = circle_data(1500, seed=22)
    rng = np.random.default_rng(23)
    t = rng.uniform(0, 2 * np.pi, 300)
    Xs = (2.0 + rng.uniform(-0.2, 0.2, 300))[:, None] * np.c_[np.cos(t), np.sin(t)]
    exact = fit_gp(X, y, restarts=0, approximation="exact")
    sor = fit_gp(X, y, restarts=0, max_exact=600, inducing=150)  # "auto" -> SoR
    assert exact.approximation_ == "exact" and sor.approximation_ == "sor"
    m_e, s_e = exact.predict(Xs)
    m_s, s_s = sor.predict(Xs)
    assert np.max(np.abs(m_s - m_e)) < 0.02 * np.ptp(y)
    assert np.all(np.isfinite(s_s)) and np.all(s_s >= 0.0)


def test_sor_fits_its_hyperparameters_on_the_subset():
    # A subset as large as the data is all of it: the SoR search then runs the exact search (same
    # objective, same starts) and finds the same hyperparameters; a smaller subset differs.
    X, y = circle_data(300, seed=26)
    exact = fit_gp(X, y, restarts=1, approximation="exact", seed=3)
    whole = fit_gp(X, y, restarts=1, approximation="sor", subset=300, inducing=60, seed=3)
    part = fit_gp(X, y, restarts=1, approximation="sor", subset=80, inducing=60, seed=3)
    assert whole.approximation_ == part.approximation_ == "sor"
    assert whole.hyperparameters_ == exact.hyperparameters_
    assert part.hyperparameters_ != exact.hyperparameters_
    assert part.hyperparameters_.length_scale == pytest.approx(exact.hyperparameters_.length_scale, rel=0.3)


def test_farthest_points_cover_the_samples_and_skip_repeats():
    X = np.c_[np.linspace(0.0, 10.0, 11), np.zeros(11)]
    # From the first sample, the farthest is the other end, then the middle: 0, 10, 5.
    np.testing.assert_array_equal(farthest_points(X, 3)[:, 0], [0.0, 5.0, 10.0])
    repeated = np.repeat(X[:3], 4, axis=0)  # 3 distinct rows, each 4 times
    assert len(farthest_points(repeated, 10)) == 3


def test_fitting_subset_is_all_samples_up_to_its_size():
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(fitting_subset(40, 50, rng), np.arange(40))
    idx = fitting_subset(400, 50, rng)
    assert len(np.unique(idx)) == 50 and np.all(np.diff(idx) > 0) and idx.max() < 400


def test_sor_refuses_a_sample_without_noise():
    X, y = random_data(20, 2, seed=27)
    with pytest.raises(ValueError, match="positive noise"):
        fit_gp(X, y, fixed=Hyperparameters(1.0, 1.0, 0.0), approximation="sor")
