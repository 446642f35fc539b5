"""The run's files (designer.report.files): summary.json is read from the Result it is given, JSON gets no
NaN, and the validation writer draws the runs the pipeline simulated."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from designer import pipeline
from designer.prove.validation import run_summary
from designer.report.files import json_ready, summary, write_json, write_validation
from factories import mission


@pytest.fixture(scope="module")
def result():
    return pipeline.run_mission(mission(), "heuristic")


def test_summary_fields_are_read_from_the_result(result):
    m, d = result.mission, result.design
    s = summary(result, command=["designer", "run"])
    assert s["design"]["kind"] == d.kind and s["design"]["cycles"] == d.cycles
    assert s["design"]["mission_time"] == d.mission_time and len(s["design"]["phases"]) == len(d.phases)
    checks = [{**c.to_dict(), "scope": "design"} for c in result.design_checks]
    checks += [{**c.to_dict(), "scope": "run"} for c in result.run_checks]
    assert s["validation"]["checks"] == checks and s["validation"]["passed"] == result.passed
    # The run's figures against the exit levels the assessment planned.
    fresh = run_summary(m, result.run, 0, list(result.assessment.exit_levels))
    first_exit = next(row["t0"] for row in fresh["stays"] if row["region"] == "X_u")
    assert s["validation"]["max_V"] == fresh["max_V"] == float(result.run.V[0][result.run.t >= first_exit].max())
    assert s["validation"]["stays"] == fresh["stays"]
    assert s["map"]["measurements"] == result.fieldmap.measurements.z.size == result.run.measurements[0].z.size
    assert s["dwell"]["V_u"] == m.V_u and s["dwell"]["lambda_a"] == result.rates.lambda_a
    assert s["timing"] == result.timing
    assert s["provenance"]["command"] == ["designer", "run"] and s["provenance"]["seeds"] == list(result.run.seeds)


def test_the_writers_stages_follow_the_pipelines_in_the_timing(result):
    s = summary(result, timing={"figures": 1.5})
    assert s["timing"] == {**result.timing, "figures": 1.5} and "figures" not in result.timing


def test_json_ready_has_no_nan_and_no_numpy():
    value = {"a": math.nan, "b": [np.float64(2.5), (np.int64(3), -math.inf)], "c": {"d": np.bool_(True)}, "e": "x"}
    ready = json_ready(value)
    assert ready == {"a": None, "b": [2.5, [3, None]], "c": {"d": True}, "e": "x"}
    assert type(ready["b"][0]) is float and type(ready["b"][1][0]) is int and type(ready["c"]["d"]) is bool
    json.dumps(ready, allow_nan=False)  # strict JSON


def test_write_json_writes_null_for_nan(tmp_path):
    write_json(tmp_path / "x.json", {"margin": math.nan, "ok": 1.0})
    assert json.loads((tmp_path / "x.json").read_text()) == {"margin": None, "ok": 1.0}


def test_the_validation_writer_draws_the_runs_the_pipeline_made(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from designer.report import plots_campaign

    from designer.report import plots_run
    from designer.simulation.loop import simulate

    m = mission(simulation__dt=0.005)  # coarse steps: five simulations in a second
    assessment = pipeline.assessed_design(m, "heuristic", certify_any=True)
    proof = pipeline.validate(assessment, [0, 1])
    disturbance, seed, _ = proof.campaign.worst
    again = simulate(m, assessment.design, [seed], disturbance=disturbance)
    np.testing.assert_array_equal(proof.worst_run.V, again.V)
    drawn = []  # what each figure was given; an empty figure stands for it (drawing them is slow)
    monkeypatch.setattr(plots_run, "worst_run", lambda *a, **kw: drawn.append(a) or plt.subplots(figsize=(1, 1))[1])
    monkeypatch.setattr(plots_campaign, "worst_ratio_histogram", lambda *a, **kw: plt.subplots(figsize=(1, 1))[1])
    write_validation(proof, tmp_path)
    (args,) = drawn
    assert args[2] is proof.worst_run and args[4] is assessment.certificate.t
    data = json.loads((tmp_path / "validation.json").read_text())
    assert data["certified_margin"] == assessment.certified_margin and "falsification" not in data
