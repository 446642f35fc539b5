"""The heuristic at its best (designer.campaign.weights): its fastest weights on the simplex, against the
paper's 0.2/0.6/0.2 and against the optimiser, and the comparison's "heuristic, best weights" row."""

from __future__ import annotations

from dataclasses import replace

import pytest

from designer.campaign.compare import _variants, best_label, markdown
from designer.campaign.weights import simplex
from designer.campaign.weights import best_weights
from designer.pipeline import make_design
from designer.planning.heuristic import heuristic_design
from designer.planning.phases import InfeasibleDesign
from factories import mission


def _with_weights(m, w):
    return replace(m, design=replace(m.design, weights=tuple(w)))


@pytest.mark.parametrize("bound", ["sharp", "paper"])
def test_best_weights_are_no_slower_than_the_papers(bound):
    m = mission(dwell__bound=bound)
    weights, design = best_weights(m)
    paper = heuristic_design(_with_weights(m, (0.2, 0.6, 0.2)))
    assert design.feasible and paper.feasible
    assert design.mission_time <= paper.mission_time + 1e-9
    # It is the fastest of the grid: no weights tried give a shorter feasible mission.
    times = [d.mission_time for d in (heuristic_design(_with_weights(m, w)) for w in simplex(0.05)) if d.feasible]
    assert design.mission_time == pytest.approx(min(times), abs=1e-9)
    assert heuristic_design(_with_weights(m, weights)).mission_time == design.mission_time


def test_the_optimiser_is_no_slower_than_the_best_weights():
    m = mission()
    _, best = best_weights(m)
    assert make_design(m, "optimised").mission_time <= best.mission_time


def test_best_weights_find_feasible_weights_where_the_papers_are_not():
    # At 7.5 m/s under the paper's bound 0.2/0.6/0.2 fails U3 (it needs 8.296 m/s); a larger w2 flies.
    m = mission(dwell__bound="paper", design__v_max=7.5)
    assert not heuristic_design(m).feasible
    weights, design = best_weights(m, step=0.1)
    assert design.feasible and weights[2] > 0.2
    with pytest.raises(InfeasibleDesign, match="no heuristic weights on the simplex grid of spacing 0.1 are feasible at v_max 1 m/s"):
        best_weights(mission(design__v_max=1.0), step=0.1)


def test_compare_has_a_best_weights_row_naming_them():
    m = mission()
    variants = {label: (vm, kind) for label, vm, kind in _variants(m)}
    weights, _ = best_weights(m)
    assert variants["heuristic_best"][1] == "heuristic"
    assert variants["heuristic_best"][0].design.weights == weights
    table = {"max_cycles": 100,
             "heuristic": {"mission_time": 8.3, "passed": False, "failed_checks": ["x"], "weights": [0.2, 0.6, 0.2]},
             "heuristic_best": {"mission_time": 8.3, "passed": False, "failed_checks": ["x"], "weights": [0.1, 0.7, 0.2]},
             "optimised": {"mission_time": 6.6, "passed": True, "certified_accounting": True}}
    assert best_label(table) == "0.1/0.7/0.2"
    assert "| heuristic | heuristic, best weights (0.1/0.7/0.2) | optimised (certified) |" in markdown(table)
