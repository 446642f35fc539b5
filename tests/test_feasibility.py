"""The necessary bounds of designer/planning/feasibility.py: closed forms, and never above what a real design achieves."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from designer.campaign.compare import min_feasible_v_max
from designer.mission.model import load_mission
from designer.planning.feasibility import necessary_bounds, optimiser_bounds
from designer.planning.heuristic import heuristic_design
from designer.report.export import design_from_summary
from factories import ROOT, mission

MISSIONS = ["paper", "lawnmower_field", "pipeline_inspection", "urban_canyon", "underwater_thermal", "current_drift"]


def test_paper_closed_form():
    m = mission()
    nb = necessary_bounds(m)
    # Disk of radius 1 at the circle's centre, path radius 2, cushion depth 2√V_u = 0.9.
    assert nb.d_out == pytest.approx(1.0, rel=1e-15)
    assert nb.d_back == pytest.approx(1.9, rel=1e-15)
    # Sharp bound from r1 = 0 to √(2 V_u): r1(t) = ḡ (e^{μt} − 1)/μ with μ = 0.5, ḡ = 0.06√3.
    gbar, mu, r_u = 0.06 * math.sqrt(3), 0.5, math.sqrt(2 * 0.2025)
    dwell = math.log(1 + mu * r_u / gbar) / mu
    assert nb.dwell == pytest.approx(dwell, rel=1e-12)
    assert nb.v_max_any == pytest.approx(15 / 8 * 2.9 / dwell, rel=1e-12)
    assert nb.v_max_capped == pytest.approx(15 / 8 * (2.9 + 4 * math.pi / 100) / dwell, rel=1e-12)
    assert nb.problems(m) == []
    # The optimiser (exit_level fixed) counts from V_l: r1 from √(2 V_l), the sharp bound's closed form.
    opt = optimiser_bounds(m)
    r_l = math.sqrt(2 * 1e-4)
    dwell_l = math.log((r_u + gbar / mu) / (r_l + gbar / mu)) / mu
    assert opt.level == 1e-4 and opt.dwell == pytest.approx(dwell_l, rel=1e-12) and dwell_l < dwell
    assert opt.v_max_capped == pytest.approx(15 / 8 * (2.9 + 4 * math.pi / 100) / dwell_l, rel=1e-12)
    assert optimiser_bounds(mission(design__exit_level="free")).level == 0.0


def test_a_too_slow_mission_is_named_with_the_speed_it_needs():
    m = mission(design__v_max=1.5)
    (problem,) = necessary_bounds(m).problems(m)
    assert "design.v_max 1.5 m/s is too slow" in problem and "needs v_max ≥ 1.94 m/s" in problem


@pytest.mark.parametrize("name", MISSIONS)
def test_the_estimate_is_below_the_heuristics_least_v_max(name):
    m = load_mission(ROOT / "problems" / f"{name}.yaml")
    nb = necessary_bounds(m)
    least = min_feasible_v_max(m, "heuristic", max_cycles=10_000, tol=1e-3)
    assert nb.v_max_any <= least
    # ... and the estimate's ingredients hold on the heuristic design at that speed, segment by segment.
    d = heuristic_design(m.replace("design.v_max", least))
    assert d.feasible
    _assert_within_the_bounds(d, nb)


def _assert_within_the_bounds(design, nb):
    for cycle in range(design.cycles):
        ph = {p.kind: p for p in design.phases if p.cycle == cycle}
        assert ph["U1"].distance >= nb.d_out * (1 - 1e-9)
        assert ph["U3"].distance >= nb.d_back * (1 - 1e-9)
        assert ph["U1"].duration + ph["U2"].duration + ph["U3"].duration <= nb.dwell * (1 + 1e-9)


@pytest.mark.parametrize("name", MISSIONS)
def test_the_estimate_is_below_the_optimisers_least_v_max(name):
    """Against the committed comparisons (bisections of the optimiser, minutes each) and the
    committed optimised designs."""
    folder = ROOT / "results" / name
    m = load_mission(ROOT / "problems" / f"{name}.yaml")
    table = json.loads((folder / "compare.json").read_text())
    capped = optimiser_bounds(m.replace("design.max_cycles", table["max_cycles"]))
    assert capped.v_max_capped >= necessary_bounds(m.replace("design.max_cycles", table["max_cycles"])).v_max_capped
    for label in ("optimised", "optimised_uncertified"):
        if label in table and table[label].get("min_feasible_v_max") is not None:
            assert capped.v_max_capped <= table[label]["min_feasible_v_max"]
    summary = json.loads((folder / "summary.json").read_text())
    if summary["design"]["kind"] == "optimised":
        d = design_from_summary(summary, m)
        assert necessary_bounds(m).v_max_any <= d.peak_speed * (1 + 1e-6)
        _assert_within_the_bounds(d, necessary_bounds(m))


def test_the_path_clearance_is_a_lower_bound_off_the_closed_form():
    # A lawn-mower path by a box pad: sampled clearance minus half the spacing, never above the truth.
    m = load_mission(ROOT / "problems" / "lawnmower_field.yaml")
    nb = necessary_bounds(m)
    dense = float(np.min(m.gps.signed_distance(m.path.samples(400_001))))
    assert nb.d_out <= dense and nb.d_out >= dense - 1e-3


def test_a_max_bound_closed_form_for_both_designs():
    m = mission(design__a_max=3.0)
    nb = necessary_bounds(m)
    # Under a_max alone a straight segment over d takes ≥ √(10/√3 · d / a_max): U1 (1 m) + U3 (1.9 m) ≤ Δt_u.
    c = 10 / math.sqrt(3)
    assert nb.a_max_any == pytest.approx((math.sqrt(c * 1.0) + math.sqrt(c * 1.9)) ** 2 / nb.dwell**2, rel=1e-12)
    slow = mission(design__a_max=0.5 * nb.a_max_any)
    assert any("design.a_max" in p and "raise design.a_max" in p for p in necessary_bounds(slow).problems(slow))
    # the heuristic checks a_max too (tangential and normal), so the bound is necessary for it as well
    heuristic = mission(design__a_max=0.5 * nb.a_max_any, design__kind="heuristic")
    assert any("raise design.a_max" in p for p in necessary_bounds(heuristic).problems(heuristic))
    assert not heuristic_design(heuristic).feasible


def test_the_farthest_point_bound_is_the_trip_there_and_back_within_the_dwell():
    # paper.yaml: the circle of radius 2 about the disk of radius 1 is 1 m from it everywhere, so
    # the farthest point needs out 1 m and back 1 + 0.9 m: the round-trip bound itself.
    m = mission()
    nb = necessary_bounds(m)
    assert nb.d_far == pytest.approx(1.0, rel=1e-12)
    assert nb.v_max_far == pytest.approx(15 / 8 * (2 * 1.0 + 0.9) / nb.dwell, rel=1e-12)
    # The disk moved 4 m off the circle's centre: the nearest point is 4 − 2 − 1 = 1 m from it, as
    # before, the farthest 2 + 4 − 1 = 5 m, and the bound, 15/8 · (2 · 5 + 0.9) / Δt_u, binds; its
    # message names the point.
    far = mission(gps__center=[4.0, 0.0], initial__x=[4.1, 0.2, 0.0], initial__x_hat=[4.2, 0.3, 0.5], design__v_max=6.0)
    nb = necessary_bounds(far)
    assert nb.d_out == pytest.approx(1.0, rel=1e-9) and nb.d_far == pytest.approx(5.0, rel=1e-6)
    assert nb.v_max_far == pytest.approx(15 / 8 * 10.9 / nb.dwell, rel=1e-6) and nb.v_max_far > nb.v_max_capped
    assert nb.v_max_least == nb.v_max_far
    (problem,) = nb.problems(far)
    assert "cannot reach the path's farthest point (5 m from the GPS region)" in problem
    assert f"needs v_max ≥ {nb.v_max_far:.4g} m/s" in problem


def test_trip_time_closed_forms():
    from designer.planning.feasibility import trip_time

    assert trip_time(6.0, 3.0, None) == pytest.approx(2.0)
    # Long enough to cruise: accelerate to 3 m/s in 1.5 s (2.25 m), cruise 1.5 m, brake: 1.5 + 0.5 + 1.5 s.
    assert trip_time(6.0, 3.0, 2.0) == pytest.approx(6.0 / 3.0 + 3.0 / 2.0)
    # Too short to reach v_max: bang-bang, d = a (T/2)², T = 2√(d/a).
    assert trip_time(2.0, 3.0, 2.0) == pytest.approx(2.0)
    assert trip_time(4.5, 3.0, 2.0) == pytest.approx(3.0)  # both forms meet at d = v²/a


def test_free_junctions_weaken_the_necessary_bounds_by_the_smoother_steps_factor():
    rest, free = necessary_bounds(mission()), necessary_bounds(mission(design__junctions="free"))
    assert free.v_max_any == pytest.approx(rest.v_max_any * 8 / 15, rel=1e-12)
    assert free.v_max_capped == pytest.approx(rest.v_max_capped * 8 / 15, rel=1e-12)
    assert free.a_max_any == pytest.approx(4 * (rest.d_out + rest.d_back) / rest.dwell**2, rel=1e-12)
    assert free.a_max_any < rest.a_max_any
    assert free.v_max_far == pytest.approx(rest.v_max_far * 8 / 15, rel=1e-12) and free.v_max_far > 0
