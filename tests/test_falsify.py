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


def test_box_and_ball_signals_by_hand():
    # The box maps each coordinate y ∈ [0, 1] to low + (high − low)·y; the ball maps the cube
    # 2y − 1 into the unit ball (points inside it stay, points outside go radially onto the sphere)
    # and scales by ḡ.
    m = mission(disturbance__low=-0.02, disturbance__high=0.04)
    y = np.array([0.0, 0.25, 1.0] + [0.5] * 3 + [0.75] * 3 + [1.0, 1.0, 0.0])
    box = falsify._signals(m, y[:, None], 4, False)[0]
    np.testing.assert_allclose(box[0], [-0.02, -0.02 + 0.25 * 0.06, 0.04], rtol=1e-12)
    ball = falsify._signals(mission(), y[:, None], 4, True)[0]
    np.testing.assert_allclose(ball[1], [0.0, 0.0, 0.0], atol=1e-15)  # the centre of the cube
    np.testing.assert_allclose(ball[2], [0.5 * GBAR] * 3, rtol=1e-12)  # ‖(½, ½, ½)‖ < 1: unchanged
    np.testing.assert_allclose(ball[3], [GBAR / math.sqrt(3), GBAR / math.sqrt(3), -GBAR / math.sqrt(3)], rtol=1e-12)
    np.testing.assert_allclose(ball[0], GBAR * np.array([-1.0, -0.5, 1.0]) / 1.5, rtol=1e-12)  # ‖z‖ = 1.5


def _verdict(**overrides):
    fields = dict(t=np.zeros(2), V_signal=np.zeros((1, 3)), overrun_signal=np.zeros((1, 3)), V_ratio=0.5,
                  overrun=-0.1, certified_ratio=0.9, excess=-0.01, evaluations=10, space="box")
    return falsify.Falsification(**{**fields, **overrides})


def test_failed_by_any_of_the_three_claims():
    assert not _verdict().failed and _verdict().within_certified_bound
    assert _verdict(V_ratio=1.001).failed
    assert _verdict(overrun=1e-6).failed and not _verdict(overrun=1e-8).failed
    assert _verdict(excess=1e-6).failed and not _verdict(excess=1e-6).within_certified_bound
    assert not _verdict(excess=1e-10).failed  # rounding of the interpolated V
    assert falsify.line(_verdict()).startswith("passed: worst of 10 signals")
    assert falsify.line(_verdict(V_ratio=2.0)).startswith("FAILED: worst of 10 signals: V/V_u 2.000")


def test_scores_against_the_run_they_simulate():
    # One batched simulation of two signals, scored by hand: the largest V after the first loss of
    # GPS over V_u; the overrun as the worst stay margin (designer.prove.validation's stays, bounds
    # by eqs. 18–19 written out under the paper's bound); the excess over a hand-made bound V̄ = 0.01.
    from designer.prove.certificate import Certificate
    from designer.prove.validation import stays

    m = paper_bound(design__kind="heuristic", **COARSE)
    d = heuristic_design(m)
    signals = np.zeros((2, 4, 3))
    signals[1] = 0.06
    t = np.linspace(0.0, d.mission_time, 101)
    flat = Certificate(t, np.full(t.size, 0.01), np.ones(t.size - 1, bool), 0.0)
    ratio, overrun, excess = falsify.scores(m, d, signals, flat, [m.V_l] * d.cycles)
    run = simulate(m, d, [m.simulation.seed], disturbance="signal", signal=signals, record=False)
    c = GBAR**2 / 4  # λ_u = 2
    for i in range(2):
        V, gps = run.V[i], run.gps[i]
        first_exit = run.t[np.argmax(~gps)]
        assert ratio[i] == pytest.approx(V[run.t >= first_exit].max() / 0.2025, rel=1e-12)
        periods, _ = stays(run.t, gps, V)
        margins = [math.log((0.2025 + c) / (s.V_start + c)) / 2.0 - s.duration if not s.with_gps
                   else s.duration - math.log(max(s.V_start / 1e-4, 1.0)) / 5.0
                   for k, s in enumerate(periods) if not s.with_gps or k < len(periods) - 1]  # an open last X_a: not judged
        assert overrun[i] == pytest.approx(-min(margins), rel=1e-9)
        assert excess[i] == pytest.approx((np.interp(t, run.t, V) - 0.01).max() / 0.2025, rel=1e-12)
    assert overrun[0] > 0  # the heuristic leaves X_a early (DESIGN.md §5): the sign shows
    assert ratio[1] > 100 * ratio[0]  # the constant push at the box's corner shows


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
