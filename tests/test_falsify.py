"""Falsification (designer/prove/falsify.py): the signals it searches, and what it finds on a design that
fails (the paper's heuristic leaves X_a early) and on a certified one (it must not break it)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.cli import main
from designer.planning.heuristic import heuristic_design
from designer.prove import falsify
from designer.simulation.loop import simulate
from designer.simulation.montecarlo import simulate_batch
import yaml

from factories import PAPER, mission, paper_bound, paper_dict, with_overrides

GBAR = 0.06 * math.sqrt(3)  # DESIGN.md §1: the box [0, 0.06]³ lies in the ball of this radius
COARSE = dict(simulation__dt=0.004)  # a 250 Hz loop: 4× fewer steps, to keep the searches fast


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=3 * 5, max_size=3 * 5), st.booleans())
def test_every_piece_lies_in_the_disturbance_set(values, ball):
    m = mission()
    signal = falsify._signals(m, np.array(values)[:, None], 5, ball)
    assert signal.shape == (1, 5, 3)
    if ball:
        assert np.all(np.linalg.norm(signal, axis=2) <= GBAR * (1 + 1e-12))
    else:
        assert np.all((signal >= 0.0) & (signal <= 0.06))


def test_corners_reach_the_box_corners():
    m = mission()
    corners = falsify._signals(m, falsify._corners(3, 2).T, 2, False)
    assert {tuple(c) for c in corners[:, 0]} == {(a, b, c) for a in (0.0, 0.06) for b in (0.0, 0.06) for c in (0.0, 0.06)}


def test_a_signal_acts_only_from_its_piece_on():
    # 10 pieces of 0.8825 s each; only piece 3 (from 2.6475 s) pushes: until then the run is the
    # undisturbed one, bit for bit, and it differs after.
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    signal = np.zeros((1, 10, 3))
    signal[0, 3] = (0.05, -0.02, 0.0)
    pushed = simulate(m, d, disturbance="signal", signal=signal, record=False)
    calm = simulate(m, d, disturbance="none", record=False)
    start = pushed.t[-1] * 3 / 10
    before = pushed.t <= start - 1e-9
    np.testing.assert_array_equal(pushed.V[0][before], calm.V[0][before])
    assert np.abs(pushed.V[0][~before] - calm.V[0][~before]).max() > 1e-6
    zero = simulate(m, d, disturbance="signal", signal=np.zeros((1, 4, 3)), record=False)
    np.testing.assert_array_equal(zero.V, calm.V)


def test_falsification_finds_the_heuristic_early_exit():
    # Under the paper's bound the heuristic's A ends on the boundary: the agent leaves X_a early and
    # its stay there falls short of (18). The random draws find it; so must the search, by at least
    # as much as the worst of them.
    m = paper_bound(design__kind="heuristic", **COARSE)
    d = heuristic_design(m)
    found = falsify.falsify(m, d, pieces=20, budget=120)
    draws = simulate_batch(m, d, [0, 1, 2], "random")
    worst_draw = max(-min(row["margin"] for row in r.summary["stays"]) for r in draws)
    assert worst_draw > 0
    assert found.failed and found.overrun >= worst_draw
    assert found.within_certified_bound  # the bound on V holds even though the dwell check fails
    assert found.evaluations >= 120 and found.V_signal.shape == (20, 3)


@pytest.mark.parametrize("bound", ["sharp", "paper"])
def test_falsification_cannot_break_a_certified_design(bound):
    # The NLP's certified design under a 250 Hz digital loop: no signal in the whole ball ‖g‖ ≤ ḡ
    # lifts V over the certified bound V̄(t) with the hold's terms, nor over V_u. (At 250 Hz the hold
    # costs the paper-bound design its last 0.3 % of margin: max V̄ = 1.003 V_u; at 1 kHz it stays
    # certified, tests/test_certificate.py.)
    # The NLP's own design (make_design refuses it at 250 Hz: its held certificate is short).
    from designer.planning.optimise import optimised_design

    m = mission(dwell__bound=bound, **COARSE)
    d = optimised_design(m)
    assert d.certified and m.simulation.loop == "digital"
    found = falsify.falsify(m, d, pieces=20, budget=100, ball=True)
    assert found.within_certified_bound and found.excess > -1e-6  # V = V̄ at t = 0: the check is live
    assert found.V_ratio < min(1.0, found.certified_ratio)
    data = falsify.report(found)
    assert data["certified_bound"]["held"] and len(data["V_ratio"]["signal"]) == 20


def test_validate_falsify_writes_its_report(tmp_path):
    out, path = tmp_path / "paper", tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"simulation.dt": 0.004})))
    code = main(["validate", str(path), "--design", "heuristic", "--seeds", "2", "--falsify", "--budget", "40", "--out", str(out)])
    assert code == 1  # the heuristic leaves X_a early (fails the random draws and the search)
    data = json.loads((out / "validation.json").read_text())
    assert data["falsification"]["failed"] and data["falsification"]["dwell_overrun"]["worst"] > 0
    assert (out / "fig_falsification.png").stat().st_size > 10_000
    assert main(["validate", str(PAPER), "--falsify", "--budget", "0", "--out", str(out)]) == 2
