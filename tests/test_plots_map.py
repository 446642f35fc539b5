"""The map's figures (designer.report.plots_map): panels, labels and legends, checked on a fitted map and a made-up study."""

from __future__ import annotations

import numpy as np
import pytest

from designer.mapping.fieldmap import fit_map
from designer.mapping.mapstudy import METRICS, MapStudy
from designer.report import plots_map
from designer.report.plots import map_panels
from factories import clear_of_axes


def test_map_study_panels_have_y_labels():
    names = ("true_positions", "estimated_positions", "noisy_input")
    rng = np.random.default_rng(0)
    study = MapStudy((0, 1, 2), {n: rng.uniform(0.01, 1.0, (3, len(METRICS))) for n in names}, "observed")
    assert all(ax.get_ylabel() for ax in plots_map.map_study(study))


def test_legends_of_fig5_fig6_are_off_the_data(heuristic_paper):
    m, d, run = heuristic_paper
    fmap = fit_map(m, run.measurements[0])
    ax = plots_map.measurements(m, fmap)
    assert clear_of_axes(ax, ax.get_legend())
    axes = plots_map.map_metrics(fmap)
    assert all(clear_of_axes(a, a.get_legend()) for a in axes[:2])
    # The calibration's value labels sit inside their bars, clear of the ideal line at 0.954.
    bars = axes[1].patches
    labels = [t for t in axes[1].texts]
    assert len(labels) == len(bars)
    axes[1].figure.canvas.draw()
    ideal = axes[1].transData.transform((0.0, 0.9545))[1]
    for bar, text in zip(bars, labels):
        tb, bb = text.get_window_extent(), bar.get_window_extent()
        assert bb.y0 <= tb.y0 and tb.y1 <= bb.y1 and tb.y1 < ideal


@pytest.mark.parametrize("count, domain, shape", [
    (4, [[-5, 5], [-5, 5]], (2, 2)),        # four square maps: 2 × 2, not a row of four
    (3, [[-5, 5], [-5, 5]], (1, 3)),
    (4, [[-3, 13], [-3, 3]], (2, 2)),       # long and flat
    (3, [[-3, 13], [-3, 3]], (3, 1)),
])
def test_map_panels_make_full_rows_near_a_page_shape(count, domain, shape):
    axes = map_panels(count, domain)
    assert len(axes) == count
    rows = {ax.get_subplotspec().rowspan.start for ax in axes}
    columns = {ax.get_subplotspec().colspan.start for ax in axes}
    assert (len(rows), len(columns)) == shape


def test_colour_bars_name_a_unit(heuristic_paper):
    m, d, run = heuristic_paper
    fmap = fit_map(m, run.measurements[0])
    for draw in (plots_map.gp_std, plots_map.gp_error):
        axes = draw(m, fmap)
        bars = [a for a in axes[-1].figure.axes if a not in list(axes)] + list(axes[-1].child_axes)
        assert any("(units of h)" in b.get_ylabel() for b in bars)


def test_calibration_is_zoomed_near_its_ideal(heuristic_paper):
    m, d, run = heuristic_paper
    fmap = fit_map(m, run.measurements[0])
    low, high = plots_map.map_metrics(fmap)[1].get_ylim()
    lowest = min(mod.metrics.calibration_band for mod in fmap.models.values())
    assert high == 1.0 and 0.5 <= low + 1e-12 and low < lowest


def test_the_predicted_std_map_shows_its_numbers_samples_and_legend_off_the_data(heuristic_paper):
    from designer.mapping.hyperparameters import Hyperparameters
    from designer.mapping.prediction import predict_map

    m, d, _ = heuristic_paper
    pred = predict_map(m, d, Hyperparameters(1.0, 1.0, 0.05))
    ax = plots_map.predicted_std(m, pred)
    p = pred.to_dict()
    assert f"max {p['max_std']:.3g}" in ax.get_title() and "map.prior" in ax.get_title()
    (samples,) = ax.collections[-1:]
    assert len(samples.get_offsets()) == len(pred.positions)
    sizes = samples.get_sizes()  # a sample late outside GPS is drawn larger than one just after a fix
    assert sizes.min() >= 6 and sizes.max() > sizes.min()
    assert clear_of_axes(ax, ax.get_legend())
    assert any("predicted posterior std (units of h)" in b.get_ylabel() for b in ax.child_axes)  # the colour bar
