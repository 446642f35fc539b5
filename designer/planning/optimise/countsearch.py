"""The search over cycle counts of designer.planning.optimise.search: from the least count that covers
the path, up while the mission gets faster, then a bisection of the bracket found and the winner's
neighbours confirmed.

Each function takes the search (designer.planning.optimise.search's ``_Search``) and asks it only
for counts: ``search.count(N)`` (the best feasible solve of N cycles, or None), ``search.time(N)``
(its mission time, s; inf when it has none), ``search.best`` (count → that solve, for every count
solved), ``search.coverage`` (short count → the most of the path it covered, m), ``search.held``
(a solve re-solved under its own hold allowance) and ``search.mission``.
"""

from __future__ import annotations

import math


def search_counts(search: _Search, lo: int, hi: int) -> int | None:
    """The best count in [lo, hi]: from the least count that covers the path (:func:`least_covering`),
    step up 1, 2, 4, … while faster, bisect the bracket, confirm the winner's neighbours. Counts
    that fail count as infinitely slow but are stepped over."""
    least = least_covering(search, lo, hi)
    if least is None:
        return None
    f = search.time
    prev, best, n = step_up(search, least, hi)
    a, b = prev, min(n, hi)
    m = best
    while b - a > 2:
        x = (a + m) // 2 if m - a >= b - m else (m + b + 1) // 2
        if x in (a, m, b):
            break
        if f(x) < f(m):
            a, m, b = (a, x, m) if x < m else (m, x, b)
        else:
            a, b = (x, b) if x < m else (a, x)
    # Confirm the winner's neighbours (and walk on while one is faster).
    while True:
        around = [k for k in (m - 1, m + 1) if lo <= k <= hi]
        better = min(around, key=f, default=m)
        if f(better) < f(m) - 1e-9:
            m = better
            continue
        # A degenerate solve may have made a count solved earlier faster (search.py, _Search._rebuild).
        return min((k for k, b in search.best.items() if b is not None), key=f, default=m)


def least_covering(search: _Search, lo: int, hi: int) -> int | None:
    """The least count in [lo, hi] with a feasible solve (None when none up to ``hi`` has one).

    From ``lo``, each short count's coverage per cycle gives the count that would cover the path
    (at most twice the count); a count that failed to converge is stepped over by a step that
    doubles. Below the first count that covers, the count under it is checked, and the gap to the
    last short count bisected while that covers too."""
    length = search.mission.path.length
    short, n, step = lo - 1, lo, 1
    while search.count(n) is None:
        rescued = [k for k, b in search.best.items() if b is not None]
        if rescued:  # a degenerate solve of n made a smaller count feasible (search.py, _Search._rebuild)
            n = min(rescued)
            break
        if n >= hi:
            return None
        short = n
        covered = search.coverage.get(n, 0.0)
        if covered > 0.0:
            n = min(max(n + 1, math.ceil(n * length / covered)), 2 * n)
        else:
            n, step = n + step, 2 * step
        n = min(n, hi)
    search.held(search.best[n])  # the count's reference may need a larger hold allowance (re-solved in place)
    short = max((k for k, b in search.best.items() if b is None and k < n), default=lo - 1)
    covering, below = n, n - 1
    while covering - short > 1:
        if search.count(below) is None:
            short = below
        else:
            covering = below
        below = (short + covering) // 2
    return covering


def step_up(search: _Search, lo: int, hi: int) -> tuple:
    """Steps of 1, 2, 4, … from ``lo`` (a feasible count) while the mission gets faster: (the
    count tried before the best one, or the best itself when it came first; the best count; the
    count the steps stopped at, the first slower feasible one, or past ``hi``). A count that fails
    (no feasible solve: infinitely slow) is stepped over, not the end of the steps: a failure
    says nothing of the counts above it (a start that did not converge). A count whose solves
    were feasible but parked cycles as hops (``search.hopped``, designer.planning.optimise.degenerate)
    ends them like a slower one: it has cycles to spare, and the counts above it more."""
    n, step = lo, 1
    best, prev, last = None, None, None
    f = search.time
    while n <= hi:
        t = f(n)
        if best is not None and (math.isfinite(t) and t > f(best) or n in search.hopped):
            break
        if math.isfinite(t) and (best is None or t < f(best)):
            prev, best = last, n
        last, n, step = n, n + step, step * 2
    return (best if prev is None else prev, best, n)
