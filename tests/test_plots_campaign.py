"""The figures of campaigns and comparisons (designer.plots_campaign), checked against the counts and tables they draw."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from designer import plots_campaign


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_validation_histogram_holds_every_run_and_the_worst_cases():
    from designer.montecarlo import RATIO_EDGES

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


def _entry(passed: bool, **kw) -> dict:
    return {"kind": "heuristic", "certified_accounting": False, "mission_time": 8.0, "min_feasible_v_max": 3.0,
            "worst_V_ratio": 0.5, "passed": passed, "map": {"estimated_positions": {"nrmse_band": 0.05}}, **kw}


def test_comparison_titles_marks_and_states_the_seeds():
    table = {"seeds": [0, 1, 2], "max_cycles": 100, "heuristic": _entry(True), "optimised": _entry(False, kind="optimised")}
    axes = plots_campaign.comparison(table)
    assert "3 disturbance seeds" in axes[0].figure._suptitle.get_text()
    ticks = [t.get_text() for t in axes[0].get_xticklabels()]
    assert "✓ passed" in ticks[0] and "✗ failed" in ticks[1]


def test_comparison_when_no_design_can_fly_shows_the_v_max_each_needs():
    table = {"seeds": [0, 1, 2], "max_cycles": 50,
             "heuristic": {"kind": "heuristic", "error": "…", "passed": False, "min_feasible_v_max": 4.6},
             "optimised": {"kind": "optimised", "error": "…", "passed": False, "min_feasible_v_max": 3.1}}
    ax = plots_campaign.comparison(table)
    assert not isinstance(ax, np.ndarray) and len(ax.figure.axes) == 1
    assert [p.get_height() for p in ax.patches] == [4.6, 3.1]
    assert "least feasible v_max" in ax.get_ylabel() and "50 cycles" in ax.get_title()
