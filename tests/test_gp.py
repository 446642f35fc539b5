"""Tests of designer.gp against scikit-learn (used only as an oracle) and first principles."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from designer.gp import MAX_EXACT, GaussianProcess, fit_gp
from designer.hyperparameters import HyperparameterBounds, Hyperparameters
from designer.kernels import se_kernel
from designer.likelihood import initial_guess, log_marginal_likelihood
from factories import paper_field


def circle_data(m: int, seed: int, noise: float = 0.05, jitter: float = 0.1):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2 * np.pi, m))  # ordered along the path
    X = 2.0 * np.c_[np.cos(t), np.sin(t)] + jitter * rng.standard_normal((m, 2))
    y = paper_field(X) + noise * rng.standard_normal(m)
    return X, y


def random_data(m: int, p: int, seed: int):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3.0, 3.0, (m, p))
    y = np.sin(X).sum(axis=1) + 0.1 * rng.standard_normal(m) + 1.5
    return X, y


def sklearn_gp(hp: Hyperparameters, alpha) -> GaussianProcessRegressor:
    kernel = ConstantKernel(hp.amplitude**2, "fixed") * RBF(hp.length_scale, "fixed")
    return GaussianProcessRegressor(kernel=kernel, alpha=alpha, optimizer=None, normalize_y=False)


def assert_rel(a, b, rtol):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(float(np.max(np.abs(b))), 1e-300)
    assert float(np.max(np.abs(a - b))) <= rtol * scale, (a, b)


HPS = [
    Hyperparameters(1.3, 0.8, 0.2),
    Hyperparameters(2.0, 1.7, 0.05),
    Hyperparameters(0.5, 0.3, 0.5),
]


# ---------------------------------------------------------------------------
# agreement with scikit-learn at fixed hyperparameters
# ---------------------------------------------------------------------------


def test_se_kernel_matches_sklearn():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(5, 3))
    kernel = ConstantKernel(1.7**2) * RBF(0.9)
    assert_rel(se_kernel(a, b, 1.7, 0.9), kernel(a, b), 1e-13)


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
# LML gradient
# ---------------------------------------------------------------------------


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


def test_data_driven_start_is_clipped_into_bounds():
    b = HyperparameterBounds().as_array()
    lo, hi = b[:, 0], b[:, 1]
    X = np.random.default_rng(25).uniform(0.0, 1e4, (20, 2))  # extent 1e4 m: beta guess too long
    for scale in (1e-9, 1e9):  # std(y) below and above the amplitude/noise bounds
        y = scale * np.random.default_rng(26).standard_normal(20)
        start = initial_guess(X, y, lo, hi)
        assert np.all(start >= lo) and np.all(start <= hi)
        assert start[1] == hi[1]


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
# subset of regressors
# ---------------------------------------------------------------------------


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


def test_bad_prediction_input_and_hyperparameters():
    X, y = circle_data(10, seed=24)
    gp = fit_gp(X, y, restarts=0)
    with pytest.raises(ValueError, match="Xs"):
        gp.predict(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="Xs"):
        gp.mean_gradient(np.zeros(2))
    with pytest.raises(ValueError, match="length_scale"):
        Hyperparameters(1.0, -1.0, 0.1)
    with pytest.raises(ValueError, match="noise"):
        Hyperparameters(1.0, 1.0, np.nan)
    with pytest.raises(ValueError, match="log_theta"):
        log_marginal_likelihood(np.zeros(2), X, y)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(amplitude=(0.0, 1.0)), "amplitude"),
        (dict(length_scale=(2.0, 1.0)), "length_scale"),
        (dict(noise=(1e-3, np.inf)), "noise"),
        (dict(noise=(1.0, 1.0)), "noise"),
    ],
)
def test_bounds_validation_names_the_field(kwargs, name):
    with pytest.raises(ValueError, match=name):
        HyperparameterBounds(**kwargs)
