"""The optimiser's cycle search, starts, options and progress (designer.planning.optimise): the search
against brute force over pinned counts, an injected failure, warm against cold starts, no solve
ending at the iteration limit, and the mission file's design.cycles and design.solver_options."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from designer.mission.model import MissionError, load_mission, parse_mission
from designer.planning.optimise import coverage, optimised_design
from designer.planning.optimise.degenerate import MIN_ARC, degenerate_cycles
from designer.planning.optimise.search import _Search
from designer.planning.phases import InfeasibleDesign
from designer.prove.certificate import certify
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


def _pair(cover):
    """(design, covered) of a decided :class:`Cover`: its solves ended short of, or at, a design."""
    assert not cover.capped
    return cover.design, cover.covered


def test_coverage_says_which_counts_cover_the_path(small_loop):
    # The brute force's infeasible counts come out short, with a part of the path covered; its
    # least feasible count covers it, with a design that keeps every constraint recomputed from
    # its phase table (designer.prove.validation).
    from designer.prove.validation import validate_design

    m, _, pinned = small_loop
    least = min(n for n, t in pinned.items() if math.isfinite(t))
    if least - 1 in pinned:
        design, covered = _pair(coverage(m, least - 1))
        assert design is None and 0.0 < covered < m.path.length
    design, covered = _pair(coverage(m, least))
    assert covered == m.path.length and design.cycles == least
    assert sum(ph.arc_length for ph in design.phases if ph.kind == "U2") == pytest.approx(m.path.length, abs=1e-7)
    assert all(c.passed for c in validate_design(m, design))


def test_a_pinned_count_too_small_says_how_much_of_the_path_it_covers():
    # The certified count is also solved as the paper's problem (uncertified) for a start, which
    # comes closer to covering the path; the message is about the mission's own problem. The test
    # needs a count that is short from every start yet allowed by the bounds: the 4 cycles of
    # loop(6.0) are (the 6 of loop(9.0), the least its bounds allow, are feasible pinned).
    m = loop(6.0)
    least = 5
    search = _Search(m, None)
    assert search.count(least - 1, thorough=True) is None
    closest = lambda paper: min(a.worst_violation for a in search.solves if a.paper_problem == paper)  # noqa: E731
    assert closest(True) < closest(False)
    with pytest.raises(InfeasibleDesign, match=rf"'arc_coverage' violated by .* its arcs cover at most {search.coverage[least - 1]:.4g} of"):
        optimised_design(m, cycles=least - 1)


def test_the_short_counts_coverage_aims_the_search(small_loop):
    # From the least count the bounds allow, one jump by the coverage per cycle lands on or just
    # above the least count that covers, and the search never solves a count below the bound.
    m, searched, pinned = small_loop
    least = min(n for n, t in pinned.items() if math.isfinite(t))
    counts = [r["cycles"] for r in searched.solver["solves"]]
    assert min(counts) == searched.solver["least_cycles"]
    assert all(c <= least + 2 for c in counts[: counts.index(least) + 1])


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
    # Every solve converges from its first start: none given up, none retried.
    assert all(s in ("Solve_Succeeded", "Solved_To_Acceptable_Level") or s.startswith("Stalled_At_Iteration")
               for s in statuses), statuses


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


# --------------------------------------------------------------------------- progress




def test_a_small_short_count_gets_a_second_opinion():
    # The 2 cycles of underwater_thermal cover 17.6 of 23.9 m from the heuristic's first cycles (a
    # local maximum of the coverage), all of it from the next start: the search keeps the 2-cycle
    # design (22.583 s) instead of stepping to 3 cycles (26.1 s).
    from pathlib import Path

    from designer.mission.model import load_mission

    m = load_mission(Path(__file__).resolve().parents[1] / "problems" / "underwater_thermal.yaml")
    d = optimised_design(m, quiet_progress=True)
    two = [r for r in d.solver["solves"] if r["cycles"] == 2]
    assert two[0]["coverage"] < 0.8 * m.path.length and any(r["feasible"] for r in two)
    assert d.cycles == 2 and d.mission_time == pytest.approx(22.583, abs=1e-3)


def test_a_speed_with_no_feasible_point_is_given_up_early():
    # paper.yaml under eq. (24) at 2.87 m/s: the round trip fits the dwell by the necessary bound,
    # but not with the certified depth (its least v_max at 100 cycles is 3.028 m/s); the elastic
    # solve has no feasible point and used to wander to the iteration limit.
    from designer.planning.optimise.solve import IPOPT_OPTIONS
    from designer.planning.optimise.stall import HOPELESS_ITERATIONS
    from factories import paper_bound

    # Either the stall test gives the solve up, or it converges to the elastic optimum short of
    # the path (which TIME_SLACK's 1e-8 s on the rows in seconds led it to): never the limit.
    m = paper_bound().replace("design.v_max", 2.87)
    search = _Search(m, None, first_feasible=True)
    assert search.count(40) is None
    assert search.solves and not any(a.feasible for a in search.solves)
    for a in search.solves:
        if a.status.startswith("Hopeless_At_Iteration_"):
            assert HOPELESS_ITERATIONS <= a.iterations and 40 not in search.coverage
        else:
            assert a.status == "Solve_Succeeded" and 0.0 < search.coverage[40] < m.path.length, a.status
        assert a.iterations < IPOPT_OPTIONS["max_iter"]


# --------------------------------------------------------------------------- degenerate cycles

MISSIONS = Path(__file__).resolve().parent / "missions"
PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _best_pinned(m, k: int) -> float:
    """The mission time of ``k`` cycles solved from every start of a pinned count and from the
    start built from ``k + 1`` cycles' solve when that one has a degenerate cycle (inf: none feasible)."""
    search = _Search(m, None)
    search.count(k, thorough=True)
    search.count(k + 1)  # its degenerate solve, if any, re-solves k from the rebuilt start (_Search._rebuild)
    a = search.best.get(k)
    assert a is None or degenerate_cycles(a).size == 0
    return a.mission_time if a is not None else math.inf


@pytest.mark.parametrize("path", [MISSIONS / "mower_20x10.yaml", PROBLEMS / "paper.yaml",
                                  PROBLEMS / "lawnmower_field.yaml", PROBLEMS / "pipeline_inspection.yaml"],
                         ids=lambda p: p.stem)
def test_the_search_has_no_hop_and_beats_the_pinned_neighbours(path):
    m = load_mission(path)
    d = optimised_design(m, quiet_progress=True)
    arcs = [ph.arc_length for ph in d.phases if ph.kind == "U2"]
    assert min(arcs) >= MIN_ARC, arcs
    N = d.cycles
    pinned = {k: _best_pinned(m, k) for k in (N - 1, N, N + 1) if k >= 1}
    # The NLP is not convex: the search's start of a count (its neighbour's solution) and a pinned
    # count's (the heuristic's) end in neighbouring local optima, measured up to 1.6e-4 apart
    # (pipeline_inspection); a hop costs seconds (2.9 % on mower_20x10), a missed count more.
    assert d.mission_time <= min(pinned.values()) * (1.0 + 5e-4), (d.mission_time, pinned)


def test_a_pinned_count_is_rebuilt_from_its_upper_neighbours_hop():
    # mower_20x10's 4 cycles come out short from every start of their own (87.49 of 87.5 m); a
    # solve of 5 cycles parks its first as a hop, and its other 4 cycles cover the path.
    m = load_mission(MISSIONS / "mower_20x10.yaml").replace("design.cycles", 4)
    d = optimised_design(m, quiet_progress=True)
    assert d.cycles == 4 and d.mission_time == pytest.approx(66.476, abs=1e-3)
    assert "degenerate dropped" in d.solver["warm_start"]
    assert min(ph.arc_length for ph in d.phases if ph.kind == "U2") >= MIN_ARC


def test_coverage_answers_a_hop_with_the_count_below():
    # "Can at most 6 cycles cover mower_20x10?": its solves of 5 and 6 cycles cover the path with
    # hops; the answer is a design of the 4 cycles they really use, none of them a hop.
    m = load_mission(MISSIONS / "mower_20x10.yaml")
    design, covered = _pair(coverage(m, 6))
    assert covered == m.path.length and design.cycles == 4
    assert min(ph.arc_length for ph in design.phases if ph.kind == "U2") >= MIN_ARC


def test_a_question_of_feasibility_solves_each_start_once():
    # mower_20x10 is a polyline: a design's solves move arc ends across its vertices and solve again
    # (solve.solve); coverage's question is answered by its first feasible solve (solve.solve_from).
    import designer.planning.optimise.search as search

    m = load_mission(MISSIONS / "mower_20x10.yaml")
    rounds = []
    real = search.solve
    search_solve = lambda *a, **k: rounds.append(a[2].source) or real(*a, **k)  # noqa: E731
    try:
        search.solve = search_solve
        design, covered = _pair(coverage(m, 6))
    finally:
        search.solve = real
    assert rounds == [] and covered == m.path.length and design.feasible


def _failing_starts(monkeypatch) -> list:
    """Make every solve of designer.planning.optimise.search fail after it ran; returns the list
    the name of each start tried is appended to."""
    import designer.planning.optimise.search as search

    starts = []
    real = search.solve_from

    def failing(*args, **kwargs):
        a = real(*args, **kwargs)
        starts.append(a.start)
        a.success, a.status = False, "Injected_Failure"
        return a

    monkeypatch.setattr(search, "solve_from", failing)
    return starts

def test_a_large_count_from_its_given_design_asks_that_start_only(monkeypatch):
    # Above SECOND_OPINION_CYCLES cycles, a count that fails from the design it was given is not
    # tried from a constructed start too (a certified one of 100 cycles takes seconds to build).
    import designer.planning.optimise.search as search

    m = loop(9.0, design__max_cycles=40)
    n = search.SECOND_OPINION_CYCLES + 2
    given = optimised_design(m, cycles=n, quiet_progress=True)
    starts = _failing_starts(monkeypatch)
    assert _pair(coverage(m.replace("design.v_max", 0.9 * m.design.v_max), n, given)) == (None, 0.0)
    assert starts == ["given design"]
    starts.clear()
    assert _pair(coverage(m, n)) == (None, 0.0)  # without a given design, the cold start is its first
    assert starts and "given design" not in starts


def test_first_only_asks_a_small_count_from_its_given_design_only(monkeypatch):
    # A small count is otherwise tried from every start (a second opinion); first_only asks the given design.
    import designer.planning.optimise.search as search

    m = loop(9.0, design__max_cycles=40)
    n = search.SECOND_OPINION_CYCLES
    given = optimised_design(m, cycles=n, quiet_progress=True)
    starts = _failing_starts(monkeypatch)
    slower = m.replace("design.v_max", 0.9 * m.design.v_max)
    assert _pair(coverage(slower, n, given, first_only=True)) == (None, 0.0)
    assert starts == ["given design"]
    starts.clear()
    assert _pair(coverage(slower, n, given)) == (None, 0.0)
    assert starts[0] == "given design" and len(starts) > 1


def test_a_solve_stopped_at_its_iteration_limit_leaves_the_question_undecided():
    # A count that covers the path, asked with 3 IPOPT iterations a solve: no design, and no "no"
    # either (Cover.capped); with IPOPT's own limit, the design.
    m = loop(9.0)
    n = optimised_design(m, quiet_progress=True).cycles
    capped = coverage(m.replace("design.solver_options", {"max_iter": 3}), n)
    assert capped.design is None and capped.capped and 3 <= capped.iterations
    design, covered = _pair(coverage(m, n))
    assert design.cycles <= n and covered == m.path.length
