"""The pipeline assembled once (designer.pipeline): the assessment's facts equal a fresh computation
of each, and one command computes the certificate once while its writers never simulate."""

from __future__ import annotations

import dataclasses
import importlib
import json
import sys

import numpy as np
import pytest

from designer import pipeline
from designer.cli import main
from designer.planning.optimise import optimised_design
from designer.planning.phases import InfeasibleDesign
from designer.prove.certificate import certify
from designer.prove.validation import exit_levels, validate_design, validate_run
from designer.simulation.loop import simulate
from factories import PAPER, mission


@pytest.fixture(scope="module")
def paper_result():
    return pipeline.run_mission(mission(), "optimised")  # the paper's mission, optimised and certified


def test_the_result_carries_the_certificate_of_its_design(paper_result):
    m, d = paper_result.mission, paper_result.design
    assert d.certified and paper_result.assessment.mission is m
    fresh = certify(m, d)
    cert = paper_result.assessment.certificate
    assert cert.margin == fresh.margin and paper_result.assessment.certified_margin == fresh.margin
    np.testing.assert_array_equal(cert.V_bar, fresh.V_bar)
    assert list(paper_result.assessment.exit_levels) == exit_levels(m, d)


def test_the_checks_read_the_assessment_as_a_fresh_run_would(paper_result):
    m, d = paper_result.mission, paper_result.design
    assert [c.to_dict() for c in paper_result.design_checks] == [c.to_dict() for c in validate_design(m, d)]
    run = simulate(m, d)
    np.testing.assert_array_equal(run.V, paper_result.run.V)
    fresh = validate_run(m, run, 0, exit_levels(m, d), certify(m, d))
    assert [c.to_dict() for c in paper_result.run_checks] == [c.to_dict() for c in fresh]
    assert {"V_below_certified", "gps_where_certain"} <= {c.name for c in fresh}  # judged by its certificate


def test_an_uncertified_design_is_assessed_without_a_certificate_unless_asked():
    m = mission()
    bare = pipeline.assessed_design(m, "heuristic")
    assert not bare.design.certified and bare.certificate is None
    with pytest.raises(ValueError, match="certify_any=True"):
        bare.certified_margin
    full = pipeline.assess(m, bare.design, certify_any=True)
    assert full.certified_margin == certify(m, bare.design).margin
    assert full.exit_levels == bare.exit_levels == (m.V_l,) * bare.design.cycles  # fixed level: V_l


def test_a_certified_design_short_under_the_hold_is_refused(monkeypatch):
    # The design certified under the paper's 1 kHz loop, flown by a 20 Hz one: the hold's
    # certificate finds it short, and the pipeline refuses it rather than report it certified.
    fast = mission()
    design = optimised_design(fast)
    slow = fast.replace("simulation.control_rate", 20.0)
    cert = certify(slow, design)
    assert design.certified and certify(fast, design).certified and not cert.certified
    monkeypatch.setattr("designer.planning.optimise.optimised_design", lambda m: design)
    with pytest.raises(InfeasibleDesign, match=f"certified margin V_u − max V̄_c = {cert.margin:.3g}"):
        pipeline.assessed_design(slow, "optimised")
    assert pipeline.assessed_design(fast, "optimised").certificate.margin == certify(fast, design).margin


# --------------------------------------------------------------------------- calls counted


def _count(monkeypatch, module: str, name: str) -> list:
    """Replace ``module.name`` wherever a designer module holds it by a wrapper that counts calls."""
    original = getattr(importlib.import_module(module), name)
    calls: list = []

    def counted(*args, **kw):
        calls.append(args)
        return original(*args, **kw)

    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("designer") and getattr(mod, name, None) is original:
            monkeypatch.setattr(mod, name, counted)
    return calls


def _simulations_inside(monkeypatch, writer: str, simulations: list) -> list:
    """Record, for each call of ``designer.report.files.<writer>``, how many simulations it ran and what
    it was given: (count, first argument, a copy of its ``timing`` before the call, or None)."""
    from designer.report import files as report

    original, seen = getattr(report, writer), []

    def watched(given, *args, **kw):
        start, timing = len(simulations), dict(getattr(given, "timing", None) or {})
        out = original(given, *args, **kw)
        seen.append((len(simulations) - start, given, timing))
        return out

    monkeypatch.setattr(report, writer, watched)
    return seen


def test_designer_run_certifies_once_and_its_writer_neither_simulates_nor_writes_into_the_result(tmp_path, monkeypatch):
    # One whole `designer run` (~8 s, most of it drawing the figures): the price of counting every stage.
    certified, simulated = _count(monkeypatch, "designer.prove.certificate", "certify"), _count(monkeypatch, "designer.simulation.loop", "simulate")
    inside = _simulations_inside(monkeypatch, "write_results", simulated)
    assert main(["run", str(PAPER), "--out", str(tmp_path / "run"), "--dpi", "30", "--quiet"]) in (0, 1)
    assert len(certified) == 1 and len(simulated) == 1
    ((count, result, timing),) = inside
    assert count == 0 and result.timing == timing and "figures" not in timing
    written = json.loads((tmp_path / "run" / "summary.json").read_text())["timing"]
    assert list(written) == [*timing, "figures"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.run = None


def test_designer_validate_certifies_once_and_its_writer_never_simulates(tmp_path, monkeypatch):
    # One whole `designer validate --falsify` on 3 seeds (~8 s, most of it the figures and the search).
    certified, simulated = _count(monkeypatch, "designer.prove.certificate", "certify"), _count(monkeypatch, "designer.simulation.loop", "simulate")
    inside = _simulations_inside(monkeypatch, "write_validation", simulated)
    args = ["validate", str(PAPER), "--seeds", "3", "--falsify", "--budget", "40", "--directions", "50", "--out", str(tmp_path / "v"), "--dpi", "30", "--quiet"]
    assert main(args) in (0, 1)
    assert len(certified) == 1 and [count for count, _, _ in inside] == [0]
    # the random batch, the two worst cases, the worst run again, the search's constants and generations, and its worst signal
    assert len(simulated) > 5


def test_the_sensors_sample_ceiling_bounds_every_design_and_refuses_below_two():
    # Samples fall on the multiples of 1/rate within the mission: a design of mission time T takes at
    # most ⌊T·rate⌋ + 1, and T is at most the work table's run steps times dt.
    from designer.mission.limits import WORK
    from designer.mission.model import MissionError
    from designer.planning.heuristic import heuristic_design
    from designer.simulation.loop import sample_times

    for rate in (0.7, 3.0, 20.0, 333.0):
        m = mission(sensor__rate=rate)
        d = heuristic_design(m)
        assert sample_times(m, d).size <= int(d.mission_time * rate) + 1
    horizon = WORK["run"].most * mission().simulation.dt
    pipeline.sample_work(mission(sensor__rate=1.0 / horizon))  # exactly two multiples: 0 and the horizon
    with pytest.raises(MissionError, match=r"sensor\.rate: at most 1 measurement"):
        pipeline.sample_work(mission(sensor__rate=0.99 / horizon))


def _map_mission_file(tmp_path, goal: dict):
    """The paper's mission with ``design.objective: map`` (speed only: a few solves) and a prior, as a file."""
    import yaml

    from factories import paper_dict, with_overrides

    data = with_overrides(paper_dict(), {"design.objective": "map", "design.map_objective": {**goal, "vary": ["speed"]},
                                         "map.prior": {"length_scale": 1.0, "signal_variance": 1.0, "noise_variance": 0.0025}})
    path = tmp_path / "paper_map.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_designer_run_with_the_map_objective_runs_the_chosen_design_end_to_end(tmp_path, capsys, monkeypatch):
    import jsonschema

    from designer.mission.model import load_mission, parse_mission
    from designer.schemas import schema

    monkeypatch.setattr("designer.report.files.figures", lambda result, folder: None)  # drawn elsewhere: time
    path = _map_mission_file(tmp_path, {"time_budget": 8.0})
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--dpi", "30", "--quiet"]) == 0
    table = capsys.readouterr().out
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    jsonschema.validate(s, schema("summary"))
    mo, d = s["map_objective"], s["design"]
    assert (mo["measure"], mo["time_budget"], mo["target_std"], mo["vary"]) == ("mean", 8.0, None, ["speed"])
    chosen, first = mo["chosen"], mo["time_optimal"]
    assert chosen["speed_scale"] < 1.0 and chosen["mission_time"] <= 8.0 and chosen["mean_std"] < first["mean_std"]
    assert d["mission_time"] == pytest.approx(chosen["mission_time"], rel=1e-12) and d["cycles"] == chosen["cycles"]
    assert s["prediction"]["mean_std"] == pytest.approx(chosen["mean_std"], rel=1e-9)  # the run predicts what was chosen
    assert s["validation"]["passed"] and mo["evaluations"] == len(mo["candidates"]) >= 2
    # the provenance is the file's (objective: map, which searches again), not the chosen candidate's
    given = parse_mission(s["provenance"]["mission"], source=str(path), name="paper_map")
    assert given == load_mission(path) and given.design.objective == "map"
    assert "objective   map (time budget 8 s; mean std over the domain): speed ×" in table


def test_a_map_budget_below_the_least_time_is_refused_saying_the_least_time(tmp_path, capsys):
    path = _map_mission_file(tmp_path, {"time_budget": 3.0})
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "design.map_objective.time_budget: 3 s is below the mission time of the time-optimal design, 6.25" in err
    assert not (tmp_path / "run").exists()


def test_check_says_the_map_objective_multiplies_the_optimisers_work(tmp_path):
    from designer.mission.model import load_mission
    from designer.planning.mapdesign import MAX_EVALUATIONS

    m = load_mission(_map_mission_file(tmp_path, {"time_budget": 8.0}))
    line = pipeline.optimiser_line(m)
    assert line.endswith(f"; design.objective: map designs up to {MAX_EVALUATIONS} candidates, each one such search")
    assert line.startswith(pipeline.optimiser_line(mission()))


def test_make_design_refuses_a_map_design_whose_lines_are_not_the_files(monkeypatch):
    from types import SimpleNamespace

    from designer.mission.model import MissionError, parse_mission
    from designer.planning import mapdesign
    from factories import paper_dict, with_overrides

    mower = {"shape": "lawnmower", "spacing": 0.5,
             "over": {"shape": "polygon", "vertices": [[1.5, -1.0], [3.0, -1.0], [3.0, 1.0], [1.5, 1.0]]}}
    m = parse_mission(with_overrides(paper_dict(), {
        "path": mower, "design.objective": "map", "design.map_objective": {"time_budget": 10.0},
        "map.prior": {"length_scale": 1.0, "signal_variance": 1.0, "noise_variance": 0.0025}}), source="m.yaml")
    design = SimpleNamespace(certified=False)
    for spacing, refused in ((0.5, False), (0.75, True)):
        chosen = mapdesign.variant(m, mapdesign.Point(spacing, 0.0, 0.8, 0))
        monkeypatch.setattr(pipeline, "map_design", lambda mission, solve, chosen=chosen: SimpleNamespace(
            assessment=SimpleNamespace(mission=chosen, design=design)))
        if refused:
            with pytest.raises(MissionError, match="^m.yaml: design.objective: map chose other lines than path's"):
                pipeline.make_design(m)
        else:  # the file's lines, slower: the design is one of the file's mission
            assert pipeline.make_design(m) is design
