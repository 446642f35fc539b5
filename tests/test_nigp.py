"""Tests of the noisy-input GP (designer.mapping.nigp)."""

from __future__ import annotations

import numpy as np
import pytest

from designer.mapping.gp import Hyperparameters, fit_gp
from designer.mapping.nigp import fit_noisy_input_gp
from factories import paper_field


def circle_problem(m: int, seed: int, input_std: float = 0.15, noise: float = 0.05):
    """Samples at true positions on the radius-2 circle, recorded at perturbed positions."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, 2 * np.pi, m)
    true = 2.0 * np.c_[np.cos(t), np.sin(t)]
    z = paper_field(true) + noise * rng.standard_normal(m)
    estimated = true + input_std * rng.standard_normal((m, 2))
    return estimated, z


def test_zero_input_noise_equals_plain_gp():
    X, y = circle_problem(80, seed=0)
    Xs = np.random.default_rng(1).uniform(-3, 3, (50, 2))
    plain = fit_gp(X, y, mean="constant", restarts=2, seed=4)
    nigp, info = fit_noisy_input_gp(X, y, np.zeros(80), mean="constant", restarts=2, seed=4)
    assert nigp.hyperparameters_ == plain.hyperparameters_
    m_p, s_p = plain.predict(Xs)
    m_n, s_n = nigp.predict(Xs)
    np.testing.assert_allclose(m_n, m_p, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s_n, s_p, rtol=1e-12, atol=1e-12)
    assert info.converged and info.iterations == 1
    np.testing.assert_array_equal(info.extra_noise_var, 0.0)


def test_refits_are_warm_started_without_restarts(monkeypatch):
    import designer.mapping.nigp as nigp_module

    calls = []

    def spy(*args, **kwargs):
        gp = fit_gp(*args, **kwargs)
        calls.append((kwargs, gp))
        return gp

    monkeypatch.setattr(nigp_module, "fit_gp", spy)
    X, y = circle_problem(60, seed=8)
    gp, info = nigp_module.fit_noisy_input_gp(X, y, np.full(60, 0.15**2), restarts=3, max_iter=4)
    assert calls[0][0]["restarts"] == 3 and calls[0][0].get("initial") is None
    assert len(calls) == 1 + info.iterations
    for (_, previous), (kwargs, _) in zip(calls, calls[1:]):
        assert kwargs["restarts"] == 0
        assert kwargs["initial"] == previous.hyperparameters_
    assert gp is calls[-1][1]
    # Unchanged (zero) extra noise means an identical problem: no refit at all.
    calls.clear()
    nigp_module.fit_noisy_input_gp(X, y, np.zeros(60), restarts=1)
    assert len(calls) == 1


def test_extra_noise_is_slope_squared_times_input_variance():
    # h(x) = 3 x on a line: the slope is known exactly and is recovered by the GP.
    rng = np.random.default_rng(2)
    m = 150
    x_true = np.sort(rng.uniform(-3, 3, m))
    input_var = rng.uniform(0.0, 0.2, m) ** 2
    x_est = x_true + np.sqrt(input_var) * rng.standard_normal(m)
    y = 3.0 * x_true + 0.05 * rng.standard_normal(m)
    gp, info = fit_noisy_input_gp(x_est[:, None], y, input_var, restarts=1)
    np.testing.assert_allclose(info.extra_noise_var, info.slopes[:, 0] ** 2 * input_var, rtol=1e-12)
    np.testing.assert_array_equal(gp.extra_noise_var_, info.extra_noise_var)
    inner = np.abs(x_est) < 2.5  # away from the ends, where the posterior mean flattens
    np.testing.assert_allclose(info.slopes[inner, 0], 3.0, rtol=0.1)
    # The input noise is explained by the slope term, so the fitted output noise
    # comes out near the true 0.05 instead of absorbing 3 * input std.
    plain = fit_gp(x_est[:, None], y, restarts=1)
    assert gp.hyperparameters_.noise < 0.5 * plain.hyperparameters_.noise
    assert info.converged


def test_isotropic_and_per_axis_input_variance_agree():
    X, y = circle_problem(60, seed=3)
    var = np.random.default_rng(4).uniform(0.0, 0.04, 60)
    a, info_a = fit_noisy_input_gp(X, y, var, restarts=1, max_iter=3)
    b, info_b = fit_noisy_input_gp(X, y, np.c_[var, var], restarts=1, max_iter=3)
    assert a.hyperparameters_ == b.hyperparameters_
    np.testing.assert_array_equal(info_a.extra_noise_var, info_b.extra_noise_var)
    # Noise along x only uses only the x slope.
    _, info_x = fit_noisy_input_gp(X, y, np.c_[var, np.zeros(60)], restarts=1, max_iter=1)
    np.testing.assert_allclose(info_x.extra_noise_var, info_x.slopes[:, 0] ** 2 * var, rtol=1e-12)


def test_iteration_limit_and_fixed_hyperparameters():
    X, y = circle_problem(60, seed=5)
    var = np.full(60, 0.15**2)
    gp, info = fit_noisy_input_gp(X, y, var, max_iter=1, restarts=0)
    assert info.iterations == 1 and not info.converged
    hp = Hyperparameters(2.0, 1.0, 0.05)
    gp, info = fit_noisy_input_gp(X, y, var, fixed=hp)
    assert gp.hyperparameters_ == hp
    assert info.iterations <= 20 and np.all(info.extra_noise_var > 0.0)


@pytest.mark.parametrize(
    ("input_var", "name"),
    [
        (np.zeros(59), "input_var"),
        (np.zeros((60, 3)), "input_var"),
        (-np.ones(60), "input_var"),
        (np.full(60, np.nan), "input_var"),
    ],
)
def test_bad_input_variance_raises(input_var, name):
    X, y = circle_problem(60, seed=6)
    with pytest.raises(ValueError, match=name):
        fit_noisy_input_gp(X, y, input_var)


def test_bad_iteration_settings_raise():
    X, y = circle_problem(20, seed=7)
    with pytest.raises(ValueError, match="max_iter"):
        fit_noisy_input_gp(X, y, np.zeros(20), max_iter=0)
    with pytest.raises(ValueError, match="tol"):
        fit_noisy_input_gp(X, y, np.zeros(20), tol=-1.0)


@pytest.mark.xfail(
    strict=True,
    reason="known, reported on issue 6: on this synthetic problem the NIGP's predictions are more accurate "
    "but its std shrinks more, so its 2σ calibration is worse (0.671 vs 0.728 pooled over three seeds); "
    "strict, so the day it passes this marker must go",
)
def test_nigp_is_better_calibrated_than_plain_gp_on_perturbed_inputs():
    # Pooled over three independent problems so one unlucky draw does not decide.
    hits_gp, hits_nigp = [], []
    for seed in (10, 11, 12):
        X, y = circle_problem(200, seed=seed)
        rng = np.random.default_rng(100 + seed)
        t = rng.uniform(0.0, 2 * np.pi, 300)
        T = (2.0 + rng.uniform(-0.15, 0.15, 300))[:, None] * np.c_[np.cos(t), np.sin(t)]
        truth = paper_field(T)
        plain = fit_gp(X, y, restarts=1)
        nigp, _ = fit_noisy_input_gp(X, y, np.full(200, 0.15**2), restarts=1)
        for model, hits in ((plain, hits_gp), (nigp, hits_nigp)):
            mean, std = model.predict(T)
            hits.append(np.abs(mean - truth) <= 2.0 * std)
    cal_gp, cal_nigp = np.mean(hits_gp), np.mean(hits_nigp)
    assert abs(cal_nigp - 0.95) < abs(cal_gp - 0.95), (cal_nigp, cal_gp)


def test_large_data_sets_use_the_subset_of_regressors_throughout():
    # Above max_exact every fit of the NIGP loop is SoR (hyperparameters on the subset), and its map
    # stays close to the exact NIGP's.
    X, y = circle_problem(400, seed=30)
    var = np.full(400, 0.15**2)
    Xs = 2.0 * np.c_[np.cos(np.linspace(0, 6, 60)), np.sin(np.linspace(0, 6, 60))]
    exact, _ = fit_noisy_input_gp(X, y, var, restarts=1, approximation="exact")
    sor, info = fit_noisy_input_gp(X, y, var, restarts=1, max_exact=200, subset=200, inducing=120)
    assert exact.approximation_ == "exact" and sor.approximation_ == "sor"
    np.testing.assert_array_equal(sor.extra_noise_var_, info.extra_noise_var)
    assert np.max(np.abs(sor.predict(Xs, False) - exact.predict(Xs, False))) < 0.05 * np.ptp(y)
