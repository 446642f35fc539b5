"""The map stage: the agent's knowledge of its position error, the metrics, the band, `designer map`."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from designer.cli import main
from designer.mapping.fieldmap import (BAND_OFFSETS, BAND_POINTS_MAX, InputNoise, band_points, error_propagation, fit_map,
                               grid, input_noise, metrics)
from designer.geometry import Circle
from designer.mapping.gp import Hyperparameters
from designer.pipeline import make_design, run_mission
from designer.report.files import load_run, save_run, summary
from designer.simulation.loop import simulate
from factories import PAPER, mission, paper_dict, with_overrides


@pytest.fixture(scope="module")
def paper_runs():
    m = mission()
    d = make_design(m)
    return m, d, simulate(m, d, list(range(12)))


def _simpson_propagation(A, tau, dt, var, nodes=64):
    """The former per-sample computation, kept as an independent check: Φ = e^{Aτ} and
    Q = dt ∫₀^τ e^{As} D e^{Aᵀs} ds by Simpson's rule on 2·nodes intervals."""
    from scipy.linalg import expm

    s = np.linspace(0.0, tau, 2 * nodes + 1)
    w = np.ones(s.size)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w *= (s[1] - s[0]) / 3.0
    return expm(A * tau), dt * sum(wi * expm(A * si) @ np.diag(var) @ expm(A * si).T for wi, si in zip(w, s))


def test_error_propagation_closed_form_for_a_scalar_drift():
    # A = a I: Φ = e^{aτ}, Γ = (e^{aτ} − 1)/a, Q = dt·σ²·(e^{2aτ} − 1)/(2a) per axis, at offsets
    # given out of order, repeated, on the dt grid (shared steps) and off it.
    a, dt, var = 0.5, 1e-3, np.array([3e-4, 3e-4, 3e-4])
    tau = np.array([1.7, 0.0, 0.05, 1.7, 0.1, 0.15, 2.3456, 0.2, 0.05])
    Phi, Gamma, Q = error_propagation(a * np.eye(3), tau, dt, var)
    grow = np.exp(a * tau)[:, None, None]
    np.testing.assert_allclose(Phi, grow * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(Gamma, (grow - 1) / a * np.eye(3), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Q, dt * var[0] * (grow**2 - 1) / (2 * a) * np.eye(3), rtol=1e-10, atol=1e-20)


def test_error_propagation_for_a_non_symmetric_drift():
    # A non-symmetric A (a rotation plus growth): the covariance is ∫ e^{As} D e^{Aᵀs} ds, not with
    # A and Aᵀ swapped. Independent: Φ by one expm per offset, Γ by the trapezoid rule and Q by
    # the former Simpson computation, each on a fine grid; 400 offsets reached step by step.
    from scipy.linalg import expm

    A = np.array([[0.2, 1.3, 0.0], [-0.4, 0.1, 0.5], [0.0, 0.0, -0.3]])
    assert not np.allclose(A, A.T)
    dt, var = 1e-3, np.array([3e-4, 1e-4, 2e-4])
    tau = np.concatenate([np.arange(400) * 0.05 % 1.3, [1.3]])
    Phi, Gamma, Q = error_propagation(A, tau, dt, var)
    for i in (0, 7, 26, 150, 399, 400):
        Phi_i, Q_i = _simpson_propagation(A, tau[i], dt, var)
        np.testing.assert_allclose(Phi[i], Phi_i, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(Q[i], Q_i, rtol=1e-8, atol=1e-18)
        s = np.linspace(0.0, tau[i], 4001)
        np.testing.assert_allclose(Gamma[i], np.trapezoid([expm(A * si) for si in s], s, axis=0), rtol=1e-6, atol=1e-12)
    s = np.linspace(0, tau[-1], 200)
    swapped = dt * sum(expm(A * si).T @ np.diag(var) @ expm(A * si) for si in s) * tau[-1] / 200
    assert np.abs(swapped - Q[-1]).max() > 1e-3 * np.abs(Q[-1]).max()  # the swap would be visible


def test_input_noise_is_the_per_sample_propagation_from_the_last_fix(paper_runs):
    # input_noise's vectorised last-fix search and its propagation, against the direct reading of
    # its docstring sample by sample: the last GPS step before the sample, and Simpson's Q from it.
    m, d, run = paper_runs
    noise = input_noise(m, d, run, 3)
    meas, t, gps, e1 = run.measurements[3], run.t, run.gps[3], run.x[3] - run.x_hat[3]
    A, dt = np.array(m.A), m.simulation.dt
    lo, hi = m.disturbance.low, m.disturbance.high
    var = np.full(m.n, (hi - lo) ** 2 / 12.0)
    for i in range(0, meas.t.size, 5):
        ki = min(max(int(np.searchsorted(t, meas.t[i], side="right")) - 1, 0), t.size - 1)
        fixes = np.nonzero(gps[: ki + 1])[0]
        last = fixes[-1] if fixes.size else 0
        Phi, Q = _simpson_propagation(A, t[ki] - t[last], dt, var)
        _, Gamma, _ = error_propagation(A, np.array([t[ki] - t[last]]), dt, var)
        drift = (Phi @ e1[last] + Gamma[0] @ np.full(m.n, (lo + hi) / 2.0))[: m.p]
        np.testing.assert_allclose(noise["corrected"].positions[i], meas.estimated[i] + drift, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(noise["corrected"].var[i], np.diag(Q)[: m.p], rtol=1e-8, atol=1e-18)
        np.testing.assert_allclose(noise["observed"].var[i], drift**2 + np.diag(Q)[: m.p], rtol=1e-8, atol=1e-18)


def test_observed_input_noise_matches_the_monte_carlo_second_moment(paper_runs):
    # The observer's estimate of E[e1_j²] at each sample against the mean over 12 simulated runs.
    m, d, run = paper_runs
    predicted = np.mean([input_noise(m, d, run, i)["observed"].var for i in range(len(run.seeds))], axis=0)
    errors = np.stack([ms.true - ms.estimated for ms in run.measurements])
    empirical = np.mean(errors**2, axis=0)
    assert predicted.shape == empirical.shape == (run.measurements[0].t.size, m.p)
    np.testing.assert_allclose(np.sqrt(predicted), np.sqrt(empirical), rtol=0.1, atol=2e-3)


def test_corrected_positions_remove_the_monte_carlo_mean_error(paper_runs):
    # The observer's predicted drift E[e1] against the mean error over 12 runs, and its covariance
    # against the spread of the error about that mean: after the correction the positions are off by
    # the spread only (here ~1 mm, against ~5 cm before).
    m, d, run = paper_runs
    noises = [input_noise(m, d, run, i) for i in range(len(run.seeds))]
    errors = np.stack([ms.true - ms.estimated for ms in run.measurements])
    drift = np.mean([n["corrected"].positions - ms.estimated for n, ms in zip(noises, run.measurements)], axis=0)
    np.testing.assert_allclose(drift, errors.mean(axis=0), rtol=0.05, atol=5e-4)
    residual = np.stack([ms.true - n["corrected"].positions for n, ms in zip(noises, run.measurements)])
    assert np.sqrt(np.mean(residual**2)) < 0.05 * np.sqrt(np.mean(errors**2))
    # The spread over 12 runs is itself uncertain (±20 % per sample): compare it over all samples.
    predicted_var = np.mean([n["corrected"].var for n in noises], axis=0)
    assert np.sqrt(predicted_var.mean()) == pytest.approx(np.sqrt(residual.var(axis=0).mean()), rel=0.35)
    for n, ms in zip(noises, run.measurements):  # the second moment is the drift² plus the covariance
        np.testing.assert_allclose(n["observed"].var, (n["corrected"].positions - ms.estimated) ** 2 + n["corrected"].var,
                                   rtol=1e-12)
        np.testing.assert_array_equal(n["observed"].positions, ms.estimated)
        np.testing.assert_array_equal(n["design"].positions, ms.estimated)


def test_design_bound_holds_at_every_sample(paper_runs):
    # ‖x − x̂‖ ≤ √(2V) ≤ √(2V̄): the design-bound variance is (√(2V̄)/2)² per axis.
    m, d, run = paper_runs
    for i, ms in enumerate(run.measurements):
        bound = 2.0 * np.sqrt(input_noise(m, d, run, i)["design"].var[:, 0])
        assert np.all(np.linalg.norm(ms.true - ms.estimated, axis=1) <= bound)


def test_band_points_cover_the_annulus_around_the_circle():
    m = mission()  # the path is the circle of radius 2, the band's half-width 0.5
    pts = band_points(m)
    r, angle = np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 1], pts[:, 0])
    # Five rings across the band (r = 2 + band · offset), each with a station every band/2 of arc.
    np.testing.assert_allclose(np.unique(np.round(r, 9)), 2.0 + 0.5 * np.array(BAND_OFFSETS), atol=1e-6)
    on_path = np.sort(angle[np.abs(r - 2.0) < 1e-9])
    gaps = np.diff(np.concatenate([on_path, [on_path[0] + 2 * np.pi]])) * 2.0
    assert gaps.max() <= 0.25 + 1e-9 and gaps.min() > 0.2


def test_band_points_follow_a_long_path_not_the_grid():
    # A 150 m loop in a 304 m domain: the 50 × 50 grid puts a point every 6 m, a band of 0.5 m
    # catches a handful; the band's points lie along all of the loop, every one within the band.
    m = mission()
    m = replace(m, path=Circle((0.0, 0.0), 150.0), field=replace(m.field, domain=((-152.0, 152.0), (-152.0, 152.0))))
    pts = band_points(m)
    r = np.hypot(pts[:, 0], pts[:, 1])
    assert np.all(np.abs(r - 150.0) <= 0.5 + 1e-9)
    # Capped at BAND_POINTS_MAX, the stations are evenly spread over the whole turn.
    assert 0.9 * BAND_POINTS_MAX <= len(pts) <= BAND_POINTS_MAX
    hist, _ = np.histogram(np.arctan2(pts[:, 1], pts[:, 0]), bins=36)
    assert hist.min() >= 0.9 * hist.mean()
    xs, ys, grid_points = grid(m)
    assert np.sum(np.abs(np.hypot(*grid_points.T) - 150.0) <= 0.5) < 60


def test_band_points_stay_in_the_domain():
    m = mission()
    m = replace(m, field=replace(m.field, domain=((-5.0, 5.0), (0.0, 5.0))))
    pts, whole = band_points(m), band_points(mission())
    assert pts[:, 1].min() >= 0.0
    np.testing.assert_array_equal(pts, whole[whole[:, 1] >= 0.0])


def test_metrics_by_hand():
    truth = np.array([[0.0, 1.0], [2.0, 4.0]])
    mean = truth + np.array([[0.1, -0.2], [0.0, 0.5]])
    band_truth = np.array([0.0, 1.0, 4.0])
    band_mean = band_truth + np.array([0.1, -0.2, 0.5])
    band_std = np.array([0.1, 0.05, 0.2])
    got = metrics(truth, mean, band_truth, band_mean, band_std)
    err = np.array([0.1, -0.2, 0.0, 0.5])
    assert got.rmse == pytest.approx(math.sqrt(np.mean(err**2)))
    assert got.nrmse == pytest.approx(got.rmse / 4.0)
    assert got.rmse_band == pytest.approx(math.sqrt((0.01 + 0.04 + 0.25) / 3))
    assert got.nrmse_band == pytest.approx(got.rmse_band / 4.0)
    assert got.calibration_band == pytest.approx(1 / 3)  # only |0.1| ≤ 2·0.1
    nlpd = np.mean([0.5 * math.log(2 * math.pi * s**2) + 0.5 * e**2 / s**2 for e, s in ((0.1, 0.1), (-0.2, 0.05), (0.5, 0.2))])
    assert got.nlpd_band == pytest.approx(nlpd)


def test_band_metrics_are_the_models_on_the_band_points(paper_runs):
    # An independent computation: predict at band_points directly and recompute the RMSE.
    m, d, run = paper_runs
    fmap = fit_map(m, run.measurements[0])
    np.testing.assert_array_equal(fmap.band_points, band_points(m))
    for model in fmap.models.values():
        mean = model.gp.predict(fmap.band_points, return_std=False)
        rmse = math.sqrt(np.mean((mean - m.field.value(fmap.band_points)) ** 2))
        assert model.metrics.rmse_band == pytest.approx(rmse, rel=1e-10)


def test_the_noisy_input_model_is_fitted_only_with_input_noise(paper_runs):
    m, d, run = paper_runs
    plain = fit_map(m, run.measurements[0])
    assert set(plain.models) == {"true_positions", "estimated_positions"}
    full = fit_map(m, run.measurements[0], input_noise(m, d, run)["observed"])
    assert set(full.models) == {"true_positions", "estimated_positions", "noisy_input"}
    # With zero input noise the noisy-input GP is the plain GP on the estimated positions.
    meas = run.measurements[0]
    zero = fit_map(m, meas, InputNoise(meas.estimated, np.zeros_like(meas.estimated)))
    np.testing.assert_allclose(zero.models["noisy_input"].mean, zero.models["estimated_positions"].mean, atol=1e-9)


def test_designer_map_refits_the_saved_run(paper_run, tmp_path, capsys):
    code, out = paper_run
    summary = json.loads((out / "summary.json").read_text())
    assert code == (0 if summary["validation"]["passed"] else 1)  # the exit code is the run's verdict
    capsys.readouterr()
    assert main(["map", str(PAPER), "--run", str(out / "run.npz"), "--out", str(tmp_path / "map")]) == 0
    refit = json.loads((tmp_path / "map" / "map.json").read_text())
    for model in ("true_positions", "estimated_positions", "noisy_input"):
        assert refit[model]["nrmse_band"] == pytest.approx(summary["map"][model]["nrmse_band"], rel=1e-9)
    for name in ("fig3_gp_mean.png", "fig6_rmse.png", "fig8_gp_std.png", "fig9_gp_error.png"):
        assert (tmp_path / "map" / name).stat().st_size > 10_000
    assert main(["map", str(PAPER), "--run", str(tmp_path / "none.npz")]) == 2
    assert "no saved run" in capsys.readouterr().err


# --------------------------------------------------------------------------- map settings: search, fixed, input noise

FIXED = {"amplitude": 2.5, "length_scale": 0.9, "noise": 0.07}


def test_fixed_hyperparameters_are_used_by_every_model(paper_runs):
    m, d, run = paper_runs
    noise = input_noise(m, d, run)["observed"]
    fixed = fit_map(mission(map__hyperparameters=FIXED, map__restarts=5), run.measurements[0], noise)
    assert set(fixed.models) == {"true_positions", "estimated_positions", "noisy_input"}
    for name, model in fixed.models.items():
        assert model.gp.hyperparameters_ == Hyperparameters(**FIXED), name
    # The fitted models on the same data are elsewhere, so the equality above is the setting's doing.
    fitted = fit_map(m, run.measurements[0], noise)
    for name, model in fitted.models.items():
        assert model.gp.hyperparameters_ != Hyperparameters(**FIXED), name


def test_bounds_confine_the_hyperparameter_search(paper_runs):
    m, d, run = paper_runs
    noise = input_noise(m, d, run)["observed"]
    lo, hi = 0.5, 0.8
    free = fit_map(m, run.measurements[0], noise)
    bounded = fit_map(mission(map__bounds={"length_scale": [lo, hi]}), run.measurements[0], noise)
    assert set(free.models) == set(bounded.models) == {"true_positions", "estimated_positions", "noisy_input"}
    for name in free.models:
        assert free.models[name].gp.hyperparameters_.length_scale > hi, name  # the free fit lies outside ...
        assert lo <= bounded.models[name].gp.hyperparameters_.length_scale <= hi, name  # ... the bounds hold it in


@pytest.fixture(scope="module")
def design_noise_result():
    """The paper's mission, heuristic design, with the noisy-input model given the design's bound."""
    return run_mission(mission(design__kind="heuristic", map__input_noise="design"))


def test_run_mission_gives_the_design_input_noise(design_noise_result):
    result = design_noise_result
    m, meas = result.mission, result.run.measurements[0]
    assert m.map.input_noise == "design"
    noises = input_noise(m, result.design, result.run)
    assert not np.allclose(noises["design"].var, noises["observed"].var)
    np.testing.assert_array_equal(result.input_noise.var, noises["design"].var)
    # ... and it is what the noisy-input model was fitted with.
    design_map = fit_map(m, meas, noises["design"])
    observed_map = fit_map(m, meas, noises["observed"])
    noisy = result.fieldmap.models["noisy_input"]
    np.testing.assert_array_equal(noisy.mean, design_map.models["noisy_input"].mean)
    assert not np.allclose(noisy.mean, observed_map.models["noisy_input"].mean)
    s = summary(result)["map"]
    assert s["input_noise"] == "design" and s["hyperparameters_fixed"] is False


def test_designer_map_honours_the_input_noise_setting(design_noise_result, tmp_path, capsys):
    # The run was mapped with the design's input noise; `designer map` with the paper's file (observed)
    # must refit with the observed one, saved beside it in run.npz.
    result = design_noise_result
    save_run(tmp_path / "run.npz", result)
    _, saved = load_run(tmp_path / "run.npz")
    assert set(saved) == {"observed", "corrected", "design"}
    for kind, noise in saved.items():
        np.testing.assert_array_equal(noise.positions, result.input_noises[kind].positions)
        np.testing.assert_array_equal(noise.var, result.input_noises[kind].var)
    assert main(["map", str(PAPER), "--run", str(tmp_path / "run.npz"), "--out", str(tmp_path / "map")]) == 0
    refit = json.loads((tmp_path / "map" / "map.json").read_text())
    assert refit["input_noise"] == "observed" and refit["hyperparameters_fixed"] is False
    observed = fit_map(result.mission, result.run.measurements[0], saved["observed"]).models["noisy_input"]
    assert refit["noisy_input"]["nrmse_band"] == pytest.approx(observed.metrics.nrmse_band, rel=1e-12)
    assert refit["noisy_input"]["nrmse_band"] != pytest.approx(
        result.fieldmap.models["noisy_input"].metrics.nrmse_band, rel=1e-6)
    # A run saved without the kind the mission asks for cannot give it.
    with np.load(tmp_path / "run.npz") as data:
        old = {k: data[k] for k in data.files if not k.endswith("_design")}
    np.savez(tmp_path / "old.npz", **old)
    capsys.readouterr()
    mission_file = tmp_path / "design.yaml"
    mission_file.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"map.input_noise": "design"})))
    assert main(["map", str(mission_file), "--run", str(tmp_path / "old.npz")]) == 2
    assert "map.input_noise" in capsys.readouterr().err


def test_memory_of_a_large_map_is_the_sor_one(monkeypatch):
    # Above MAX_EXACT the map holds the SoR's matrices, not (m, m) ones: 20 000 samples must not be
    # refused for the 19 GB an exact GP would need.
    import designer.mapping.fieldmap as fieldmap
    from designer.mapping.gp import MAX_EXACT
    from designer.mapping.sor import INDUCING, SOR_SUBSET
    from designer.simulation.loop import Measurements

    asked = []

    class Asked(Exception):
        pass

    def spy(source, what, need, advice):
        asked.append(need)
        raise Asked

    monkeypatch.setattr(fieldmap, "check_memory", spy)
    m = mission()
    for size in (40, 20_000):
        xy = np.random.default_rng(0).uniform(-2, 2, (size, 2))
        with pytest.raises(Asked):
            fit_map(m, Measurements(np.arange(size) * 0.01, xy, xy, np.zeros(size), np.zeros(size)))
    k, g2 = len(band_points(m)), m.map.grid**2
    assert asked[0] == 8.0 * (3 * (g2 + k) * 40 + 6 * 40 * 40)
    assert 20_000 > MAX_EXACT
    assert asked[1] == 8.0 * (3 * (g2 + k) * INDUCING + 6 * SOR_SUBSET**2 + 3 * INDUCING * 20_000)


def test_small_gps_run_blas_on_one_thread_and_large_ones_on_all():
    from threadpoolctl import threadpool_info

    from designer.mapping.fieldmap import SMALL_GP, blas_threads

    def threads():
        return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]

    before = threads()
    with blas_threads(SMALL_GP - 1):
        assert set(threads()) == {1}
    with blas_threads(SMALL_GP):
        assert threads() == before
    assert threads() == before
