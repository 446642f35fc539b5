"""Tests of designer.mapping.gp against scikit-learn (used only as an oracle) and first principles."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from designer.mapping.gp import MAX_EXACT, GaussianProcess, fit_gp
from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters
from designer.mapping.kernels import se_kernel
from designer.mapping.likelihood import initial_guess, log_marginal_likelihood
from factories import paper_field
from gpcases import assert_rel, circle_data, random_data


def sklearn_gp(hp: Hyperparameters, alpha) -> GaussianProcessRegressor:
    kernel = ConstantKernel(hp.amplitude**2, "fixed") * RBF(hp.length_scale, "fixed")
    return GaussianProcessRegressor(kernel=kernel, alpha=alpha, optimizer=None, normalize_y=False)


HPS = [
    Hyperparameters(1.3, 0.8, 0.2),
    Hyperparameters(2.0, 1.7, 0.05),
    Hyperparameters(0.5, 0.3, 0.5),
]


# ---------------------------------------------------------------------------
# agreement with scikit-learn at fixed hyperparameters
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("hp", HPS)
def test_predictions_and_lml_match_sklearn_with_alpha(hp):
    X, y = random_data(60, 2, seed=1)
    Xs = np.random.default_rng(2).uniform(-4, 4, (40, 2))
    ours = fit_gp(X, y, fixed=hp)
    sk = sklearn_gp(hp, alpha=hp.noise**2).fit(X, y)
    mean, std = ours.predict(Xs)
    sk_mean, sk_std = sk.predict(Xs, return_std=True)  # alpha is not added to predictive std
    assert_rel(mean, sk_mean, 1e-8)
    assert_rel(std, sk_std, 1e-8)
    assert ours.log_marginal_likelihood_ == pytest.approx(sk.log_marginal_likelihood_value_, rel=1e-10)
    lml, _ = log_marginal_likelihood(np.log(hp.as_array()), X, y)
    assert lml == pytest.approx(sk.log_marginal_likelihood_value_, rel=1e-10)


@pytest.mark.parametrize("hp", HPS)
def test_latent_std_matches_sklearn_white_kernel_minus_noise(hp):
    X, y = random_data(50, 2, seed=3)
    Xs = np.random.default_rng(4).uniform(-4, 4, (30, 2))
    kernel = ConstantKernel(hp.amplitude**2, "fixed") * RBF(hp.length_scale, "fixed") + WhiteKernel(
        hp.noise**2, "fixed"
    )
    sk = GaussianProcessRegressor(kernel=kernel, alpha=0.0, optimizer=None).fit(X, y)
    sk_mean, sk_std = sk.predict(Xs, return_std=True)  # includes the WhiteKernel noise
    mean, std = fit_gp(X, y, fixed=hp).predict(Xs)
    assert_rel(mean, sk_mean, 1e-8)
    assert_rel(std**2, sk_std**2 - hp.noise**2, 1e-8)


def test_constant_mean_matches_sklearn_on_centred_data():
    hp = HPS[0]
    X, y = random_data(40, 2, seed=5)
    Xs = np.random.default_rng(6).uniform(-4, 4, (25, 2))
    ours = fit_gp(X, y, fixed=hp, mean="constant")
    sk = sklearn_gp(hp, hp.noise**2).fit(X, y - y.mean())
    sk_mean, sk_std = sk.predict(Xs, return_std=True)
    mean, std = ours.predict(Xs)
    assert ours.mean_ == pytest.approx(y.mean())
    assert_rel(mean, sk_mean + y.mean(), 1e-8)
    assert_rel(std, sk_std, 1e-8)
    assert ours.log_marginal_likelihood_ == pytest.approx(sk.log_marginal_likelihood_value_, rel=1e-10)


def test_heteroscedastic_noise_matches_sklearn_alpha_array():
    hp = HPS[1]
    X, y = random_data(60, 2, seed=7)
    extra = np.random.default_rng(8).uniform(0.0, 0.3, 60) ** 2
    Xs = np.random.default_rng(9).uniform(-4, 4, (30, 2))
    ours = fit_gp(X, y, fixed=hp, extra_noise_var=extra)
    sk = sklearn_gp(hp, alpha=hp.noise**2 + extra).fit(X, y)
    sk_mean, sk_std = sk.predict(Xs, return_std=True)
    mean, std = ours.predict(Xs)
    assert_rel(mean, sk_mean, 1e-8)
    assert_rel(std, sk_std, 1e-8)
    assert ours.log_marginal_likelihood_ == pytest.approx(sk.log_marginal_likelihood_value_, rel=1e-10)
    lml, _ = log_marginal_likelihood(np.log(hp.as_array()), X, y, extra_noise_var=extra)
    assert lml == pytest.approx(sk.log_marginal_likelihood_value_, rel=1e-10)
    np.testing.assert_array_equal(ours.extra_noise_var_, extra)


# ---------------------------------------------------------------------------
# optimisation
# ---------------------------------------------------------------------------


def lml_at(hp: Hyperparameters, X, y, extra=None) -> float:
    return log_marginal_likelihood(np.log(hp.as_array()), X, y, extra_noise_var=extra)[0]


def test_optimum_in_bounds_and_no_worse_than_data_driven_start():
    X, y = circle_data(120, seed=10)
    bounds = HyperparameterBounds()
    gp = fit_gp(X, y, restarts=0, bounds=bounds)
    b = bounds.as_array()
    start = Hyperparameters(*initial_guess(X, y, b[:, 0], b[:, 1]))
    theta = gp.hyperparameters_.as_array()
    assert np.all(theta >= b[:, 0]) and np.all(theta <= b[:, 1])
    assert gp.log_marginal_likelihood_ >= lml_at(start, X, y)
    assert gp.log_marginal_likelihood_ == pytest.approx(lml_at(gp.hyperparameters_, X, y), rel=1e-12)
    assert gp.converged_ and gp.n_restarts_ == 0


def test_active_bounds_are_respected_and_start_is_not_beaten_by_worse_point():
    X, y = circle_data(80, seed=11)
    # The unconstrained optimum has beta ~ 1 m and sigma_n ~ 0.1: both bounds bind.
    bounds = HyperparameterBounds(amplitude=(0.5, 3.0), length_scale=(2.0, 5.0), noise=(0.3, 1.0))
    initial = Hyperparameters(1.0, 3.0, 0.5)
    gp = fit_gp(X, y, restarts=2, bounds=bounds, initial=initial)
    hp = gp.hyperparameters_
    assert hp.length_scale == pytest.approx(2.0) and 2.0 <= hp.length_scale <= 5.0
    assert hp.noise == pytest.approx(0.3) and 0.3 <= hp.noise <= 1.0
    assert 0.5 <= hp.amplitude <= 3.0
    assert gp.log_marginal_likelihood_ >= lml_at(initial, X, y)


def test_restarts_never_lower_the_lml():
    X, y = circle_data(100, seed=12)
    single = fit_gp(X, y, restarts=0)
    multi = fit_gp(X, y, restarts=4)
    assert multi.n_restarts_ == 4
    assert multi.log_marginal_likelihood_ >= single.log_marginal_likelihood_


def test_restart_seed_is_reproducible():
    X, y = circle_data(60, seed=13)
    a, b = fit_gp(X, y, restarts=2, seed=3), fit_gp(X, y, restarts=2, seed=3)
    assert a.hyperparameters_ == b.hyperparameters_


def test_fitted_lml_at_least_sklearn_optimum():
    X, y = circle_data(150, seed=14)
    bounds = HyperparameterBounds()
    b = bounds.as_array()
    ours = fit_gp(X, y, restarts=3, bounds=bounds)
    start = initial_guess(X, y, b[:, 0], b[:, 1])
    kernel = ConstantKernel(start[0] ** 2, tuple(b[0] ** 2)) * RBF(start[1], tuple(b[1])) + WhiteKernel(
        start[2] ** 2, tuple(b[2] ** 2)
    )
    sk = GaussianProcessRegressor(kernel=kernel, n_restarts_optimizer=3, random_state=0).fit(X, y)
    assert ours.log_marginal_likelihood_ >= sk.log_marginal_likelihood_value_ - 1e-6 * abs(
        sk.log_marginal_likelihood_value_
    )


# ---------------------------------------------------------------------------
# behaviour
# ---------------------------------------------------------------------------


def test_interpolates_noise_free_data_with_tiny_noise():
    rng = np.random.default_rng(15)
    X = rng.uniform(-3, 3, (40, 2))
    y = paper_field(X)
    gp = fit_gp(X, y, restarts=1, bounds=HyperparameterBounds(noise=(1e-6, 1e-5)))
    mean, std = gp.predict(X)
    np.testing.assert_allclose(mean, y, atol=1e-4 * np.ptp(y))
    assert np.max(std) < 1e-3 * np.ptp(y)


def test_constant_mean_reverts_to_data_mean_far_away():
    X, y = circle_data(60, seed=16)
    y = y + 10.0
    far = np.array([[40.0, 40.0], [-50.0, 30.0]])
    const = fit_gp(X, y, mean="constant", restarts=1)
    mean, std = const.predict(far)
    np.testing.assert_allclose(mean, y.mean(), rtol=1e-9)
    np.testing.assert_allclose(std, const.hyperparameters_.amplitude, rtol=1e-9)
    zero = fit_gp(X, y, mean="zero", restarts=1)
    np.testing.assert_allclose(zero.predict(far, return_std=False), 0.0, atol=1e-9)


def test_jitter_rescues_duplicated_inputs_without_noise():
    X = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.5], [2.0, 1.0]])
    y = np.array([1.0, 1.0, 2.0, 0.5])
    hp = Hyperparameters(1.0, 1.0, 0.0)
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(se_kernel(X, X, 1.0, 1.0))  # the plain factorisation really fails
    gp = fit_gp(X, y, fixed=hp)
    assert gp.jitter_ > 0.0
    mean, std = gp.predict(np.array([[0.0, 0.0], [1.5, 0.7]]))
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(std))
    assert mean[0] == pytest.approx(1.0, abs=1e-4)
    assert fit_gp(X[1:], y[1:], fixed=hp).jitter_ == 0.0


def test_mean_gradient_matches_finite_differences():
    X, y = circle_data(80, seed=17)
    Xs = np.random.default_rng(18).uniform(-3, 3, (20, 2))
    for gp in (
        fit_gp(X, y, mean="constant", restarts=1),
        fit_gp(X, y, approximation="sor", inducing=30, restarts=1),
    ):
        grad = gp.mean_gradient(Xs)
        h = 1e-5
        fd = np.stack(
            [(gp.predict(Xs + h * e, False) - gp.predict(Xs - h * e, False)) / (2 * h) for e in np.eye(2)],
            axis=1,
        )
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-7 * np.max(np.abs(fd)))


def test_model_is_immutable():
    X, y = circle_data(20, seed=19)
    gp = fit_gp(X, y, restarts=0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        gp.mean_ = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        gp.X_train_[0, 0] = 1.0
    assert isinstance(gp, GaussianProcess)


# ---------------------------------------------------------------------------
# the switch to the subset of regressors
# ---------------------------------------------------------------------------


def test_auto_is_exact_up_to_max_exact_and_sor_above():
    # The stated switch: MAX_EXACT samples (and the paper's 47) are fitted exactly, bit for bit as
    # approximation="exact"; one more sample goes to SoR.
    hp = Hyperparameters(1.0, 0.8, 0.05)
    X, y = circle_data(MAX_EXACT + 1, seed=24)
    at = fit_gp(X[:-1], y[:-1], fixed=hp)
    exact = fit_gp(X[:-1], y[:-1], fixed=hp, approximation="exact")
    assert at.approximation_ == "exact"
    np.testing.assert_array_equal(at.predict(X[:50])[1], exact.predict(X[:50])[1])
    assert fit_gp(X, y, fixed=hp).approximation_ == "sor"
    X47, y47 = circle_data(47, seed=25)
    small, exact47 = fit_gp(X47, y47, restarts=2), fit_gp(X47, y47, restarts=2, approximation="exact")
    assert small.approximation_ == "exact" and small.hyperparameters_ == exact47.hyperparameters_


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(X=np.zeros(5), y=np.zeros(5)), "X"),
        (dict(X=np.zeros((0, 2)), y=np.zeros(0)), "X"),
        (dict(X=np.full((5, 2), np.nan), y=np.zeros(5)), "X"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(4)), "y"),
        (dict(X=np.zeros((5, 2)), y=np.array([0, 1, np.inf, 0, 0])), "y"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(5), extra_noise_var=np.zeros(4)), "extra_noise_var"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(5), extra_noise_var=-np.ones(5)), "extra_noise_var"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(5), mean="linear"), "mean"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(5), approximation="fitc"), "approximation"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(5), restarts=-1), "restarts"),
        (dict(X=np.zeros((5, 2)), y=np.zeros(5), inducing=0), "inducing"),
    ],
)
def test_bad_input_names_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        fit_gp(**kwargs)


def test_bad_prediction_input_names_xs():
    X, y = circle_data(10, seed=24)
    gp = fit_gp(X, y, restarts=0)
    with pytest.raises(ValueError, match="Xs"):
        gp.predict(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="Xs"):
        gp.mean_gradient(np.zeros(2))
