"""One IPOPT solve of one cycle count, its options, and the progress lines.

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
from designer.mission.model import Mission
from designer.planning.optimise.builder import Problem, problem
from designer.planning.optimise.derivatives import derivative_functions
from designer.planning.optimise.guesses import Start, from_solution, pack, parameters
from designer.planning.optimise.hold import Allowance
from designer.planning.optimise.plan import Plan
from designer.progress import say

#: IPOPT's options (its own names). The tolerances fit the problem: every constraint row is in
#: seconds, metres or a logarithm (designer.planning.optimise.constraints), and validation checks the
#: limits to 1e-7 with the NLP's relative margin 1e-8 inside. An iteration count that 1000
#: wasted iterations used to reach is cut at ``max_iter``: a solve that stalls there is retried
#: from another start by the search, which is faster than letting it wander.
IPOPT_OPTIONS = {
    "print_level": 0,
    "sb": "yes",
    "linear_solver": "mumps",
    "mu_strategy": "monotone",
    "tol": 1e-8,
    "constr_viol_tol": 1e-9,
    "acceptable_tol": 1e-6,
    "acceptable_constr_viol_tol": 1e-9,
    "acceptable_iter": 8,
    "max_iter": 400,
}

#: A solution is feasible when no constraint row is violated by more than this (its row's unit).
FEASIBLE_VIOLATION = 1e-8

#: Rounds of moving polyline arc ends across vertices (see :func:`solve`).
SEGMENT_ROUNDS = 6

def options(mission: Mission, overrides: dict | None = None) -> dict:
    """IPOPT's options: the defaults, then the mission's ``design.solver_options``, then ``overrides``."""
    out = dict(IPOPT_OPTIONS)
    out.update(dict(mission.design.solver_options))
    out.update(overrides or {})
    return out


def _solver(mission: Mission, prob: Problem, opts: dict) -> tuple[ca.Function, float]:
    """The nlpsol of ``prob`` for IPOPT options ``opts`` (built once per set) and its build time;
    its derivatives come from the per-cycle blocks (designer.planning.optimise.derivatives)."""
    key = tuple(sorted(opts.items()))
    if key in prob.solvers:
        return prob.solvers[key], 0.0
    clock = time.perf_counter()
    nlp = {"x": prob.x, "p": prob.p, "f": prob.f, "g": prob.g}
    if "derivatives" not in prob.parts:  # the same for every set of options
        prob.parts["derivatives"] = derivative_functions(mission, prob)
    solver = ca.nlpsol(f"designer_nlp_{prob.cycles}", "ipopt", nlp, {"ipopt": dict(opts), "print_time": False,
                                                                  "show_eval_warnings": False, **prob.parts["derivatives"]})
    prob.solvers[key] = solver
    return solver, time.perf_counter() - clock


@dataclass
class Attempt:
    """One IPOPT solve of one cycle count.

    status, success, iterations : IPOPT's return status and iteration count
    solve_time, build_time : s (build: 0 when the problem and its solver were cached)
    violation : the largest constraint violation; worst_group, worst_violation name its group
    mission_time : s (of the solution, feasible or not)
    start : where the solve started (Start.source)
    hold : the hold's allowance it was solved with; params : its parameter vector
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

    @property
    def feasible(self) -> bool:
        return self.success and self.violation <= FEASIBLE_VIOLATION

    def row(self) -> dict:
        """The solve's record in ``design.solver["solves"]``."""
        return {"cycles": self.cycles, "status": self.status, "feasible": self.feasible,
                "iterations": self.iterations, "solve_time": self.solve_time, "build_time": self.build_time,
                "constraint_violation": self.violation, "worst_group": self.worst_group or None,
                "mission_time": self.mission_time if self.feasible else None, "start": self.start}

    def as_start(self, source: str) -> Start:
        return from_solution(self.problem, self.x, self.params, source)


def solve_from(mission: Mission, geo: Plan, start: Start, hold: Allowance, solver_options: dict | None = None) -> Attempt:
    """Solve the NLP of ``geo`` from ``start`` once, keeping the hold's allowance ``hold``; prints
    the progress line."""
    prob, build = problem(mission, geo)
    solver, build_solver = _solver(mission, prob, options(mission, solver_options))
    pv = parameters(mission, hold)
    x0 = pack(mission, prob, start, hold)
    clock = time.perf_counter()
    sol = solver(x0=x0, p=pv, lbx=prob.lbx, ubx=prob.ubx, lbg=prob.lbg, ubg=prob.ubg)
    interrupt.check()  # IPOPT may have swallowed a Ctrl-C
    elapsed = time.perf_counter() - clock
    stats = solver.stats()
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
        cycles=prob.cycles, status=str(stats.get("return_status", "?")), success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", -1)), solve_time=elapsed, build_time=build + build_solver,
        violation=float(viol.max()) if viol.size else 0.0, worst_group=worst_group, worst_violation=worst,
        mission_time=total, x=x, lam_g=np.array(sol["lam_g"]).ravel(), start=start.source, problem=prob,
        hold=hold, params=pv,
    )
    say(f"optimise: {attempt.cycles:4d} cycles  {attempt.status:<28s} {attempt.iterations:4d} it  {elapsed:6.2f} s"
        + (f" (+{attempt.build_time:.2f} s build)" if attempt.build_time else "")
        + f"  mission {total:.4f} s" + ("" if attempt.feasible else " (infeasible)") + f"  [{start.source}]")
    return attempt


def solve(mission: Mission, geo: Plan, start: Start, hold: Allowance, solver_options: dict | None = None) -> list[Attempt]:
    """Solve from ``start``; on a polyline, arc ends that the solution pushes against a vertex
    are moved to the neighbouring segment and the problem re-solved from the solution, up to
    :data:`SEGMENT_ROUNDS` times, while it gets faster. Returns every solve, the best last."""
    tried = [solve_from(mission, geo, start, hold, solver_options)]
    best = tried[0]
    for _ in range(SEGMENT_ROUNDS):
        g = best.problem.plan
        if g.segments is None or not best.feasible:
            break
        moved = _moved_segments(mission, best)
        if moved is None:
            break
        trial = solve_from(mission, replace(g, segments=moved), best.as_start(best.start), hold, solver_options)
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
    """Why no count was feasible: the attempt closest to feasible, its group and violation."""
    worst = min(tried, key=lambda a: a.worst_violation if a.worst_group else math.inf)
    counts = sorted({a.cycles for a in tried})
    span = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    unit = worst.problem.units.get(worst.worst_group, "")
    return (
        f"no feasible design with {span} cycles (v_max {mission.design.v_max:g} m/s): at best "
        f"({worst.cycles} cycles) IPOPT ends with status {worst.status} and constraint group "
        f"'{worst.worst_group or '?'}' violated by {worst.worst_violation:.3g}" + (f" (in {unit})" if unit else "")
    )
