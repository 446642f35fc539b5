"""The NLP of a cycle count (designer/planning/optimise/builder.py): its cache, the layout and
bounds of its decision vector, its constraint groups, the parameters' order, the tiling rows and
what evaluate() returns — each against the plan and the mission computed by hand."""

import math

import casadi as ca
import numpy as np
import pytest

from designer.planning.optimise.builder import RHO_MAX, T_MIN, TIME_SLACK, PARAMS, problem
from designer.planning.optimise.constraints import EPS_M, MARGIN
from designer.planning.optimise.guesses import Start, constructed, pack, parameters, resampled
from designer.planning.optimise.hold import allowance
from designer.planning.optimise.plan import plan
from designer.planning.phases import PEAK_RATE
from factories import mission

UNCERTIFIED = ("T_A", "T_U1", "T_U2", "T_U3", "s", "delta", "log_V_exit", "log_V_return", "exit_arc", "cushion")
CERTIFIED = ("T_A", "T_U1", "T_U2", "T_U3", "s", "delta", "log_V_exit", "log_V_return", "rho_certain",
             "log_V_certain", "exit_arc", "cushion")


def corridor(**overrides):
    """A straight open path from (0, 0) to (10, 0) between two GPS disks of radius 1 at (−2, 0) and
    (12, 0); the agent starts in the eastern one, so the arcs are swept from the path's end."""
    return mission(gps={"shape": "union", "regions": [{"shape": "disk", "center": [-2.0, 0.0], "radius": 1.0},
                                                      {"shape": "disk", "center": [12.0, 0.0], "radius": 1.0}]},
                   path={"shape": "polyline", "points": [[0.0, 0.0], [10.0, 0.0]], "closed": False},
                   initial__x=[12.0, 0.05, 0.0], initial__x_hat=[12.0, 0.1, 0.0],
                   field__domain=[[-4.0, 14.0], [-3.0, 3.0]], bounds__V_u=0.04, **overrides)


def _g(prob, x, pv):
    return np.array(ca.Function("g", [prob.x, prob.p], [prob.g])(x, pv)).ravel()


def test_a_count_is_built_once_and_cached():
    m = mission(bounds__V_l=1.7e-4)  # a structure no other test builds
    geo = plan(m, 3)
    first, seconds = problem(m, geo)
    assert seconds > 0.0 and seconds == first.build_time
    again, seconds = problem(m, geo)
    assert again is first and seconds == 0.0
    # The limits are parameters: a faster mission reuses the problem; another V_l is another NLP.
    assert problem(mission(bounds__V_l=1.7e-4, design__v_max=3.0), geo) == (first, 0.0)
    assert problem(mission(bounds__V_l=1.8e-4), geo)[0] is not first


@pytest.mark.parametrize("certified, names", [(True, CERTIFIED), (False, UNCERTIFIED)])
def test_variable_layout_cycle_by_cycle(certified, names):
    m = mission(design__certified=certified)
    N = 3
    prob, _ = problem(m, plan(m, N))
    sizes = {name: 2 if name == "cushion" else 1 for name in names}
    per_cycle = sum(sizes.values())
    assert list(prob.variables) == list(names)
    assert prob.x.numel() == N * per_cycle == prob.lbx.size == prob.ubx.size
    at = 0
    for i in range(N):  # cycle i's variables form one block, in the layout's order
        for name in names:
            n = sizes[name]
            assert prob.variables[name][i * n: (i + 1) * n].tolist() == list(range(at, at + n)), (i, name)
            at += n
    lo, hi = math.log(m.V_l) - 30.0, math.log(m.V_u) + 5.0
    for name in ("T_A", "T_U1", "T_U2", "T_U3"):
        assert np.all(prob.lbx[prob.variables[name]] == T_MIN) and np.all(prob.ubx[prob.variables[name]] == math.inf)
    for name in ("log_V_exit", "log_V_return") + (("log_V_certain",) if certified else ()):
        assert np.allclose(prob.lbx[prob.variables[name]], lo) and np.allclose(prob.ubx[prob.variables[name]], hi)
    assert np.all(prob.lbx[prob.variables["delta"]] == 0.0)
    for name in ("s", "exit_arc", "cushion"):  # a closed path: the arcs may start anywhere
        assert np.all(prob.lbx[prob.variables[name]] == -math.inf) and np.all(prob.ubx[prob.variables[name]] == math.inf)
    if certified:
        assert np.all(prob.lbx[prob.variables["rho_certain"]] == 0.0)
        assert np.all(prob.ubx[prob.variables["rho_certain"]] == RHO_MAX)


def test_open_and_fixed_plans_bound_the_arcs():
    m = corridor()
    prob, _ = problem(m, plan(m, 2))
    assert np.all(prob.lbx[prob.variables["s"]] == 0.0) and np.all(prob.ubx[prob.variables["s"]] == 10.0)
    m = corridor(design__free_points=False)
    geo = plan(m, 2)
    prob, _ = problem(m, geo)
    assert geo.kind == "fixed" and "cushion" not in prob.variables and "exit_arc" not in prob.variables
    s, d = prob.variables["s"], prob.variables["delta"]
    assert prob.lbx[s].tolist() == prob.ubx[s].tolist() == list(geo.starts) == [5.0, 0.0]
    assert prob.lbx[d].tolist() == prob.ubx[d].tolist() == [5.0, 5.0]


@pytest.mark.parametrize("factory", [mission, lambda: mission(design__certified=False), corridor])
def test_groups_partition_the_constraint_vector(factory):
    m = factory()
    prob, _ = problem(m, plan(m, 3))
    ng = prob.g.numel()
    rows = np.concatenate(list(prob.groups.values()))
    assert np.array_equal(np.sort(rows), np.arange(ng))  # every row in exactly one group
    assert prob.lbg.size == prob.ubg.size == ng and np.all(prob.lbg <= prob.ubg)
    assert set(prob.units) == set(prob.groups)
    # The groups of each cycle repeat (all cycles of the paper's disk are of one kind); the
    # tiling adds N − 1 contiguity rows and one coverage row.
    assert prob.groups["arc_contiguous"].size == 2 and prob.groups["arc_coverage"].size == 1
    assert prob.groups["V_decay"].size == prob.groups["V_growth"].size == 3
    for name, ix in prob.groups.items():  # one bound per group
        assert np.unique(prob.lbg[ix]).size == 1 and np.unique(prob.ubg[ix]).size == 1, name


def test_rows_in_seconds_end_below_their_limit_by_more_than_a_solves_violation():
    # A solve may leave a row 1e-9 s (constr_viol_tol) over its bound; on a U2 of T_MIN = 1 ms at
    # its v_max that was a peak speed 1e-6 of v_max over v_max (validation allows 1e-7): found on paper.yaml
    # with design.cycles: 3. Every row in seconds ends TIME_SLACK below 0, the others at their limit.
    from designer.planning.optimise.solve import FEASIBLE_VIOLATION, IPOPT_OPTIONS

    m = mission(design__a_max=40.0, design__u_max=30.0)
    prob, _ = problem(m, plan(m, 3))
    seconds = [name for name, unit in prob.units.items() if unit == "s"]
    assert {"v_max_U2", "a_max_U2", "u_max", "dwell_a"} <= set(seconds)
    for name, ix in prob.groups.items():
        assert np.all(prob.ubg[ix] == (-TIME_SLACK if prob.units[name] == "s" else prob.ubg[ix][0])), name
    # what a solve may leave over a row, and what a solution called feasible may: neither crosses 0
    assert TIME_SLACK >= 10 * IPOPT_OPTIONS["constr_viol_tol"] and TIME_SLACK >= FEASIBLE_VIOLATION


def test_parameters_enter_in_PARAMS_order():
    # The v_max rows are 15/8 (1 + margin) d / v_max − T, the cushion rows (R − depth) − ‖c‖:
    # evaluated with guesses.parameters, they read v_max and the cushion depth from their places.
    m = mission(design__v_max=7.0, design__cushion_depth=0.95)
    hold = allowance(m)
    prob, _ = problem(m, plan(m, 3))
    x = pack(m, prob, constructed(m, prob.plan, hold), hold)
    pv = parameters(m, hold)
    assert pv[PARAMS.index("v_max")] == 7.0 and pv[PARAMS.index("cushion_depth")] == 0.95
    g = _g(prob, x, pv)
    delta, T_U2 = x[prob.variables["delta"]], x[prob.variables["T_U2"]]
    assert np.allclose(g[prob.groups["v_max_U2"]], PEAK_RATE * (1 + MARGIN) * delta / 7.0 - T_U2, atol=1e-12)
    cushions = x[prob.variables["cushion"]].reshape(-1, 2)
    smoothed = np.sqrt(np.sum(cushions**2, axis=1) + EPS_M**2)  # the NLP's norm, smoothed at 0
    assert np.allclose(g[prob.groups["cushion_depth"]], (1.0 - 0.95) - smoothed, atol=1e-12)
    swapped = pv.copy()
    swapped[PARAMS.index("v_max")] = 3.5
    assert np.allclose(_g(prob, x, swapped)[prob.groups["v_max_U2"]], PEAK_RATE * (1 + MARGIN) * delta / 3.5 - T_U2)


@pytest.mark.parametrize("factory", [mission, corridor])
def test_tiling_rows_vanish_on_a_tiling_start(factory):
    m = factory()
    hold = allowance(m)
    for N in (2, 4):
        prob, _ = problem(m, plan(m, N))
        tiling = np.concatenate([prob.groups["arc_contiguous"], prob.groups["arc_coverage"]])
        assert np.all(prob.lbg[tiling] == 0.0) and np.all(prob.ubg[tiling] == 0.0)
        built = constructed(m, prob.plan, hold)
        for start in (built, resampled(constructed(m, plan(m, N + 1), hold), plan(m, N), m.path.length, "resampled")):
            x = pack(m, prob, start, hold)
            assert np.allclose(_g(prob, x, parameters(m, hold))[tiling], 0.0, atol=1e-12)
        # An arc 0.1 m longer leaves the path short of covered by as much; an arc moved by 0.1 m
        # leaves a gap (or overlap) of as much.
        longer = Start(built.durations, built.starts, built.deltas + np.r_[0.1, np.zeros(N - 1)], built.exits,
                       built.cushions, "longer")
        g = _g(prob, pack(m, prob, longer, hold), parameters(m, hold))
        assert g[prob.groups["arc_coverage"]] == pytest.approx([0.1])
        moved = Start(built.durations, built.starts + np.r_[0.0, 0.1, np.zeros(N - 2)], built.deltas, built.exits,
                      built.cushions, "moved")
        g = _g(prob, pack(m, prob, moved, hold), parameters(m, hold))
        assert np.abs(g[prob.groups["arc_contiguous"]]).max() == pytest.approx(0.1)
        assert g[prob.groups["arc_coverage"]] == pytest.approx([0.0], abs=1e-12)


def test_evaluate_returns_the_points_of_the_cycles():
    m = mission()
    hold = allowance(m)
    prob, _ = problem(m, plan(m, 3))
    x = pack(m, prob, constructed(m, prob.plan, hold), hold)
    x = x + np.random.default_rng(2).uniform(-0.05, 0.05, x.size)  # anywhere, not only at the start
    out = prob.evaluate(x=x, p=parameters(m, hold))
    s, delta = x[prob.variables["s"]], x[prob.variables["delta"]]
    theta = x[prob.variables["exit_arc"]] / 1.0  # arc length on the unit circle
    assert np.allclose(np.array(out["exit"]).T, np.column_stack([np.cos(theta), np.sin(theta)]))
    assert np.allclose(np.array(out["cushion"]).T, x[prob.variables["cushion"]].reshape(-1, 2))
    # The path: the circle of radius 2 about the origin, by arc length from its +x point.
    assert np.allclose(np.array(out["q"]).T, 2.0 * np.column_stack([np.cos(s / 2), np.sin(s / 2)]))
    assert np.allclose(np.array(out["r"]).T, 2.0 * np.column_stack([np.cos((s + delta) / 2), np.sin((s + delta) / 2)]))
    durations = sum(x[prob.variables[k]].sum() for k in ("T_A", "T_U1", "T_U2", "T_U3"))
    assert float(out["mission_time"]) == pytest.approx(durations)
