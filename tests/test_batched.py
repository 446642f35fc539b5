"""validate_run's checks computed on a whole batch (designer/prove/batched.py) against validate_run itself, run by run."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from designer.planning.heuristic import heuristic_design
from designer.prove.assessment import assess
from designer.prove.batched import coverage_margins, farthest_path_point, merged_stays, verdicts
from designer.prove.validation import run_summary, stays, validate_run
from designer.simulation.batch import Traces, traces
from designer.simulation.loop import simulate
from factories import mission

#: Margins of the batched checks against validate_run's (the batched loop agrees to about 1e-13).
CLOSE = 1e-9


def _compare(m, design, seeds, levels, claim):
    """Every run's verdicts, margins, stays, flickers and largest V against validate_run's."""
    v = verdicts(m, design, traces(m, design, seeds), levels, claim)
    run = simulate(m, design, seeds)
    failed = 0
    for i in range(len(seeds)):
        checks = validate_run(m, run, i, levels, claim)
        assert v.names == tuple(c.name for c in checks)
        for c, ok, margin in zip(checks, v.passed[:, i], v.margin[:, i]):
            assert ok == c.passed, (seeds[i], c)
            assert margin == pytest.approx(c.margin, abs=CLOSE), (seeds[i], c)
        summary = run_summary(m, run, i, levels, claim)
        assert v.flickers[i] == summary["gps_flickers"]
        assert v.max_V[i] == pytest.approx(summary["max_V"], abs=CLOSE)
        rows = v.stays.of(i)
        assert [r.keys() for r in rows] == [r.keys() for r in summary["stays"]]
        for mine, theirs in zip(rows, summary["stays"]):
            assert mine == pytest.approx(theirs, abs=CLOSE)
        failed += not all(c.passed for c in checks)
    return failed


def test_the_certified_design_is_judged_as_validate_run_judges_it():
    m = mission(disturbance__process="mixture", simulation__dt=0.002)
    a = assess(m, heuristic_design(m), certify_any=True)
    cert = a.certificate
    # The certificate's checks read the certificate whether or not the heuristic claims it.
    _compare(m, a.design, [0, 1, 2, 3], a.exit_levels, cert)


def test_failing_runs_are_judged_as_validate_run_judges_them():
    # The paper's heuristic under constant disturbances exits X_a early: stays in X_a fail (eq. 18).
    m = mission(disturbance__process="constant", simulation__dt=0.002)
    d = heuristic_design(m)
    a = assess(m, d)
    assert _compare(m, d, list(range(6)), a.exit_levels, None) > 0


def test_a_lagged_vehicle_is_judged_as_validate_run_judges_it():
    m = mission(vehicle={"velocity_lag": 0.05, "a_max": 100.0}, disturbance__process="ou", simulation__dt=0.002)
    d = heuristic_design(m)
    _compare(m, d, [4, 5], None, None)


def test_merged_stays_split_every_run_as_validation_stays_does():
    # Random flags with runs of every length, flickers (stays under 20 ms) among them.
    rng = np.random.default_rng(2)
    t = np.arange(400) * 0.004
    lengths = rng.integers(1, 12, size=(30, 400))
    gps = np.array([np.repeat(np.arange(400) % 2 == rng.integers(2), row)[:400] for row in lengths])
    V = rng.random(gps.shape)
    (run, flag, start, end), flickers = merged_stays(t, np.ascontiguousarray(gps.T))  # time first
    for r in range(gps.shape[0]):
        want, count = stays(t, gps[r], V[r])
        mine = run == r
        assert flickers[r] == count
        got = [(bool(f), float(t[a]), float(t[b]), float(V[r, a])) for f, a, b in zip(flag[mine], start[mine], end[mine])]
        assert got == [(s.with_gps, s.t0, s.t1, s.V_start) for s in want]


def test_a_run_that_never_switches_is_one_stay():
    t = np.arange(5) * 0.1
    gps = np.array([[True] * 5, [False] * 5]).T
    (run, flag, start, end), flickers = merged_stays(t, gps)
    assert run.tolist() == [0, 1] and flag.tolist() == [True, False]
    assert start.tolist() == [0, 0] and end.tolist() == [4, 4] and flickers.tolist() == [0, 0]


def test_the_farthest_path_point_is_the_nearest_neighbours_farthest():
    # Against a k-d tree over all the trajectory's points; the trajectories pushed off the
    # reference by different amounts so that the candidate steps differ.
    m = mission(simulation__dt=0.005)
    d = heuristic_design(m)
    tr = traces(m, d, [0, 1, 2])
    shift = np.array([0.0, 0.3, -0.6])[None, None, :] * np.sin(tr.t)[:, None, None]
    moved = Traces(tr.t, tr.V, tr.gps, tr.position + shift, tr.seeds)
    got = farthest_path_point(m, d, moved)
    samples = m.path.samples(1000)
    for i in range(3):
        dist, _ = cKDTree(moved.position[:, :, i]).query(samples)
        assert got[i] == pytest.approx(dist.max(), abs=1e-12)


def test_the_campaigns_coverage_keeps_the_verdicts_and_the_least_margin_exact():
    # exact=False: every other run's margin a lower bound; the batch's least margin, its run and
    # every verdict as the exact computation gives them, also when some runs fail.
    m = mission(simulation__dt=0.005)
    d = heuristic_design(m)
    tr = traces(m, d, list(range(8)))
    exact, cheap = coverage_margins(m, d, tr), coverage_margins(m, d, tr, exact=False)
    assert np.all(cheap <= exact + 1e-15)
    assert cheap.min() == exact.min() == cheap[np.argmin(exact)]
    far = 2 * np.sqrt(m.V_u) - exact
    tight = replace(m, V_u=float(np.median(far) / 2) ** 2)  # 2√V_u the median farthest distance: half the runs fail
    exact, cheap = coverage_margins(tight, d, tr), coverage_margins(tight, d, tr, exact=False)
    assert np.array_equal(exact >= -1e-7, cheap >= -1e-7) and not np.all(exact >= -1e-7)
    failing = exact < -1e-7
    np.testing.assert_array_equal(cheap[failing], exact[failing])


def test_the_campaigns_gps_check_keeps_the_verdicts_and_the_failing_margins_exact():
    # exact=False measures gps_where_certain only where a run's flag is off at a step the
    # certificate counts as certain; the others pass with margin 0, a lower bound. A GPS disk
    # smaller than the one certified puts the real position outside it at such steps in some runs.
    m = mission(disturbance__process="mixture", simulation__dt=0.005)
    a = assess(m, heuristic_design(m), certify_any=True)
    seeds = list(range(8))
    v = verdicts(m, a.design, traces(m, a.design, seeds), a.exit_levels, a.certificate)
    depth = v.margin[v.names.index("gps_where_certain")]
    # The disk shrunk by the median least depth: about half the runs leave it where GPS is counted certain.
    small = mission(disturbance__process="mixture", simulation__dt=0.005, gps__radius=1.0 - float(np.median(depth)))
    tr = traces(small, a.design, seeds)
    exact = verdicts(small, a.design, tr, a.exit_levels, a.certificate)
    cheap = verdicts(small, a.design, tr, a.exit_levels, a.certificate, exact=False)
    c = exact.names.index("gps_where_certain")
    np.testing.assert_array_equal(cheap.passed, exact.passed)
    assert not exact.passed[c].all() and exact.passed[c].any()
    assert np.all(cheap.margin[c] <= exact.margin[c])
    failing = ~exact.passed[c]
    np.testing.assert_array_equal(cheap.margin[c, failing], exact.margin[c, failing])
    others = [i for i, name in enumerate(exact.names) if name not in ("gps_where_certain", "path_covered")]
    np.testing.assert_array_equal(cheap.margin[others], exact.margin[others])
    np.testing.assert_array_equal(cheap.max_V, exact.max_V)
