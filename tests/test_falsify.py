"""Falsification (designer/prove/falsify.py): the sets it searches (ball, box, the ḡ-sphere's constants),
the pieces aligned with the planned crossings, and what it finds on designs that fail (the paper's
heuristic leaves X_a early; issue 21's lawn-mower design at 50 Hz re-enters the pad early under a
constant push) and on a certified one (it must not break it)."""

from __future__ import annotations

import json
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from designer.cli import main
from designer.mission.model import parse_mission
from designer.planning.heuristic import heuristic_design
from designer.planning.phases import Design, Phase
from designer.prove import falsify
from designer.prove.validation import exit_levels, validate_run
from designer.simulation.loop import simulate
from designer.simulation.montecarlo import simulate_batch

from factories import PAPER, mission, paper_bound, paper_dict, with_overrides

GBAR = 0.06 * math.sqrt(3)  # docs/design.md §1: the box [0, 0.06]³ lies in the ball of this radius
COARSE = dict(simulation__dt=0.004)  # a 250 Hz loop: 4× fewer steps, to keep the searches fast
LAWNMOWER = Path(__file__).resolve().parents[1] / "problems" / "lawnmower_survey.yaml"


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=3 * 5, max_size=3 * 5), st.sampled_from(["ball", "box"]))
def test_every_piece_lies_in_the_disturbance_set(values, space):
    m = mission()
    signal = falsify.decode(m, np.reshape(values, (1, 5, 3)), space)
    assert signal.shape == (1, 5, 3)
    assert np.all(falsify.in_space(m, signal[0], space))
    if space == "ball":
        assert np.all(np.linalg.norm(signal, axis=2) <= GBAR * (1 + 1e-12))
    else:
        assert np.all((signal >= 0.0) & (signal <= 0.06))


@pytest.mark.parametrize("space", ["ball", "box"])
def test_encode_inverts_decode_on_the_constants(space):
    m = mission()
    g = falsify.constants(m, space)
    np.testing.assert_allclose(falsify.decode(m, falsify.encode(m, g, space), space), g, atol=1e-15)


def test_the_constants_are_the_sphere_and_the_box_corners():
    m = mission()
    g = falsify.constants(m, "both")
    sphere, corners = g[:1000], g[1000:]
    np.testing.assert_allclose(np.linalg.norm(sphere, axis=1), GBAR, rtol=1e-12)
    assert {tuple(c) for c in corners} == {(a, b, c) for a in (0.0, 0.06) for b in (0.0, 0.06) for c in (0.0, 0.06)}
    assert len(falsify.constants(m, "box")) == 8 and len(falsify.constants(m, "ball", 50)) == 50


def test_the_directions_cover_the_circle_and_the_sphere_evenly():
    circle = falsify.directions(2, 360)
    angles = np.degrees(np.arctan2(circle[:, 1], circle[:, 0])) % 360
    np.testing.assert_allclose(angles, np.arange(360), atol=1e-9)  # 1° apart, 0° first
    sphere = falsify.directions(3, 1000)
    np.testing.assert_allclose(np.linalg.norm(sphere, axis=1), 1.0, rtol=1e-12)
    # Even cover: every direction's nearest neighbour within a factor 2 of the equal-area spacing
    # √(4π/N), and no cap of 20° (solid angle 2π(1 − cos 20°)) empty of directions.
    cosine = sphere @ sphere.T
    np.fill_diagonal(cosine, -1.0)
    nearest = np.arccos(cosine.max(axis=1))
    spacing = math.sqrt(4 * math.pi / 1000)
    assert spacing / 2 < nearest.min() and nearest.max() < 2 * spacing
    probes = np.random.default_rng(1).standard_normal((2000, 3))
    probes /= np.linalg.norm(probes, axis=1, keepdims=True)
    assert np.degrees(np.arccos((probes @ sphere.T).max(axis=1))).max() < 20.0
    other = falsify.directions(4, 20)
    assert other.shape == (20, 4) and {tuple(r) for r in other[:8]} == {tuple(r) for r in np.vstack([np.eye(4), -np.eye(4)])}
    np.testing.assert_allclose(np.linalg.norm(other, axis=1), 1.0)
    with pytest.raises(ValueError, match="count must be ≥ 1"):
        falsify.directions(2, 0)
    with pytest.raises(ValueError, match="count must be ≥ 1, got 0"):
        falsify.constants(mission(), "ball", 0)
    with pytest.raises(ValueError, match="space must be one of ball, box, both"):
        falsify.constants(mission(), "cube")


def _verdict(**overrides):
    fields = dict(t=np.zeros(2), V_signal=np.zeros((1, 3)), overrun_signal=np.zeros((1, 3)), V_ratio=0.5,
                  overrun=-0.1, certified_ratio=0.9, excess=-0.01, evaluations=10, space="box", sweep=None)
    return falsify.Falsification(**{**fields, **overrides})


def test_failed_by_any_of_the_three_claims():
    assert not _verdict().failed and _verdict().within_certified_bound
    assert _verdict(V_ratio=1.001).failed
    assert _verdict(overrun=1e-6).failed and not _verdict(overrun=1e-8).failed
    assert _verdict(excess=1e-6).failed and not _verdict(excess=1e-6).within_certified_bound
    assert not _verdict(excess=1e-10).failed  # rounding of the interpolated V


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
    assert overrun[0] > 0  # the heuristic leaves X_a early (docs/design.md §5): the sign shows
    assert ratio[1] > 100 * ratio[0]  # the constant push at the box's corner shows


def test_the_pieces_start_and_end_at_the_planned_crossings():
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    exits = [p.t1 for p in d.phases if p.kind == "A"][:-1] if d.phases[-1].kind == "A" else [p.t1 for p in d.phases if p.kind == "A"]
    crossings = falsify.crossings(m, d)
    for t in exits:  # every A → U1 switch of the table is a crossing (and the reference's own within a step)
        assert np.min(np.abs(crossings - t)) < 1e-12
    t = falsify.breakpoints(m, d, 30)
    assert t[0] == 0.0 and t[-1] == pytest.approx(d.mission_time + m.simulation.settle) and len(t) - 1 >= 30
    assert np.all(np.diff(t) >= m.simulation.dt)
    for c in crossings:
        if m.simulation.dt <= c <= t[-1] - m.simulation.dt:
            assert np.min(np.abs(t - c)) < m.simulation.dt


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


def test_an_aligned_signal_switches_exactly_at_its_breakpoint():
    # A push only on the piece that starts at the first exit: until that step the run is the
    # undisturbed one, bit for bit, and it differs after.
    m = mission(design__kind="heuristic", **COARSE)
    d = heuristic_design(m)
    t = falsify.breakpoints(m, d, 4)
    k = int(np.argmin(np.abs(t - d.phases[0].t1)))
    signal = np.zeros((1, len(t) - 1, 3))
    signal[0, k] = (0.05, -0.02, 0.0)
    steps = falsify.per_step(m, d, t, signal)
    first = int(np.argmax(np.any(steps[0] != 0.0, axis=1)))
    assert first == math.ceil(t[k] / m.simulation.dt - 1e-9)
    pushed = simulate(m, d, disturbance="signal", signal=steps, record=False)
    calm = simulate(m, d, disturbance="none", record=False)
    np.testing.assert_array_equal(pushed.V[0][: first + 1], calm.V[0][: first + 1])
    assert np.abs(pushed.V[0][first + 2 :] - calm.V[0][first + 2 :]).max() > 1e-6


def test_the_sweep_scores_each_constant_as_validate_run_judges_it():
    # Independent of the batch: each constant simulated alone and judged by validate_run's checks.
    m = paper_bound(design__kind="heuristic", **COARSE)
    d = heuristic_design(m)
    found = falsify.sweep(m, d, "ball", 4)
    levels = exit_levels(m, d)
    for g, overrun, ratio in zip(found.g, found.overrun, found.V_ratio):
        run = simulate(m, d, disturbance="signal", signal=g[None, None, :], record=False)
        checks = {c.name: c for c in validate_run(m, run, 0, levels)}
        dwell = min(checks[name].margin for name in ("stays_in_X_u", "stays_in_X_a"))
        assert overrun == pytest.approx(-dwell, abs=1e-12) or (overrun > 0) == (dwell < 0)
        assert (ratio > 1.0) == (checks["V_below_V_u"].margin < 0)


def test_falsification_finds_the_heuristic_early_exit():
    # Under the paper's bound the heuristic's A ends on the boundary: the agent leaves X_a early and
    # its stay there falls short of (18). The random draws find it; so must the search, by at least
    # as much as the worst of them.
    m = paper_bound(design__kind="heuristic", **COARSE)
    d = heuristic_design(m)
    found = falsify.falsify(m, d, pieces=20, budget=120, directions=50)
    draws = simulate_batch(m, d, [0, 1, 2], "random")
    worst_draw = max(-min(row["margin"] for row in r.summary["stays"]) for r in draws)
    assert worst_draw > 0
    assert found.failed and found.overrun >= worst_draw
    assert found.overrun >= found.sweep.overrun.max()  # the evolution starts from the worst constants
    assert found.within_certified_bound  # the bound on V holds even though the dwell check fails
    assert found.evaluations >= 120 + 58 and found.evaluations < 2 * 120 + 58 and found.V_signal.shape == (len(found.t) - 1, 3)


#: Issue 21's design: lawnmower_survey.yaml at control_rate 50, certified (max V̄/V_u 0.326), as the
#: optimiser made it on main f9d1eca. Frozen here so that the test keeps this situation whatever the
#: design code becomes: on the return the agent runs ahead of its reference under a constant push,
#: enters the pad early, and the first held correction pulls it out again.
ISSUE_21 = (
    ("A", 0.0, 2.6516176252037784, (-4.0, 5.0), (-1.0, 2.0000742852969484), math.nan, math.nan, 0.0012499999999999911, 1.539616641044977e-10),
    ("U1", 2.6516176252037784, 0.8839163136759158, (-1.0, 2.0000742852969484), (-9.814708808472847e-10, 1.0), math.nan, math.nan, 1.539616641044977e-10, 7.835031387197418e-05),
    ("U2", 3.535533938879694, 67.50000067463478, (-9.814708808472847e-10, 1.0), (20.00000000001819, 9.0), -9.814708808472847e-10, 108.00000000099966, 7.835031387197418e-05, 0.46765298074958406),
    ("U3", 71.03553461351447, 15.083760993414133, (20.00000000001819, 9.0), (-3.8284271237623955, 5.171572876152947), math.nan, math.nan, 0.46765298074958406, 0.6967060404742883),
)


@pytest.fixture(scope="module")
def issue_21():
    """The mission at 50 Hz, the frozen design judged by the paper's (18) (its certified flag dropped,
    so no certificate covers its stays) and that sweep of the 360 directions on the ḡ-sphere."""
    data = with_overrides(yaml.safe_load(LAWNMOWER.read_text()), {"simulation.control_rate": 50})
    m = parse_mission(data, source="lawnmower_survey.yaml", name="lawnmower_survey")
    d = Design("optimised", tuple(Phase(kind, 0, *row) for kind, *row in ISSUE_21), (), True, certified=False)
    return m, d, falsify.sweep(m, d, "ball")


def test_the_sweep_finds_issue_21s_constant_push(issue_21):
    # Issue 21: constants on the ḡ-sphere make the agent re-enter the pad ahead of its reference and
    # leave again: judged by the paper's (18), 26 of the 360 directions fail (22 before the chord
    # feed-forward), the worst by 1.427 s. The worst the sweep finds is checked by validate_run.
    m, d, found = issue_21
    assert len(found.g) == 360 and int(found.failures.sum()) == 26
    g = found.g[found.worst]
    assert np.linalg.norm(g) == pytest.approx(m.disturbance.gbar)
    assert found.overrun[found.worst] == pytest.approx(1.427, abs=2e-3)
    run = simulate(m, d, disturbance="signal", signal=g[None, None, :], record=False)
    checks = {c.name: c for c in validate_run(m, run, 0, exit_levels(m, d))}
    assert checks["stays_in_X_a"].margin == pytest.approx(-found.overrun[found.worst], abs=1e-9)
    assert found.V_ratio.max() < 1.0 and found.excess.max() <= 1e-9  # the bound on V holds: the dwell check fails


def test_the_certificate_covers_issue_21s_re_entries(issue_21):
    # The same design claiming its certificate: every re-entry is judged by the stay in X_u after
    # it (designer.prove.validation.stay_margins), and none of the 360 constants fails.
    m, d, _ = issue_21
    certified = dataclasses.replace(d, certified=True)
    found = falsify.sweep(m, certified, "ball")
    assert int(found.failures.sum()) == 0 and found.overrun.max() < 0


def test_a_small_budget_falsifies_issue_21s_design(issue_21):
    # The failing directions are scattered (the sample phase at the re-entry decides): a coarse grid
    # can miss them. The search reports the failure with the overrun of its best constant or more.
    m, d, found = issue_21
    result = falsify.falsify(m, d, pieces=4, budget=16, space="ball", directions=120)
    assert result.failed and result.overrun >= 1.0 and result.sweep.failures.any()
    assert result.overrun >= result.sweep.overrun.max()
    assert falsify.report(result)["constants"]["failures"] == int(result.sweep.failures.sum())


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
    found = falsify.falsify(m, d, pieces=20, budget=100, space="ball", directions=100)
    assert found.within_certified_bound and found.excess > -1e-6  # V = V̄ at t = 0: the check is live
    assert found.V_ratio < min(1.0, found.certified_ratio)
    data = falsify.report(found)
    assert data["certified_bound"]["held"] and len(data["V_ratio"]["signal"]) == len(found.t) - 1 >= 20
    assert data["space"] == "ball" and data["constants"]["count"] == 100


def test_validate_falsify_writes_its_report(tmp_path):
    out, path = tmp_path / "paper", tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"simulation.dt": 0.004})))
    code = main(["validate", str(path), "--design", "heuristic", "--seeds", "2", "--falsify", "--budget", "40",
                 "--set", "box", "--out", str(out)])
    assert code == 1  # the heuristic leaves X_a early (fails the random draws and the search)
    data = json.loads((out / "validation.json").read_text())
    assert data["falsification"]["failed"] and data["falsification"]["dwell_overrun"]["worst"] > 0
    assert data["falsification"]["space"] == "box" and data["falsification"]["constants"]["count"] == 8
    assert (out / "fig_falsification.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, needle", [
    (["--budget", "0"], "error: --budget must be ≥ 1, got 0"),
    (["--directions", "0"], "error: --directions must be between 1 and 100000, got 0"),
    (["--directions", "100001"], "error: --directions must be between 1 and 100000, got 100001"),
    (["--directions", "-3"], "error: --directions must be between 1 and 100000, got -3"),
    (["--directions", "many"], "invalid int value: 'many'"),
    (["--set", "cube"], "invalid choice: 'cube'"),
    (["--set", ""], "invalid choice: ''"),
])
def test_hostile_falsify_options_exit_2_with_one_line(tmp_path, capsys, args, needle):
    # Checked before the mission is read; argparse's own refusals (a type or a choice) exit 2 too.
    try:
        code = main(["validate", str(PAPER), "--falsify", *args, "--out", str(tmp_path / "v")])
    except SystemExit as exit_:
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert needle in err.strip().splitlines()[-1] and "Traceback" not in err
    assert not (tmp_path / "v").exists()


def test_box_candidates_span_the_box_from_its_lower_corner():
    # [0, 1] → [low, high] affinely, per component, for a box not anchored at 0 (paper.yaml's low is
    # 0, where dropping the lower end would not show); encode inverts it.
    m = mission(disturbance__low=-0.04, disturbance__high=0.06)
    y = np.array([[[0.0, 0.5, 1.0], [0.25, 0.0, 0.75]]])
    g = falsify.decode(m, y, "box")
    np.testing.assert_allclose(g, -0.04 + 0.1 * y, atol=1e-15)
    assert g.min() == pytest.approx(-0.04) and g.max() == pytest.approx(0.06)
    np.testing.assert_allclose(falsify.encode(m, g, "box"), y, atol=1e-12)


def test_ball_candidates_inside_the_unit_ball_stay_inside():
    # The cube 2y − 1 is pulled radially into the unit ball only where it lies outside it: a point
    # inside keeps its place (so the search reaches the ball's interior, not just its sphere), the
    # centre is the zero signal, a point outside lands on the sphere in its own direction.
    m = mission()
    z = np.array([[[0.0, 0.0, 0.0], [0.2, -0.1, 0.3], [1.0, 1.0, -1.0]]])
    g = falsify.decode(m, 0.5 * (z + 1.0), "ball")
    np.testing.assert_allclose(g[0, :2], GBAR * z[0, :2], atol=1e-15)
    np.testing.assert_allclose(g[0, 2], GBAR * z[0, 2] / math.sqrt(3), atol=1e-15)


@pytest.mark.parametrize("V_ratio, overrun, excess, verdict", [(0.5, -1.0, -0.1, "passed"), (1.2, -1.0, -0.1, "FAILED"),
                                                               (0.5, 0.01, -0.1, "FAILED"), (0.5, -1.0, 0.01, "FAILED")])
def test_the_table_line_says_failed_exactly_when_a_signal_broke_the_design(V_ratio, overrun, excess, verdict):
    found = falsify.Sweep(np.zeros((1, 3)), np.array([V_ratio]), np.array([overrun]), np.array([excess]))
    result = falsify.Falsification(np.array([0.0, 1.0]), np.zeros((1, 3)), np.zeros((1, 3)), V_ratio, overrun, 0.8,
                                   excess, 10, "both", found)
    assert falsify.line(result).startswith(f"{verdict}: worst of 10 signals in the both")
    assert falsify.report(result)["failed"] == (verdict == "FAILED")
