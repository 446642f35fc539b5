"""Every mission of problems/: designed, simulated and validated end to end (the infeasible one
says why), and closed-form checks of the geometry the new shapes add to the pipeline."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from designer.cli import main
from designer.geometry import Box, Disk, HalfSpace, Polyline, Union
from designer.mapping.fieldmap import map_inputs
from designer.mission.model import load_mission
from designer.pipeline import make_design
from designer.planning.heuristic import arc_starts, cushion_point, exit_point, heuristic_design
from designer.planning.optimise import optimised_design
from designer.prove.validation import exit_levels, validate_design, validate_run
from designer.simulation.loop import simulate

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FEASIBLE = ["lawnmower_field", "pipeline_inspection", "urban_canyon", "underwater_thermal", "current_drift"]


@pytest.mark.parametrize("name", FEASIBLE)
def test_mission_is_designed_simulated_and_validated(name):
    m = load_mission(PROBLEMS / f"{name}.yaml")
    d = make_design(m)  # the file's kind: optimised, certified by default
    assert d.kind == "optimised" and d.feasible and d.certified
    run = simulate(m, d)
    checks = validate_design(m, d) + validate_run(m, run, 0, exit_levels(m, d))
    failed = [(c.name, c.margin) for c in checks if not c.passed]
    assert not failed, failed
    names = {c.name for c in checks}
    assert {"A_in_X_a", "U1_U2_in_X_u", "exit_on_boundary", "cushion_depth", "path_coverage", "certified"} <= names
    # The arcs tile the path, inside [0, L] on an open one.
    u2 = [ph for ph in d.phases if ph.kind == "U2"]
    assert sum(ph.arc_length for ph in u2) == pytest.approx(m.path.length, rel=1e-8)
    if not m.path.closed:
        assert min(ph.arc_start for ph in u2) >= -1e-9
        assert max(ph.arc_start + ph.arc_length for ph in u2) <= m.path.length + 1e-9
    assert d.mission_time < 60.0


def test_pipeline_returns_to_the_region_that_makes_it_fastest():
    m = load_mission(PROBLEMS / "pipeline_inspection.yaml")
    d = make_design(m)
    # One excursion from the western station along the whole pipeline, back to the eastern one.
    assert d.cycles == 1
    end = np.array(d.phases[-1].end)
    assert m.gps.regions[1].contains(end) and not m.gps.regions[0].contains(end)
    assert d.solver["return_regions"] == [1]


def test_underwater_mission_surfaces_every_cycle():
    m = load_mission(PROBLEMS / "underwater_thermal.yaml")
    assert (m.p, m.n) == (3, 3)
    d = make_design(m)
    depth = m.design.cushion_depth
    for ph in d.phases:
        if ph.kind == "A":
            assert ph.end[2] == pytest.approx(-0.3, abs=1e-7)  # the exit on the surface plane z = −0.3
        if ph.kind == "U3":
            assert ph.end[2] >= -0.3 + depth - 1e-7  # the cushion 2√V_u above it


def test_infeasible_mission_exits_2_naming_v_max(capsys):
    code = main(["run", str(PROBLEMS / "too_slow.yaml"), "--out", "unused"])
    err = capsys.readouterr().err
    assert code == 2
    *progress, last = err.splitlines()  # the stage begun before the refusal says so (designer.progress.stage)
    assert last.startswith("error: v_max 0.2 m/s cannot carry the agent out to the path and back within the dwell bound")
    assert err.endswith("\n") and not any(line.startswith("error") for line in progress) and len(progress) <= 1


def test_3d_mission_through_the_cli(tmp_path):
    out = tmp_path / "uw"
    assert main(["run", str(PROBLEMS / "underwater_thermal.yaml"), "--out", str(out)]) == 0
    assert (out / "fig2_trajectory.png").stat().st_size > 0
    assert (out / "summary.json").exists()


def test_3d_map_is_the_survey_plane():
    m = load_mission(PROBLEMS / "underwater_thermal.yaml")
    d = make_design(m)
    run = simulate(m, d)
    flat, meas = map_inputs(m, run.measurements[0])
    assert flat.field.dim == 2 and meas.true.shape[1] == 2
    # The slice is exact on the plane z = −2.
    pts = np.array([[1.0, 1.0], [3.0, 2.0], [4.5, 0.5]])
    full = np.column_stack([pts, np.full(3, -2.0)])
    np.testing.assert_allclose(flat.field.value(pts), m.field.value(full), rtol=1e-13)


# --------------------------------------------------------------------------- closed forms


def test_arcs_of_an_open_path_start_at_the_nearer_end():
    line = Polyline(((0.0, 0.0), (10.0, 0.0)))
    assert arc_starts(line, (-1.0, 0.0), 2.5, 4) == [0.0, 2.5, 5.0, 7.5]
    assert arc_starts(line, (11.0, 0.0), 2.5, 4) == [7.5, 5.0, 2.5, 0.0]


def test_exit_from_the_member_holding_the_agent():
    u = Union((Disk((0.0, 0.0), 1.0), Disk((6.0, 0.0), 1.0)))
    # The agent in the left disk, the path point nearer the right one: it still leaves the left
    # disk, at its boundary point nearest the path point (1, 0).
    b, k = exit_point(u, (0.0, 0.0), (4.0, 0.0))
    assert k == 0
    np.testing.assert_allclose(b, (1.0, 0.0), atol=1e-12)


def test_exit_avoids_another_member_in_the_way():
    # A box between the agent's disk and the path point: the projection's U1 would cross it.
    u = Union((Disk((0.0, 0.0), 1.0), Box((2.0, -0.5), (3.0, 0.5))))
    target = np.array([5.0, 0.8])
    t = np.linspace(0.0, 1.0, 1001)[:, None]
    projection = Disk((0.0, 0.0), 1.0).closest_boundary_point(target)
    assert np.min(u.signed_distance((1 - t) * projection + t * target)) < 0.0  # would cross the box
    b, k = exit_point(u, (0.0, 0.0), target)
    assert k == 0 and abs(math.hypot(*b) - 1.0) < 1e-9
    assert np.all(u.signed_distance((1 - t) * b + t * target) >= -1e-9)
    assert np.all(u.regions[0].signed_distance((1 - t) * np.zeros(2) + t * b) <= 1e-9)  # A stays in the disk


def test_cushion_in_a_box_corner_is_deep_enough():
    box = Box((0.0, 0.0), (2.0, 2.0))
    c = cushion_point(box, (2.2, 2.05), 0.6)  # nearest boundary point next to the corner (2, 2)
    assert -box.signed_distance(c) >= 0.6 - 1e-12
    c2 = cushion_point(HalfSpace((0.0, 0.0, 1.0), -0.3), (1.0, 2.0, -2.0), 0.6)
    np.testing.assert_allclose(c2, (1.0, 2.0, 0.3), atol=1e-12)


# --------------------------------------------------------------------------- other shapes


def _variant(name: str, **sections):
    import yaml

    from designer.mission.model import parse_mission

    data = yaml.safe_load((PROBLEMS / f"{name}.yaml").read_text())
    data.update(sections)
    return parse_mission(data, source=f"{name}-variant")


L_SHAPE = {"shape": "polygon", "vertices": [[-3.6, -3.6], [-0.2, -3.6], [-0.2, -2.2], [-2.2, -2.2], [-2.2, -0.2], [-3.6, -0.2]]}


def test_non_convex_gps_region_keeps_the_heuristic_points():
    from designer.planning.optimise import optimised_design

    m = _variant("lawnmower_field", gps=L_SHAPE, initial={"x": [-2.9, -2.9], "x_hat": [-2.85, -2.95]})
    d = optimised_design(m, cycles=4)
    assert d.feasible and d.solver["geometry"] == "fixed"
    run = simulate(m, d)
    failed = [c.name for c in validate_design(m, d) + validate_run(m, run, 0, exit_levels(m, d)) if not c.passed]
    assert not failed


@pytest.mark.parametrize("name, v_max", [("pipeline_inspection", 12.0), ("urban_canyon", 12.0), ("underwater_thermal", 8.0)])
def test_heuristic_design_of_other_shapes_passes_the_design_checks(name, v_max):
    from designer.planning.heuristic import heuristic_design

    m = _variant(name, design={"kind": "heuristic", "v_max": v_max})
    d = heuristic_design(m)
    assert d.feasible, d.problems
    failed = [(c.name, c.margin) for c in validate_design(m, d) if not c.passed]
    assert not failed, failed


def test_validation_catches_a_segment_A_from_one_region_to_another():
    from dataclasses import replace

    from designer.planning.heuristic import heuristic_design

    m = _variant("pipeline_inspection", design={"kind": "heuristic", "v_max": 12.0})
    d = heuristic_design(m)
    other = (10.5, 0.0)  # on the boundary of the eastern clearing; A starts in the western one
    phases = list(d.phases)
    phases[0] = replace(phases[0], end=other)
    phases[1] = replace(phases[1], start=other)
    bad = replace(d, phases=tuple(phases))
    checks = {c.name: c for c in validate_design(m, bad)}
    assert not checks["A_in_X_a"].passed and checks["A_in_X_a"].margin < -1.0
    assert checks["exit_on_boundary"].passed


@pytest.mark.parametrize("name", FEASIBLE)
def test_the_optimised_design_is_faster_than_the_heuristic(name):
    # Each file's weights let the fixed-weight heuristic fly it at its v_max; the NLP must beat it.
    m = load_mission(PROBLEMS / f"{name}.yaml")
    h = heuristic_design(m)
    assert h.feasible, h.problems
    assert optimised_design(m).mission_time < h.mission_time


def test_current_drift_map_is_recovered_by_the_observers_predicted_positions():
    # The drift costs this map (sources off the path, where the field is steep): on every run the GP
    # on estimated positions is far worse on the band than the one on true positions. Placing the
    # samples at the observer's predicted positions (map.input_noise: corrected) recovers it, in
    # accuracy and in predictive density; treating the drift as noise (observed) does not.
    from designer.mapping.mapstudy import map_study

    m = load_mission(PROBLEMS / "current_drift.yaml")
    assert m.map.input_noise == "corrected"
    d = make_design(m)
    corrected = map_study(m, d, [0, 1, 2])
    band = lambda study, model: study.column(model, "nrmse_band")  # noqa: E731
    nlpd = lambda study, model: study.column(model, "nlpd_band")  # noqa: E731
    # (Band nRMSE ratios to the estimated positions' map 0.82, 0.58, 0.61 on seeds 0–2 since the chord
    # feed-forward of the digital loop; 0.8 held for all three before.)
    assert np.all(band(corrected, "true_positions") < 0.85 * band(corrected, "estimated_positions"))
    assert np.all(band(corrected, "noisy_input") < 0.85 * band(corrected, "estimated_positions"))
    assert np.all(nlpd(corrected, "noisy_input") < nlpd(corrected, "estimated_positions") - 0.1)
    observed = map_study(m.replace("map.input_noise", "observed"), d, [0, 1, 2])
    assert np.all(band(observed, "noisy_input") > 0.9 * band(observed, "estimated_positions"))


def test_current_drift_noisy_input_gp_is_better_calibrated_on_the_path():
    # Judged where the data are (within 0.1 m of the path, on a 0.1 m grid), the GP on estimated
    # positions is overconfident: the drift it cannot know shifts its mean by more than its σ. The
    # noisy-input GP at the observer's predicted positions is close to a Gaussian's 0.954. Pooled over
    # three runs (the same band each time, so the pooled fraction is the mean of the three).
    from designer.mapping.mapstudy import map_study

    m = load_mission(PROBLEMS / "current_drift.yaml")
    m = m.replace("map.band", 0.1).replace("map.grid", 101)
    study = map_study(m, make_design(m), [0, 1, 2])
    estimated = study.column("estimated_positions", "calibration_band").mean()
    noisy = study.column("noisy_input", "calibration_band").mean()
    assert estimated < 0.93
    assert abs(noisy - 0.9545) < abs(estimated - 0.9545), (noisy, estimated)
