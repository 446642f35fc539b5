"""The NLP of a cycle count, assembled from per-cycle CasADi Functions built once (docs/design.md §4).

A cycle's constraints depend on the cycle before it only through ``ℓ_in`` (ln V̄ entering A) and
``a_start`` (the previous cushion), and on the next only through the arcs' tiling. So one SX
Function per *kind of cycle* (the plan's treatment of the member it leaves and returns to) holds
every per-cycle group; a count's NLP maps it over the cycles in an MX graph and adds the tiling.
The per-cycle Functions are cached across counts and the assembled problems per count, so the
cycle search and the ``v_max`` bisection (v_max, a_max, u_max, the energy weight, the cushion
depth and the hold's allowance are parameters) pay the tracing once.

Per cycle the decision variables are

    T_A, T_U1, T_U2, T_U3   segment durations, s (each ≥ :data:`T_MIN`)
    s, delta                the arc ``[s, s + δ]`` followed in U2, m
    log_V_exit, log_V_return  ℓ = ln V̄ when leaving X_a and when back in it
    rho_certain, log_V_certain  certified: the fraction ρ* of A with GPS certain, ℓ at its end
    exit_arc                exit on a disk's circle as arc length from its +x point, m
    exit_point              exit on an assigned face, m (free plans, face members)
    cushion                 the cushion point, m (free exit points)
    u_in, u_out             the speeds at U1 → U2 and U2 → U3, m/s (``design.junctions: free``;
                            held at 0 where U1 has no outward row: a "fixed" plan, a union)
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from designer.geometry import union_members
from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.optimise import constraints as cg
from designer.planning.optimise import hold
from designer.planning.optimise import junctions as jn
from designer.planning.optimise.plan import Plan
from designer.prove.certificate import loop_constants

#: Least duration of any segment, s: keeps every ρ = (t − t0)/T well defined.
T_MIN = 1e-3

#: s: how far below 0 every constraint row written in seconds (v_max, a_max, u_max, dwell_a) must
#: end: ten times the solves' constr_viol_tol and no less than the violation a solution called
#: feasible may keep (designer.planning.optimise.solve), so that neither puts a segment over its
#: limit, even a U2 of T_MIN. It costs the mission at most that much time per binding row.
TIME_SLACK = 1e-8

#: Largest certified fraction ρ* of A: its last sample then stays strictly inside X_a, where the
#: logarithm of the depth is defined.
RHO_MAX = 0.999

#: How many assembled problems (per count and plan) and per-cycle Functions are kept.
CACHE_SIZE = 48

#: The parameters of every problem, in order.
PARAMS = ("v_max", "a_max", "u_max", "energy_weight", "cushion_depth", "hold_e2", "hold_V", "coverage_weight")


@dataclass
class Problem:
    """One assembled NLP for a cycle count.

    cycles : int
    plan : Plan
    x, p, f, g : casadi.MX, the decision vector, parameters, objective and constraints
    variables : dict name → index array into the decision vector (cycle by cycle)
    groups : dict name → index array into the constraint vector
    units : dict group name → unit of its rows (for messages)
    lbx, ubx, lbg, ubg : ndarray, bounds
    evaluate : casadi.Function (x, p) → exit, cushion, q, r (p, N), mission_time
    build_time : float, s, the time spent building it (per-cycle Functions included)
    solvers : dict of IPOPT options (frozen) → the nlpsol built for them (see designer.planning.optimise.solve)
    parts : how it was assembled (cycle keys, variable offsets, cycle data, first constraint row of
        each cycle, the tiling rows): what designer.planning.optimise.derivatives needs
    """

    cycles: int
    plan: Plan
    x: ca.MX
    p: ca.MX
    f: ca.MX
    g: ca.MX
    variables: dict
    groups: dict
    units: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    evaluate: ca.Function
    build_time: float
    solvers: dict = field(default_factory=dict)
    parts: dict = field(default_factory=dict)


@dataclass(frozen=True)
class CycleFunction:
    """The per-cycle Function of one kind of cycle and its layout.

    layout : tuple of (variable name, size, lower, upper)
    rows : tuple of (group name, rows, lower, upper, unit), in the order of ``g``
    points : Function (z, p, data) → (exit, cushion)
    cycle : Function (z, ell_in, a_start, p, data) → (g, time, energy, exit, cushion, q, r)
    """

    layout: tuple
    rows: tuple
    points: ca.Function
    cycle: ca.Function

    @property
    def size(self) -> int:
        return sum(n for _, n, _, _ in self.layout)

    def offset(self, name: str) -> slice | None:
        at = 0
        for key, n, _, _ in self.layout:
            if key == name:
                return slice(at, at + n)
            at += n
        return None


_PROBLEMS: "OrderedDict[tuple, Problem]" = OrderedDict()
_CYCLES: "OrderedDict[tuple, CycleFunction]" = OrderedDict()


def clear_cache() -> None:
    """Forget every built problem and per-cycle Function (designer.planning.optimise.derivatives,
    which builds on this module, forgets its own Functions with these: its ``clear_cache``)."""
    _PROBLEMS.clear()
    _CYCLES.clear()


def structure(mission: Mission) -> tuple:
    """Everything that shapes the NLP except the parameters (:data:`PARAMS`)."""
    d = mission.design
    return (
        mission.gps, mission.path, mission.x_hat0, mission.A, rates(mission), mission.V_u, mission.V_l,
        mission.V0, d.exit_level, d.free_points, d.objective, d.a_max is not None, d.u_max is not None,
        d.certified, d.certificate, loop_constants(mission), mission.simulation.dt, d.junctions,
    )


def _remember(cache: OrderedDict, key, value):
    cache[key] = value
    while len(cache) > CACHE_SIZE:
        cache.popitem(last=False)
    return value


def problem(mission: Mission, geo: Plan) -> tuple[Problem, float]:
    """The NLP of ``geo``'s cycle count, built once per (structure, plan) and cached.

    Returns the problem and the seconds spent building it in this call (0 when cached)."""
    key = (structure(mission), geo)
    if key in _PROBLEMS:
        _PROBLEMS.move_to_end(key)
        return _PROBLEMS[key], 0.0
    built = _assemble(mission, geo)
    return _remember(_PROBLEMS, key, built), built.build_time


# --------------------------------------------------------------------------- kinds of cycle


def cycle_key(mission: Mission, geo: Plan, i: int) -> tuple:
    """What makes cycle ``i``'s Function: the plan's kind and the members it leaves and returns to
    (and, for a "fixed" plan, its held points)."""
    polyline = geo.segments is not None
    if geo.kind == "disk":
        return ("disk", polyline)
    if geo.kind == "free":
        return ("free", polyline, geo.exit_member[i], geo.exit_face[i], geo.return_member[i])
    start = mission.x_hat0[: mission.p] if i == 0 else geo.cushions[i - 1]
    return ("fixed", geo.exit_member[i], tuple(start), geo.exits[i], geo.cushions[i], geo.starts[i], geo.delta)


def cycle_data(mission: Mission, geo: Plan, i: int) -> np.ndarray:
    """The numbers a cycle's Function takes beside its variables: on a polyline the segments
    holding the arc's ends (point, direction, arc length offset and length of each); else one 0."""
    if geo.segments is None:
        return np.zeros(1)
    path = mission.path
    pts, units, lens, cum = path.segment_table
    ks, ws, ke, we = geo.segments[i]
    L = path.length
    return np.concatenate([pts[ks], units[ks], [ws * L + cum[ks], lens[ks]], pts[ke], units[ke], [we * L + cum[ke], lens[ke]]])


def cycle_function(mission: Mission, key: tuple) -> CycleFunction:
    """The per-cycle Function of ``key`` (see :func:`cycle_key`), built once and cached."""
    full = (structure(mission), key)
    if full in _CYCLES:
        _CYCLES.move_to_end(full)
        return _CYCLES[full]
    return _remember(_CYCLES, full, _build_cycle(mission, key))


def _build_cycle(mission: Mission, key: tuple) -> CycleFunction:
    d = mission.design
    p, path = mission.p, mission.path
    leaves = union_members(mission.gps)
    inf = math.inf
    kind, polyline = key[0], key[0] != "fixed" and key[1]
    ell_lo, ell_hi = math.log(mission.V_l) - 30.0, math.log(mission.V_u) + 5.0
    s_lo, s_hi = (-inf, inf) if path.closed else (0.0, path.length)

    layout = [("T_A", 1, T_MIN, inf), ("T_U1", 1, T_MIN, inf), ("T_U2", 1, T_MIN, inf), ("T_U3", 1, T_MIN, inf),
              ("s", 1, s_lo, s_hi), ("delta", 1, 0.0, inf), ("log_V_exit", 1, ell_lo, ell_hi),
              ("log_V_return", 1, ell_lo, ell_hi)]
    if d.certified:
        layout += [("rho_certain", 1, 0.0, RHO_MAX), ("log_V_certain", 1, ell_lo, ell_hi)]
    exit_leaf = leaves[key[2]] if kind == "free" else mission.gps
    if (kind == "disk" and d.free_points) or (kind == "free" and exit_leaf.nlp_kind == "disk"):
        layout.append(("exit_arc", 1, -inf, inf))
    elif kind == "free":
        layout.append(("exit_point", p, -inf, inf))
    if (kind == "disk" and d.free_points) or kind == "free":
        layout.append(("cushion", p, -inf, inf))
    # Speeds move where U1 has an outward row and no member to clear; held at 0, exact closed-form rows.
    moves = d.junctions == "free" and (kind == "disk" or (kind == "free" and len(leaves) == 1))
    if d.junctions == "free":
        layout += [("u_in", 1, 0.0, inf if moves else 0.0), ("u_out", 1, 0.0, inf if moves else 0.0)]

    z = ca.SX.sym("z", sum(n for _, n, _, _ in layout))
    at, var = 0, {}
    for name, n, _, _ in layout:
        var[name] = z[at: at + n]
        at += n
    pv = ca.SX.sym("p", len(PARAMS))
    par = dict(zip(PARAMS, ca.vertsplit(pv)))
    data = ca.SX.sym("data", 4 * p + 4 if polyline else 1)
    ell_in = ca.SX.sym("ell_in")
    a_start = ca.SX.sym("a_start", p)

    rows = []
    s, delta = var["s"], var["delta"]
    if polyline:
        # Each arc end as a point of its own straight segment, kept on it (Polyline.arc_segments).
        P_s, U_s, off_s, len_s = data[:p], data[p: 2 * p], data[2 * p], data[2 * p + 1]
        P_e, U_e, off_e, len_e = data[2 * p + 2: 3 * p + 2], data[3 * p + 2: 4 * p + 2], data[4 * p + 2], data[4 * p + 3]
        a_loc, e_loc = s - off_s, s + delta - off_e
        q, r = P_s + U_s * a_loc, P_e + U_e * e_loc
        on_segment = ca.vertcat(a_loc, len_s - a_loc, e_loc, len_e - e_loc)
    else:
        q, r = path.casadi_point(s), path.casadi_point(s + delta)
        on_segment = None

    exit_pt, cushion, depth_of, geometry_rows, outward = _geometry(mission, key, var, par, q, r, a_start)
    c = cg.Cycle(var["T_A"], var["T_U1"], var["T_U2"], var["T_U3"], s, delta, ell_in, var["log_V_exit"],
                 var["log_V_return"], var.get("rho_certain"), var.get("log_V_certain"), a_start, exit_pt, q, r,
                 cushion, par["v_max"], par["a_max"], par["u_max"], par["energy_weight"], par["cushion_depth"],
                 par["hold_e2"], par["hold_V"], var.get("u_in"), var.get("u_out"))
    law = cg.growth_law(rates(mission))
    decay, radius = hold.forms(mission)
    rows += cg.linkage(c, law, decay)
    if d.certified:
        rows += cg.certified_depth(c, depth_of, radius)
    rows += cg.dwell(c, law, decay, d.exit_level, mission.V_l, mission.V_u)
    blends = jn.data(c, *_junction_frames(path, s, delta, data if polyline else None, p)) if moves else None
    rows += _motion_rows(mission, c, blends, outward)
    if d.u_max is not None:
        rows += cg.control(c, path, np.array(mission.A, float), np.asarray(mission.x_hat0[p:], float))
    rows += geometry_rows
    if not path.closed:
        rows.append(("arc_in_path", s + delta - path.length, -inf, 0.0, "m"))
    if on_segment is not None:
        rows.append(("arc_end_segments", on_segment, 0.0, inf, "m"))

    g = ca.vertcat(*[ca.vec(expr) for _, expr, _, _, _ in rows])
    table = tuple((name, ca.vec(expr).numel(), lb, ub - TIME_SLACK if unit == "s" else ub, unit) for name, expr, lb, ub, unit in rows)
    time_expr = c.T_A + c.T_U
    energy_expr = cg.energy(c) if d.objective == "time_energy" else ca.SX(0.0)
    if d.objective == "time_energy" and blends is not None:
        energy_expr = cg.ENERGY_RATE * ca.sumsqr(c.exit - c.a_start) / c.T_A + jn.energy(c, blends)
    points = ca.Function("cycle_points", [z, pv, data], [exit_pt, cushion])
    cycle = ca.Function("cycle", [z, ell_in, a_start, pv, data], [g, time_expr, energy_expr, exit_pt, cushion, q, r])
    return CycleFunction(tuple(layout), table, points, cycle)


def _geometry(mission: Mission, key: tuple, var: dict, par: dict, q, r, a_start):
    """The exit and cushion points of a cycle, its depth function for the certified group, its
    geometry groups (U1 leaves the member outwards; the cushion is deep enough) and the outward
    unit normal of the member's supporting line at the exit (None for a "fixed" plan)."""
    inf = math.inf
    kind = key[0]
    rows = []
    if kind == "disk":
        disk = mission.gps
        cen, R = ca.DM(np.asarray(disk.center, float)), disk.radius
        if mission.design.free_points:
            theta = var["exit_arc"] / R  # arc length in metres along the circle: scaled like every length
            exit_pt = cen + R * ca.vertcat(ca.cos(theta), ca.sin(theta))
            cushion = var["cushion"]
            # U1 leaves ∂X_a outwards, so the straight segment stays in X_u (the disk is convex).
            rows.append(("U1_outside", ca.dot(q - exit_pt, exit_pt - cen) / R, 0.0, inf, "m"))
            rows.append(("cushion_depth", (R - par["cushion_depth"]) - cg.norm(cushion - cen), 0.0, inf, "m"))
            outward = (exit_pt - cen) / R
        else:
            # eq. (27): the boundary point nearest the arc's start; the cushion below the one nearest its end.
            exit_pt = cen + R * (q - cen) / cg.norm(q - cen)
            cushion = cen + (R - par["cushion_depth"]) * (r - cen) / cg.norm(r - cen)
            outward = (q - cen) / cg.norm(q - cen)

        def depth_of(pos, S_j):
            return R - cg.norm(pos - cen)

        return exit_pt, cushion, depth_of, rows, outward
    if kind == "free":
        leaves = union_members(mission.gps)
        _, _, exit_member, exit_face, return_member = key
        leaf, ret = leaves[exit_member], leaves[return_member]
        if leaf.nlp_kind == "disk":
            cen, R = ca.DM(np.asarray(leaf.center, float)), leaf.radius
            theta = var["exit_arc"] / R
            exit_pt = cen + R * ca.vertcat(ca.cos(theta), ca.sin(theta))
            rows.append(("U1_outside", ca.dot(q - exit_pt, exit_pt - cen) / R, 0.0, inf, "m"))
            outward = (exit_pt - cen) / R

            def depth_of(pos, S_j):
                return R - cg.norm(pos - cen)
        else:
            exit_pt = var["exit_point"]
            fl = leaf.faces()
            n_j, o_j = fl[exit_face]
            rows.append(("exit_on_boundary", ca.dot(ca.DM(n_j), exit_pt) - o_j, 0.0, 0.0, "m"))
            others = [f for k, f in enumerate(fl) if k != exit_face]
            if others:
                rows.append(("exit_in_region", cg.face_rows(others, exit_pt), 0.0, inf, "m"))
            rows.append(("U1_outside", o_j - ca.dot(ca.DM(n_j), q), 0.0, inf, "m"))  # the path point lies beyond the face
            outward = -ca.DM(n_j)  # the member is n·x ≥ o: its outward normal is −n

            def depth_of(pos, S_j):
                return cg.face_rows(fl, pos)
        cushion = var["cushion"]
        if ret.nlp_kind == "disk":
            rows.append(("cushion_depth", (ret.radius - par["cushion_depth"]) - cg.norm(cushion - ca.DM(ret.center)), 0.0, inf, "m"))
        else:
            rows.append(("cushion_depth", cg.face_rows(ret.faces(), cushion, par["cushion_depth"]), 0.0, inf, "m"))
        if len(leaves) > 1:
            # U1 must not cross the other GPS regions: sampled points outside each of them.
            pts = ca.horzcat(*[exit_pt + t * (q - exit_pt) for t in cg.U1_SAMPLES])
            clear = [ca.vec(other.casadi_depth(pts)) for k, other in enumerate(leaves) if k != exit_member]
            if clear:
                rows.append(("U1_clear_of_other_regions", ca.vertcat(*clear), -inf, 0.0, "m"))
        return exit_pt, cushion, depth_of, rows, outward
    # "fixed": the heuristic's points, held; the depth along A is tabulated once.
    _, exit_member, start, exit_np, cushion_np, _, _ = key
    leaf = union_members(mission.gps)[exit_member]
    grid = np.linspace(0.0, 1.0, 401)
    seg = np.asarray(start)[None, :] + grid[:, None] * (np.asarray(exit_np) - np.asarray(start))[None, :]
    profile = ca.interpolant("depth_profile", "linear", [grid], -leaf.signed_distance(seg))

    def depth_of(pos, S_j):
        return profile(S_j)

    return ca.DM(exit_np), ca.DM(cushion_np), depth_of, rows, None


def _motion_rows(mission: Mission, c: cg.Cycle, blends: dict | None, outward) -> list:
    """v_max (and a_max) on every segment: the smoother step's closed forms, or with free junctions
    (``blends``, designer.planning.optimise.junctions) A's closed form and the blends' rows, with
    their geometry rows (``outward``: the exit's outward normal)."""
    d = mission.design
    kappa = mission.path.max_curvature() if d.a_max is not None else 0.0
    if blends is None:
        return cg.speed(c) + (cg.acceleration(c, kappa) if d.a_max is not None else [])
    rows = [row for row in cg.speed(c) if row[0] == "v_max_A"] + jn.speed(c, blends)
    if d.a_max is not None:
        rows += [row for row in cg.acceleration(c, kappa) if row[0] == "a_max_A"] + jn.acceleration(c, blends, kappa)
    return rows + jn.geometry(c, blends, outward)


def _junction_frames(path, s, delta, data, p: int) -> tuple:
    """The path's unit tangent and curvature vector where U2 starts and ends (CasADi columns): on a
    polyline the directions of the straight segments holding the arc's ends (curvature 0); else the
    path's ``casadi_tangent`` and its derivative in arc length."""
    if data is not None:
        zero = ca.SX.zeros(p, 1)
        return data[p: 2 * p], zero, data[3 * p + 2: 4 * p + 2], zero
    t_q, t_r = path.casadi_tangent(s), path.casadi_tangent(s + delta)
    return t_q, ca.jacobian(t_q, s), t_r, ca.jacobian(t_r, s)


# --------------------------------------------------------------------------- assembly


def _assemble(mission: Mission, geo: Plan) -> Problem:
    clock = time.perf_counter()
    N, p, path = geo.cycles, mission.p, mission.path
    keys = [cycle_key(mission, geo, i) for i in range(N)]
    fns = {k: cycle_function(mission, k) for k in dict.fromkeys(keys)}
    sizes = [fns[k].size for k in keys]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    X = ca.MX.sym("x", int(offsets[-1]))
    P = ca.MX.sym("p", len(PARAMS))
    Z = [X[int(offsets[i]): int(offsets[i + 1])] for i in range(N)]
    data = [cycle_data(mission, geo, i) for i in range(N)]

    lbx, ubx, variables = _variable_bounds(fns, keys, offsets, geo)

    # Where each cycle starts: x̂(0), then the previous cushion; ℓ enters as ln V(0), then ℓ_return.
    cushions = _mapped(fns, keys, lambda f, k, idx: f.points.map(len(idx))(
        ca.horzcat(*[Z[i] for i in idx]), P, ca.DM(np.column_stack([data[i] for i in idx])))[1])
    x_hat0 = ca.DM(np.asarray(mission.x_hat0[:p], float))
    a_start = [x_hat0] + cushions[:-1]
    ret_ix = variables["log_V_return"]
    ell_in = [ca.MX(math.log(mission.V0))] + [X[int(ret_ix[i])] for i in range(N - 1)]

    g_parts, lbg, ubg, groups, units = [], [], [], {}, {}
    row_start = [0] * N
    total, energy = 0, 0
    outputs = {name: [None] * N for name in ("exit", "cushion", "q", "r")}
    for k, f in fns.items():
        idx = [i for i in range(N) if keys[i] == k]
        res = f.cycle.map(len(idx))(ca.horzcat(*[Z[i] for i in idx]), ca.horzcat(*[ell_in[i] for i in idx]),
                                    ca.horzcat(*[a_start[i] for i in idx]), P,
                                    ca.DM(np.column_stack([data[i] for i in idx])))
        start = sum(part.numel() for part in g_parts)
        g_parts.append(ca.vec(res[0]))
        total, energy = total + ca.sum2(res[1]), energy + ca.sum2(res[2])
        for j, name in enumerate(("exit", "cushion", "q", "r")):
            for col, i in enumerate(idx):
                outputs[name][i] = res[3 + j][:, col]
        per_cycle = f.cycle.size1_out(0)
        for col in range(len(idx)):
            at = row_start[idx[col]] = start + col * per_cycle
            for name, n, lb, ub, unit in f.rows:
                groups.setdefault(name, []).extend(range(at, at + n))
                units[name] = unit
                lbg.append(np.full(n, lb)), ubg.append(np.full(n, ub))
                at += n

    for name, expr, lb, ub in _tiling(X, variables, geo, path.length):
        start = sum(part.numel() for part in g_parts)
        g_parts.append(expr)
        groups[name] = list(range(start, start + expr.numel()))
        units[name] = "m"
        lbg.append(np.full(expr.numel(), lb)), ubg.append(np.full(expr.numel(), ub))

    tiling_start = sum(part.numel() for part in g_parts[: len(fns)])
    g = ca.vertcat(*g_parts)
    # The elastic problem's reward for covered arc (designer.planning.optimise.solve; 0 otherwise).
    covered = P[PARAMS.index("coverage_weight")] * ca.sum1(X[variables["delta"].tolist()])
    f_obj = total + (P[PARAMS.index("energy_weight")] * energy if mission.design.objective == "time_energy" else 0) - covered
    named = {name: ca.horzcat(*cols) for name, cols in outputs.items()}
    evaluate = ca.Function("evaluate", [X, P], [*named.values(), total], ["x", "p"], [*named.keys(), "mission_time"])
    parts = {"keys": keys, "offsets": offsets, "data": data, "row_start": row_start, "tiling_start": tiling_start,
             "tiling": ca.vertcat(*g_parts[len(fns):])}
    return Problem(N, geo, X, P, f_obj, g, variables, {n: np.array(ix, int) for n, ix in groups.items()}, units,
                   lbx, ubx, np.concatenate(lbg), np.concatenate(ubg), evaluate, time.perf_counter() - clock, parts=parts)


def _variable_bounds(fns: dict, keys: list, offsets: np.ndarray, geo: Plan) -> tuple:
    """The bounds of the decision vector and the index of every variable, cycle by cycle."""
    lbx, ubx = np.empty(offsets[-1]), np.empty(offsets[-1])
    variables: dict[str, list] = {}
    for i, k in enumerate(keys):
        at = offsets[i]
        for name, n, lb, ub in fns[k].layout:
            lbx[at: at + n], ubx[at: at + n] = lb, ub
            variables.setdefault(name, []).extend(range(at, at + n))
            at += n
    variables = {name: np.array(ix, int) for name, ix in variables.items()}
    if geo.kind == "fixed":  # the heuristic's arcs, held
        lbx[variables["s"]] = ubx[variables["s"]] = geo.starts
        lbx[variables["delta"]] = ubx[variables["delta"]] = geo.delta
    return lbx, ubx, variables


def _tiling(X: ca.MX, variables: dict, geo: Plan, length: float) -> list:
    """The rows by which the arcs tile the whole path (an open one from the end the plan starts
    at): (name, expression, lower, upper), linear in x."""
    s_ix, d_ix = variables["s"], variables["delta"]
    rows = []
    if geo.cycles > 1:
        s, dl = X[s_ix.tolist()], X[d_ix.tolist()]
        contiguous = (s[:-1] - s[1:] - dl[1:]) if geo.reverse else (s[1:] - s[:-1] - dl[:-1])
        rows.append(("arc_contiguous", contiguous, 0.0, 0.0))
    rows.append(("arc_coverage", ca.sum1(X[d_ix.tolist()]) - length, 0.0, 0.0))
    return rows


def _mapped(fns, keys, call):
    """Per cycle, the column ``call`` gives for the cycles of each kind (in cycle order)."""
    out = [None] * len(keys)
    for k, f in fns.items():
        idx = [i for i, kk in enumerate(keys) if kk == k]
        res = call(f, k, idx)
        for col, i in enumerate(idx):
            out[i] = res[:, col]
    return out
