"""Heuristic against optimised (designer.campaign.compare): speed limits by bisection and the comparison dict."""

from __future__ import annotations

import math
import re

import pytest

from designer.campaign.compare import compare, min_feasible_v_max
from designer.planning.optimise import Cover
from designer.planning.phases import InfeasibleDesign
from factories import mission, paper_bound

PEAK_RATE = 15 / 8  # docs/design.md §3: max S′ of the smoother step, written out (not imported from the code)

DWELL_FROM_V_L = 0.5 * math.log((0.2025 + 0.0027) / (1e-4 + 0.0027))  # paper.yaml under eq. (24), s
SHARP_FROM_V_L = 2.0 * math.log((math.sqrt(0.405) + 0.06 * math.sqrt(3) / 0.5) / (math.sqrt(2e-4) + 0.06 * math.sqrt(3) / 0.5))  # §2b


@pytest.fixture(scope="module")
def paper():
    """paper.yaml under the paper's bound, eq. (24), whose numbers these tests check."""
    return paper_bound()


def test_sharp_bound_lowers_the_heuristic_limit():
    # Under the sharp bound (the default) U3 gets 0.2 · 2.6716 s: 15/8 · 1.9 / 0.5343 = 6.667 m/s.
    expected = PEAK_RATE * 1.9 / (0.2 * SHARP_FROM_V_L)
    assert round(SHARP_FROM_V_L, 4) == 2.6716
    assert min_feasible_v_max(mission(), "heuristic") == pytest.approx(expected, rel=2e-3)


def test_heuristic_min_v_max_is_the_U3_limit(paper):
    # The heuristic gives U3 a fifth of the dwell from V_l for the 1.9 m back to the cushion, so
    # it needs v_max ≥ 15/8 · 1.9 / (0.2 · 2.1472) = 8.296 m/s (every other segment needs less).
    expected = PEAK_RATE * 1.9 / (0.2 * DWELL_FROM_V_L)
    assert min_feasible_v_max(paper, "heuristic") == pytest.approx(expected, rel=2e-3)


def test_optimised_min_v_max_is_the_round_trip_limit(paper):
    # Under the paper's accounting, with 20 cycles each follows L/20 of the path, out 1 m and back
    # 1.9 m within the dwell from V_l: 15/8 · (2.9 + 4π/20) / 2.1472 = 3.081 m/s.
    expected = PEAK_RATE * (2.9 + 4 * math.pi / 20) / DWELL_FROM_V_L
    uncertified = paper_bound(design__certified=False)
    v_opt = min_feasible_v_max(uncertified, "optimised", max_cycles=20, tol=1e-3)
    assert v_opt == pytest.approx(expected, rel=2e-3)
    assert v_opt <= 0.5 * min_feasible_v_max(paper, "heuristic")
    # The certificate counts the tail of A as outside GPS: its limit lies above, within a few %
    # for the continuous loop (3.113 m/s measured with this optimiser); the digital loop's hold
    # allowance (designer.planning.optimise.hold) asks for more again (3.52 m/s measured).
    continuous = paper_bound(simulation__loop="continuous")
    v_cert = min_feasible_v_max(continuous, "optimised", max_cycles=20, tol=1e-3)
    assert v_opt * (1 - 1e-3) <= v_cert <= 1.03 * expected
    assert min_feasible_v_max(paper, "optimised", max_cycles=20, tol=1e-3) >= v_cert * (1 - 1e-3)


def test_min_v_max_rejects_unknown_kind(paper):
    with pytest.raises(ValueError, match="kind must be one of heuristic, optimised"):
        min_feasible_v_max(paper, "greedy")


def test_compare_reports_every_design(paper):
    seen = []

    def map_metrics(m, design, run):
        seen.append((design.kind, design.certified))
        return {"samples": len(run.measurements[0].t)}

    assert paper.design.certified  # paper.yaml asks for the optimised design, certified by default
    result = compare(paper, seeds=(0,), max_cycles=5, tol=1e-2, map_metrics=map_metrics)  # 5: the rows, not the limits
    assert seen == [("heuristic", False), ("heuristic", False), ("optimised", True), ("optimised", False), ("optimised", True)]
    # paper_bound() asks for eq. (24): the last row is the optimum under the sharp bound, faster.
    sharp = result["optimised_sharp_bound"]
    assert result["dwell_bound"] == "paper" and sharp["certified_margin"] >= 0
    assert sharp["mission_time"] < result["optimised"]["mission_time"]
    h, o, u = result["heuristic"], result["optimised"], result["optimised_uncertified"]
    best = result["heuristic_best"]  # the heuristic with the fastest weights of the simplex (designer.campaign.weights)
    assert best["mission_time"] <= h["mission_time"] + 1e-9 and h["weights"] == [0.2, 0.6, 0.2]
    assert o["mission_time"] <= best["mission_time"]
    keys = {"mission_time", "cycles", "peak_speed", "min_feasible_v_max", "worst_V_ratio",
            "dwell_a_margin", "dwell_u_margin", "certified_margin", "passed", "failed_checks", "map"}
    assert keys <= h.keys() and keys <= o.keys() and keys <= u.keys()
    assert h["mission_time"] == pytest.approx(7.2757, abs=1e-4)
    assert result["ratio"] == pytest.approx(o["mission_time"] / h["mission_time"])
    # The uncertified optimum meets the bar of 0.84 × the heuristic; the certificate costs time.
    assert u["mission_time"] <= 0.84 * h["mission_time"] < o["mission_time"] < h["mission_time"]
    assert o["min_feasible_v_max"] < h["min_feasible_v_max"]
    assert o["certified_margin"] >= 0 > u["certified_margin"]
    for entry in (h, o, u):
        assert entry["worst_V_ratio"] < 1.0
        assert entry["dwell_a_margin"] > -1e-7 and entry["dwell_u_margin"] > -1e-7
        assert entry["passed"] == (not entry["failed_checks"])
    # Uncertified designs may fail one check only: the real agent leaves X_a before the planned
    # exit (docs/design.md §5), so a real stay in X_a can fall short of (18). The certified one passes.
    for entry in (h, u):
        assert all(name.startswith("stays_in_X_a") for name in entry["failed_checks"])
    assert o["passed"]


def test_an_infeasible_heuristic_is_reported_with_the_v_max_it_needs():
    # At 6 m/s the paper's weights leave U3 0.2 · 2.1472 s for 1.9 m: it needs 8.296 m/s.
    from designer.campaign.compare import markdown

    m = paper_bound(design__v_max=6.0)
    table = compare(m, seeds=(0,), max_cycles=5, tol=1e-2, map_metrics=None)
    h = table["heuristic"]
    assert "cycle 0 U3, 1.9 m in" in h["error"] and not h["passed"]
    assert h["min_feasible_v_max"] == pytest.approx(PEAK_RATE * 1.9 / (0.2 * DWELL_FROM_V_L), rel=1e-2)
    assert table["optimised"]["passed"]
    text = markdown(table)
    assert "infeasible at the mission's v_max" in text and "needs v_max ≥ 8.296" in text


def test_a_speed_no_design_reaches_stops_at_designers_limit(paper, monkeypatch):
    # Doubling v_max from 10 m/s stops at the limit on design.v_max (10⁴ m/s), not past it.
    import designer.campaign.compare as compare

    tried = []
    monkeypatch.setattr(compare._Speeds, "__call__", lambda self, v: tried.append(v) and False)
    with pytest.raises(InfeasibleDesign, match=r"heuristic design infeasible with ≤ 100 cycles for every v_max up to 10000 m/s"):
        min_feasible_v_max(paper, "heuristic")
    assert tried == [10.0 * 2**k for k in range(10)] + [10000.0]


def test_the_speed_estimate_is_where_the_coverage_line_meets_the_path(paper):
    # Two short speeds on the line C(v) = 5 v − 3 (m): the path's 4π m are covered at (4π + 3)/5;
    # the probe lies 0.4 tol · hi below that after a feasible step, above it after a short one.
    from designer.campaign.compare import _Speeds

    speeds = _Speeds(paper, "optimised", 20)
    speeds.short = {2.0: 7.0, 2.5: 9.5}
    root = (4 * math.pi + 3) / 5
    assert speeds.estimate(2.5, 4.0, 1e-3, True) == pytest.approx(root - 0.4e-3 * 4.0)
    assert speeds.estimate(2.5, 4.0, 1e-3, False) == pytest.approx(root + 0.4e-3 * 4.0)
    assert speeds.estimate(3.2, 4.0, 1e-3, True) is None  # outside the bracket: bisect
    speeds.short = {2.0: 7.0}  # one short speed: its coverage scaled with the speed
    assert speeds.estimate(1.9, 4.0, 1e-3, False) == pytest.approx(2.0 * 4 * math.pi / 7.0 + 0.4e-3 * 4.0)


def test_the_bisections_start_keeps_its_speed_rows_strictly(paper):
    # The optimum at 10 m/s has active speed rows; slowed to 8 m/s as the v_max bisection starts
    # its next speed, every speed row holds with the margin (at v_max exactly, rounding left them
    # 1e-8 over the feasibility tolerance and IPOPT wandered away from an otherwise feasible start).
    from dataclasses import replace

    import casadi as ca
    import numpy as np

    from designer.planning.optimise import optimised_design
    from designer.planning.optimise.builder import TIME_SLACK, problem
    from designer.planning.optimise.guesses import from_design, pack, parameters
    from designer.planning.optimise.hold import allowance
    from designer.planning.optimise.plan import plan
    from designer.planning.optimise.search import SLOWED_MARGIN, _slowed
    from designer.planning.optimise.solve import FEASIBLE_VIOLATION

    fast = optimised_design(paper, quiet_progress=True)
    slow = paper.replace("design.v_max", 8.0)
    prob, _ = problem(slow, plan(slow, fast.cycles))
    hold = allowance(slow)
    rows = np.concatenate([prob.groups[k] for k in prob.groups if k.startswith("v_max_")])
    g = ca.Function("g", [prob.x, prob.p], [prob.g])

    def least_slack(start):
        return float((prob.ubg[rows] - np.array(g(pack(slow, prob, start, hold), parameters(slow, hold))).ravel()[rows]).min())

    start = _slowed(from_design(fast, "given design"), fast.peak_speed / 8.0)
    exact = replace(start, durations=start.durations / (1.0 + SLOWED_MARGIN))  # peak speed at v_max exactly
    assert rows.size and np.isfinite(prob.ubg[rows]).all()
    assert least_slack(start) > 10 * FEASIBLE_VIOLATION
    # the optimum's speed rows were active: at v_max exactly a row is at its limit 0, which is
    # TIME_SLACK over the NLP's bound (builder.TIME_SLACK)
    assert abs(least_slack(exact) + TIME_SLACK) < 0.1 * least_slack(start)


def test_markdown_shows_an_error_quoting_user_strings_as_text():
    from designer.campaign.compare import markdown

    inject = "<script>alert(1)</script> | [x](javascript:alert(1)) **b**"
    table = {"heuristic": {"passed": False, "error": f"InfeasibleDesign: {inject}; more", "failed_checks": []},
             "optimised": {"passed": True, "mission_time": 6.0}}
    text = markdown(table)
    assert "<script" not in text and not re.search(r"(?<!\\)\]\(", text) and "**b**" not in text  # no link
    assert "heuristic: &lt;script&gt;alert(1)&lt;/script&gt; \\| \\[x\\](javascript:alert(1)) \\*\\*b\\*\\*." in text


def test_markdown_says_none_found_where_the_search_found_no_speed():
    # paper_lagged's heuristic: no feasible speed, NaN in memory and null once read back from compare.json
    from designer.campaign.compare import markdown

    for missing in (math.nan, None):
        table = {"heuristic": {"passed": False, "error": "InfeasibleDesign: a_max", "failed_checks": [],
                               "min_feasible_v_max": missing},
                 "optimised": {"passed": True, "mission_time": 6.0, "min_feasible_v_max": 2.262}}
        row = next(line for line in markdown(table).splitlines() if line.startswith("| least feasible v_max"))
        assert row.endswith("| none found | 2.262 |") and "nan" not in row


class _Fake:
    """A feasible design of ``cycles`` cycles as the least-v_max search sees one."""

    def __init__(self, cycles: int):
        self.cycles, self.feasible, self.peak_speed = cycles, True, 1.0


def _edge_at(edge: float, calls: list, cycles: int = 20, iterations: int = 50, capped: bool = False):
    """designer.planning.optimise.coverage of a mission whose every count covers the path from
    ``edge`` m/s up (covering 60 % of it below, in ``iterations`` iterations, ``capped`` or not),
    recording (v_max, count, warm's count, max_iter)."""

    def coverage(m, count, warm=None, first_only=False):
        calls.append((m.design.v_max, count, None if warm is None else warm.cycles, dict(m.design.solver_options).get("max_iter")))
        if m.design.v_max >= edge:
            return Cover(_Fake(count), m.path.length, iterations)
        return Cover(None, 0.6 * m.path.length, iterations, capped)

    return coverage


def test_the_bracket_reads_as_what_it_proved():
    from designer.campaign.compare import Bracket, bracket_line

    b = Bracket(2.41, 2.38, 2.12, probes=5, warm=4)
    assert b.line() == "feasible at 2.41 m/s, no design found at 2.38 m/s; the necessary bound is 2.12 m/s"
    assert Bracket(2.2, math.nan, 2.19).line() == "feasible at 2.2 m/s, nothing tried below it; the necessary bound is 2.19 m/s"
    assert Bracket(math.nan, math.nan, 2.19).line() == "no design found; the necessary bound is 2.19 m/s"
    assert bracket_line(b.row()) == b.line() + " (5 speeds tested, 4 solved from a neighbouring speed's design)"
    assert b.row()["no_design_found"] == 2.38 and Bracket(2.2, math.nan, 2.19).row()["no_design_found"] is None
    # A speed whose solves ran out of iterations proved nothing: the bracket says so, not "no design".
    u = Bracket(2.41, 2.38, 2.12, probes=5, warm=4, undecided=1000)
    assert u.line() == "feasible at 2.41 m/s, undecided at 2.38 m/s after 1000 iterations; the necessary bound is 2.12 m/s"
    assert u.row()["no_design_found"] is None and u.row()["undecided"] == 2.38 and u.row()["undecided_iterations"] == 1000
    assert bracket_line(u.row()).startswith(u.line() + " (5 speeds tested")
    old = {k: v for k, v in b.row().items() if not k.startswith("undecided")}  # a compare.json from before
    assert bracket_line(old) == bracket_line(b.row())


def test_the_search_stops_after_its_hopeless_speeds_and_states_the_bracket(paper, monkeypatch):
    import designer.campaign.compare as compare

    calls = []
    monkeypatch.setattr(compare, "coverage", _edge_at(3.5, calls))
    start = _Fake(3)  # the design compare made at the mission's 10 m/s, 3 cycles
    b = compare.least_v_max(paper, "optimised", max_cycles=20, tol=1e-4, hopeless=3, start=start)
    necessary = compare.optimiser_bounds(paper.replace("design.max_cycles", 20)).v_max_least
    assert b.necessary == necessary and b.hopeless
    assert 3.5 <= b.feasible and necessary <= b.infeasible < 3.5
    failed = [v for v, *_ in calls if v < 3.5]
    assert len({*failed}) == 3  # three speeds without a design, then it stops (1e-4 was far off)
    assert 10.0 not in [v for v, *_ in calls]  # the mission's own speed: known feasible from its design
    # Each speed first asks the count of the last feasible design (3 cycles, from that design),
    # then, short there (60 % covered), the count its coverage per cycle asks for (5), then the
    # largest count; every solve capped at SOLVE_ITERATIONS iterations (50 are used each, within
    # the speed's budget).
    assert calls[0] == (calls[0][0], 3, 3, compare.SOLVE_ITERATIONS)
    assert all(it == compare.SOLVE_ITERATIONS for *_, it in calls)
    shorts = [c for c in calls if c[0] < 3.5]
    assert [c[1] for c in shorts] == [3, 5, 20] * 3
    assert b.probes == len({v for v, *_ in calls}) and b.warm == sum(1 for _, n, w, _ in calls if w == n)


def test_without_the_bound_the_search_narrows_to_its_tolerance(paper, monkeypatch):
    import designer.campaign.compare as compare

    calls = []
    monkeypatch.setattr(compare, "coverage", _edge_at(3.5, calls))
    assert compare.min_feasible_v_max(paper, "optimised", max_cycles=20, tol=1e-4) == pytest.approx(3.5, rel=1e-4)
    assert len({v for v, *_ in calls if v < 3.5}) > 3


def test_no_weights_are_searched_below_the_necessary_bounds(monkeypatch):
    # problems/too_slow.yaml: 0.2 m/s, below what any design needs (1.57 m/s): the 171 heuristic
    # designs of the simplex (97 s on a loaded machine) cannot find feasible weights, so none is made.
    import designer.campaign.compare as compare
    from designer.mission.model import load_mission
    from factories import ROOT

    def never(*args, **kwargs):
        raise AssertionError("best_weights called below the necessary bounds")

    monkeypatch.setattr(compare, "best_weights", never)
    slow = load_mission(ROOT / "problems" / "too_slow.yaml")
    assert compare.necessary_bounds(slow).problems(slow)
    assert [label for label, *_ in compare._variants(slow)] == ["heuristic", "optimised", "optimised_uncertified",
                                                                 "optimised_paper_bound"]


def test_the_speeds_doubled_to_a_feasible_one_start_the_bracket_without_counting_as_hopeless(paper, monkeypatch):
    # From 1 m/s (below the edge at 3.5 m/s) the mission's speed is doubled to 4 m/s, and the two
    # speeds without a design on the way do not count towards the bound of 2: it holds inside the bracket.
    import designer.campaign.compare as compare

    calls = []
    monkeypatch.setattr(compare, "coverage", _edge_at(3.5, calls))
    slow = paper.replace("design.v_max", 1.0)
    b = compare.least_v_max(slow, "optimised", max_cycles=20, tol=1e-4, hopeless=2)
    doubled = [1.0, 2.0, 4.0]
    assert [v for v, *_ in calls][:3] == doubled
    assert 3.5 <= b.feasible < 4.0 and 3.08 < b.infeasible < 3.5
    inside = {v for v, *_ in calls if v < 3.5} - set(doubled)
    assert 1 <= len(inside) <= 2 and (b.hopeless or b.feasible - b.infeasible <= 1e-4 * b.feasible)


def test_the_count_a_short_solve_asks_for_is_its_coverage_per_cycle_scaled_to_the_path():
    from designer.campaign.compare import more_cycles

    assert more_cycles(3, 6.0, 10.0) == 5  # 2 m per cycle: 5 cycles for 10 m
    assert more_cycles(3, 7.5, 10.0) == 4  # 2.5 m per cycle: exactly 4 (no rounding up past it)
    assert more_cycles(3, 9.99, 10.0) == 4  # never the same count again
    assert more_cycles(4, 0.0, 10.0) > 10**9  # nothing covered: no count is asked for but the largest


def test_a_speed_whose_short_count_asks_for_a_few_more_cycles_never_solves_the_largest(paper, monkeypatch):
    # Below 3.5 m/s every count of 5 cycles or more covers the path; 3 cycles cover 60 % of it.
    import designer.campaign.compare as compare

    calls = []

    def coverage(m, count, warm=None, first_only=False):
        calls.append((m.design.v_max, count, first_only))
        covers = count >= 5 or m.design.v_max >= 3.5
        return Cover(_Fake(count), m.path.length, 10) if covers else Cover(None, 0.6 * m.path.length, 10)

    monkeypatch.setattr(compare, "coverage", coverage)
    step = compare._Speeds(paper, "optimised", 20)
    step.warm = _Fake(3)
    assert step(3.0)
    assert calls == [(3.0, 3, True), (3.0, 5, False)] and step.warm.cycles == 5  # 3 from its design only


def test_a_speed_whose_solves_reach_their_iteration_limit_is_undecided_not_infeasible(paper, monkeypatch):
    # Below 3.5 m/s every solve ends at its iteration limit: the bracket's lower end is undecided,
    # with the iterations spent there, and compare.json says so.
    import designer.campaign.compare as compare

    calls = []
    monkeypatch.setattr(compare, "coverage", _edge_at(3.5, calls, iterations=compare.SOLVE_ITERATIONS, capped=True))
    b = compare.least_v_max(paper, "optimised", max_cycles=20, tol=1e-4, hopeless=3, start=_Fake(3))
    assert 3.5 <= b.feasible and b.infeasible < 3.5
    spent = compare.SOLVE_ITERATIONS * sum(v == b.infeasible for v, *_ in calls)  # each call reports that many used
    assert b.undecided == spent > 0 and f"undecided at {b.infeasible:.4g} m/s after {spent} iterations" in b.line()
    assert b.row()["no_design_found"] is None and b.row()["undecided"] == b.infeasible


def test_a_speeds_solves_share_its_iteration_budget(paper, monkeypatch):
    # Each solve of a speed may use SOLVE_ITERATIONS, and all of them together SPEED_ITERATIONS:
    # a speed that spent its budget asks no more counts, and is undecided.
    import designer.campaign.compare as compare

    calls = []
    used = compare.SOLVE_ITERATIONS
    monkeypatch.setattr(compare, "coverage", _edge_at(3.5, calls, iterations=used, capped=False))
    monkeypatch.setattr(compare, "SPEED_ITERATIONS", used + used // 2)
    step = compare._Speeds(paper, "optimised", 20)
    step.warm = _Fake(3)
    assert not step(3.0)
    assert [(n, it) for _, n, _, it in calls] == [(3, used), (5, used // 2)]  # the rest of the budget; no 20 cycles
    assert step.undecided == {3.0: 2 * used}
    # A speed whose solves ended without a design within its budget is no design, not undecided.
    calls.clear()
    monkeypatch.setattr(compare, "SPEED_ITERATIONS", 10 * used)
    assert not step(3.1) and 3.1 not in step.undecided and [n for _, n, *_ in calls] == [3, 5, 20]


def test_a_probe_that_needs_more_than_a_hundred_iterations_certifies_its_speed():
    # problems/paper_lagged.yaml at 6.01 m/s from the design of its own 10 m/s (3 cycles): the
    # 3 cycles converge short in 260 iterations (12.555 of 12.566 m), then 4 cycles cover the path
    # in 218. Capped at 100 iterations a solve (before), the speed came out "infeasible", and the
    # least v_max 6.386 m/s where a longer solve certifies 4.049 m/s.
    import designer.campaign.compare as compare
    from designer.mission.model import load_mission
    from designer.planning.optimise import optimised_design
    from factories import ROOT

    m = load_mission(ROOT / "problems" / "paper_lagged.yaml")
    step = compare._Speeds(m, "optimised", 100)
    step.warm = optimised_design(m, quiet_progress=True)
    assert step.warm.cycles == 3
    assert step(6.01187) and step.warm.cycles == 4 and step.warm.feasible and not step.undecided


def test_each_row_is_judged_on_the_mission_its_design_flies(monkeypatch):
    # design.objective: map may choose other lines or a lower speed: the chosen design flies the
    # assessment's mission, and compare must check and simulate it there, not on the file's (found
    # with problems/lawnmower_map.yaml: its rows failed U2_on_path against the file's 0.8 m lines).
    import dataclasses

    import designer.campaign.compare as cmp

    real, judged = cmp.assessed_design, []
    flown = {}

    def assessed(m, kind=None, **kw):
        a = real(m, kind, **kw)
        flown[kind] = a.mission.replace("name", f"flown_{kind}")  # the mission "chosen" for this design
        return dataclasses.replace(a, mission=flown[kind])

    def least(m, kind, max_cycles, tol, start=None):
        judged.append(("least", m.name))
        return cmp.Bracket(m.design.v_max, math.nan, 1.0, 0, 0, False)

    validate = cmp.validate_design
    monkeypatch.setattr(cmp, "_variants", lambda m: [("heuristic", m, "heuristic"), ("optimised", m, "optimised")])
    monkeypatch.setattr(cmp, "assessed_design", assessed)
    monkeypatch.setattr(cmp, "_least_v_max", least)
    monkeypatch.setattr(cmp, "validate_design", lambda m, d, c: judged.append(("checks", m.name)) or validate(m, d, c))
    out = compare(mission(design__certified=False), seeds=[0], map_metrics=None)
    assert sorted(judged) == [("checks", "flown_heuristic"), ("checks", "flown_optimised"),
                              ("least", "flown_heuristic"), ("least", "flown_optimised")]
    assert "ratio" in out and out["optimised"]["cycles"] >= 1
