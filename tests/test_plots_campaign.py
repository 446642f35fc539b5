"""The figures of campaigns and comparisons (designer.report.plots_campaign), checked against the counts and tables they draw."""

from __future__ import annotations

import numpy as np

from designer.report import plots_campaign


def test_validation_histogram_holds_every_run_and_the_worst_cases():
    from designer.simulation.montecarlo import RATIO_EDGES

    ratios = np.random.default_rng(1).uniform(0.02, 0.05, 200)
    counts, _ = np.histogram(ratios, RATIO_EDGES)  # as a campaign keeps them
    cases = {"worst_e1": 0.8, "outward": 0.3}
    ax = plots_campaign.worst_ratio_histogram(RATIO_EDGES, counts, cases)
    assert ax.get_xscale() == "log"
    lo, hi = ax.get_xlim()
    assert lo < ratios.min() and max(cases.values()) < hi and 1.0 < hi
    (steps,) = [p for p in ax.patches if hasattr(p, "get_data")]
    assert steps.get_data().values.sum() == ratios.size  # no run falls outside the bins
    assert ax.get_ylabel() == "random runs"
    few = plots_campaign.worst_ratio_histogram(RATIO_EDGES, np.histogram(ratios[:3], RATIO_EDGES)[0], cases)
    ticks = [t for t in few.get_yticks() if few.get_ylim()[0] <= t <= few.get_ylim()[1]]
    assert all(float(t).is_integer() for t in ticks)  # a count of runs: no fractional ticks for three runs


def _entry(passed: bool, **kw) -> dict:
    return {"kind": "heuristic", "certified_accounting": False, "mission_time": 8.0, "min_feasible_v_max": 3.0,
            "worst_V_ratio": 0.5, "passed": passed, "map": {"estimated_positions": {"nrmse_band": 0.05}}, **kw}


def test_comparison_titles_marks_and_states_the_seeds():
    table = {"seeds": [0, 1, 2], "max_cycles": 100, "heuristic": _entry(True), "optimised": _entry(False, kind="optimised")}
    axes = plots_campaign.comparison(table)
    assert "3 disturbance seeds" in axes[0].figure._suptitle.get_text()
    ticks = [t.get_text() for t in axes[0].get_xticklabels()]
    assert "✓ passed" in ticks[0] and "✗ failed" in ticks[1]


def test_the_names_of_five_compared_designs_do_not_overlap():
    kinds = ("heuristic", "heuristic_best", "optimised", "optimised_uncertified", "optimised_paper_bound")
    table = {"seeds": [0], "max_cycles": 100, **{k: _entry(True, kind=k) for k in kinds}}
    axes = plots_campaign.comparison(table)
    figure = axes[0].figure
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    for ax in axes:
        boxes = [t.get_window_extent(renderer) for t in ax.get_xticklabels()]
        assert len(boxes) == 5 and all(not a.overlaps(b) for a, b in zip(boxes, boxes[1:]))


def test_comparison_when_no_design_can_fly_shows_the_v_max_each_needs():
    table = {"seeds": [0, 1, 2], "max_cycles": 50,
             "heuristic": {"kind": "heuristic", "error": "…", "passed": False, "min_feasible_v_max": 4.6},
             "optimised": {"kind": "optimised", "error": "…", "passed": False, "min_feasible_v_max": 3.1}}
    ax = plots_campaign.comparison(table)
    assert not isinstance(ax, np.ndarray) and len(ax.figure.axes) == 1
    assert [p.get_height() for p in ax.patches] == [4.6, 3.1]
    assert "least feasible v_max" in ax.get_ylabel() and "50 cycles" in ax.get_title()


def test_falsification_draws_the_worst_signal_and_its_run_against_the_certified_bound():
    from types import SimpleNamespace

    from designer.prove.falsify import Falsification, Sweep
    from designer.simulation.loop import Run
    from factories import mission

    m = mission()
    signal = np.arange(3 * m.n, dtype=float).reshape(3, m.n) / 100.0
    sweep = Sweep(np.zeros((1, m.n)), np.zeros(1), np.zeros(1), np.zeros(1))
    found = Falsification(np.linspace(0.0, 6.0, 4), signal, signal, 0.7, -0.1, 0.9, -0.05, 40, "box", sweep)
    t = np.linspace(0.0, 6.0, 61)
    V = 0.01 + 0.001 * t
    run = Run(t, None, None, np.zeros((t.size, m.n)), V[None], (t < 3.0)[None], (0,), "signal", ())
    cert = SimpleNamespace(t=t[::2], V_bar=2.0 * V[::2])
    top, bottom = plots_campaign.falsification(m, found, run, cert)
    assert len(top.patches) == m.n  # one stair line per component of g
    np.testing.assert_allclose(top.patches[0].get_data().values, signal[:, 0])
    sim, bound = bottom.get_lines()[:2]
    np.testing.assert_allclose(sim.get_ydata(), V / m.V_u)
    np.testing.assert_allclose(bound.get_ydata(), 2.0 * V[::2] / m.V_u)
    assert "worst of 40 signals (3 pieces, box)" in top.get_title()
    assert "m/s" in top.get_ylabel() and bottom.get_xlabel() == "t (s)"  # units, and the axis style of the other figures
    styles = {(p.get_linestyle(), p.get_linewidth()) for p in top.patches}
    assert len(styles) == m.n  # components that coincide stay apart by their style
