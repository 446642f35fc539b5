"""The map's figures (designer.report.plots_map): panels, labels and legends, checked on a fitted map and a made-up study."""

from __future__ import annotations

import numpy as np

from designer.mapping.fieldmap import fit_map
from designer.mapping.mapstudy import METRICS, MapStudy
from designer.report import plots_map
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
