"""The optimised design: the search over cycle counts, and the phase table of the best solve.

Every count is solved elastic (designer.planning.optimise.solve): where it can cover the path its
solution is its time optimum, where it cannot it covers as much as it can, and IPOPT converges in
both cases. So the search first finds the least count that covers the path: from the least count
the necessary bounds allow (designer.planning.optimise.bounds) it jumps to the count the last
short count's coverage per cycle asks for, then checks the count below (bisecting down if that
covers too). From there it steps up 1, 2, 4, … while the mission gets faster, bisects the bracket
found, and confirms the winner's neighbours.

Each count starts from its nearest solved count's solution resampled to it (neighbouring optima
are nearly alike cycle by cycle). A solve that fails to converge is retried from a constructed
start (or the heuristic's), with IPOPT's other barrier update, and from the solution of the
paper's problem at that count; a count that fails from every start is reported and stepped over,
never the end of the search. A pinned count that fails or comes out short is tried from every start,
and from its upper neighbour's solve. A solve with a degenerate cycle (a U2 arc under 1 mm,
designer.planning.optimise.degenerate) is never a count's answer: its other cycles are a start of
the count below, solved at once, and the search's answer is the best count it found.

A certified design under the digital loop keeps the hold's allowance (designer.planning.optimise.hold).
When the mission leaves the acceleration free, its bound on ‖e2‖ is first taken from the
heuristic's reference. The first count that covers the path, and then the winner, raise it to what
their own reference needs (:meth:`_Search.held`), and the search goes on under the raised
bound, until the winner keeps the allowance it was solved with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from designer.geometry import union_members
from designer.mission.model import Mission
from designer.planning.heuristic import heuristic_design
from designer.planning.optimise.bounds import necessary_bounds, raise_if_hopeless
from designer.planning.optimise.countsearch import search_counts
from designer.planning.optimise.degenerate import degenerate_cycles, rebuilt, why_not
from designer.planning.optimise.guesses import Start, constructed, from_design, resampled, truncated
from designer.planning.optimise.hold import Allowance, allowance, e2_from_reference
from designer.planning.optimise.plan import Plan, plan
from designer.planning.optimise.solve import Attempt, solve, solve_from
from designer.planning.optimise.table import candidate_rows, phase_table
from designer.planning.phases import PEAK_RATE, Design, InfeasibleDesign, as_point
from designer.progress import quiet, say
from designer.prove.certificate import hold_terms


#: IPOPT options of the last retry of a count (the caller's own options still win).
RETRY_OPTIONS = {"mu_strategy": "monotone"}

#: Up to this many cycles a count that comes out short is tried from one more start (the
#: constructed one after the heuristic's) before it is taken as short: an elastic solve's coverage
#: is a local maximum (the 2 cycles of problems/underwater_thermal.yaml cover 17.6 of 23.9 m from
#: the heuristic's first cycles, all of it from the constructed start); such solves take
#: milliseconds, those of survey-scale counts seconds.
SECOND_OPINION_CYCLES = 20

#: IPOPT's ends of a solve that leave the question open: its iteration limit, and a start (or an
#: iterate) whose functions evaluate to NaN (a constructed start of many cycles may, before any iteration).
UNDECIDED = ("Maximum_Iterations_Exceeded", "Invalid_Number_Detected")

#: Times the hold's bound on ‖e2‖ may be raised to a reference's own need, and the slack kept on it.
HOLD_ROUNDS = 4
HOLD_SLACK = 1.05


class _Search:
    """The solves of one design: every attempt per count, and the best per count."""

    def __init__(self, mission: Mission, solver_options: dict | None, fail_at: frozenset = frozenset(),
                 warm: Design | None = None, first_feasible: bool = False, first_only: bool = False):
        self.mission = mission
        self.first_only = first_only  # each count is asked from its first start only (see coverage)
        self.first_feasible = first_feasible  # a question of feasibility (see coverage): solves stop at their
        # first feasible iterate, and a count gets only its first starts
        self.options = solver_options
        self.warm = warm
        self.solves: list[Attempt] = []
        self.best: dict[int, Attempt | None] = {}
        self.fail_at = fail_at  # counts whose solves are made to fail (tests of the search)
        self._heuristic = None
        self.coverage: dict[int, float] = {}  # short counts: the most of the path they covered, m
        self.converged: dict[int, Attempt] = {}  # per count on its own plan, the best converged solve (feasible or short)
        self.rebuilt: dict[int, Start] = {}  # count → start built from a degenerate solve of more cycles (tried first)
        self.hopped: set[int] = set()  # counts whose degenerate solve was made a start of fewer cycles
        self.rounds = 0  # times the hold's allowance was raised (see :meth:`held`)
        self._e2_needed: dict[int, float] = {}  # id of a solve (kept in self.solves) → its reference's ‖e2‖ bound, m
        self.hold = self._first_allowance()

    def _first_allowance(self) -> Allowance:
        """The a-priori allowance, or (acceleration free) the one of the heuristic's reference."""
        m = self.mission
        if not e2_from_reference(m):
            return allowance(m)
        h = self.heuristic()
        return allowance(m, HOLD_SLACK * float(hold_terms(m, h).e2.max()) if h is not None else 0.0)

    def heuristic(self) -> Design | None:
        if self._heuristic is None:
            try:
                self._heuristic = heuristic_design(self.mission)
            except (ValueError, ZeroDivisionError):
                self._heuristic = False
        return self._heuristic or None

    def held(self, a: Attempt) -> Attempt:
        """``a``'s count solved again under the hold's bound on ‖e2‖ that its own reference needs
        (times :data:`HOLD_SLACK`), until the solve keeps the allowance it was solved with; only
        when the mission leaves the acceleration free (see the module docstring). A raised
        allowance holds for every later solve, and every feasible count solved before is forgotten
        (a larger allowance only shrinks a count's feasible set: short and failed counts stay so).
        When the count is no longer feasible under it, the allowance is left as it was, and
        ``a`` returned: the certificate of the digital loop (designer.pipeline.assessed_design),
        which bounds ‖e2‖ period by period, then judges ``a``. At most :data:`HOLD_ROUNDS` raises."""
        m = self.mission
        if not e2_from_reference(m):
            return a
        while self.rounds < HOLD_ROUNDS:
            if id(a) not in self._e2_needed:
                self._e2_needed[id(a)] = float(hold_terms(m, _design_from(m, a, self, 0)).e2.max())
            e2 = self._e2_needed[id(a)]
            if e2 <= a.hold.e2:
                return a
            kept, known = self.hold, self.best
            self.hold = allowance(m, HOLD_SLACK * e2)
            self.best = {n: b for n, b in known.items() if b is None}
            own = a.problem.plan == plan(m, a.cycles)
            again = self.count(a.cycles) if own else self._run(m, a.problem.plan, a.as_start("own hold"))
            if again is None or not again.feasible or degenerate_cycles(again).size:
                self.hold, self.best, self.rounds = kept, known, HOLD_ROUNDS
                say(f"optimise: {a.cycles:4d} cycles  kept: its reference needs ‖e2‖ ≤ {e2:.4g} m, "
                    f"which it cannot be solved for (the certificate judges it with {kept.e2:.4g} m)")
                return a
            self.rounds += 1
            say(f"optimise: the hold's bound on ‖e2‖ raised to {self.hold.e2:.4g} m (the reference of {a.cycles} cycles needs {e2:.4g} m)")
            a = again
        return a

    def _run(self, mission: Mission, geo: Plan, start: Start, retry: dict | None = None) -> Attempt:
        if geo.segments is not None:  # the polyline segments holding the start's own arc ends
            geo = replace(geo, segments=mission.path.arc_segments(start.starts, start.deltas))
        own = dict(mission.design.solver_options)  # the mission's own options win over a retry's
        hold = self.hold if mission is self.mission else allowance(mission)
        options = {**{k: v for k, v in (retry or {}).items() if k not in own}, **(self.options or {})}
        if self.first_feasible:  # its first feasible solve answers a question of feasibility; moving the
            # arc ends across the path's vertices (solve.solve's rounds) would only make it faster
            tried = [solve_from(mission, geo, start, hold, options, elastic=True, first_feasible=True)]
        else:
            tried = solve(mission, geo, start, hold, options, elastic=True)
        if geo.cycles in self.fail_at and mission is self.mission:
            for a in tried:
                a.success, a.status = False, "Injected_Failure"
        for a in tried:
            a.paper_problem = mission is not self.mission
        self.solves.extend(tried)
        return tried[-1]

    def _heuristic_start(self, N: int) -> Start | None:
        """The heuristic's table when it has ``N`` cycles, its first ``N`` cycles when it has more (a
        start that keeps every row but the coverage); None otherwise. For the mission's own plan."""
        h = self.heuristic()
        if h is None or not h.feasible or h.cycles < N:
            return None
        if h.cycles == N:
            return from_design(h, "heuristic")
        return truncated(from_design(h, ""), N, f"the heuristic's first {N} cycles")

    def _constructed(self, mission: Mission, geo: Plan) -> Start:
        return constructed(mission, geo, self.hold if mission is self.mission else allowance(mission))

    def count(self, N: int, geo: Plan | None = None, thorough: bool = False) -> Attempt | None:
        """The best feasible solve of ``N`` cycles (None when it has none), from the first start that
        converges: the given design's, the nearest solved count's, the constructed one, then the
        cold start with IPOPT's other barrier update and the paper problem's solution. A count that
        comes out short keeps its coverage in :attr:`coverage` and, unless ``thorough``, is not
        tried again from the other starts (from one more up to :data:`SECOND_OPINION_CYCLES`)."""
        if geo is None and N in self.best:
            return self.best[N]
        m = self.mission
        own = plan(m, N)
        geo = own if geo is None else geo
        mine = geo == own
        d = m.design
        heuristic = self._heuristic_start(N) if mine else None

        def cold():  # the heuristic's start, else a constructed one
            return heuristic or self._constructed(m, geo)

        starts = [(lambda: self.rebuilt.pop(N), None)] if mine and N in self.rebuilt else []
        if self.warm is not None and self.warm.cycles == N:
            starts.append((lambda: _slowed(from_design(self.warm, "given design"), self.warm.peak_speed / d.v_max), None))
        near = self._nearest(N)
        if near is not None:
            starts.append((lambda: resampled(near.as_start(""), geo, m.path.length, f"from {near.cycles} cycles"), None))
        if not (starts and self.first_feasible and N > SECOND_OPINION_CYCLES):  # a large question of feasibility
            # asks its first start of N cycles only (each is a long solve, and its answer is "at most")
            starts.append((cold, None))
        if N <= SECOND_OPINION_CYCLES and heuristic is not None:
            starts.append((lambda: self._constructed(m, geo), None))  # the second opinion of a small count
        if not self.first_feasible or N <= SECOND_OPINION_CYCLES:  # a large question of feasibility stops here
            # The cold start again with IPOPT's other barrier update (it converges where the
            # default stalls on some problems, and stalls on others), then, the slowest, the
            # solution of the paper's problem (a solve of its own before the count's).
            starts.append((cold, RETRY_OPTIONS))
            if d.certified or d.exit_level != "fixed":
                starts.append((lambda: self._paper_start(geo), None))
        if self.first_only:
            starts = starts[:1]
        result, shorts = None, 0
        for make, retry in starts:
            start = make()
            if start is None:
                continue
            a = self._run(m, geo, start, retry)
            if (hops := a.feasible and degenerate_cycles(a).size > 0) and mine:
                self._rebuild(a)
            if a.feasible and not hops:
                result = a
                break
            if hops:  # a hop is never the count's answer; it counts as a short solve for the next start
                shorts += 1
                if not thorough and shorts >= (2 if N <= SECOND_OPINION_CYCLES else 1):
                    break
            elif a.short:
                shorts += 1
                if a.coverage > self.coverage.get(N, 0.0) and mine:
                    self.coverage[N], self.converged[N] = a.coverage, a
                if not thorough and shorts >= (2 if N <= SECOND_OPINION_CYCLES else 1):
                    break
        if result is None:
            say(f"optimise: {N:4d} cycles  " + (f"short: they cover at most {self.coverage[N]:.6g} of {m.path.length:.6g} m"
                                                 if N in self.coverage else "failed from every start"))
        if mine:
            self.best[N] = result
            if result is not None:
                self.converged[N] = result
        return result

    def _rebuild(self, a: Attempt) -> None:
        """The solve ``a`` (feasible, with degenerate cycles, designer.planning.optimise.degenerate)
        made a start of the count it really uses: kept for that count's first start when it is not
        solved yet; else solved now, and its best when faster (or when it had none)."""
        start = None if a.cycles in self.hopped else rebuilt(a)
        if start is None:  # no hop, or this count's hops were dropped once already (the next hop is much alike)
            return
        self.hopped.add(a.cycles)
        n, m = start.cycles, self.mission
        if n not in self.best:
            self.rebuilt[n] = start
            return
        b = self._run(m, plan(m, n), start)
        if b.feasible and degenerate_cycles(b).size:
            return self._rebuild(b)
        if b.feasible and (self.best[n] is None or b.mission_time < self.best[n].mission_time - 1e-9):
            say(f"optimise: {n:4d} cycles  {b.mission_time:.6g} s from {a.cycles} cycles' solve without its degenerate cycles")
            self.best[n] = self.converged[n] = b
            self.coverage.pop(n, None)

    def _paper_start(self, geo: Plan) -> Start | None:
        """The solution of the paper's problem (uncertified, exit at V_l) at the same count."""
        base = self.mission.replace("design.certified", False).replace("design.exit_level", "fixed")
        a = self._run(base, geo, replace(self._constructed(base, geo), source="constructed, the paper problem"))
        return a.as_start("paper problem") if a.feasible else None

    def _nearest(self, N: int) -> Attempt | None:
        """The converged solve (feasible, or short: its arcs are then stretched to the path) of the count nearest ``N``."""
        return min(self.converged.values(), key=lambda a: (abs(a.cycles - N), a.cycles), default=None)

    def time(self, N: int) -> float:
        a = self.count(N)
        return a.mission_time if a is not None else math.inf


#: The relative margin by which :func:`_slowed` keeps a start's peak speed below v_max: at v_max
#: exactly, rounding leaves its speed rows violated by ~1e-8 m/s, over the feasibility tolerance, and
#: the solve of a start that is feasible in every other row then wanders for a hundred iterations.
SLOWED_MARGIN = 1e-6


def _slowed(start: Start, factor: float) -> Start:
    """``start`` with every duration stretched by ``factor`` (when > 1) and :data:`SLOWED_MARGIN`:
    a design for a faster agent made to keep a lower v_max (the v_max bisection's start)."""
    return replace(start, durations=start.durations * max(1.0, factor) * (1.0 + SLOWED_MARGIN))


def optimised_design(mission: Mission, cycles: int | None = None, *, solver_options: dict | None = None,
                     quiet_progress: bool | None = None, warm: Design | None = None,
                     _fail_at: frozenset = frozenset()) -> Design:
    """Design the switching trajectory by the multi-phase NLP (docs/design.md §4).

    Parameters
    ----------
    mission : Mission
    cycles : int or None, pin the number of cycles (default ``mission.design.cycles``; when that
        is None too, the count is searched, see the module docstring)
    solver_options : dict, IPOPT options overriding the defaults and ``design.solver_options``
    quiet_progress : bool, silence (True) or allow (False) the progress lines on stderr; None
        keeps the caller's setting (designer.progress: they also need the ``designer`` logger at INFO)
    warm : Design, a table to start its own count from first (e.g. the last feasible design of a
        ``v_max`` bisection)

    Returns
    -------
    Design, kind "optimised", with ``solver`` = {"status", "iterations", "solve_time" (s, every
    solve), "build_time", "constraint_violation", "cycles", "warm_start", "candidates" (the best
    solve per count tried), "solves" (every IPOPT solve: count, status, iterations, seconds,
    violation, start), "least_cycles", "iteration_limit" (solves that ended there), "hold_e2" (m,
    the bound on ‖e2‖ the certified NLP kept for the digital loop's hold; 0 when none)}

    Raises
    ------
    InfeasibleDesign
        When no count is feasible; the message names the constraint group and by how much.
    """
    if quiet_progress is not None:
        with quiet(quiet_progress):
            return optimised_design(mission, cycles, solver_options=solver_options, warm=warm, _fail_at=_fail_at)
    pinned = cycles if cycles is not None else mission.design.cycles
    max_cycles = mission.design.max_cycles if pinned is None else pinned
    bounds = necessary_bounds(mission)
    raise_if_hopeless(mission, bounds, max_cycles)
    search = _Search(mission, solver_options, _fail_at, warm)
    if pinned is not None:
        if search.count(pinned, thorough=True) is None:
            search.count(pinned + 1)  # a degenerate solve of one more cycle is a start of the pinned count
        best_n = pinned if search.best.get(pinned) is not None else None
    else:
        best_n = search_counts(search, max(1, bounds.least_cycles), max_cycles)
    if best_n is None:
        raise InfeasibleDesign(why_not(mission, search.solves, pinned))
    best = search.held(_member_search(search, search.best[best_n]))
    return _design_from(mission, best, search, bounds.least_cycles)


@dataclass(frozen=True)
class Cover:
    """What :func:`coverage` found.

    design : Design or None, a feasible design of at most the count asked (None: none found)
    covered : float, m: the path's length with a design; without, the most of it an elastic solve
        covered (0 when no start converged)
    iterations : int, IPOPT's iterations over every solve made
    capped : bool, whether a solve ended undecided (:data:`UNDECIDED`: at IPOPT's iteration limit, or
        on a NaN): without a design the answer is then undecided (more iterations, or another start,
        might have covered the path), not "no"
    """

    design: Design | None
    covered: float
    iterations: int = 0
    capped: bool = False


def coverage(mission: Mission, cycles: int, warm: Design | None = None, *, first_only: bool = False) -> Cover:
    """Whether ``cycles`` cycles can cover the mission's path, and how much of it they cover.

    The count is solved as :func:`optimised_design` solves it pinned, from ``warm`` first, except
    that a solve stops at its first iterate that keeps every row and the hold's allowance is not
    raised (that only changes which design is returned, never whether one is); above
    :data:`SECOND_OPINION_CYCLES` cycles, a solve that comes out short is final too, and only the
    first of the given, the nearest and the cold start is tried. Each start is solved once: its arc
    ends are not moved across the path's vertices (designer.planning.optimise.solve.solve), which
    only makes a feasible solve faster. Such a solve is given up when its gap to the rows it must
    keep (the path's coverage among them) stops falling (designer.planning.optimise.stall), else
    it runs to the mission's iteration limit (``design.solver_options`` max_iter), and then says so
    (:attr:`Cover.capped`). A covering solve with a degenerate cycle answers through the count
    below, solved from its other cycles (the question is "at most"). ``first_only``: every count
    is asked from its first start only (``warm`` when it has the count, the rebuilt start of a count
    below a degenerate solve), at any count: a quick question whose "no" may be wrong
    (designer.campaign.compare asks the last feasible speed's count so).

    Raises
    ------
    InfeasibleDesign
        When the necessary bounds already rule the count out (designer.planning.optimise.bounds).
    """
    bounds = necessary_bounds(mission)
    raise_if_hopeless(mission, bounds, cycles)
    search = _Search(mission, None, warm=warm, first_feasible=True, first_only=first_only)
    a = search.count(cycles, thorough=cycles <= SECOND_OPINION_CYCLES)
    while a is None and search.rebuilt:  # each rebuilt count is below the one solved before it
        a = search.count(max(search.rebuilt))
    iterations = sum(max(s.iterations, 0) for s in search.solves)
    if a is None:
        capped = any(s.status in UNDECIDED for s in search.solves)
        return Cover(None, search.coverage.get(cycles, 0.0), iterations, capped)
    return Cover(_design_from(mission, a, search, bounds.least_cycles), mission.path.length, iterations)


def _member_search(search: _Search, best: Attempt) -> Attempt:
    """With several GPS regions, choose the region each cycle returns to (docs/design.md: the one that
    makes the mission fastest). The count search used the nearest region per cycle (the
    heuristic's rule); at the best count, one greedy pass tries every other region for each cycle
    in turn and keeps a change that shortens the mission. Not an exhaustive search over all
    ``M^N`` assignments."""
    mission = search.mission
    leaves = union_members(mission.gps)
    geo = best.problem.plan
    if len(leaves) < 2 or geo.kind != "free":
        return best
    N = best.cycles
    returns = list(geo.return_member)
    reach = mission.design.v_max * necessary_bounds(mission).dwell / PEAK_RATE  # farthest one dwell can go
    path, depth = mission.path, mission.design.cushion_depth
    for i in range(N):
        r_i = path.point(geo.starts[i] + geo.delta)
        q_i = path.point(geo.starts[i])
        out_i = float(leaves[geo.exit_member[i]].signed_distance(q_i))
        for m in range(len(leaves)):
            if m == returns[i]:
                continue
            # Skip regions this cycle cannot reach back, or the next cycle cannot start from, in one dwell.
            back = float(leaves[m].signed_distance(r_i)) + depth
            if out_i + geo.delta + back > reach:
                continue
            if i + 1 < N and depth + float(leaves[m].signed_distance(path.point(geo.starts[i + 1]))) > reach:
                continue
            trial = returns.copy()
            trial[i] = m
            try:
                g = plan(mission, N, tuple(trial))
            except (ValueError, ZeroDivisionError):
                continue
            if any(leaves[k].nlp_kind == "other" for k in g.return_member):
                continue
            a = search.count(N, g)
            if a is not None and a.mission_time < best.mission_time - 1e-9:
                best, returns = a, trial
    return best


def _design_from(mission: Mission, attempt: Attempt, search: _Search, least_cycles: int) -> Design:
    """The phase table of a solution, with V̄ propagated exactly from V(0) (eqs. 22, 24)."""
    prob = attempt.problem
    phases = phase_table(mission, attempt)
    solves = [s.row() for s in search.solves]
    solver = {
        "status": attempt.status,
        "iterations": attempt.iterations,
        "solve_time": sum(s.solve_time for s in search.solves),
        "build_time": sum(s.build_time for s in search.solves),
        "constraint_violation": attempt.violation,
        "cycles": prob.cycles,
        "warm_start": attempt.start,
        "exit_level": mission.design.exit_level,
        "certified": mission.design.certified,
        "geometry": prob.plan.kind,
        "return_regions": list(prob.plan.return_member),
        "least_cycles": least_cycles,
        "hold_e2": attempt.hold.e2,
        "iteration_limit": sum(s.status == "Maximum_Iterations_Exceeded" for s in search.solves),
        "candidates": candidate_rows(search.best, search.solves),
        "solves": solves,
    }
    rest = as_point(mission.x_hat0[mission.p:])
    return Design("optimised", tuple(phases), rest, feasible=attempt.feasible, solver=solver, certified=mission.design.certified)
