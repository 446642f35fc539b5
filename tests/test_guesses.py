"""Start points of the NLP (designer/planning/optimise/guesses.py): a packed start satisfies its
problem's linkage and certified-depth rows (evaluated through the assembled problem's g), with
each ρ* the largest on its grid; resampling keeps the first cycle and tiles the path; the least
segment and arc times against their closed forms; a phase table round-trips."""

import math

import casadi as ca
import numpy as np
import pytest

from designer.planning.dwell import rates
from designer.planning.heuristic import heuristic_design
from designer.planning.optimise.builder import RHO_MAX, T_MIN, PARAMS, problem
from designer.planning.optimise.guesses import (Start, arc_time, constructed, from_design, pack, parameters,
                                                 resampled, segment_time, without)
from designer.planning.optimise.hold import allowance
from designer.planning.optimise.plan import Plan, plan
from factories import mission

LINKAGE = ("V_decay", "V_tail", "V_growth")

MISSIONS = {
    "certified_digital": lambda: mission(),
    "certified_continuous": lambda: mission(simulation__loop="continuous"),
    "uncertified": lambda: mission(design__certified=False),
}


def _rows(m, N, start=None):
    """(problem, packed x, g at x, parameters) for ``N`` cycles from ``start`` (default: constructed)."""
    hold = allowance(m)
    prob, _ = problem(m, plan(m, N))
    start = start or constructed(m, prob.plan, hold)
    x = pack(m, prob, start, hold)
    pv = parameters(m, hold)
    g = np.array(ca.Function("g", [prob.x, prob.p], [prob.g])(x, pv)).ravel()
    return prob, x, g, pv


@pytest.mark.parametrize("name", sorted(MISSIONS))
@pytest.mark.parametrize("N", [2, 3])
def test_packed_constructed_start_satisfies_linkage_and_depth_rows(name, N):
    m = MISSIONS[name]()
    prob, x, g, _ = _rows(m, N)
    present = [k for k in LINKAGE if k in prob.groups]
    assert present == (list(LINKAGE) if m.design.certified else ["V_decay", "V_growth"])
    for group in present:
        # Inequalities ≥ 0 that the packing meets with equality: ℓ carried exactly along its durations.
        assert np.allclose(g[prob.groups[group]], 0.0, atol=1e-12), group
    if m.design.certified:
        assert g[prob.groups["certified_depth"]].min() >= 0.0
    within = (g >= prob.lbg - 1e-12) & (g <= prob.ubg + 1e-12)
    for group in [*present, "certified_depth"] if m.design.certified else present:
        assert within[prob.groups[group]].all(), group
    assert np.all((x >= prob.lbx) & (x <= prob.ubx))


@pytest.mark.parametrize("name", ["certified_digital", "certified_continuous"])
def test_each_rho_is_the_largest_the_geometry_certifies(name):
    m = MISSIONS[name]()
    prob, x, g, pv = _rows(m, 3)
    g_of = ca.Function("g", [prob.x, prob.p], [prob.g])
    step = RHO_MAX / 256  # the grid of guesses._certain_fraction
    for ix in prob.variables["rho_certain"]:
        assert 0.0 < x[ix] < RHO_MAX  # the paper's disk certifies part of A, not all of it
        bumped = x.copy()
        bumped[ix] += step
        depth = np.array(g_of(bumped, pv)).ravel()[prob.groups["certified_depth"]]
        assert depth.min() < 0.0  # one grid step further is not certified


def test_packing_carries_ell_along_any_durations():
    # Durations far from any optimum: the linkage rows still hold, only the dwell rows may not.
    m = mission(design__certified=False)
    hold = allowance(m)
    geo = plan(m, 3)
    base = constructed(m, geo, hold)
    rng = np.random.default_rng(5)
    durations = base.durations * rng.uniform(0.5, 3.0, base.durations.shape)
    start = Start(durations, base.starts, base.deltas, base.exits, base.cushions, "random")
    prob, x, g, _ = _rows(m, 3, start)
    for group in ("V_decay", "V_growth"):
        assert np.allclose(g[prob.groups[group]], 0.0, atol=1e-12), group
    assert np.allclose(x[prob.variables["T_A"]], durations[:, 0])
    # ℓ by hand: ln V(0), falling at λ_a over A (eq. 22), then grown over the three U segments.
    r = rates(m)
    ell = math.log(m.V0)
    for i in range(3):
        ell_exit = ell - r.lambda_a * durations[i, 0]
        assert x[prob.variables["log_V_exit"][i]] == pytest.approx(ell_exit, abs=1e-12)
        ell = math.log(float(r.growth(math.exp(ell_exit), durations[i, 1:].sum())))
        assert x[prob.variables["log_V_return"][i]] == pytest.approx(ell, abs=1e-12)


def test_parameters_follow_PARAMS_order():
    m = mission(design__a_max=25.0, design__energy_weight=0.4)
    hold = allowance(m)
    pv = parameters(m, hold)
    expected = {"v_max": 10.0, "a_max": 25.0, "u_max": 1.0, "energy_weight": 0.4,
                "cushion_depth": m.design.cushion_depth, "hold_e2": hold.e2, "hold_V": 0.5 * hold.e2**2,
                "coverage_weight": 0.0}
    assert pv.tolist() == pytest.approx([expected[name] for name in PARAMS])
    expected["coverage_weight"] = 3.5
    assert parameters(m, hold, 3.5).tolist() == pytest.approx([expected[name] for name in PARAMS])
    assert hold.e2 > 0  # a digital loop with a_max keeps an a-priori allowance


def _start(M, length=12.0, reverse=False):
    rng = np.random.default_rng(M)
    deltas = rng.uniform(0.5, 1.5, M)
    deltas *= length / deltas.sum()
    starts = (length - np.cumsum(deltas)) if reverse else np.concatenate([[0.0], np.cumsum(deltas[:-1])])
    return Start(rng.uniform(0.1, 1.0, (M, 4)), starts, deltas, rng.normal(size=(M, 2)), rng.normal(size=(M, 2)), "old")


def _plan(N, length=12.0):
    """A plan of N equal arcs of a 2-D path (only the fields resampled reads are meaningful)."""
    rng = np.random.default_rng(100 + N)
    delta = length / N
    points = lambda: tuple(tuple(p) for p in rng.normal(size=(N, 2)))  # noqa: E731
    return Plan("disk", (0,) * N, (-1,) * N, (0,) * N, False, tuple(delta * np.arange(N)), delta, points(), points())


@pytest.mark.parametrize("M, N", [(3, 5), (5, 3), (4, 4), (1, 3), (4, 1)])
@pytest.mark.parametrize("reverse", [False, True])
def test_resampled_keeps_the_first_cycle_and_tiles_the_path(M, N, reverse):
    old = _start(M, reverse=reverse)
    new = resampled(old, _plan(N), 12.0, "resampled")
    assert new.cycles == N and new.source == "resampled"
    assert new.deltas.sum() == pytest.approx(12.0)
    assert np.all(new.durations >= T_MIN)
    if reverse and M > 1:  # swept from the end down: the top of the first arc kept
        assert np.allclose(new.starts[:-1], new.starts[1:] + new.deltas[1:])
        assert new.starts[0] + new.deltas[0] == pytest.approx(old.starts[0] + old.deltas[0])
        assert new.starts[-1] == pytest.approx(0.0)
    else:
        assert np.allclose(new.starts[1:], new.starts[:-1] + new.deltas[:-1])
        assert new.starts[0] == old.starts[0]
    # The first cycle: its A, U1, U3, exit and cushion, and U2 at its own speed.
    assert np.array_equal(new.durations[0, [0, 1, 3]], np.maximum(old.durations[0, [0, 1, 3]], T_MIN))
    assert np.array_equal(new.exits[0], old.exits[0]) and np.array_equal(new.cushions[0], old.cushions[0])
    rate = old.durations[0, 2] / old.deltas[0]
    assert new.durations[0, 2] == pytest.approx(max(rate * new.deltas[0], T_MIN))
    if M == N:
        assert np.array_equal(new.durations, old.durations) and np.array_equal(new.deltas, old.deltas)


def test_resampled_from_a_short_count_takes_the_plans_arcs_and_points():
    # An elastic solve's short count covers 9 of 12 m: its points lie along its own arcs, not the
    # plan's, so the new count keeps only its durations (interpolated) and U2's speed.
    old = _start(3, length=9.0)
    geo = _plan(5)
    new = resampled(old, geo, 12.0, "from 3 cycles")
    assert np.array_equal(new.starts, geo.starts) and np.allclose(new.deltas, 12.0 / 5)
    assert np.array_equal(new.exits, np.array(geo.exits)) and np.array_equal(new.cushions, np.array(geo.cushions))
    assert np.array_equal(new.durations[0, [0, 1, 3]], old.durations[0, [0, 1, 3]])
    assert new.durations[0, 2] == pytest.approx(old.durations[0, 2] / old.deltas[0] * new.deltas[0])


def test_segment_time_closed_forms():
    m = mission(design__v_max=4.0)
    assert segment_time(3.0, m) == pytest.approx(15 / 8 * 3.0 / 4.0)
    slow = mission(design__v_max=4.0, design__a_max=2.0)
    accel = math.sqrt(10 / math.sqrt(3) * 3.0 / 2.0)  # 4.16 s > 1.41 s: the acceleration binds
    assert segment_time(3.0, slow) == pytest.approx(accel)
    assert segment_time(0.01, slow) == pytest.approx(max(15 / 8 * 0.01 / 4.0, math.sqrt(10 / math.sqrt(3) * 0.01 / 2.0)))
    fast = mission(design__v_max=0.5, design__a_max=100.0)
    assert segment_time(3.0, fast) == pytest.approx(15 / 8 * 3.0 / 0.5)  # the speed binds


def test_arc_time_against_a_dense_maximum_on_the_circle():
    m = mission(design__v_max=4.0)
    assert arc_time(2.0, m) == pytest.approx(15 / 8 * 2.0 / 4.0)
    a_max, kappa, delta = 3.0, 1.0 / 2.0, 2.0  # the paper's path: a circle of radius 2 m
    slow = mission(design__v_max=4.0, design__a_max=a_max)
    rho = np.linspace(0.0, 1.0, 20001)
    S1 = 30 * rho**2 * (1 - rho) ** 2
    S2 = 60 * rho * (1 - rho) * (1 - 2 * rho)
    dense = np.max(((delta * S2) ** 2 + kappa**2 * (delta * S1) ** 4) ** 0.25) / math.sqrt(a_max)
    assert dense > 15 / 8 * delta / 4.0  # the acceleration binds
    assert arc_time(delta, slow) == pytest.approx(dense, rel=1e-3)


def test_from_design_round_trips_the_heuristics_table():
    m = mission()
    d = heuristic_design(m)
    start = from_design(d, "heuristic")
    assert start.cycles == d.cycles and start.source == "heuristic"
    for kind, col in zip(("A", "U1", "U2", "U3"), range(4)):
        assert start.durations[:, col].tolist() == [ph.duration for ph in d.phases if ph.kind == kind]
    assert start.durations.sum() == pytest.approx(d.mission_time)
    assert np.allclose(start.starts + start.deltas, [ph.arc_start + ph.arc_length for ph in d.phases if ph.kind == "U2"])
    # Packed into the problem of its count, the NLP's own mission time is the table's.
    hold = allowance(m)
    prob, _ = problem(m, plan(m, d.cycles))
    x = pack(m, prob, start, hold)
    assert float(prob.evaluate(x=x, p=parameters(m, hold))["mission_time"]) == pytest.approx(d.mission_time)
    assert np.allclose(np.array(prob.evaluate(x=x, p=parameters(m, hold))["exit"]).T, start.exits)


def test_without_drops_the_named_cycles_and_keeps_the_rest_as_they_are():
    rng = np.random.default_rng(3)
    N = 5
    start = Start(rng.uniform(0.1, 1.0, (N, 4)), np.arange(N) * 2.0, np.array([2.0, 1e-11, 2.0, 2.0, 2.0]),
                  rng.normal(size=(N, 2)), rng.normal(size=(N, 2)), "solution")
    out = without(start, [1], "rebuilt")
    kept = [0, 2, 3, 4]
    assert out.cycles == 4 and out.source == "rebuilt"
    for name in ("durations", "starts", "deltas", "exits", "cushions"):
        assert np.array_equal(getattr(out, name), getattr(start, name)[kept])
    assert out.deltas.sum() == 8.0  # the arcs kept, the hop's 1e-11 m gone


def test_the_geometry_of_an_A_is_its_sampled_depth_in_a_disk():
    # A from the centre of a disk of radius 2 m to 1 m east: at every candidate ρ* and sample σ the
    # point is S(ρ*σ) m east of the centre, so its depth is 2 − S(ρ*σ) (the disk's own distance).
    from designer.geometry import Disk
    from designer.planning.optimise.constraints import CERTIFY_SIGMA
    from designer.planning.optimise.guesses import RHO_GRID, stay
    from designer.planning.trajectory import smoother_step

    a = stay(Disk((0.0, 0.0), 2.0), (0.0, 0.0), (1.0, 0.0))
    expected = 2.0 - smoother_step(RHO_GRID[:, None] * CERTIFY_SIGMA[None, :])
    assert a.distance == 1.0 and a.depth.shape == expected.shape
    assert np.allclose(a.depth, expected, atol=1e-12)
    assert RHO_GRID[0] == 0.0 and RHO_GRID[-1] == RHO_MAX and len(RHO_GRID) == 257
