"""design.objective: map (designer/planning/mapdesign.py): the outer search over the lawn mower's
lines, the speed and the cycles around the time-optimal certified NLP.

The search's mechanics are checked on a synthetic inner solve (fast); its answer against an
independent brute-force grid of the same candidates on the paper's mission, its budget from the
chosen design's phase table, its certificate and its validation with the real NLP (slow)."""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from designer.mapping.prediction import predict_map
from designer.mission.model import MissionError, parse_mission
from designer.planning import mapdesign
from designer.planning.mapdesign import (Candidate, Grid, Point, coverage_point, default_grid, map_design, meets, objective_line, rank,
                                         start_point, variant, within)
from designer.planning.phases import InfeasibleDesign
from factories import ROOT, paper_dict, with_overrides

PRIOR = {"length_scale": 1.0, "signal_variance": 1.0, "noise_variance": 0.0025}
POLYGON = [[1.5, -1.0], [3.0, -1.0], [3.0, 1.0], [1.5, 1.0]]


def map_mission(goal: dict, **overrides):
    """The paper's mission with ``objective: map`` and ``goal`` (``{time_budget: …}`` or ``{target_std: …}``)."""
    data = with_overrides(paper_dict(), {"design.objective": "map", "design.map_objective": goal, "map.prior": PRIOR,
                                         **{k.replace("__", "."): v for k, v in overrides.items()}})
    return parse_mission(data, source="paper.yaml", name="paper")


def lawnmower_mission(goal: dict, over: dict | None = None):
    """The paper's mission sweeping a site beside its GPS disk."""
    over = over or {"shape": "polygon", "vertices": POLYGON}
    extra = {"direction": "x"} if over["shape"] == "rectangle" else {"angle": 10.0}
    return map_mission(goal, path={"shape": "lawnmower", "spacing": 0.5, "over": over, **extra})


# --------------------------------------------------------------------------- the pieces


def test_the_order_prefers_what_meets_the_bound_then_the_measure_or_the_time():
    budget = map_mission({"time_budget": 10.0}).design.map_objective
    target = map_mission({"target_std": 0.5}).design.map_objective  # measure max
    point = Point(None, None, 1.0, 0)
    fast_poor, slow_good = Candidate(point, 5.0, 1, 0.6, 0.9), Candidate(point, 9.0, 2, 0.4, 0.45)
    over = Candidate(point, 12.0, 2, 0.1, 0.2)
    failed = Candidate(point, math.nan, 0, math.nan, math.nan, "no design")
    assert sorted([over, failed, fast_poor, slow_good], key=lambda c: rank(c, budget)) == [slow_good, fast_poor, over, failed]
    assert sorted([over, failed, fast_poor, slow_good], key=lambda c: rank(c, target)) == [slow_good, over, fast_poor, failed]
    assert meets(slow_good, budget) and not meets(over, budget) and not meets(failed, budget)
    assert meets(over, target) and not meets(fast_poor, target)
    assert within(10.0 * (1 + 1e-10), 10.0) and not within(10.0 * (1 + 1e-8), 10.0)


def test_the_start_and_the_grid_are_the_files_lines_around_the_priors_length_scale():
    circle = map_mission({"time_budget": 10.0})
    assert start_point(circle) == Point(None, None, 1.0, 0)
    assert default_grid(circle) == Grid((None,), (None,), mapdesign.SPEEDS, mapdesign.EXTRA_CYCLES)
    assert coverage_point(circle) is None
    mower = lawnmower_mission({"time_budget": 10.0})
    assert start_point(mower) == Point(0.5, 10.0, 1.0, 0)
    grid = default_grid(mower)
    assert grid.spacing == (0.5, 0.75, 1.0, 1.5)  # 0.5, 0.75, 1, 1.5 × the length scale 1 m, the file's 0.5 among them
    assert grid.angle == (10.0, 55.0, 100.0, 145.0) and grid.extra == mapdesign.EXTRA_CYCLES
    assert coverage_point(mower) == Point(1.0, 10.0, 1.0, 0)  # the prior's length scale, the file's angle
    rectangle = lawnmower_mission({"time_budget": 10.0}, {"shape": "rectangle", "lower": [1.5, -1.0], "upper": [3.0, 1.0]})
    assert start_point(rectangle).angle == "x" and default_grid(rectangle).angle == ("x", "y")
    pinned = map_mission({"time_budget": 10.0, "vary": ["speed"]}, design__cycles=3)
    assert default_grid(pinned).extra == (0,) and default_grid(pinned).speed == mapdesign.SPEEDS


def test_a_variant_is_the_file_with_the_candidates_values_and_the_time_objective():
    mower = lawnmower_mission({"time_budget": 10.0})
    m = variant(mower, Point(0.75, 55.0, 0.5, 2), least_cycles=3)
    assert m.raw["path"]["spacing"] == 0.75 and m.raw["path"]["angle"] == 55.0
    assert m.design.v_max == pytest.approx(0.5 * mower.design.v_max, rel=1e-15)
    assert m.design.cycles == 5 and m.design.objective == "time" and m.design.map_objective is None
    assert m.path.length != mower.path.length and mower.raw["path"]["spacing"] == 0.5  # the given mission unchanged
    assert variant(mower, Point(0.5, 10.0, 1.0, 0)).design.cycles is None  # no extra cycles: the count is searched
    rectangle = lawnmower_mission({"time_budget": 10.0}, {"shape": "rectangle", "lower": [1.5, -1.0], "upper": [3.0, 1.0]})
    assert variant(rectangle, Point(0.5, "y", 1.0, 0)).raw["path"]["direction"] == "y"
    with pytest.raises(MissionError, match="spacing"):  # a spacing wider than the site is the file's own refusal
        variant(mower, Point(5.0, 10.0, 1.0, 0))


def test_the_run_tables_line_names_the_goal_the_choice_and_the_time_optimal_design():
    chosen = Candidate(Point(0.4, 0.0, 0.85, 1), 11.5, 2, 0.16, 0.8).to_dict()
    first = Candidate(Point(0.8, 0.0, 1.0, 0), 8.43, 1, 0.21, 1.09).to_dict()
    line = objective_line({"measure": "mean", "time_budget": 12.65, "target_std": None, "chosen": chosen,
                           "time_optimal": first, "coverage": None, "evaluations": 9})
    assert line == ("map (time budget 12.65 s; mean std over the domain): spacing 0.4 m, angle 0°, speed ×0.85, cycles +1 "
                    "→ 11.5 s, mean/max std 0.16/0.8; time-optimal 8.43 s, 0.21/1.09 (9 candidates)")
    coverage = Candidate(Point(1.0, 0.0, 1.0, 0), 7.9, 1, 0.25, 1.2).to_dict()
    target = objective_line({"measure": "max", "time_budget": None, "target_std": 0.3, "chosen": chosen,
                             "time_optimal": first, "coverage": coverage, "evaluations": 3})
    assert target.startswith("map (target max std 0.3; max std over the domain): spacing 0.4 m")
    assert target.endswith("; coverage baseline (1 m lines) 7.9 s, 0.25/1.2 (3 candidates)")
    failed = Candidate(Point(1.0, 0.0, 1.0, 0), math.nan, 0, math.nan, math.nan, "no design").to_dict()
    assert "; coverage baseline: no design (3 candidates)" in objective_line(
        {"measure": "max", "time_budget": None, "target_std": 0.3, "chosen": chosen, "time_optimal": first,
         "coverage": failed, "evaluations": 3})


# --------------------------------------------------------------------------- the search, on a synthetic inner solve


class Synthetic:
    """An inner solve whose mission time and predicted std are closed forms of the candidate's speed
    scale ``s`` and pinned count: time 6/s + 2·(extra cycles), mean std 0.5·s + 0.3/(1 + extra)
    (slower and more returns both help, both take longer); a speed in ``refused`` has no design."""

    def __init__(self, v_max: float, refused=()):
        self.v_max, self.refused, self.calls = v_max, refused, []

    def scale_and_extra(self, m):
        s = round(m.design.v_max / self.v_max, 9)
        return s, (m.design.cycles or 1) - 1

    def time(self, s, extra):
        return 6.0 / s + 2.0 * extra

    def std(self, s, extra):
        return 0.5 * s + 0.3 / (1 + extra)

    def __call__(self, m):
        s, extra = self.scale_and_extra(m)
        self.calls.append((s, extra))
        if s in self.refused:
            raise InfeasibleDesign(f"paper.yaml: no design at speed ×{s:g}")
        design = SimpleNamespace(mission_time=self.time(s, extra), cycles=1 + extra, phases=())
        return SimpleNamespace(mission=m, design=design, certificate=None)


@pytest.fixture
def synthetic(monkeypatch):
    m = map_mission({"time_budget": 10.0})
    solve = Synthetic(m.design.v_max)

    def predicted(mission, design, hyperparameters, *, certificate=None):
        s, extra = solve.scale_and_extra(mission)
        return SimpleNamespace(std=np.full((2, 2), solve.std(s, extra)))

    monkeypatch.setattr(mapdesign, "predict_map", predicted)
    return m, solve


def brute_force(solve, grid, objective):
    """Every candidate of ``grid`` in closed form, and the best that meets the objective's bound."""
    rows = [(s, k, solve.time(s, k), solve.std(s, k)) for s, k in itertools.product(grid.speed, grid.extra)
            if s not in solve.refused]
    if objective.time_budget is not None:
        return min((r for r in rows if within(r[2], objective.time_budget)), key=lambda r: (r[3], r[2]))
    return min((r for r in rows if r[3] <= objective.target_std), key=lambda r: (r[2], r[3]))


@pytest.mark.parametrize("budget", [6.5, 9.0, 10.0, 14.0, 30.0])
def test_the_search_finds_the_grids_best_within_the_budget(synthetic, budget):
    m, solve = synthetic
    m = map_mission({"time_budget": budget})
    grid = Grid((None,), (None,), (1.0, 0.85, 0.7, 0.55, 0.4), (0, 1, 2))
    choice = map_design(m, solve, grid=grid)
    s, k, t, std = brute_force(solve, grid, m.design.map_objective)
    assert (choice.chosen.point.speed, choice.chosen.point.extra) == (s, k)
    assert choice.chosen.mission_time == t <= budget and choice.chosen.mean_std == pytest.approx(std, rel=1e-12)
    assert choice.time_optimal.point == Point(None, None, 1.0, 0) and choice.time_optimal.mission_time == 6.0
    assert len(choice.candidates) == len(set(solve.calls)) == len(solve.calls)  # each candidate solved once
    assert choice.chosen.mean_std <= choice.time_optimal.mean_std


def test_the_search_for_a_target_finds_the_least_time_that_reaches_it(synthetic):
    _, solve = synthetic
    m = map_mission({"target_std": 0.55, "measure": "mean"})
    grid = Grid((None,), (None,), (1.0, 0.85, 0.7, 0.55, 0.4), (0, 1, 2))
    choice = map_design(m, solve, grid=grid)
    s, k, t, std = brute_force(solve, grid, m.design.map_objective)
    assert (choice.chosen.point.speed, choice.chosen.point.extra, choice.chosen.mission_time) == (s, k, t)
    assert choice.chosen.mean_std <= 0.55
    with pytest.raises(InfeasibleDesign) as info:
        map_design(map_mission({"target_std": 0.1, "measure": "mean"}), solve, grid=grid)
    assert str(info.value).startswith("paper.yaml: design.map_objective.target_std: no candidate's mean std reaches 0.1; "
                                      "the least found is ")


def test_a_budget_below_the_time_optimal_design_says_the_least_time(synthetic):
    _, solve = synthetic
    with pytest.raises(InfeasibleDesign) as info:
        map_design(map_mission({"time_budget": 5.0}), solve)
    assert str(info.value) == ("paper.yaml: design.map_objective.time_budget: 5 s is below the mission time of the "
                               "time-optimal design, 6 s (1 cycles), the least this mission takes: raise it to at least 6 s")
    assert solve.calls == [(1.0, 0)]  # one solve: nothing else is tried


def test_candidates_without_a_design_are_stepped_over_and_the_solves_are_bounded(synthetic):
    _, solve = synthetic
    solve.refused = (0.85,)
    grid = Grid((None,), (None,), (1.0, 0.85, 0.7, 0.55, 0.4), (0, 1, 2))
    choice = map_design(map_mission({"time_budget": 30.0}), solve, grid=grid)
    failed = [c for c in choice.candidates if c.failure is not None]
    assert failed and all(c.point.speed == 0.85 for c in failed) and "no design at speed ×0.85" in failed[0].failure
    assert choice.chosen.point.speed != 0.85
    solve.calls.clear()
    few = map_design(map_mission({"time_budget": 30.0}), solve, grid=grid, most=3)
    assert len(solve.calls) == 3 and few.chosen.mission_time <= 30.0


def test_the_lines_are_searched_one_variable_at_a_time_to_the_grids_best(monkeypatch):
    """A separable synthetic landscape over the lawn mower's spacing and angle, with room in the
    budget: the coordinate search must land on the full grid's best."""
    m = lawnmower_mission({"time_budget": 100.0})
    solve = Synthetic(m.design.v_max)
    best_angle = 100.0

    def std(mission):
        path = mission.raw["path"]
        s, extra = solve.scale_and_extra(mission)
        return (path["spacing"] - 0.75) ** 2 + 0.01 * abs(path["angle"] - best_angle) + solve.std(s, extra)

    monkeypatch.setattr(mapdesign, "predict_map", lambda mission, design, hp, *, certificate=None: SimpleNamespace(
        std=np.full((2, 2), std(mission))))
    choice = map_design(m, solve)
    grid = default_grid(m)
    best = min(itertools.product(grid.spacing, grid.angle), key=lambda p: (p[0] - 0.75) ** 2 + 0.01 * abs(p[1] - best_angle))
    assert (choice.chosen.point.spacing, choice.chosen.point.angle) == best == (0.75, 100.0)
    assert choice.chosen.point.speed == min(grid.speed) and choice.chosen.point.extra == max(grid.extra)
    assert len(choice.candidates) <= mapdesign.MAX_EVALUATIONS


# --------------------------------------------------------------------------- the real NLP (slow)


def _independent(speed: float, extra: int, least: dict) -> tuple[float, float, float] | None:
    """(mission time, mean std, max std) of the candidate computed without designer.planning.mapdesign:
    the paper's mission at ``speed`` × v_max, the count pinned ``extra`` above its least-time count;
    None when its design fails a design check (the search steps over those)."""
    from designer.pipeline import assessed_design
    from designer.prove.validation import validate_design

    over = {"design.v_max": 10.0 * speed, "map.prior": PRIOR}
    if extra:
        over["design.cycles"] = least[speed] + extra
    m = parse_mission(with_overrides(paper_dict(), over), source="paper.yaml", name="paper")
    a = assessed_design(m)
    least.setdefault(speed, a.design.cycles)
    if not all(c.passed for c in validate_design(m, a.design, a.certificate)):
        return None
    p = predict_map(m, a.design, m.map.prior.as_hyperparameters(), certificate=a.certificate)
    return a.design.mission_time, float(p.std.mean()), float(p.std.max())


GRID = Grid((None,), (None,), (1.0, 0.8, 0.6), (0, 1))
BUDGET = 10.0


@pytest.fixture(scope="module")
def paper_choice():
    from designer.pipeline import candidate_design

    m = map_mission({"time_budget": BUDGET})
    return m, map_design(m, candidate_design, grid=GRID)


@pytest.mark.slow
def test_the_searchs_answer_is_the_brute_force_grids_best(paper_choice):
    _, choice = paper_choice
    least: dict = {}
    rows = {(s, k): _independent(s, k, least) for s in GRID.speed for k in GRID.extra}
    best = min((v for v in rows.values() if v is not None and v[0] <= BUDGET), key=lambda v: v[1])
    assert choice.chosen.mean_std <= best[1] * (1 + 1e-6)  # no worse than the grid's best (and it is one of them)
    found = rows[(choice.chosen.point.speed, choice.chosen.point.extra)]
    assert choice.chosen.mission_time == pytest.approx(found[0], rel=1e-6)
    assert choice.chosen.mean_std == pytest.approx(found[1], rel=1e-6)


@pytest.mark.slow
def test_the_choice_keeps_to_the_budget_is_certified_and_validates(paper_choice):
    from designer.prove.validation import validate_design

    m, choice = paper_choice
    a = choice.assessment
    total = sum(ph.duration for ph in a.design.phases)  # the phase table's own durations, not the search's number
    assert total <= BUDGET and a.design.phases[-1].t1 == pytest.approx(total, rel=1e-9)
    assert a.design.certified and a.certificate.certified and a.certificate.margin >= 0.0
    checks = validate_design(a.mission, a.design, a.certificate)
    assert all(c.passed for c in checks), [(c.name, c.margin) for c in checks if not c.passed]
    assert a.mission.design.objective == "time" and a.mission.design.v_max <= m.design.v_max
    assert choice.chosen.mean_std <= choice.time_optimal.mean_std and choice.coverage is None  # a circle has no lines
    again = predict_map(a.mission, a.design, m.map.prior.as_hyperparameters(), certificate=a.certificate)
    assert float(again.std.mean()) == pytest.approx(choice.chosen.mean_std, rel=1e-12)


@pytest.mark.slow
def test_a_huge_budget_is_no_worse_than_the_time_optimal_design():
    from designer.pipeline import candidate_design

    m = map_mission({"time_budget": 1e4, "measure": "max"})
    choice = map_design(m, candidate_design, grid=Grid((None,), (None,), (1.0, 0.6), (0,)))
    assert choice.chosen.max_std <= choice.time_optimal.max_std
    assert choice.time_optimal.mission_time == pytest.approx(6.251, abs=1e-3)  # the paper's certified digital-loop optimum


@pytest.mark.slow
def test_the_map_objective_changes_lawnmower_maps_answer():
    """problems/lawnmower_map.yaml: a budget 1.5 × lawnmower_field's time-optimal 8.433 s buys closer
    strips and a visibly better predicted map (mean std 0.211 → 0.162, max 1.09 → 0.804 when written)."""
    from designer.mission.model import load_mission
    from designer.pipeline import candidate_design

    m = load_mission(ROOT / "problems" / "lawnmower_map.yaml")
    choice = map_design(m, candidate_design)
    first, chosen = choice.time_optimal, choice.chosen
    assert first.point == Point(0.8, 0.0, 1.0, 0) and first.mission_time == pytest.approx(8.433, abs=2e-3)
    assert chosen.point != first.point and chosen.mission_time <= 12.65
    assert chosen.mean_std <= 0.85 * first.mean_std and chosen.max_std < first.max_std
    # the coverage baseline's lines are the prior's 0.8 m, the file's: here it is the time-optimal design,
    # and the choice's max std is at least 20 % below it (issue 26's bar, on the prediction)
    assert choice.coverage == first and chosen.max_std <= 0.8 * choice.coverage.max_std
    assert len(choice.candidates) <= mapdesign.MAX_EVALUATIONS
