"""Start points of the NLP: constructed, from a phase table, from a solution, and resampled from
a neighbouring cycle count's solution.

A :class:`Start` holds a start in physical terms (durations, arcs, points); :func:`pack` turns it
into the decision vector of a problem, carrying ℓ = ln V̄ along its own durations (eqs. 22, 24) and,
for a certified problem, choosing each ρ* as the largest fraction of A the geometry certifies from
that ℓ — so the start is consistent: its linkage and depth rows hold, only its dwell rows may not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.geometry import union_members
from designer.mission.model import Mission
from designer.mission.settings import DesignSettings
from designer.planning.dwell import rates
from designer.planning.optimise.builder import RHO_MAX, T_MIN, Problem, PARAMS
from designer.planning.optimise.constraints import ACCEL_RHO, CERTIFY_SIGMA, EPS_M
from designer.planning.optimise.hold import Allowance
from designer.planning.optimise.plan import Plan
from designer.planning.phases import PEAK_ACCEL, PEAK_RATE, Design
from designer.planning.trajectory import smoother_step


@dataclass(frozen=True)
class Start:
    """A start of the NLP, per cycle.

    durations : ndarray (N, 4), s: T_A, T_U1, T_U2, T_U3
    starts, deltas : ndarray (N,), m: the arcs
    exits, cushions : ndarray (N, p), m
    source : str, where it came from (reported in ``design.solver``)
    """

    durations: np.ndarray
    starts: np.ndarray
    deltas: np.ndarray
    exits: np.ndarray
    cushions: np.ndarray
    source: str

    @property
    def cycles(self) -> int:
        return len(self.starts)


def parameters(mission: Mission, hold: Allowance, coverage_weight: float = 0.0) -> np.ndarray:
    """The parameter vector of a problem (unused ones get a harmless 1), in :data:`PARAMS` order;
    ``coverage_weight`` (s/m) is the elastic problem's reward for covered arc (0: the problem itself)."""
    d = mission.design
    values = {"v_max": d.v_max, "a_max": d.a_max or 1.0, "u_max": d.u_max or 1.0,
              "energy_weight": d.energy_weight, "cushion_depth": d.cushion_depth,
              "hold_e2": hold.e2, "hold_V": hold.V, "coverage_weight": coverage_weight}
    return np.array([values[name] for name in PARAMS], float)


def segment_time(distance: float, mission: Mission, design: DesignSettings | None = None) -> float:
    """Least duration of a straight segment of ``distance`` m under v_max (and a_max), s; those of
    ``design`` when given (limits no mission file may set, such as an unbounded v_max), else the mission's."""
    d = design or mission.design
    t = PEAK_RATE * distance / d.v_max
    if d.a_max is not None:
        t = max(t, math.sqrt(PEAK_ACCEL * distance / d.a_max))
    return t


def arc_time(delta: float, mission: Mission, design: DesignSettings | None = None) -> float:
    """Least duration of U2 over an arc of ``delta`` m of the mission's path under v_max (and a_max with
    the centripetal term), s; the limits of ``design`` when given, as in :func:`segment_time`."""
    d = design or mission.design
    t = PEAK_RATE * delta / d.v_max
    if d.a_max is not None:
        kappa = mission.path.max_curvature()
        S1, S2 = smoother_step(ACCEL_RHO, 1), smoother_step(ACCEL_RHO, 2)
        t = max(t, float(np.max(((delta * S2) ** 2 + kappa**2 * (delta * S1) ** 4) ** 0.25)) / math.sqrt(d.a_max))
    return t


def constructed(mission: Mission, geo: Plan, hold: Allowance) -> Start:
    """Equal arcs from the plan's start, through the plan's exit and cushion points, each segment as
    fast as the limits allow and each A long enough for (18) — for a certified design counted to
    the last moment GPS is certain (see :func:`_certified_stay`)."""
    r = rates(mission)
    path, p = mission.path, mission.p
    leaves = [mission.gps] if geo.kind == "disk" else union_members(mission.gps)
    here, V = np.asarray(mission.x_hat0[:p], float), mission.V0
    durations = []
    for i in range(geo.cycles):
        q, rr = path.point(geo.starts[i]), path.point(geo.starts[i] + geo.delta)
        b, cushion = np.asarray(geo.exits[i], float), np.asarray(geo.cushions[i], float)
        t_a = max(r.dt_a_min(V), segment_time(float(np.linalg.norm(b - here)), mission), 10 * T_MIN)
        t1 = max(segment_time(float(np.linalg.norm(q - b)), mission), 10 * T_MIN)
        t2 = max(arc_time(geo.delta, mission), 10 * T_MIN)
        t3 = max(segment_time(float(np.linalg.norm(cushion - rr)), mission), 10 * T_MIN)
        if mission.design.certified:
            leaf = leaves[0 if geo.kind == "disk" else geo.exit_member[i]]
            t_a, V_exit = _certified_stay(mission, leaf, here, b, V, t_a, hold)
        else:
            V_exit = float(r.decay(V, t_a))
        durations.append((t_a, t1, t2, t3))
        here, V = cushion, float(r.growth(V_exit, t1 + t2 + t3))
    return Start(np.array(durations), np.array(geo.starts, float), np.full(geo.cycles, geo.delta),
                 np.array(geo.exits, float), np.array(geo.cushions, float), "constructed")


def from_design(design: Design, source: str) -> Start:
    """The start of a phase table (e.g. the heuristic's)."""
    by = {k: [ph for ph in design.phases if ph.kind == k] for k in ("A", "U1", "U2", "U3")}
    return Start(np.array([[ph.duration for ph in by[k]] for k in ("A", "U1", "U2", "U3")]).T,
                 np.array([ph.arc_start for ph in by["U2"]]), np.array([ph.arc_length for ph in by["U2"]]),
                 np.array([ph.end for ph in by["A"]], float), np.array([ph.end for ph in by["U3"]], float), source)


def from_solution(prob: Problem, x: np.ndarray, pv: np.ndarray, source: str) -> Start:
    """The start of a solved problem's decision vector ``x`` (solved with parameters ``pv``)."""
    named = prob.evaluate(x=x, p=pv)
    v = {name: x[ix] for name, ix in prob.variables.items()}
    return Start(np.column_stack([v["T_A"], v["T_U1"], v["T_U2"], v["T_U3"]]), v["s"], v["delta"],
                 np.array(named["exit"]).T, np.array(named["cushion"]).T, source)


def truncated(start: Start, N: int, source: str) -> Start:
    """The first ``N`` cycles of a start of more cycles, as they are. Its arcs cover only part of
    the path, so where each cycle of ``start`` keeps its own rows (a feasible heuristic's), it is a
    feasible start of the elastic problem of ``N`` cycles (designer.planning.optimise.solve)."""
    return Start(start.durations[:N], start.starts[:N], start.deltas[:N], start.exits[:N], start.cushions[:N], source)


def without(start: Start, dropped, source: str) -> Start:
    """``start`` with the cycles ``dropped`` (indices) removed and the others kept as they are: a
    solution of N cycles whose dropped cycles are degenerate hops (arcs of next to nothing) made a
    start of fewer cycles. Its arcs still cover what ``start``'s covered, less the dropped arcs."""
    keep = np.setdiff1d(np.arange(start.cycles), np.asarray(dropped, int))
    return Start(start.durations[keep], start.starts[keep], start.deltas[keep], start.exits[keep],
                 start.cushions[keep], source)


def resampled(start: Start, geo: Plan, length: float, source: str) -> Start:
    """A neighbouring count's start moved to the plan ``geo``'s count: the first cycle (from x̂(0))
    kept, the others interpolated along the path (neighbouring counts' optima are nearly alike
    cycle by cycle); the arcs rescaled to tile the path, U2 keeping its speed. When ``start``'s
    arcs cover less than the path (an elastic solve's short count), its exit and cushion points lie
    where its own arcs were, so the plan's arcs and points are taken instead."""
    N = geo.cycles
    M = start.cycles
    if M == N:
        return Start(start.durations, start.starts, start.deltas, start.exits, start.cushions, source)
    u_old = (np.cumsum(start.deltas) - 0.5 * start.deltas) / max(start.deltas.sum(), 1e-300)
    rate = start.durations[:, 2] / np.maximum(start.deltas, 1e-12)  # s per m of arc
    u_new = (np.arange(N) + 0.5) / N

    def at(values):
        values = np.asarray(values, float)
        if M == 1:
            return np.repeat(values[:1], N, axis=0)
        cols = values.reshape(M, -1)
        out = np.column_stack([np.interp(u_new[1:], u_old[1:], cols[1:, k]) for k in range(cols.shape[1])]) if N > 1 else np.empty((0, cols.shape[1]))
        return np.vstack([cols[:1], out]).reshape((N,) + values.shape[1:])

    durations = at(start.durations)
    if start.deltas.sum() < length * (1.0 - 1e-9):
        starts, deltas = np.array(geo.starts, float), np.full(N, geo.delta)
        exits, cushions = np.array(geo.exits, float), np.array(geo.cushions, float)
    else:
        deltas = at(start.deltas * M / N)
        deltas *= length / deltas.sum()
        if M > 1 and start.starts[1] < start.starts[0]:
            # an open path swept from its end: arc i is [s_i, s_i + δ_i] with s_{i+1} = s_i − δ_{i+1}
            starts = start.starts[0] + start.deltas[0] - np.cumsum(deltas)
        else:
            starts = start.starts[0] + np.concatenate([[0.0], np.cumsum(deltas[:-1])])
        exits, cushions = at(start.exits), at(start.cushions)
    durations[:, 2] = at(rate) * deltas
    return Start(np.maximum(durations, T_MIN), starts, deltas, exits, cushions, source)


def exit_variables(mission: Mission, geo: Plan, exits: np.ndarray) -> dict:
    """The exit decision values of points ``exits`` (N, p): arc length along a disk member's
    circle (unwrapped across cycles), the point itself on a face."""
    leaves = [mission.gps] if geo.kind == "disk" else union_members(mission.gps)
    members_of = [0] * geo.cycles if geo.kind == "disk" else geo.exit_member
    if geo.kind == "fixed" or (geo.kind == "disk" and not mission.design.free_points):
        return {}
    angles, radii, points = [], [], []
    for e, m in zip(exits, members_of):
        leaf = leaves[m]
        if leaf.nlp_kind == "disk":
            angles.append(math.atan2(e[1] - leaf.center[1], e[0] - leaf.center[0]))
            radii.append(leaf.radius)
        else:
            points.extend(np.asarray(e, float).tolist())
    return {"exit_arc": np.unwrap(angles) * np.array(radii) if angles else [], "exit_point": points}


#: The candidates of ρ* of :func:`_certain_fraction` (a grid of 256 steps on [0, RHO_MAX]), the
#: fractions of A the NLP's certified_depth rows sample for each (candidates, samples), and the
#: smoother step of those fractions: the same for every A, so computed once.
RHO_GRID = RHO_MAX * np.linspace(0.0, 1.0, 257)
_RHO_J = RHO_GRID[:, None] * CERTIFY_SIGMA[None, :]
_STEP_J = smoother_step(_RHO_J)


@dataclass(frozen=True)
class Stay:
    """The straight A from ``a_start`` to ``exit_pt`` (m): the depth in GPS of its sampled points
    at each candidate ρ* (:data:`RHO_GRID`, shape (257, samples), m) and its length (m), which do
    not depend on its duration."""

    depth: np.ndarray
    distance: float


def stay(leaf, a_start, exit_pt) -> Stay:
    """The geometry of the A from ``a_start`` to ``exit_pt`` in the GPS region ``leaf``."""
    a_start, exit_pt = np.asarray(a_start, float), np.asarray(exit_pt, float)
    pos = a_start + _STEP_J[..., None] * (exit_pt - a_start)
    depth = -np.asarray(leaf.signed_distance(pos.reshape(-1, len(a_start))), float).reshape(_RHO_J.shape)
    return Stay(depth, float(np.linalg.norm(exit_pt - a_start)))


def _certain_fraction(a: Stay, ell_in: float, T_A: float, hold: Allowance) -> float:
    """The largest ρ* ≤ RHO_MAX (on :data:`RHO_GRID`) up to which the sampled points of the A
    ``a``, of ``T_A`` s, are as deep as the NLP's certified_depth rows ask (0 if none), all
    candidates evaluated at once."""
    speed = max(a.distance, EPS_M) / T_A
    holds = np.all(a.depth >= hold.radius(ell_in, _RHO_J * T_A, _RHO_J, speed, T_A, hold.e2, np.exp), axis=1)
    if holds.all():
        return RHO_MAX
    first_bad = int(np.argmin(holds))
    return float(RHO_GRID[first_bad - 1]) if first_bad > 0 else 0.0


def _certified_stay(mission: Mission, leaf, a_start, exit_pt, V: float, least: float, hold: Allowance) -> tuple[float, float]:
    """The shortest A of at least ``least`` s whose certain part brings V̄ to V_l (18), and V̄ at
    its end (the uncertain tail grows it by eq. 24); ``least`` itself when none up to 2¹⁰ times it does."""
    r = rates(mission)
    a = stay(leaf, a_start, exit_pt)  # its geometry, the same at every duration tried

    def certain_level(T):
        rho = _certain_fraction(a, math.log(V), T, hold)
        return rho, math.exp(hold.decay.ell_after(math.log(V), rho * T))

    def done(T):
        return certain_level(T)[1] <= mission.V_l

    lo, hi = least, least
    while not done(hi) and hi < least * 1024:
        lo, hi = hi, hi * 2.0
    if not done(hi):
        hi = least
    elif hi > least:
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if done(mid) else (mid, hi)
    rho, V_certain = certain_level(hi)
    return hi, float(r.growth(math.exp(hold.decay.floored(math.log(V_certain))), (1.0 - rho) * hi))


def pack(mission: Mission, prob: Problem, start: Start, hold: Allowance) -> np.ndarray:
    """The decision vector of ``start`` for ``prob``, with ℓ (and ρ*) carried consistently."""
    r = rates(mission)
    geo = prob.plan
    N, p = prob.cycles, mission.p
    T = np.maximum(np.asarray(start.durations, float), T_MIN)
    fixed = geo.kind == "fixed"
    exits = np.array(geo.exits, float) if fixed else np.asarray(start.exits, float)
    cushions = np.array(geo.cushions, float) if fixed else np.asarray(start.cushions, float)
    lo, hi = math.log(mission.V_l) - 30.0, math.log(mission.V_u) + 5.0
    leaves = [mission.gps] if geo.kind == "disk" else union_members(mission.gps)
    values = {k: [] for k in ("log_V_exit", "log_V_return", "rho_certain", "log_V_certain")}
    ell, here = math.log(mission.V0), np.asarray(mission.x_hat0[:p], float)
    for i in range(N):
        T_A, T_U = T[i, 0], T[i, 1:].sum()
        if mission.design.certified:
            leaf = leaves[0 if geo.kind == "disk" else geo.exit_member[i]]
            rho = _certain_fraction(stay(leaf, here, exits[i]), ell, T_A, hold)
            ell_c = float(hold.decay.ell_after(ell, rho * T_A))
            floored = float(hold.decay.floored(ell_c))
            ell_exit = math.log(max(float(r.growth(math.exp(floored), (1.0 - rho) * T_A)), 1e-300))
            values["rho_certain"].append(rho)
            values["log_V_certain"].append(float(np.clip(ell_c, lo, hi)))
        else:
            ell_exit = ell - r.lambda_a * T_A
        ell_ret = math.log(max(float(r.growth(math.exp(ell_exit), T_U)), 1e-300))
        values["log_V_exit"].append(float(np.clip(ell_exit, lo, hi)))
        values["log_V_return"].append(float(np.clip(ell_ret, lo, hi)))
        ell, here = ell_ret, cushions[i]
    values.update(T_A=T[:, 0], T_U1=T[:, 1], T_U2=T[:, 2], T_U3=T[:, 3], s=start.starts, delta=start.deltas,
                  cushion=np.ravel(cushions), u_in=np.zeros(N), u_out=np.zeros(N), **exit_variables(mission, geo, exits))
    x0 = np.zeros_like(prob.lbx)
    for name, ix in prob.variables.items():
        x0[ix] = np.asarray(values[name], float)
    return np.clip(x0, prob.lbx, prob.ubx)
