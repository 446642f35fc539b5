"""One IPOPT solve of one cycle count, its options, and the progress lines.

A count is solved *elastic* where its arcs are free (plans "disk" and "free"): the row by which
the arcs cover the path (Σδ = L) becomes Σδ ≤ L, and the objective rewards covered arc at
:func:`coverage_weight` s/m. That problem is feasible at every count, so IPOPT converges on it
instead of wandering where the count is too small, and its answer says which: where the count can
cover the path, the weight (an exact penalty, far above the row's multiplier at a time optimum)
makes its solution the time optimum of the count itself; where it cannot, the solution covers as
much of the path as the count can, which tells the cycle search how many cycles it lacks.

The IPOPT options live in :data:`IPOPT_OPTIONS`; a mission's ``design.solver_options`` and the
``solver_options`` of a Python call override them key by key. Every solve prints one line on
stderr (count, status, iterations, seconds, mission time) unless silenced by
:func:`designer.progress.quiet`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from designer import interrupt
from designer.mission.ipopt import checked_options
from designer.mission.model import Mission
from designer.planning.optimise.builder import Problem, problem
from designer.planning.optimise.derivatives import derivative_functions
from designer.planning.optimise.guesses import Start, arc_time, from_solution, pack, parameters
from designer.planning.optimise.hold import Allowance
from designer.planning.optimise.plan import Plan
from designer.planning.optimise.stall import Stall
from designer.progress import say

#: IPOPT's options (its own names). The tolerances fit the problem: every constraint row is in
#: seconds, metres or a logarithm (designer.planning.optimise.constraints), and validation checks the
#: limits to 1e-7 with the NLP's relative margin 1e-8 inside. An iteration count that 1000
#: wasted iterations used to reach is cut at ``max_iter``: a solve that stalls there is retried
#: from another start by the search, which is faster than letting it wander. The barrier update
#: is IPOPT's adaptive one: it starts μ from the start's own complementarity, so a start from a
#: neighbouring solution converges in tens of iterations where the monotone update's μ₀ = 0.1 pushes
#: it back into the interior (on the pinned sweep of bench/bench_nlp.py --survey the monotone update
#: ended 3 of 53 solves at the iteration limit and 3 in infeasibility, the adaptive one none of 42).
IPOPT_OPTIONS = {
    "print_level": 0,
    "sb": "yes",
    "linear_solver": "mumps",
    "mu_strategy": "adaptive",
    "tol": 1e-8,
    "constr_viol_tol": 1e-9,
    "acceptable_tol": 1e-6,
    "acceptable_constr_viol_tol": 1e-9,
    "acceptable_iter": 8,
    "max_iter": 400,
}

#: A solution is feasible when no constraint row is violated by more than this (its row's unit).
FEASIBLE_VIOLATION = 1e-8

#: The elastic problem's reward per metre of covered arc, in units of the least time a metre of arc
#: takes at the limits (:func:`coverage_weight`). The coverage row's multiplier at a time optimum is
#: about 1.3 of that unit on the long loops of bench/bench_nlp.py, at the least count that covers them too.
ELASTIC_WEIGHT = 50.0

#: Rounds of moving polyline arc ends across vertices (see :func:`solve`).
SEGMENT_ROUNDS = 6

def options(mission: Mission, overrides: dict | None = None) -> dict:
    """IPOPT's options: the defaults, then the mission's ``design.solver_options``, then ``overrides``
    (checked against designer.mission.ipopt's allow-list, as the mission's are when it is read).

    Raises
    ------
    ValueError
        Naming the first override refused.
    """
    out = dict(IPOPT_OPTIONS)
    out.update(dict(mission.design.solver_options))
    out.update(checked_options(overrides or {}))
    return out


def coverage_weight(mission: Mission, cycles: int) -> float:
    """The elastic problem's reward for covered arc, s/m: :data:`ELASTIC_WEIGHT` times the least
    time per metre of an arc of ``L / cycles`` at the limits (v_max, and a_max when set)."""
    arc = mission.path.length / cycles
    return ELASTIC_WEIGHT * arc_time(arc, mission) / arc


def _solver(mission: Mission, prob: Problem, opts: dict) -> tuple[ca.Function, Stall, float]:
    """The nlpsol of ``prob`` for IPOPT options ``opts`` with its stall test (built once per set)
    and its build time; its derivatives come from the per-cycle blocks
    (designer.planning.optimise.derivatives)."""
    key = tuple(sorted(opts.items()))
    if key in prob.solvers:
        return (*prob.solvers[key], 0.0)
    clock = time.perf_counter()
    nlp = {"x": prob.x, "p": prob.p, "f": prob.f, "g": prob.g}
    if "derivatives" not in prob.parts:  # the same for every set of options
        prob.parts["derivatives"] = derivative_functions(mission, prob)
    stall = Stall(f"stall_{prob.cycles}", prob.x.numel(), prob.g.numel(), FEASIBLE_VIOLATION)
    solver = ca.nlpsol(f"designer_nlp_{prob.cycles}", "ipopt", nlp, {"ipopt": dict(opts), "print_time": False,
                                                                  "show_eval_warnings": False, "iteration_callback": stall,
                                                                  **prob.parts["derivatives"]})
    prob.solvers[key] = (solver, stall)
    return solver, stall, time.perf_counter() - clock


@dataclass
class Attempt:
    """One IPOPT solve of one cycle count.

    status, success, iterations : IPOPT's return status and iteration count
    solve_time, build_time : s (build: 0 when the problem and its solver were cached)
    violation : the largest constraint violation; worst_group, worst_violation name its group
    mission_time : s (of the solution, feasible or not)
    start : where the solve started (Start.source)
    hold : the hold's allowance it was solved with; params : its parameter vector
    elastic : solved elastic (see the module docstring); coverage : m, the path its arcs cover
    paper_problem : a solve of the paper's problem (uncertified, exit at V_l), made as a start only
    """

    cycles: int
    status: str
    success: bool
    iterations: int
    solve_time: float
    build_time: float
    violation: float
    worst_group: str
    worst_violation: float
    mission_time: float
    x: np.ndarray
    lam_g: np.ndarray
    start: str
    problem: Problem
    hold: Allowance
    params: np.ndarray
    elastic: bool = False
    coverage: float = math.nan
    paper_problem: bool = False

    @property
    def feasible(self) -> bool:
        """Converged, and within :data:`FEASIBLE_VIOLATION` of every row of the problem itself
        (an elastic solve only when its arcs cover the path)."""
        return self.success and self.violation <= FEASIBLE_VIOLATION

    @property
    def short(self) -> bool:
        """An elastic solve that converged with arcs that do not cover the path: the count lacks cycles."""
        return self.elastic and self.success and not self.feasible and self.worst_group == "arc_coverage"

    def row(self) -> dict:
        """The solve's record in ``design.solver["solves"]``."""
        return {"cycles": self.cycles, "status": self.status, "feasible": self.feasible,
                "iterations": self.iterations, "solve_time": self.solve_time, "build_time": self.build_time,
                "constraint_violation": self.violation, "worst_group": self.worst_group or None,
                "mission_time": self.mission_time if self.feasible else None, "start": self.start,
                "elastic": self.elastic, "coverage": self.coverage, "paper_problem": self.paper_problem}

    def as_start(self, source: str) -> Start:
        return from_solution(self.problem, self.x, self.params, source)


def solve_from(mission: Mission, geo: Plan, start: Start, hold: Allowance, solver_options: dict | None = None,
               elastic: bool = False, first_feasible: bool = False) -> Attempt:
    """Solve the NLP of ``geo`` from ``start`` once, keeping the hold's allowance ``hold``, elastic
    or not (see the module docstring; only where the plan's arcs are free); ``first_feasible``:
    stop at the first iterate that keeps every row (designer.planning.optimise.stall). Prints the
    progress line."""
    prob, build = problem(mission, geo)
    solver, stall, build_solver = _solver(mission, prob, options(mission, solver_options))
    elastic = elastic and geo.kind != "fixed"
    pv = parameters(mission, hold, coverage_weight(mission, geo.cycles) if elastic else 0.0)
    x0 = pack(mission, prob, start, hold)
    lbg = prob.lbg.copy()
    if elastic:
        lbg[prob.groups["arc_coverage"]] = -math.inf
    stall.arm(lbg, prob.ubg, prob.lbg, first_feasible)
    clock = time.perf_counter()
    sol = solver(x0=x0, p=pv, lbx=prob.lbx, ubx=prob.ubx, lbg=lbg, ubg=prob.ubg)
    interrupt.check()  # IPOPT may have swallowed a Ctrl-C
    elapsed = time.perf_counter() - clock
    stats = solver.stats()
    status, success = str(stats.get("return_status", "?")), bool(stats.get("success", False))
    if stall.stopped:  # the stall test ended the solve: its best feasible iterate is the answer
        best = stall.best
        sol = {"x": best.x, "g": best.g, "lam_g": best.lam_g}
        status, success = f"{'Feasible' if first_feasible else 'Stalled'}_At_Iteration_{best.iteration}", True
    elif stall.hopeless:  # no feasible iterate, and no progress towards one
        status, success = f"Hopeless_At_Iteration_{stats.get('iter_count', -1)}", False
    x = np.array(sol["x"]).ravel()
    gval = np.array(sol["g"]).ravel()
    viol = np.maximum(np.maximum(prob.lbg - gval, gval - prob.ubg), 0.0)
    viol = np.where(np.isfinite(viol), viol, np.inf)
    worst_group, worst = "", 0.0
    for name, ix in prob.groups.items():
        v = float(viol[ix].max()) if ix.size else 0.0
        if v > worst:
            worst_group, worst = name, v
    total = float(prob.evaluate(x=x, p=pv)["mission_time"])
    attempt = Attempt(
        cycles=prob.cycles, status=status, success=success,
        iterations=int(stats.get("iter_count", -1)), solve_time=elapsed, build_time=build + build_solver,
        violation=float(viol.max()) if viol.size else 0.0, worst_group=worst_group, worst_violation=worst,
        mission_time=total, x=x, lam_g=np.array(sol["lam_g"]).ravel(), start=start.source, problem=prob,
        hold=hold, params=parameters(mission, hold), elastic=elastic,
        coverage=float(x[prob.variables["delta"]].sum()),
    )
    outcome = (f"covers {attempt.coverage:.6g} of {mission.path.length:.6g} m" if attempt.short
               else f"mission {total:.4f} s" + ("" if attempt.feasible else " (infeasible)"))
    say(f"optimise: {attempt.cycles:4d} cycles  {attempt.status:<28s} {attempt.iterations:4d} it  {elapsed:6.2f} s"
        + (f" (+{attempt.build_time:.2f} s build)" if attempt.build_time else "")
        + f"  {outcome}  [{'elastic, ' if elastic else ''}{start.source}]")
    return attempt


def solve(mission: Mission, geo: Plan, start: Start, hold: Allowance, solver_options: dict | None = None,
          elastic: bool = False, first_feasible: bool = False) -> list[Attempt]:
    """Solve from ``start``; on a polyline, arc ends that the solution pushes against a vertex
    are moved to the neighbouring segment and the problem re-solved from the solution, up to
    :data:`SEGMENT_ROUNDS` times, while it gets faster. Returns every solve, the best last."""
    tried = [solve_from(mission, geo, start, hold, solver_options, elastic, first_feasible)]
    best = tried[0]
    for _ in range(SEGMENT_ROUNDS):
        g = best.problem.plan
        if g.segments is None or not best.feasible:
            break
        moved = _moved_segments(mission, best)
        if moved is None:
            break
        trial = solve_from(mission, replace(g, segments=moved), best.as_start(best.start), hold, solver_options, elastic,
                           first_feasible)
        tried.append(trial)
        if not (trial.feasible and trial.mission_time < best.mission_time - 1e-9):
            break
        best = trial
    tried.remove(best)
    return tried + [best]


def _moved_segments(mission: Mission, attempt: Attempt):
    """Segments of the arc ends after moving those whose segment bound is binding (by its
    multiplier) across the vertex; None when none is."""
    prob = attempt.problem
    ix = prob.groups["arc_end_segments"]
    lam = np.abs(attempt.lam_g[ix]).reshape(-1, 4)  # rows: start ≥ lower, start ≤ upper, end ≥ lower, end ≤ upper
    s = attempt.x[prob.variables["s"]]
    d = attempt.x[prob.variables["delta"]]
    path = mission.path
    tol = 1e-7 * max(1.0, path.length)
    values = {}  # knot value → nudge
    for i in range(len(s)):
        for value, low, high in ((s[i], lam[i, 0], lam[i, 1]), (s[i] + d[i], lam[i, 2], lam[i, 3])):
            if max(low, high) > 1e-8:
                key = round(float(value) / tol)
                nudge = -1.0 if low > high else 1.0
                if key not in values or max(low, high) > values[key][1]:
                    values[key] = (nudge, max(low, high))
    if not values:
        return None

    def nudged(value):
        key = round(float(value) / tol)
        return float(value) + (values[key][0] * 1e3 * tol if key in values else 0.0)

    moved = tuple(path.segment_at(nudged(s[i]), True) + path.segment_at(nudged(s[i] + d[i]), False) for i in range(len(s)))
    return None if moved == prob.plan.segments else moved


def failure_message(mission: Mission, tried: list[Attempt]) -> str:
    """Why no count was feasible: the attempt closest to feasible, its group and violation (the
    solves of the paper's problem, made only as starts, are not the mission's own)."""
    own = [a for a in tried if not a.paper_problem] or tried
    worst = min(own, key=lambda a: a.worst_violation if a.worst_group else math.inf)
    counts = sorted({a.cycles for a in tried})
    span = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    unit = worst.problem.units.get(worst.worst_group, "")
    shortfall = (f": its arcs cover at most {worst.coverage:.4g} of the path's {mission.path.length:.4g} m while "
                 "keeping every other constraint" if worst.short else "")
    return (
        f"no feasible design with {span} cycles (v_max {mission.design.v_max:g} m/s): at best "
        f"({worst.cycles} cycles) IPOPT ends with status {worst.status} and constraint group "
        f"'{worst.worst_group or '?'}' violated by {worst.worst_violation:.3g}" + (f" (in {unit})" if unit else "")
        + shortfall
    )
