"""The map over many runs: each run's map as a single run would give it, the spread and the pairs."""

from __future__ import annotations

import json

import numpy as np
import pytest

import designer.mapping.mapstudy as mapstudy
from designer.cli import main
from designer.mapping.fieldmap import MODELS, fit_map, input_noise
from designer.mapping.mapstudy import METRICS, MapStudy, map_study, markdown, study_report
from designer.pipeline import make_design
from designer.simulation.loop import simulate
from factories import PAPER, mission


@pytest.fixture(scope="module")
def heuristic():
    m = mission(design__kind="heuristic")
    return m, make_design(m)


def test_each_run_is_mapped_as_a_single_run_would_be(heuristic, monkeypatch):
    m, d = heuristic
    monkeypatch.setattr(mapstudy, "BATCH", 2)  # three seeds: batches of 2 and 1
    study = map_study(m, d, [4, 5, 6])
    for row, seed in enumerate((4, 5, 6)):
        run = simulate(m, d, [seed])
        fmap = fit_map(m, run.measurements[0], input_noise(m, d, run)["observed"])
        for name in MODELS:
            expected = [getattr(fmap.models[name].metrics, k) for k in METRICS]
            np.testing.assert_allclose(study.metrics[name][row], expected, rtol=1e-10, err_msg=f"{name} seed {seed}")


def test_design_input_noise_reaches_the_noisy_input_model(heuristic):
    m, d = heuristic
    md = mission(design__kind="heuristic", map__input_noise="design")
    observed, design = map_study(m, d, [0]), map_study(md, d, [0])
    assert design.input_noise == "design"
    np.testing.assert_array_equal(design.metrics["estimated_positions"], observed.metrics["estimated_positions"])
    assert not np.allclose(design.metrics["noisy_input"], observed.metrics["noisy_input"])


def test_report_counts_against_a_hand_made_study():
    K = 4
    columns = {name: np.zeros((K, len(METRICS))) for name in MODELS}
    band, cal = METRICS.index("nrmse_band"), METRICS.index("calibration_band")
    columns["estimated_positions"][:, band] = [0.04, 0.04, 0.04, 0.04]
    columns["noisy_input"][:, band] = [0.03, 0.04, 0.05, 0.06]  # no worse in 2 of 4 runs (one tie)
    columns["true_positions"][:, band] = [0.02, 0.02, 0.02, 0.08]
    columns["noisy_input"][:, cal] = [0.9, 0.95, 0.99, 0.995]  # 3 of 4 within [0.9, 0.99], ends included
    report = study_report(MapStudy((7, 8, 9, 10), columns, "observed"))
    assert report["runs"] == 4 and report["seeds"] == [7, 10]
    pairs = report["pairs"]
    assert pairs["noisy_input_vs_estimated_positions"]["no_worse_on_band"] == 0.5
    assert pairs["noisy_input_vs_estimated_positions"]["median_ratio_band"] == pytest.approx(1.125)
    assert pairs["true_positions_vs_estimated_positions"]["no_worse_on_band"] == 0.75
    assert pairs["noisy_input_vs_true_positions"]["no_worse_on_band"] == 0.25
    s = report["models"]["noisy_input"]
    assert s["calibration_in_range"] == 0.75
    assert s["nrmse_band"]["mean"] == pytest.approx(0.045) and s["nrmse_band"]["median"] == pytest.approx(0.045)
    assert s["nrmse_band"]["std"] == pytest.approx(np.std([0.03, 0.04, 0.05, 0.06]))
    assert (s["nrmse_band"]["min"], s["nrmse_band"]["max"]) == (0.03, 0.06)
    text = markdown(report)
    assert "| noisy_input | 0.0450 ± 0.0112 |" in text
    assert "noisy_input no worse than estimated_positions on the band in 50% of runs" in text


def test_designer_map_seeds_writes_the_study(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["map", str(PAPER), "--seeds", "2", "--design", "heuristic", "--out", str(out)]) == 0
    data = json.loads((out / "map_seeds.json").read_text())
    assert data["runs"] == 2 and set(data["models"]) == set(MODELS)
    assert (out / "map_seeds.md").read_text().startswith("Map over 2 runs")
    assert (out / "fig_map_seeds.png").stat().st_size > 10_000
    assert "no worse than" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--seeds", "0"], "--seeds must be between 1 and"),
    (["--seeds", "2", "--run", "x.npz"], "--run and --seeds exclude each other"),
    (["--design", "heuristic"], "--design is for --seeds"),
])
def test_designer_map_rejects_bad_options(args, message, tmp_path, capsys):
    assert main(["map", str(PAPER), *args, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "map_seeds.json").exists()
