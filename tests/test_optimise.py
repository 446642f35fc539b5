"""The optimised design (designer.planning.optimise): the multi-phase NLP against closed forms, an independent
search, the heuristic, the phase-table validation and simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from designer.planning import optimise
from designer.planning.dwell import rates
from designer.planning.heuristic import heuristic_design
from designer.planning.optimise import optimised_design
from designer.planning.phases import KINDS, InfeasibleDesign
from designer.prove.validation import validate_design, validate_run
from designer.simulation.loop import simulate
from factories import paper_bound as certified_mission

PEAK_RATE = 15 / 8  # docs/design.md §3: max S′ of the smoother step, written here (never the code's constant)


def mission(**overrides):
    """The paper's mission under the paper's accounting (uncertified, eq. 24), with overrides."""
    return certified_mission(design__certified=False, **overrides)

# Hand-derived figures of problems/paper.yaml (docs/design.md §2, §6): λ_a = 5, λ_u = 2, c = ḡ²/(2λ_u)
# with ḡ = 0.06√3, V(0) = ½‖x(0) − x̂(0)‖² = 0.147078, dwell from V_l up to V_u 2.1472 s.
HEURISTIC_TIME = 7.2757
DWELL_FROM_V_L = 0.5 * math.log((0.2025 + 0.0027) / (1e-4 + 0.0027))


@pytest.fixture(scope="module")
def paper():
    return mission()


@pytest.fixture(scope="module")
def paper_design(paper):
    return optimised_design(paper)


def test_paper_numbers(paper):
    r = rates(paper)
    assert (r.lambda_a, r.lambda_u) == (5.0, 2.0)
    assert r.c == pytest.approx(0.0027)
    assert paper.V0 == pytest.approx(0.14708, abs=1e-5)
    assert r.dt_u_max(paper.V_l) == pytest.approx(DWELL_FROM_V_L) == pytest.approx(2.1472, abs=1e-4)
    assert heuristic_design(paper).mission_time == pytest.approx(HEURISTIC_TIME, abs=1e-4)


# --------------------------------------------------------------------------- the bars on the paper


def test_paper_exit_fixed_beats_heuristic_by_16_percent(paper, paper_design):
    h = heuristic_design(paper)
    assert paper_design.kind == "optimised" and paper_design.feasible
    assert paper_design.cycles == 2
    assert paper_design.mission_time <= 0.84 * h.mission_time


def test_paper_exit_free_beats_heuristic_by_30_percent(paper):
    m = mission(design__exit_level="free")
    d = optimised_design(m)
    assert d.mission_time <= 0.70 * heuristic_design(m).mission_time


def _relaxed_optimum(m, exit_level: str, starts: int = 40) -> float:
    """The least mission time of ANY 2-cycle design of the family on the concentric paper geometry,
    by a multi-start SLSQP over the durations and the arc split (independent of designer.planning.optimise).

    Distances are replaced by their least values (U1 ≥ R_p − R_g, U3 ≥ R_p − (R_g − depth), the
    first A ≥ R_g − |x̂(0)|, the second ≥ depth), so the value is a lower bound for the family."""
    r = rates(m)
    v, L = m.design.v_max, m.path.length
    depth = m.design.cushion_depth
    d_out, d_back = m.path.radius - m.gps.radius, m.path.radius - (m.gps.radius - depth)
    d_a = (m.gps.radius - float(np.linalg.norm(m.x_hat0[:2])), depth)
    lam_a, lam_u, c, V_l, V_u = r.lambda_a, r.lambda_u, r.c, m.V_l, m.V_u

    def levels(z):  # z = [TA0, U1, U2, U3 (cycle 0), TA1, U1, U2, U3 (cycle 1), δ0]
        out, V = [], m.V0
        for i in range(2):
            TA, TU = z[4 * i], z[4 * i + 1] + z[4 * i + 2] + z[4 * i + 3]
            V_exit = V * math.exp(-lam_a * TA)
            V_ret = (V_exit + c) * math.exp(lam_u * TU) - c
            out.append((V_exit, TU))
            V = V_ret
        return out

    def constraints(z):
        g = [z[8], L - z[8]]
        for i, arc in enumerate((z[8], L - z[8])):
            TA, U1, U2, U3 = z[4 * i: 4 * i + 4]
            g += [TA - PEAK_RATE * d_a[i] / v, U1 - PEAK_RATE * d_out / v, U2 - PEAK_RATE * arc / v, U3 - PEAK_RATE * d_back / v]
        for V_exit, TU in levels(z):
            start = V_l if exit_level == "fixed" else V_exit
            g.append(math.log((V_u + c) / (start + c)) / lam_u - TU)  # eq. (19)
            if exit_level != "free":
                g.append(math.log(V_l) - math.log(V_exit))  # eq. (18)
        return np.array(g)

    rng = np.random.default_rng(1)
    best = math.inf
    for _ in range(starts):
        z0 = np.concatenate([rng.uniform(0.2, 2.0, 8), [rng.uniform(0.0, L)]])
        res = minimize(lambda z: float(np.sum(z[:8])), z0, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": constraints}], bounds=[(1e-3, 10.0)] * 8 + [(0.0, L)],
                       options={"maxiter": 500, "ftol": 1e-12})
        if res.success and constraints(res.x).min() > -1e-8:
            best = min(best, float(res.fun))
    return best


@pytest.mark.parametrize("exit_level", ["fixed", "free"])
def test_paper_optimum_matches_independent_search(exit_level):
    m = mission(design__exit_level=exit_level)
    d = optimised_design(m)
    assert d.cycles == 2
    bound = _relaxed_optimum(m, exit_level)
    assert bound - 1e-6 <= d.mission_time <= 1.005 * bound


def test_paper_exit_fixed_hand_value(paper_design):
    # Last cycle at its full dwell, first cycle as fast as the speed allows (every U segment at
    # v_max, radial, cushion 0.9 m deep): T_U0 = 15/8·(2.9 + L − δ1)/10 with δ1 = 10(D − 15/8·0.29)/(15/8)…
    D, k = DWELL_FROM_V_L, PEAK_RATE / 10.0
    delta1 = (D - k * 2.9) / k
    TU0 = k * (2.9 + 4 * math.pi - delta1)
    V_back = (1e-4 + 0.0027) * math.exp(2 * TU0) - 0.0027
    expected = math.log(0.1470778389 / 1e-4) / 5 + TU0 + math.log(V_back / 1e-4) / 5 + D
    assert paper_design.mission_time == pytest.approx(expected, abs=1e-6)
    assert expected == pytest.approx(6.0725, abs=1e-4)


# --------------------------------------------------------------------------- closed form


def test_single_cycle_closed_form():
    """A small circle beside the disk: one cycle, every segment at v_max, durations by hand."""
    m = mission(path__center=[2.5, 0.0], path__radius=0.3)
    d = optimised_design(m)
    v = m.design.v_max
    d_out, arc, d_back = 2.2 - 1.0, 2 * math.pi * 0.3, 2.2 - (1.0 - 0.9)
    T_A = math.log(m.V0 / m.V_l) / 5.0
    expected = [T_A, PEAK_RATE * d_out / v, PEAK_RATE * arc / v, PEAK_RATE * d_back / v]
    assert d.cycles == 1
    assert [ph.duration for ph in d.phases] == pytest.approx(expected, abs=1e-6)
    assert d.mission_time == pytest.approx(sum(expected), abs=1e-6)
    assert d.phases[1].end == pytest.approx((2.2, 0.0), abs=1e-6)  # the path point nearest the disk
    assert [c["cycles"] for c in d.solver["candidates"]] == [1, 2]  # the bound, then its neighbour


# --------------------------------------------------------------------------- the phase table


VARIANTS = {
    "paper": {},
    "projected_points": {"design__free_points": False},
    "v_max_5": {"design__v_max": 5.0},
    "below_V_l": {"design__exit_level": "below_V_l"},
    "a_max_30": {"design__a_max": 30.0},
    "a_max_12": {"design__a_max": 12.0},  # binds on the arc too (its tangential δS″/T²)
    "u_max_20": {"design__u_max": 20.0},
    "u_max_6": {"design__u_max": 6.0},  # binds on the radial moves, where the sign of A x̄_d matters
    "time_energy": {"design__objective": "time_energy", "design__energy_weight": 0.05},
    "cushion_0.95": {"design__cushion_depth": 0.95},
}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_every_constraint_recomputed_from_the_table(name):
    m = mission(**VARIANTS[name])
    d = optimised_design(m)
    failed = [c for c in validate_design(m, d) if not c.passed]
    assert not failed, failed


def test_exit_free_passes_all_but_the_V_l_rule():
    # validate_design's dwell_a check demands V̄ ≤ V_l at every exit (the paper's rule), which an
    # exit level "free" design is allowed to break; every other check must hold.
    m = mission(design__exit_level="free")
    failed = {c.name for c in validate_design(m, optimised_design(m)) if not c.passed}
    assert failed <= {"dwell_a"}


def test_table_layout(paper, paper_design):
    d, gps, path = paper_design, paper.gps, paper.path
    assert [ph.kind for ph in d.phases] == list(KINDS) * d.cycles
    assert d.rest == tuple(paper.x_hat0[2:])
    assert d.phases[0].start == pytest.approx(paper.x_hat0[:2])
    for a, b in zip(d.phases, d.phases[1:]):
        assert b.t0 == a.t1 and b.start == a.end and b.V_start == a.V_end
    for ph in d.phases:
        assert all(type(v) is float for v in ph.start + ph.end)
        if ph.kind == "A":
            assert abs(float(gps.signed_distance(np.array(ph.end)))) < 1e-9
        if ph.kind == "U2":
            assert ph.start == pytest.approx(tuple(path.point(ph.arc_start)), abs=1e-9)
            assert ph.end == pytest.approx(tuple(path.point(ph.arc_start + ph.arc_length)), abs=1e-9)
        if ph.kind == "U3":
            assert -float(gps.signed_distance(np.array(ph.end))) >= paper.design.cushion_depth - 1e-8
    assert sum(ph.arc_length for ph in d.phases if ph.kind == "U2") == pytest.approx(path.length, abs=1e-8)
    # V̄ is the exact propagation from V(0) by eqs. (22), (24)
    r, V = rates(paper), paper.V0
    for ph in d.phases:
        V = r.decay(V, ph.duration) if ph.kind == "A" else r.growth(V, ph.duration)
        assert ph.V_end == pytest.approx(V, rel=1e-12)
    assert d.peak_speed <= paper.design.v_max * (1 + 1e-9)


def test_solver_report(paper_design):
    s = paper_design.solver
    assert s["status"] == "Solve_Succeeded"
    assert s["iterations"] > 0 and s["solve_time"] > 0 and s["constraint_violation"] < 1e-8
    rows = s["candidates"]
    assert [row["cycles"] for row in rows] == [2, 3]  # the least count, confirmed by its neighbour
    assert all({"cycles", "status", "mission_time"} <= row.keys() for row in rows)
    assert min(row["mission_time"] for row in rows) == pytest.approx(paper_design.mission_time)


def test_problem_is_built_once_per_count(paper):
    faster = paper.replace("design.v_max", 12.0)
    built, _ = optimise.problem(paper, optimise.plan(paper, 3))
    again, seconds = optimise.problem(faster, optimise.plan(faster, 3))
    assert again is built and seconds == 0.0  # v_max is a parameter: the same problem, not rebuilt
    assert optimise.problem(paper, optimise.plan(paper, 4))[0] is not built
    assert optimised_design(faster, cycles=3).mission_time < optimised_design(paper, cycles=3).mission_time


def test_energy_objective_trades_time_for_energy(paper):
    def energy(d):  # ∫‖ẋ̄_d‖² dt = 10/7 · d²/T per segment
        return sum(10 / 7 * ph.distance**2 / ph.duration for ph in d.phases)

    time_only = optimised_design(paper)
    m = mission(design__objective="time_energy", design__energy_weight=1.0)
    both = optimised_design(m)
    assert both.mission_time > time_only.mission_time + 1e-3
    assert energy(both) < energy(time_only) - 1e-3


# --------------------------------------------------------------------------- against the heuristic


@pytest.mark.parametrize("overrides", [{}, {"design__v_max": 8.5}, {"design__v_max": 20.0},
                                       {"design__cushion_depth": 0.95}, {"design__exit_level": "below_V_l"}])
def test_never_slower_than_a_feasible_heuristic(overrides):
    m = mission(**overrides)
    h = heuristic_design(m)
    assert h.feasible
    assert optimised_design(m).mission_time <= h.mission_time + 1e-9


# --------------------------------------------------------------------------- infeasible missions


@pytest.mark.parametrize(
    "overrides, cycles, message",
    [
        ({"design__v_max": 2.0}, None,
         r"v_max 2 m/s cannot carry the agent out to the path and back within the dwell bound 2\.147 s: "
         r"it needs at least 2\.642 m/s"),
        ({"design__v_max": 3.0}, 10, r"v_max 3 m/s .* it needs at least 3\.63 m/s .* with 10 cycles"),
        ({"design__a_max": 3.0}, None, r"a_max 3 m/s² cannot carry .* needs at least 9\.35\d m/s²"),
        ({"design__u_max": 0.1}, None, r"u_max 0\.1 cannot hold the reference at rest at x̂\(0\)"),
        # passes the cheap checks; IPOPT's last iterate names the group that could not be met
        ({"design__u_max": 1.1}, 3, r"3 cycles .* status \w+ and constraint group '\w+' violated by [0-9.e+-]+"),
    ],
)
def test_infeasible_missions_say_why(overrides, cycles, message):
    with pytest.raises(InfeasibleDesign, match=message):
        optimised_design(mission(**overrides), cycles=cycles)


# --------------------------------------------------------------------------- simulation


@pytest.mark.parametrize("disturbance", ["random", "worst_e1"])
def test_simulated_run_keeps_the_bound(paper, paper_design, disturbance):
    run = simulate(paper, paper_design, (0, 1), disturbance=disturbance, record=False)
    for k in range(len(run.seeds)):
        checks = {c.name: c for c in validate_run(paper, run, k)}
        assert checks["V_below_V_u"].passed and checks["stays_in_X_u"].passed


# --------------------------------------------------------------------------- certified designs


@pytest.fixture(scope="module")
def certified():
    m = certified_mission()
    return m, optimised_design(m)


def test_certified_design_is_certified_by_time_stepping(certified):
    # The NLP imposes the certified accounting at sampled points; designer.prove.certificate recomputes
    # it independently by stepping the reference at 1 ms: the bound must stay under V_u.
    from designer.prove.certificate import certify

    m, d = certified
    assert d.certified and d.feasible
    assert certify(m, d).margin >= 0.0
    assert all(c.passed for c in validate_design(m, d)), [c for c in validate_design(m, d) if not c.passed]


def test_certificate_costs_time_but_stays_below_the_heuristic(certified):
    m, d = certified
    uncertified = optimised_design(mission())
    assert uncertified.mission_time < d.mission_time < HEURISTIC_TIME


def test_certified_design_passes_the_worst_cases_in_simulation(certified):
    from designer.prove.validation import exit_levels

    m, d = certified
    for case in ("worst_e1", "outward"):
        run = simulate(m, d, [0], disturbance=case)
        failed = [c.name for c in validate_run(m, run, 0, exit_levels(m, d)) if not c.passed]
        assert not failed, (case, failed)


def test_uncertified_design_shows_the_early_exit_under_the_outward_push():
    # Segment A ends on the boundary: pushed outward, the real agent loses GPS before the planned
    # exit, and its stay in X_a falls short of (18) (docs/design.md §5's known weakness).
    m = mission()
    d = optimised_design(m)
    run = simulate(m, d, [0], disturbance="outward")
    checks = {c.name: c for c in validate_run(m, run)}
    assert not checks["stays_in_X_a"].passed
    first_exit = run.t[np.argmax(~run.gps[0])]
    assert first_exit < d.phases[0].t1


def test_a_pinned_count_above_the_optimum_passes_its_own_design_checks():
    # paper.yaml with design.cycles: 3 (its optimum has 2) parks a cycle as a hop whose U2 lasts the
    # least 1 ms at v_max; the solve's 1e-9 s left on that row was 3.2e-6 m/s over v_max, and the
    # design failed its own v_max check (builder.TIME_SLACK). Checked from the phase table here too.
    from designer.pipeline import assessed_design
    from designer.planning.phases import PEAK_RATE
    from factories import mission

    m = mission(design__cycles=3)
    a = assessed_design(m)
    assert a.design.cycles == 3
    assert [c.name for c in validate_design(a.mission, a.design, a.certificate) if not c.passed] == []
    peaks = [PEAK_RATE * (ph.arc_length if ph.kind == "U2" else np.linalg.norm(np.subtract(ph.end, ph.start))) / ph.duration
             for ph in a.design.phases if ph.kind != "A"]
    assert max(peaks) <= m.design.v_max
