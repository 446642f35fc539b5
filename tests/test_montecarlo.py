"""Monte Carlo and worst-case validation: split independence, the ḡ = 0 limit, and `designer validate`."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml

from designer.cli import main
from designer.planning.heuristic import heuristic_design
from designer.simulation.loop import simulate
from designer.prove.confidence import upper_bound
from designer.simulation.montecarlo import (
    RATIO_EDGES, campaign, merge, percentile, report, simulate_batch, tally, tally_seeds, validation_mission, default_jobs,
)
from factories import mission, paper_dict, with_overrides


def test_results_do_not_depend_on_how_runs_are_split():
    m = mission(design__kind="heuristic", simulation__dt=0.01)  # the bookkeeping does not depend on dt
    d = heuristic_design(m)
    seeds = list(range(7))
    one = report(m, d, campaign(m, d, seeds, batch=100))
    split = report(m, d, campaign(m, d, seeds, batch=3))
    assert one == split
    assert one["cases"]["random"]["runs"] == 7


def test_merged_tallies_equal_the_tally_of_all_runs():
    # Merging per-batch summaries must give exactly what one pass over every run gives: counts,
    # worst run and its seed, least margins, the exact mean, the histogram, the failures in order.
    m = mission(design__kind="heuristic", simulation__dt=0.01)  # the bookkeeping does not depend on dt
    d = heuristic_design(m)
    runs = simulate_batch(m, d, list(range(6)), "random")
    whole = tally(runs)
    merged = merge(merge(tally(runs[:1]), tally(runs[1:4])), tally(runs[4:]))
    for name in ("runs", "passed", "worst", "ratio_sum", "stays_u", "stays_a", "flickers", "coverage", "failures",
                 "failure_count", "worst_stays", "check_failures"):
        assert getattr(merged, name) == getattr(whole, name), name
    np.testing.assert_array_equal(merged.histogram, whole.histogram)
    ratios = [r.max_V_ratio for r in runs]
    assert whole.worst == (max(ratios), runs[int(np.argmax(ratios))].seed)
    assert float(whole.ratio_sum / whole.runs) == pytest.approx(np.mean(ratios), rel=1e-15)
    assert whole.histogram.sum() == 6
    assert whole.failure_count == sum(len(r.failures) for r in runs)


def test_percentile_bounds_the_exact_percentile_within_a_bin():
    m = mission(design__kind="heuristic", simulation__dt=0.01)  # the bookkeeping does not depend on dt
    d = heuristic_design(m)
    runs = simulate_batch(m, d, list(range(8)), "random")
    t = tally(runs)
    ratios = np.sort([r.max_V_ratio for r in runs])
    for q in (50, 99, 100):
        exact = ratios[int(np.ceil(q / 100 * len(ratios))) - 1]  # the smallest run with ≥ q % at or below it
        assert exact <= percentile(t, q) <= exact * RATIO_EDGES[1] / RATIO_EDGES[0]
        assert percentile(t, q) <= t.worst[0] == ratios[-1]  # no percentile above the maximum
    one = tally(runs[:1])  # a single run (a worst case): every percentile is its value
    assert percentile(one, 50) == percentile(one, 99) == one.worst[0] == runs[0].max_V_ratio


def test_batched_runs_equal_single_runs():
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    batch = simulate_batch(m, d, [4, 9], "random")
    single = simulate_batch(m, d, [9], "random")
    assert batch[1].max_V_ratio == single[0].max_V_ratio
    assert batch[1].summary == single[0].summary


def test_without_disturbance_the_worst_cases_equal_the_nominal_run():
    m = mission(design__kind="heuristic", disturbance__high=0.0)
    d = heuristic_design(m)
    nominal = simulate(m, d, [0], disturbance="none")
    for case in ("worst_e1", "outward", "random"):
        other = simulate(m, d, [0], disturbance=case)
        np.testing.assert_array_equal(other.V, nominal.V)
        np.testing.assert_array_equal(other.x, nominal.x)


def test_worst_e1_grows_V_fastest():
    # g = ḡ e1/‖e1‖ maximises e1ᵀg, so no random draw makes V larger (docs/design.md §5).
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    c = campaign(m, d, list(range(20)))
    assert c.cases["random"].worst[0] <= c.cases["worst_e1"].worst[0]


def test_report_counts_agree_with_the_runs():
    m = mission(design__kind="heuristic", simulation__dt=0.01)
    d = heuristic_design(m)
    c = campaign(m, d, list(range(5)))
    data = report(m, d, c)
    assert data["cases"]["random"]["runs"] == 5
    runs = simulate_batch(m, d, list(range(5)), "random")
    failed_runs = {(f["seed"], f["disturbance"]) for f in data["failures"] if f["disturbance"] == "random"}
    assert len(failed_runs) == sum(not r.passed for r in runs) == data["cases"]["random"]["failed"]
    assert data["passed"] is c.passed
    assert data["certified"] is (data["certified_margin"] >= 0)


def test_the_failure_bound_counts_the_random_runs_overall_and_per_check():
    m = mission(design__kind="heuristic", simulation__dt=0.01)
    d = heuristic_design(m)
    runs = simulate_batch(m, d, list(range(5)), "random")
    c = report(m, d, campaign(m, d, list(range(5)), confidence=0.9))["confidence"]
    k = sum(not r.passed for r in runs)
    assert (c["runs"], c["failures"], c["level"]) == (5, k, 0.9)
    assert c["p_fail_upper"] == upper_bound(k, 5, 0.9)
    assert set(c["checks"]) == set(runs[0].checks)
    for name, row in c["checks"].items():
        failed = sum(any(f["check"] == name for f in r.failures) for r in runs)
        assert row == {"failures": failed, "p_fail_upper": upper_bound(failed, 5, 0.9)}
    assert "certified by its certificate, not by the sample" in c["note"]


def test_a_target_stops_at_the_first_failing_batch_and_keeps_the_worst_cases():
    m = mission(design__kind="heuristic", simulation__dt=0.01)  # the heuristic exits X_a early: runs fail
    d = heuristic_design(m)
    stopped = campaign(m, d, range(40), batch=4, target=1e-3)
    first = next(i for i in range(0, 40, 4) if not all(r.passed for r in simulate_batch(m, d, list(range(i, i + 4)), "random")))
    assert stopped.cases["random"].runs == first + 4 and set(stopped.cases) == {"random", "worst_e1", "outward"}


def test_a_target_stops_once_the_bound_is_below_it():
    m = mission(design__kind="heuristic", simulation__dt=0.01, disturbance__high=0.0, disturbance__low=0.0)
    d = heuristic_design(m)
    c = campaign(m, d, range(100), batch=10, target=0.2)  # 0 of n: 1 − 0.05^{1/n} < 0.2 from n = 14
    assert c.cases["random"].runs == 20 and c.cases["random"].passed == 20


def test_validate_simulates_the_mixture_unless_the_file_names_a_process():
    assert validation_mission(mission()).disturbance.process.kind == "mixture"
    assert validation_mission(mission(), "ou").disturbance.process.kind == "ou"
    named = mission(disturbance__process="constant")
    assert validation_mission(named).disturbance.process.kind == "constant"
    assert mission().disturbance.process.kind == "white"  # simulate and run keep the white noise


@pytest.mark.parametrize("option, value, message", [
    ("--confidence", "0", "must lie in (0, 1), got 0"), ("--confidence", "1", "must lie in (0, 1), got 1"),
    ("--confidence", "nan", "must lie in (0, 1), got nan"), ("--confidence", "x", "must be a probability in (0, 1), got 'x'"),
    ("--target", "0", "must lie in (0, 1), got 0"), ("--target", "1", "must lie in (0, 1), got 1"),
    ("--target", "-1e-3", "must lie in (0, 1), got -1e-3"), ("--target", "nan", "must lie in (0, 1), got nan"),
    ("--process", "pink", "invalid choice: 'pink'"),
])
def test_validate_refuses_a_bad_confidence_target_or_process(tmp_path, capsys, option, value, message):
    with pytest.raises(SystemExit) as info:
        main(["validate", str(tmp_path / "x.yaml"), f"{option}={value}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: {message}" in err and "Traceback" not in err


def test_validate_exits_1_naming_check_seed_and_time(tmp_path, capsys):
    path = tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.kind": "heuristic"})))
    out = tmp_path / "out"
    code = main(["validate", str(path), "--seeds", "3", "--out", str(out)])
    captured = capsys.readouterr()
    err = captured.err
    assert code == 1
    # Every file written is reported, figures included, and validation.json follows its schema.
    written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert written == ["fig_validation_hist.png", "fig_validation_worst.png", "validation.json"]
    assert all(str(out / name) in captured.out for name in written)
    import jsonschema

    from designer.schemas import schema

    jsonschema.validate(json.loads((out / "validation.json").read_text()), schema("validation"))
    # The paper's heuristic leaves X_a before its dwell bound (docs/design.md §5): named with seed and time.
    assert re.search(r"FAILED stays_in_X_a: run seed \d+ \(random\) at t = \d+\.\d+ s", err)
    data = json.loads((out / "validation.json").read_text())
    assert data["passed"] is False and data["cases"]["random"]["runs"] == 3
    assert data["confidence"]["process"] == "mixture" and data["confidence"]["runs"] == 3
    assert re.search(r"p_fail +\d of 3 random runs \(mixture\) failed: p_fail ≤ [\d.e-]+ at 95 % .*"
                     "certified by its certificate, not by the sample", captured.out)
    assert {"worst_e1", "outward"} <= set(data["cases"])
    for name in ("fig_validation_hist.png", "fig_validation_worst.png"):
        assert (out / name).stat().st_size > 10_000
    from designer.report.outputs import MARKER

    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [MARKER]  # no leftovers beside the marker


def test_validate_rejects_bad_arguments(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err


@pytest.mark.parametrize("bound", ["sharp", "paper"])
def test_certified_free_exit_level_passes_the_outward_push(bound):
    # Issue 11 §3: with design.exit_level: free the real agent may leave X_a at the last moment the
    # certificate calls GPS certain, before its reference reaches the boundary; the stay in X_a is
    # judged against the certified level there (designer.prove.validation.exit_levels), not the table's
    # level at the end of A, which the agent is never promised to reach.
    from designer.pipeline import make_design
    from designer.prove.validation import exit_levels

    m = mission(design__exit_level="free", dwell__bound=bound)
    d = make_design(m)
    assert d.certified
    levels = exit_levels(m, d)
    table = [ph.V_end for ph in d.phases if ph.kind == "A"]
    assert all(lv >= t for lv, t in zip(levels, table))  # the certified level is reached earlier
    for case in ("outward", "worst_e1"):
        r = simulate_batch(m, d, [0], case)[0]
        assert r.passed, (case, r.failures)
        a_stays = [row for row in r.summary["stays"] if row["region"] == "X_a"]
        assert all(row["margin"] > 0 for row in a_stays)


def test_a_long_certified_loop_passes_its_worst_cases():
    # Issue 11 §4: a loop 1.2 m outside a large GPS disk (the paper's agent, v_max 10, a 2 Hz
    # sensor, dt 2 ms), where the old optimiser's certified 116-cycle design failed a stay in X_u.
    # Here 20 m / 21.2 m (about 14 cycles, to stay fast): every stay within its bound under both
    # worst cases and random draws, though the agent flickers across the boundary at its exits.
    from designer.pipeline import make_design

    m = mission(gps__radius=20.0, path__radius=21.2, simulation__dt=0.002, sensor__rate=2.0,
                field__domain=[[-25.0, 25.0], [-25.0, 25.0]])
    d = make_design(m)
    assert d.certified and d.cycles >= 10
    for case, seeds in (("worst_e1", [0]), ("outward", [0]), ("random", [0, 1])):
        for r in simulate_batch(m, d, seeds, case):
            assert r.passed, (case, r.seed, r.failures)
            assert r.max_V_ratio < 1.0


@pytest.mark.parametrize("dt", [0.002, 0.008])
def test_a_design_called_certified_passes_the_held_certificate(dt):
    # Issue 11 §3: a certified design must pass every check it is judged by. The NLP keeps the
    # digital loop's hold allowance (designer.planning.optimise.hold), and make_design checks the design
    # under the hold's certificate all the same (exit 2, naming the margin and the fix, if short):
    # at 500 Hz and at 125 Hz the paper's certified design keeps a margin.
    from designer.pipeline import make_design
    from designer.prove.certificate import certify

    m = mission(simulation__dt=dt)
    d = make_design(m)
    assert d.certified and certify(m, d).certified


def test_the_batched_tally_equals_the_per_run_tally():
    # tally_seeds (the batched loop and checks) against tally(simulate_batch) (a run at a time):
    # the same counts, worst seed, stays and failures; the floats to rounding.
    m = validation_mission(mission(design__kind="heuristic", simulation__dt=0.005))
    d = heuristic_design(m)
    seeds = list(range(6))
    mine, theirs = tally_seeds(m, d, seeds), tally(simulate_batch(m, d, seeds, "random"))
    assert theirs.passed < theirs.runs  # the heuristic's early exits: failures to compare
    for name in ("runs", "passed", "failure_count", "check_failures"):
        assert getattr(mine, name) == getattr(theirs, name), name
    assert mine.worst[1] == theirs.worst[1] and mine.worst[0] == pytest.approx(theirs.worst[0], abs=1e-12)
    assert float(mine.ratio_sum) == pytest.approx(float(theirs.ratio_sum), rel=1e-12)
    np.testing.assert_array_equal(mine.histogram, theirs.histogram)
    for name in ("stays_u", "stays_a"):
        a, b = getattr(mine, name), getattr(theirs, name)
        assert a[:2] == b[:2] and a[2][1] == b[2][1] and a[2][0] == pytest.approx(b[2][0], abs=1e-9)
    assert mine.flickers == theirs.flickers and mine.coverage == pytest.approx(theirs.coverage, abs=1e-12)
    assert [(f["check"], f["seed"]) for f in mine.failures] == [(f["check"], f["seed"]) for f in theirs.failures]
    for a, b in zip(mine.failures, theirs.failures):
        assert a == pytest.approx(b, abs=1e-9, nan_ok=True)
    assert len(mine.worst_stays) == len(theirs.worst_stays)
    for a, b in zip(mine.worst_stays, theirs.worst_stays):
        assert a == pytest.approx(b, abs=1e-9)


def test_validate_starts_a_worker_per_core_only_for_campaigns_of_many_batches(monkeypatch):
    # Without --jobs: a local cluster (its start costs seconds) from CLUSTER_FROM batches on.
    import os

    from designer.simulation.montecarlo import CLUSTER_FROM

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert default_jobs(CLUSTER_FROM * 1000, 1000) == 2
    assert default_jobs(CLUSTER_FROM * 1000 - 1, 1000) == 1
    assert default_jobs(200, 2741) == 1  # the default --seeds: in this process
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert default_jobs(10**6, 2741) == 1
