"""designer.mapping.prediction: the posterior std of a design's map predicted before flight.

Every formula against an independent computation: the prior's expected squared slope against a
Monte Carlo over GP prior draws (finite differences), the posterior std against the closed form
written here with numpy, the sparse form against the exact one. Then the prediction against the map
fitted after simulation with the same hyperparameters, on paper.yaml and lawnmower_field.yaml
(docs/design.md §11 gives the numbers measured here and why they differ).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from designer.mapping.fieldmap import fit_map, grid, input_noise
from designer.mapping.hyperparameters import Hyperparameters, Prior
from designer.mapping.nigp import fit_noisy_input_gp
from designer.mapping.prediction import (SOURCES, expected_slope_square, planned_samples, posterior_std, predict_map,
                                         run_hyperparameters)
from designer.mission.model import load_mission, parse_mission
from designer.pipeline import assessed_design
from designer.simulation.loop import simulate
from factories import ROOT, paper_dict, with_overrides


def test_expected_slope_square_matches_finite_differences_of_gp_prior_draws():
    # Draw (h(x), h(x + δe1), h(x + δe2)) jointly from the SE prior — covariance written out here —
    # and average the finite-difference slopes' squares, weighted by an input covariance diag(s1, s2):
    # E[slopeᵀ Σx slope] must be (α²/β²)(s1 + s2), the extra noise the prediction gives a sample.
    alpha, beta, delta = 1.7, 0.8, 1e-3 * 0.8
    pts = np.array([[0.0, 0.0], [delta, 0.0], [0.0, delta]])
    d2 = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
    cov = alpha**2 * np.exp(-d2 / (2 * beta**2))
    draws = np.random.default_rng(3).multivariate_normal(np.zeros(3), cov, size=400_000, method="svd")
    slopes = (draws[:, 1:] - draws[:, :1]) / delta
    s = np.array([0.02, 0.05])  # m², per axis
    hp = Hyperparameters(alpha, beta, 0.1)
    for j in range(2):  # per axis: E[(∂h/∂x_j)²] = α²/β² (Monte Carlo error ~0.2 % at this count)
        assert np.mean(slopes[:, j] ** 2) == pytest.approx(expected_slope_square(hp), rel=0.01)
    assert np.mean(slopes**2 @ s) == pytest.approx(expected_slope_square(hp) * s.sum(), rel=0.01)


def _small_mission(grid_points: int = 6):
    return parse_mission(with_overrides(paper_dict(), {"map.grid": grid_points}), source="m.yaml", name="m")


def test_posterior_std_is_the_closed_form_gp_variance():
    m = _small_mission()
    rng = np.random.default_rng(0)
    X = rng.uniform(-3.0, 3.0, (12, 2))
    extra = rng.uniform(0.0, 0.05, 12)
    hp = Hyperparameters(1.3, 0.9, 0.07)
    pred = posterior_std(m, X, extra, hp)
    # R&W eq. 2.26 by hand: σ²(x*) = k(x*, x*) − k*ᵀ (K + diag(σn² + s))⁻¹ k*.
    k = lambda a, b: hp.amplitude**2 * np.exp(-((a[:, None] - b[None]) ** 2).sum(-1) / (2 * hp.length_scale**2))  # noqa: E731
    points = grid(m)[2]
    Ks = k(X, points)
    var = hp.amplitude**2 - np.einsum("ij,ij->j", Ks, np.linalg.solve(k(X, X) + np.diag(hp.noise**2 + extra), Ks))
    assert pred.approximation == "exact"
    np.testing.assert_allclose(pred.std.ravel(), np.sqrt(var), rtol=1e-9, atol=1e-12)
    Kb = k(X, pred.band_points)
    var_b = hp.amplitude**2 - np.einsum("ij,ij->j", Kb, np.linalg.solve(k(X, X) + np.diag(hp.noise**2 + extra), Kb))
    np.testing.assert_allclose(pred.band_std, np.sqrt(var_b), rtol=1e-9, atol=1e-12)
    # More noise on the samples never lowers the std anywhere.
    assert np.all(posterior_std(m, X, extra + 0.1, hp).std >= pred.std - 1e-12)


def test_above_max_exact_the_prediction_takes_the_maps_sparse_form():
    # With every sample an inducing point (fewer than designer.mapping.sor.INDUCING), the projected-
    # process variance is the exact one: the sparse branch is checked against the exact branch.
    m = _small_mission()
    X = np.random.default_rng(1).uniform(-3.0, 3.0, (40, 2))
    hp = Hyperparameters(1.0, 1.2, 0.05)
    exact = posterior_std(m, X, np.full(40, 0.01), hp)
    sparse = posterior_std(m, X, np.full(40, 0.01), hp, max_exact=10)
    assert (exact.approximation, sparse.approximation) == ("exact", "sor")
    np.testing.assert_allclose(sparse.std, exact.std, rtol=1e-5, atol=1e-8)


def test_the_source_is_one_of_the_sources():
    with pytest.raises(ValueError, match="source must be one of prior, fitted"):
        posterior_std(_small_mission(), np.zeros((2, 2)), np.zeros(2), Hyperparameters(1.0, 1.0, 0.1), source="guess")
    assert SOURCES == ("prior", "fitted")


def test_planned_samples_are_when_and_where_the_simulation_samples(heuristic_paper):
    m, d, run = heuristic_paper
    t, positions, var = planned_samples(m, d)
    meas = run.measurements[0]
    np.testing.assert_array_equal(t, meas.t)  # the same times, to the bit
    np.testing.assert_array_equal(var, input_noise(m, d, run)["design"].var)  # the map's "design" input noise
    # The estimate tracks the reference: planned and recorded positions within the bound on ‖x − x̂‖.
    assert np.max(np.linalg.norm(positions - meas.estimated, axis=1)) < m.max_position_error


# --------------------------------------------------------------------------- against the realised map

#: Per mission, a prior near the hyperparameters its own noisy-input map fits (so the comparison is
#: at the field's scale), the noise the sensor's: length scale m, variances field units².
PRIORS = {"paper": Prior(1.6, 13.7, 0.0025), "lawnmower_field": Prior(1.14, 1.13, 0.0025)}


@pytest.fixture(scope="module", params=sorted(PRIORS))
def realised(request):
    """A mission with ``map.prior``, the map fixed to the same hyperparameters and given the design's
    input noise; its design, prediction and the map fitted after one simulated run."""
    name = request.param
    m = load_mission(ROOT / "problems" / f"{name}.yaml")
    prior = PRIORS[name]
    settings = dataclasses.replace(m.map, prior=prior, hyperparameters=prior.as_hyperparameters(), input_noise="design")
    m = dataclasses.replace(m, map=settings)
    a = assessed_design(m)
    run = simulate(m, a.design)
    noise = input_noise(m, a.design, run, certificate=a.certificate)["design"]
    fmap = fit_map(m, run.measurements[0], noise)
    return name, m, a, run, noise, fmap


def _relative(predicted, realised):
    return np.abs(predicted - realised) / realised


def test_without_input_noise_the_prediction_is_the_realised_map_to_5_percent(realised):
    # Same hyperparameters, no input noise: only planned (reference) against realised (estimated)
    # positions differ. Measured: paper max 1.3 %, lawnmower_field 0.05 %.
    _, m, a, _, _, fmap = realised
    pred = predict_map(m, a.design, m.map.prior.as_hyperparameters(), certificate=a.certificate, input_noise=False)
    assert np.max(_relative(pred.std, fmap.models["estimated_positions"].std)) < 0.05


def test_given_the_realised_slopes_the_prediction_is_the_noisy_input_map_to_5_percent(realised):
    # The prediction's one approximation beyond the positions is the slope: with the slopes the
    # noisy-input map converged to, at the planned positions, every grid point is within 5 %.
    _, m, a, run, noise, fmap = realised
    hp = m.map.prior.as_hyperparameters()
    _, info = fit_noisy_input_gp(noise.positions[:, :2], run.measurements[0].z, noise.var[:, :2], fixed=hp)
    _, positions, _ = planned_samples(m, a.design, certificate=a.certificate)
    pred = posterior_std(m, positions, info.extra_noise_var, hp)
    assert np.max(_relative(pred.std, fmap.models["noisy_input"].std)) < 0.05


#: With the prior's expected slopes, measured at this commit (docs/design.md §11): the largest
#: relative difference on the grid (paper 1.76, lawnmower_field 0.30: near the samples, where the
#: std is smallest and the slopes decide it) and the fraction of grid points within 5 %.
EXPECTED = {"paper": (1.9, 0.94), "lawnmower_field": (0.35, 0.90)}


def test_with_the_expected_slopes_the_prediction_is_near_the_noisy_input_map(realised):
    name, m, a, _, _, fmap = realised
    pred = predict_map(m, a.design, m.map.prior.as_hyperparameters(), certificate=a.certificate)
    rel = _relative(pred.std, fmap.models["noisy_input"].std)
    worst, within = EXPECTED[name]
    assert np.max(rel) < worst and np.mean(rel <= 0.05) >= within and np.mean(rel) < 0.05
    # What designer reports — mean and max over the domain and over the band — within 5 %
    # (measured: at most 4.6 %, the paper's band mean, 0.637 predicted for 0.609 realised).
    realised_band = fmap.models["noisy_input"].gp.predict(pred.band_points)[1]
    for predicted, real in ((pred.std, fmap.models["noisy_input"].std), (pred.band_std, realised_band)):
        assert np.mean(predicted) == pytest.approx(np.mean(real), rel=0.05)
        assert np.max(predicted) == pytest.approx(np.max(real), rel=0.05)


# --------------------------------------------------------------------------- in a run


def test_a_run_without_map_prior_predicts_with_its_own_map_and_says_so(paper_run):
    from designer.mapping.hyperparameters import Hyperparameters as H

    code, out = paper_run
    s = json.loads((out / "summary.json").read_text())
    p = s["prediction"]
    assert p["source"] == "fitted" and p["approximation"] == "exact"
    assert p["samples"] == s["map"]["measurements"]
    assert p["hyperparameters"] == s["map"]["noisy_input"]["hyperparameters"]
    assert 0.0 < p["mean_std_band"] <= p["max_std_band"] <= p["max_std"] <= H(**p["hyperparameters"]).amplitude + 1e-9
    assert p["mean_std"] <= p["max_std"]
    table = (out.parent / "stdout.txt").read_text()
    assert f"domain mean {p['mean_std']:.3g} / max {p['max_std']:.3g}" in table
    assert "no map.prior: hyperparameters fitted on this run's map" in table
    assert (out / "fig11_predicted_std.png").stat().st_size > 0


def test_run_hyperparameters_are_the_prior_when_given(realised):
    _, m, _, _, _, fmap = realised
    assert run_hyperparameters(m, fmap) == (m.map.prior.as_hyperparameters(), "prior")
    without = dataclasses.replace(m, map=dataclasses.replace(m.map, prior=None))
    assert run_hyperparameters(without, fmap) == (fmap.models["noisy_input"].gp.hyperparameters_, "fitted")
