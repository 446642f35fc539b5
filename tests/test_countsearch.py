"""The count search (designer.planning.optimise.countsearch) on a stand-in for the solves: counts
whose mission times and coverage are given, its answer against the brute-force best count."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from designer.planning.optimise.countsearch import least_covering, search_counts


class Counts:
    """The solves of a search as a table: ``times[N]`` (s) for a count that covers the path, and
    ``per_cycle`` m covered per cycle by a count that does not (below ``least``). Records the counts asked."""

    def __init__(self, times: dict[int, float], least: int, per_cycle: float, length: float = 10.0,
                 fails: frozenset = frozenset(), hops: frozenset = frozenset()):
        self.times, self.least, self.per_cycle, self.fails, self.hops = times, least, per_cycle, fails, hops
        self.mission = SimpleNamespace(path=SimpleNamespace(length=length))
        self.best, self.coverage, self.asked, self.hopped = {}, {}, [], set()

    def count(self, N: int):
        self.asked.append(N)
        if N in self.hops:  # its solves are feasible but park a cycle as a hop: never its answer
            self.hopped.add(N)
            self.best[N] = None
        if N not in self.best:
            t = self.times.get(N, math.inf) if N >= self.least else math.inf
            if N < self.least and N not in self.fails:
                self.coverage[N] = N * self.per_cycle
            self.best[N] = SimpleNamespace(cycles=N, mission_time=t) if math.isfinite(t) else None
        return self.best[N]

    def time(self, N: int) -> float:
        a = self.count(N)
        return a.mission_time if a is not None else math.inf

    def held(self, a):
        return a


@pytest.mark.parametrize("optimum", [4, 5, 9, 17, 30])
def test_the_search_finds_the_best_count_of_a_valley(optimum):
    # Mission times convex in the count (fewer cycles: longer arcs, more cycles: more round trips).
    times = {n: (n - optimum) ** 2 + 50.0 for n in range(4, 41)}
    search = Counts(times, least=4, per_cycle=2.4)
    assert search_counts(search, 1, 40) == optimum == min(times, key=times.get)


def test_the_least_covering_count_follows_the_coverage_per_cycle():
    # One cycle covers 0.7 m of 10 m: from count 1 the next tried is ceil(1 · 10 / 0.7) capped at 2 · 1,
    # so the counts double up to 16, and the gap to 8 (the last short one) is bisected down to 15.
    search = Counts({n: 100.0 - n for n in range(15, 41)}, least=15, per_cycle=0.7)
    assert least_covering(search, 1, 40) == 15
    assert search.asked[:5] == [1, 2, 4, 8, 15]


def test_no_covering_count_up_to_the_limit_is_none():
    search = Counts({}, least=50, per_cycle=0.1)
    assert search_counts(search, 1, 40) is None
    assert max(search.asked) == 40


def test_a_count_below_the_least_that_fails_is_stepped_over():
    # 1 fails to converge (no coverage to go by): the steps double from it, 2 comes out short.
    search = Counts({n: 30.0 - n for n in range(6, 13)}, least=6, per_cycle=1.0, fails=frozenset({1}))
    assert least_covering(search, 1, 12) == 6
    assert search.asked[:3] == [1, 2, 4]


def test_the_steps_up_step_over_a_failing_count():
    # The optimum is 12 cycles; 5 fails from every start. The steps 4, 5, 7, 11, 19 step over 5
    # (it says nothing of the counts above) and stop at 19, the first slower feasible count; the
    # bracket [7, 19] is then bisected to 12. Stopping at 5 would have answered 4.
    from designer.planning.optimise.countsearch import step_up

    times = {n: (n - 12) ** 2 + 50.0 for n in range(4, 41) if n != 5}
    search = Counts(times, least=4, per_cycle=2.4)
    assert step_up(search, 4, 40) == (7, 11, 19)
    assert sorted(set(search.asked)) == [4, 5, 7, 11, 19]
    assert search_counts(Counts(times, least=4, per_cycle=2.4), 4, 40) == 12


def test_the_steps_up_stop_past_the_limit_when_every_count_above_fails():
    from designer.planning.optimise.countsearch import step_up

    search = Counts({4: 60.0, 5: 55.0}, least=4, per_cycle=2.4)
    assert step_up(search, 4, 12) == (4, 5, 19)  # 7 and 11 fail, stepped over past the limit


def test_the_steps_up_end_at_a_count_whose_solves_are_hops():
    # Every count above the optimum 25 solves to a design that parks its surplus cycles as hops
    # (paper.yaml under eq. 24, a_max 12: 26, 28, 32, … 88 all did): such a count has cycles to
    # spare, so the steps end there, not at the limit (stepping over them cost 12 more solves).
    from designer.planning.optimise.countsearch import step_up

    times = {25: 91.45}
    hops = frozenset(range(26, 101))
    search = Counts(times, least=25, per_cycle=0.4, hops=hops)
    assert step_up(search, 25, 100) == (25, 25, 26)
    assert sorted(set(search.asked)) == [25, 26]
    assert search_counts(Counts(times, least=25, per_cycle=0.4, hops=hops), 25, 100) == 25
