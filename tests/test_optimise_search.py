"""The optimiser's cycle search, starts, options and progress (designer.optimise): the search
against brute force over pinned counts, an injected failure, warm against cold starts, no solve
ending at the iteration limit, and the mission file's design.cycles and design.solver_options."""

from __future__ import annotations

import logging
import math

import pytest

from designer.certificate import certify
from designer.dwell import rates
from designer.mission import MissionError, parse_mission
from designer.optimise import optimised_design
from designer.optimise.constraints import growth_law
from designer.optimise.search import _Search
from designer.phases import InfeasibleDesign
from factories import mission, paper_dict, with_overrides


def loop(R: float, certified: bool = True, **overrides):
    """A circle 1 m outside a GPS disk of radius R (the paper's agent): the certified optimum
    needs more cycles than the provable least count."""
    c = [(1.0 if certified else 0.5) - R, 0.3]
    return mission(design__certified=certified, gps__center=c, gps__radius=R, path__center=c, path__radius=R + 1.0,
                   field__domain=[[c[0] - R - 3, c[0] + R + 3], [-R - 3, R + 3]], **overrides)


# Module scope: one search and one brute force over the pinned counts (about 8 s together on a
# loaded machine), shared by the tests below.
@pytest.fixture(scope="module")
def small_loop():
    m = loop(9.0)
    searched = optimised_design(m)
    least = searched.solver["least_cycles"]
    pinned = {}
    for n in range(least, least + 5):
        try:
            pinned[n] = optimised_design(m, cycles=n).mission_time
        except InfeasibleDesign:
            pinned[n] = math.inf
    return m, searched, pinned


def test_search_finds_the_best_pinned_count(small_loop):
    m, searched, pinned = small_loop
    best = min(pinned, key=pinned.get)
    assert searched.cycles == best > searched.solver["least_cycles"]  # not simply the bound
    assert searched.mission_time == pytest.approx(pinned[best], rel=1e-6)


def test_every_solve_is_reported(small_loop):
    _, searched, _ = small_loop
    solves = searched.solver["solves"]
    assert len(solves) >= len(searched.solver["candidates"])
    for row in solves:
        assert {"cycles", "status", "iterations", "solve_time", "constraint_violation", "start"} <= row.keys()
    assert searched.solver["iteration_limit"] == sum(r["status"] == "Maximum_Iterations_Exceeded" for r in solves)


@pytest.mark.parametrize("offset", [0, 1])  # the least count (on the way up), the winner's upper neighbour
def test_an_injected_failure_does_not_stop_the_search(small_loop, offset):
    m, searched, pinned = small_loop
    broken = searched.solver["least_cycles"] if offset == 0 else searched.cycles + 1
    d = optimised_design(m, _fail_at=frozenset({broken}))
    assert d.cycles == searched.cycles
    assert d.mission_time == pytest.approx(searched.mission_time, rel=1e-6)
    failed = [r for r in d.solver["solves"] if r["cycles"] == broken and r["status"] == "Injected_Failure"]
    assert len(failed) >= 2  # retried (from another start, or with the other barrier update) before it was stepped over
    assert not any(c["feasible"] for c in d.solver["candidates"] if c["cycles"] == broken)


def test_warm_start_reaches_the_cold_optimum():
    m = loop(9.0)
    search = _Search(m, None)
    search.count(9)
    warm = search.count(10)
    assert warm.start == "from 9 cycles"
    cold = optimised_design(m, cycles=10)
    assert cold.solver["warm_start"] != "from 9 cycles"
    # The NLP is not convex: warm and cold starts may end in neighbouring local optima. Measured
    # gap 0.23 % here (sharp bound); the search's own target is 0.5 %.
    assert warm.mission_time == pytest.approx(cold.mission_time, rel=5e-3)


def test_no_certified_solve_ends_at_the_iteration_limit():
    m = loop(15.0)
    statuses = []
    for n in (12, 14, 16):
        try:
            d = optimised_design(m, cycles=n)
            statuses += [r["status"] for r in d.solver["solves"]]
        except InfeasibleDesign:
            statuses.append("infeasible")
    assert "Maximum_Iterations_Exceeded" not in statuses, statuses
    assert "infeasible" not in statuses


def test_paper_bars():
    # The continuous loop under the paper's bound, eq. (24): the optima of the paper's accounting
    # and of the certified one; the sharp bound gives a faster certified design.
    continuous = {"simulation__loop": "continuous"}
    paper = optimised_design(mission(dwell__bound="paper", **continuous))
    assert paper.mission_time == pytest.approx(6.5919, abs=1e-4)
    uncertified = mission(dwell__bound="paper", design__certified=False, **continuous)
    assert optimised_design(uncertified).mission_time == pytest.approx(6.0725, abs=1e-4)
    sharp = optimised_design(mission(**continuous))
    assert sharp.certified and sharp.mission_time < paper.mission_time - 0.1
    # The digital loop (the default) keeps the hold's allowance: the digital certificate passes,
    # it costs time over the continuous loop, and the sharp bound still beats eq. (24)'s optimum.
    m = mission()
    digital = optimised_design(m)
    assert certify(m, digital).margin >= 0.0
    assert sharp.mission_time < digital.mission_time < paper.mission_time


# --------------------------------------------------------------------------- the growth law


@pytest.mark.parametrize("T", [1e-3, 0.3, 2.0])
@pytest.mark.parametrize("V", [1e-6, 1e-4, 0.1])
def test_growth_law_is_eq_24(V, T):
    # The NLP's log form against eq. (24) written out: (V + c)·e^{λ_u T} − c, λ_u = 2, c = 0.0027.
    law = growth_law(rates(mission(dwell__bound="paper")))
    expected = (V + 0.0027) * math.exp(2.0 * T) - 0.0027
    assert math.exp(float(law.log_grown(math.log(V), T))) == pytest.approx(expected, rel=1e-12)
    assert float(law.log_q(math.log(V))) == pytest.approx(math.log(V))


@pytest.mark.parametrize("a", [0.0, -0.5, 0.3])  # drift A = a·I: μ(A) = a, zero, stable or not
@pytest.mark.parametrize("T", [1e-3, 0.3, 2.0])
def test_growth_law_is_the_sharp_bound(a, T):
    # The comparison lemma on r1 = √(2V) written out: r1(T) = e^{aT} r1 + ḡ(e^{aT} − 1)/a (ḡ T at a = 0).
    m = mission(dynamics__A=a)
    law = growth_law(rates(m))
    V, gbar = 1e-3, m.disturbance.gbar
    r1 = math.exp(a * T) * math.sqrt(2 * V) + (gbar * T if a == 0 else gbar * math.expm1(a * T) / a)
    assert float(law.log_grown(math.log(V), T)) == pytest.approx(math.log(r1), rel=1e-12)
    assert law.ell_of_log_q(law.log_q(math.log(V))) == pytest.approx(math.log(V))


# --------------------------------------------------------------------------- the mission file


def parse(**overrides):
    return parse_mission(with_overrides(paper_dict(), overrides), source="paper.yaml")


def test_design_cycles_pins_the_count():
    m = parse(**{"design.cycles": 4})
    assert m.design.cycles == 4
    d = optimised_design(m)
    assert d.cycles == 4 and [c["cycles"] for c in d.solver["candidates"]] == [4]


@pytest.mark.parametrize("value, message", [(0, "must be ≥ 1, got 0"), (2.5, "must be an integer"),
                                            ("many", "must be an integer")])
def test_bad_design_cycles_say_why(value, message):
    with pytest.raises(MissionError, match=f"paper.yaml: design.cycles: {message}"):
        parse(**{"design.cycles": value})


@pytest.mark.parametrize("value, message", [
    ([1, 2], "design.solver_options: must be a mapping of IPOPT option names to values, got a list"),
    ({"max_iter": [1]}, "design.solver_options: max_iter: must be a number, string or boolean"),
    ({1: 2}, "design.solver_options: option names must be strings"),
])
def test_bad_solver_options_say_why(value, message):
    with pytest.raises(MissionError, match=message):
        parse(**{"design.solver_options": value})


def test_solver_options_reach_ipopt():
    m = parse(**{"design.solver_options": {"max_iter": 2}, "design.certified": False, "dwell.bound": "paper"})
    assert dict(m.design.solver_options) == {"max_iter": 2}
    with pytest.raises(InfeasibleDesign, match="Maximum_Iterations_Exceeded"):
        optimised_design(m, cycles=2)
    # the Python call overrides the mission file
    assert optimised_design(m, cycles=2, solver_options={"max_iter": 400}).mission_time == pytest.approx(6.0725, abs=1e-4)


# --------------------------------------------------------------------------- progress


def test_one_progress_line_per_solve_and_quiet_silences_them(capsys, caplog):
    caplog.set_level(logging.INFO, logger="designer")  # the lines follow the designer logger (designer.progress)
    m = mission(design__certified=False)
    d = optimised_design(m, quiet_progress=False)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("optimise:")]
    solves = [line for line in lines if " it " in line]
    assert len(solves) == len(d.solver["solves"]) > 0
    assert all("cycles" in line and "mission" in line for line in solves)
    assert all("failed from every start" in line for line in lines if " it " not in line)
    optimised_design(m, quiet_progress=True)
    assert capsys.readouterr().err == ""



def test_a_path_too_far_for_v_max_is_hopeless():
    # problems/lawnmower_survey.yaml under eq. (24): 9.21 s outside GPS; its far sweep ends lie about
    # 21 m from the pad, so a stay there needs ≥ 15/8 · (2 · 21 + 2.83) / 9.21 ≈ 9.1 m/s.
    from designer.mission import load_mission
    from factories import ROOT

    m = load_mission(ROOT / "problems" / "lawnmower_survey.yaml")
    slow = m.replace("dwell.bound", "paper").replace("design.v_max", 5.0)
    with pytest.raises(InfeasibleDesign, match=r"v_max 5 m/s cannot reach the path's farthest point \(2\d\.\d+ m .* needs at least 9\.\d+ m/s"):
        optimised_design(slow)
