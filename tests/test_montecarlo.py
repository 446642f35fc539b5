"""Monte Carlo and worst-case validation: split independence, the ḡ = 0 limit, and `designer validate`."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml

from designer.cli import main
from designer.heuristic import heuristic_design
from designer.montecarlo import campaign, report, simulate_batch
from designer.simulation import simulate
from factories import mission, paper_dict, with_overrides


def _numbers(c):
    return [(r.seed, r.disturbance, r.max_V_ratio, r.passed, r.summary["stays"]) for r in c.runs]


def test_results_do_not_depend_on_how_runs_are_split():
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    seeds = list(range(7))
    one = campaign(m, d, seeds, batch=100)
    split = campaign(m, d, seeds, batch=3)
    parallel = campaign(m, d, seeds, batch=2, jobs=2)
    assert _numbers(one) == _numbers(split) == _numbers(parallel)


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
    # g = ḡ e1/‖e1‖ maximises e1ᵀg, so no random draw makes V larger (DESIGN.md §5).
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    c = campaign(m, d, list(range(20)))
    worst = c.of("worst_e1")[0].max_V_ratio
    assert all(r.max_V_ratio <= worst for r in c.of("random"))


def test_report_counts_agree_with_the_runs():
    m = mission(design__kind="heuristic")
    d = heuristic_design(m)
    c = campaign(m, d, list(range(5)))
    data = report(m, d, c)
    assert data["cases"]["random"]["runs"] == 5
    failed_runs = {(f["seed"], f["disturbance"]) for f in data["failures"]}
    assert len(failed_runs) == sum(not r.passed for r in c.runs)
    assert data["passed"] is c.passed
    assert data["certified"] is (data["certified_margin"] >= 0)


def test_validate_exits_1_naming_check_seed_and_time(tmp_path, capsys):
    path = tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.kind": "heuristic"})))
    out = tmp_path / "out"
    code = main(["validate", str(path), "--seeds", "3", "--out", str(out)])
    captured = capsys.readouterr()
    err = captured.err
    assert code == 1
    # Every file written is reported, figures included, and validation.json follows its schema.
    written = sorted(p.name for p in out.iterdir())
    assert written == ["fig_validation_hist.png", "fig_validation_worst.png", "validation.json"]
    assert all(str(out / name) in captured.out for name in written)
    import jsonschema

    from designer.schemas import schema

    jsonschema.validate(json.loads((out / "validation.json").read_text()), schema("validation"))
    # The paper's heuristic leaves X_a before its dwell bound (DESIGN.md §5): named with seed and time.
    assert re.search(r"FAILED stays_in_X_a: run seed \d+ \(random\) at t = \d+\.\d+ s", err)
    data = json.loads((out / "validation.json").read_text())
    assert data["passed"] is False and data["cases"]["random"]["runs"] == 3
    assert {"worst_e1", "outward"} <= set(data["cases"])
    for name in ("fig_validation_hist.png", "fig_validation_worst.png"):
        assert (out / name).stat().st_size > 10_000
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_validate_rejects_bad_arguments(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err


@pytest.mark.parametrize("bound", ["sharp", "paper"])
def test_certified_free_exit_level_passes_the_outward_push(bound):
    # Issue 11 §3: with design.exit_level: free the real agent may leave X_a at the last moment the
    # certificate calls GPS certain, before its reference reaches the boundary; the stay in X_a is
    # judged against the certified level there (designer.validation.exit_levels), not the table's
    # level at the end of A, which the agent is never promised to reach.
    from designer.pipeline import make_design
    from designer.validation import exit_levels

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
