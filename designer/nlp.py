"""The optimised design: the switching trajectory as one multi-phase NLP (DESIGN.md §4).

Every cycle of the phase table (A, U1, U2, U3) becomes four phases of one nonlinear program solved
by IPOPT through CasADi. Per cycle ``i`` the decision variables are

    T_A, T_U1, T_U2, T_U3   segment durations, s (each ≥ :data:`T_MIN`)
    s_i, δ_i                the arc ``[s_i, s_i + δ_i]`` followed in U2, metres
    θ_i, x_ε^i              exit angle on ∂X_a and cushion point (when ``free_points``)
    ℓ_exit, ℓ_return        ln V̄ when leaving X_a and when back in it

and the constraint groups (each named, so that a failed solve says which one broke) are

    V_decay, V_growth       linkage of ln V̄ across phases, eqs. (22), (24)
    dwell_a, dwell_u        the dwell-time conditions (18), (19) in their exponential form
    v_max_*, a_max_*, u_max peak speed (and acceleration, nominal control) on every segment
    U1_outside              U1 leaves X_a outwards, so it stays in X_u (free points)
    cushion_depth           the cushion lies at depth ≥ cushion_depth inside X_a (free points)
    arc_contiguous, arc_coverage   the arcs tile the whole path

Positions are continuous at every joint by construction: each segment starts at the expression
where the previous one ends. The exit level ``V̄`` at the end of A follows
``mission.design.exit_level``:

    "fixed"      V̄_exit ≤ V_l, and the dwell outside is counted from V_l as the paper does
    "below_V_l"  V̄_exit ≤ V_l, the dwell outside counted from the actual V̄_exit
    "free"       any V̄_exit; only (19) limits it (so V̄_exit < V_u)

The table built from the solution carries the bound ``V̄`` propagated exactly (eqs. 22, 24) from
``V(0)``, whatever the accounting used for (19).

Where ``mission.design.certified`` is set, the certified accounting (DESIGN.md §5,
designer.certificate) replaces the paper's in the constraints: GPS is certain in segment A only
while the reference is at least the error radius ``r(V̄)`` deep inside X_a. Per cycle a variable
``ρ*`` marks the fraction of A up to which that holds — imposed at sampled points of ``[0, ρ*]`` —
and the rest of A counts, with U1–U3, as time possibly without GPS: the dwell conditions apply to
``ρ* T_A`` (18) and to ``(1 − ρ*) T_A + T_U`` (19). The table itself keeps the paper's accounting;
the certificate is recomputed from it downstream by time stepping (designer.certificate.certify).

Geometry (any region and path of designer.geometry). The path enters through its
``casadi_point``/``casadi_tangent``; on a polyline each arc end is written as a point of one
segment, kept on it by the group ``arc_end_segments`` and moved across a vertex between solves
when its multiplier says the solution pushes there (the clamped piecewise-linear expression stalls
IPOPT). Open paths: ``0 ≤ s_i``, ``s_i + δ_i ≤ L`` (``arc_in_path``), contiguous arcs summing to
``L``, swept from the end nearer ``x̂(0)``. The region's treatment is fixed per cycle count
outside the NLP by a :class:`Plan`:

    "disk"   a single 2-D disk: exit angle and free cushion (the paper's problem, unchanged)
    "free"   convex members (disk, box, convex polygon, half-space) and unions of them: each
             cycle leaves the member holding the agent (the previous cushion's), through an
             assigned face (the one of the heuristic's exit: ``exit_on_boundary`` equality,
             ``exit_in_region`` for the other faces) or circle, with U1 beyond that face's plane
             (``U1_outside``: exact for a convex member); the cushion lies ``cushion_depth`` deep
             in the member assigned for the return (``cushion_depth``: linear in the faces). In a
             union U1 is also kept out of the other members at sampled points
             (``U1_clear_of_other_regions``). The certified group uses the same faces.
    "fixed"  anything else (a non-convex polygon, a 3-D ball, ``free_points: false`` outside the
             2-D disk): the heuristic's exit and cushion points and arcs are held and only the
             timing (durations, exit levels, the certified split) is optimised.

The member each cycle returns to: the count search uses the nearest (the heuristic's rule); at
the best count one greedy pass tries each other member per cycle and keeps what is faster
(:func:`_member_search`) — not an exhaustive search over all assignments.

The number of cycles is searched upward from the least count the speed limit allows; each count's
problem is built once (:func:`problem`) and cached, with ``v_max``, ``a_max``, ``u_max``, the
energy weight and the cushion depth as parameters, so repeated solves (a ``v_max`` bisection) only
re-run IPOPT.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from designer import interrupt
from designer.dwell import Rates, rates
from designer.geometry import Box, Circle, Disk, HalfSpace, Polygon, Polyline
from designer.heuristic import arc_starts, cushion_point, exit_point, heuristic_design, member_of, members
from designer.mission import Mission
from designer.phases import PEAK_RATE, Design, InfeasibleDesign, Phase, as_point

#: Least duration of any segment, s: keeps every ρ = (t − t0)/T well defined.
T_MIN = 1e-3

#: Peak of |S″(ρ)|: the peak acceleration of a straight segment is PEAK_ACCEL · d / T².
PEAK_ACCEL = 10.0 / math.sqrt(3.0)

#: ∫₀¹ S′(ρ)² dρ: the energy ∫‖ẋ̄_d‖² dt of a segment of length d in time T is ENERGY_RATE · d² / T.
ENERGY_RATE = 10.0 / 7.0

#: Relative safety margin on the speed and dwell constraints, so that IPOPT's tolerance cannot
#: leave a design a hair outside a limit that validation checks to 1e-7.
MARGIN = 1e-8

#: Points ρ in [0, 1] where the sampled constraints (a_max on U2, u_max) are imposed: an even grid
#: plus the peaks of S′ (ρ = ½) and of |S″| (ρ = ½ ± √3/6).
SAMPLE_RHO = np.unique(np.concatenate([np.linspace(0.0, 1.0, 12), [0.5, 0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6]]))

#: Points ρ where the arc's acceleration is sampled (a finer grid: its peak has no closed form).
ACCEL_RHO = np.unique(np.concatenate([np.linspace(0.0, 1.0, 41), SAMPLE_RHO]))

#: Fractions σ of [0, ρ*] where a certified design's reference must be at least r(V̄) deep.
CERTIFY_SIGMA = np.linspace(0.0, 1.0, 21)

#: Relative margin on the error radius at those points, covering the stretches between them.
CERTIFY_MARGIN = 0.02

#: Rounds of moving polyline arc ends across vertices (see :func:`solve`).
SEGMENT_ROUNDS = 6

#: Fractions of U1 at which it is kept out of the other members of a union (free points).
U1_SAMPLES = np.linspace(0.05, 1.0, 12)

#: Smoothing length of distances under a root, m (keeps the a_max constraints differentiable at 0).
_EPS_M = 1e-9

#: How many built problems are kept (keyed by cycle count and structural settings).
CACHE_SIZE = 48

_IPOPT = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.linear_solver": "mumps",
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.acceptable_tol": 1e-8,
    "ipopt.acceptable_constr_viol_tol": 1e-9,
    "ipopt.max_iter": 1000,
    "ipopt.mu_strategy": "adaptive",
}

_FEASIBLE_VIOLATION = 1e-8


# --------------------------------------------------------------------------- the NLP builder


@dataclass
class _Builder:
    """Collects variables (with bounds and guess) and named constraint groups of one NLP."""

    x: list = field(default_factory=list)
    lbx: list = field(default_factory=list)
    ubx: list = field(default_factory=list)
    x0: list = field(default_factory=list)
    variables: dict = field(default_factory=dict)
    g: list = field(default_factory=list)
    lbg: list = field(default_factory=list)
    ubg: list = field(default_factory=list)
    groups: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    params: list = field(default_factory=list)
    param_names: list = field(default_factory=list)
    _nx: int = 0
    _ng: int = 0

    def var(self, name: str, size: int, lb: float, ub: float, guess) -> ca.SX:
        """A vector variable of ``size`` entries with its bounds and initial guess."""
        sym = ca.SX.sym(name, size)
        self.x.append(sym)
        self.lbx.append(np.full(size, lb, float))
        self.ubx.append(np.full(size, ub, float))
        self.x0.append(np.broadcast_to(np.asarray(guess, float), (size,)).copy())
        self.variables[name] = slice(self._nx, self._nx + size)
        self._nx += size
        return sym

    def group(self, name: str, expr: ca.SX, lb: float, ub: float, unit: str = "") -> None:
        """A named group of constraints ``lb ≤ expr ≤ ub`` (elementwise)."""
        expr = ca.vec(expr)
        n = expr.numel()
        if n == 0:
            return
        if name in self.groups:
            raise ValueError(f"constraint group {name!r} added twice")
        self.g.append(expr)
        self.lbg.append(np.full(n, lb, float))
        self.ubg.append(np.full(n, ub, float))
        self.groups[name] = slice(self._ng, self._ng + n)
        self.units[name] = unit
        self._ng += n

    def param(self, name: str) -> ca.SX:
        sym = ca.SX.sym(name)
        self.params.append(sym)
        self.param_names.append(name)
        return sym


@dataclass
class Problem:
    """One built NLP for a cycle count: the IPOPT solver and the layout of its variables.

    cycles : int
    solver : casadi.Function, the IPOPT solver (inputs x0, p, lbx, ubx, lbg, ubg)
    variables : dict name → slice into the decision vector
    groups : dict name → slice into the constraint vector
    units : dict name → unit of the group's expression (for messages)
    lbx, ubx, x0, lbg, ubg : ndarray, bounds and the default (constructed) guess
    param_names : list of str, the order of the parameter vector
    evaluate : casadi.Function, x → named expressions used to read the solution
    build_time : float, s
    """

    cycles: int
    solver: ca.Function
    variables: dict
    groups: dict
    units: dict
    lbx: np.ndarray
    ubx: np.ndarray
    x0: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    param_names: list
    evaluate: ca.Function
    build_time: float
    geometry: "Plan | None" = None


# --------------------------------------------------------------------------- geometry in CasADi


def _leaf_kind(leaf) -> str:
    """How the NLP writes one convex member: "disk" (2-D, exit by its angle), "faces" (box,
    convex polygon, half-space: an intersection of half-planes) or "other" (not convex or not
    supported: the NLP then keeps the heuristic's points and arcs)."""
    if isinstance(leaf, Disk) and leaf.dim == 2:
        return "disk"
    if isinstance(leaf, (Box, HalfSpace)) or (isinstance(leaf, Polygon) and leaf.is_convex):
        return "faces"
    return "other"


def _faces(leaf) -> list[tuple[np.ndarray, float]]:
    """Unit inward normals and offsets ``(n_k, o_k)`` with ``leaf = {x : n_k · x ≥ o_k for all k}``."""
    if isinstance(leaf, Box):
        out = []
        for i in range(leaf.dim):
            e = np.zeros(leaf.dim)
            e[i] = 1.0
            out += [(e, float(leaf.lower[i])), (-e, -float(leaf.upper[i]))]
        return out
    if isinstance(leaf, HalfSpace):
        return [(np.asarray(leaf.normal, float), float(leaf.offset))]
    a, _, _, normals = leaf._edges
    return [(np.asarray(nk, float), float(nk @ ak)) for nk, ak in zip(normals, a)]


def _face_rows(faces, x, shift=0.0):
    """``n_k · x − o_k − shift`` for every face k, stacked: (faces, k) for columns x (p, k)."""
    return ca.vertcat(*[ca.mtimes(ca.DM(n).T, x) - o - shift for n, o in faces])


@dataclass(frozen=True)
class Plan:
    """How one cycle count's NLP treats the geometry, fixed outside the NLP.

    kind : "disk" (a single 2-D disk: exit angles, the paper's problem), "free" (convex members:
        free exit points on an assigned face or circle and free cushions in an assigned member)
        or "fixed" (the heuristic's exit and cushion points and arcs held fixed; only the timing is
        optimised: non-convex polygons, 3-D disks, ``free_points: false`` outside the 2-D disk)
    exit_member, exit_face : per cycle, the member A runs in and leaves (its face, −1 for a disk)
    return_member : per cycle, the member U3 returns to (the next cycle's exit member)
    reverse : open path swept from its end s = L (arcs in decreasing order)
    starts, delta, exits, cushions : the geometry of the warm start (and of "fixed")
    """

    kind: str
    exit_member: tuple[int, ...]
    exit_face: tuple[int, ...]
    return_member: tuple[int, ...]
    reverse: bool
    starts: tuple[float, ...]
    delta: float
    exits: tuple[tuple[float, ...], ...]
    cushions: tuple[tuple[float, ...], ...]
    segments: tuple[tuple[int, int, int, int], ...] | None = None


def _segment_of(path, value: float, at_start: bool) -> tuple[int, int]:
    """Segment index and wrap count of arc length ``value`` on a polyline: at a vertex the
    segment leaving it for an arc's start, the one arriving at it for an arc's end."""
    cum = path.vertex_arclengths
    L = path.length
    w = math.floor(value / L) if path.closed else 0
    v = value - w * L
    if at_start:
        k = int(np.searchsorted(cum, v + 1e-12 * max(1.0, L), side="right") - 1)
    else:
        k = int(np.searchsorted(cum, v - 1e-12 * max(1.0, L), side="left") - 1)
    return int(np.clip(k, 0, len(cum) - 2)), int(w)


def _polyline_segments(path, starts, delta_or_deltas) -> tuple | None:
    """For a polyline: per arc, the segment (and wrap) holding its start and its end, so that the
    NLP writes each end as a point of one straight segment (smooth; the kinks of the clamped
    expression stall IPOPT). None for smooth paths."""
    if not isinstance(path, Polyline):
        return None
    deltas = np.broadcast_to(np.asarray(delta_or_deltas, float), (len(starts),))
    out = []
    for s0, d in zip(starts, deltas):
        ks, ws = _segment_of(path, float(s0), True)
        ke, we = _segment_of(path, float(s0 + d), False)
        out.append((ks, ws, ke, we))
    return tuple(out)


def _member_cushion(leaf, point, depth: float) -> np.ndarray:
    return cushion_point(leaf, point, depth)


def plan(mission: Mission, N: int, returns: tuple[int, ...] | None = None) -> Plan:
    """The geometry plan for ``N`` equal arcs from the heuristic's start (designer.heuristic):
    each cycle leaves from the member holding the agent, at its boundary point nearest the arc's
    start, and returns to ``returns[i]`` (default: the member nearest the arc's end)."""
    gps, path, p = mission.gps, mission.path, mission.p
    leaves = members(gps)
    kinds = [_leaf_kind(leaf) for leaf in leaves]
    if isinstance(gps, Disk) and gps.dim == 2:
        kind = "disk"
    elif mission.design.free_points and all(k != "other" for k in kinds):
        kind = "free"
    else:
        kind = "fixed"
    delta = path.length / N
    start = np.asarray(mission.x_hat0[:p], float)
    starts = arc_starts(path, start, delta, N)
    reverse = (not path.closed) and N > 1 and starts[1] < starts[0]
    here = start
    e_m = member_of(gps, here)
    em, ef, rm, exits, cushions = [], [], [], [], []
    for i in range(N):
        q = path.point(starts[i])
        r_ = path.point(starts[i] + delta)
        if kind == "fixed":
            b, e_m = exit_point(gps, here, q)
        else:
            b = np.asarray(leaves[e_m].closest_boundary_point(q), float)
        face = -1
        if kinds[e_m] == "faces":
            face = int(np.argmin([abs(float(n @ b) - o) for n, o in _faces(leaves[e_m])]))
        r_m = member_of(gps, r_) if returns is None else int(returns[i])
        cushion = _member_cushion(leaves[r_m], r_, mission.design.cushion_depth)
        em.append(e_m), ef.append(face), rm.append(r_m)
        exits.append(as_point(b)), cushions.append(as_point(cushion))
        here, e_m = cushion, r_m
    return Plan(kind, tuple(em), tuple(ef), tuple(rm), bool(reverse), tuple(float(x) for x in starts), float(delta),
                tuple(exits), tuple(cushions), _polyline_segments(path, starts, delta) if kind != "fixed" else None)


def _max_curvature(path) -> float:
    """Largest curvature of the path (sampled; a polyline's corners are not counted), 1/m."""
    if isinstance(path, Circle):
        return 1.0 / path.radius
    return float(np.max(path.curvature(np.linspace(0.0, path.length, 4001))))


def _unit_from(center, pts):
    """Unit vectors from ``center`` to the columns of ``pts`` (never the centre: the path is in X_u)."""
    d = pts - ca.repmat(ca.DM(center), 1, pts.shape[1])
    return d / ca.repmat(ca.sqrt(ca.sum1(d**2)), 2, 1)


def _sum_sq(d):
    return ca.sum1(d**2)


def _S(rho: float, derivative: int = 0) -> float:
    r = float(rho)
    if derivative == 0:
        return r**3 * (10.0 + r * (-15.0 + 6.0 * r))
    if derivative == 1:
        return 30.0 * r**2 * (1.0 - r) ** 2
    return 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r)


# --------------------------------------------------------------------------- building


_CACHE: "OrderedDict[tuple, Problem]" = OrderedDict()


def _structure(mission: Mission) -> tuple:
    """Everything that shapes the NLP except the parameters (v_max, a_max, u_max, weight, depth)."""
    d = mission.design
    r = rates(mission)
    return (
        mission.gps, mission.path, mission.x_hat0, mission.A, r.lambda_a, r.lambda_u, r.c,
        mission.V_u, mission.V_l, mission.V0, d.exit_level, d.free_points, d.objective,
        d.a_max is not None, d.u_max is not None, d.certified, d.certificate,
    )


def problem(mission: Mission, cycles: int, geometry: Plan | None = None) -> Problem:
    """The NLP for ``cycles`` cycles, built once per (cycle count, structural settings, geometry
    plan) and cached. ``geometry`` defaults to :func:`plan` with the nearest-member returns."""
    geometry = plan(mission, cycles) if geometry is None else geometry
    key = (cycles, _structure(mission), geometry)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    built = _build(mission, cycles, geometry)
    _CACHE[key] = built
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return built


def _build(mission: Mission, N: int, geo: Plan) -> Problem:
    start_clock = time.perf_counter()
    r = rates(mission)
    settings = mission.design
    gps, path, p = mission.gps, mission.path, mission.p
    leaves = members(gps)
    b = _Builder()
    inf = np.inf

    v_max = b.param("v_max")
    a_max = b.param("a_max")
    u_max = b.param("u_max")
    w_energy = b.param("energy_weight")
    depth = b.param("cushion_depth")

    # Durations and arcs; the guesses here are placeholders, replaced by a warm start per solve.
    TA = b.var("T_A", N, T_MIN, inf, 0.5).T
    TU1 = b.var("T_U1", N, T_MIN, inf, 0.2).T
    TU2 = b.var("T_U2", N, T_MIN, inf, 0.5).T
    TU3 = b.var("T_U3", N, T_MIN, inf, 0.3).T
    if path.closed:
        s = b.var("s", N, -inf, inf, 0.0).T
    else:
        s = b.var("s", N, 0.0, path.length, 0.0).T  # open: every arc inside [0, L]
    delta = b.var("delta", N, 0.0, inf, path.length / N).T
    if geo.kind == "fixed":  # the heuristic's arcs, held
        b.lbx[-2][:] = b.ubx[-2][:] = geo.starts
        b.lbx[-1][:] = b.ubx[-1][:] = geo.delta
    # ln V̄ is boxed loosely (far outside anything a design reaches) so exp() cannot overflow.
    ell_lo, ell_hi = math.log(mission.V_l) - 30.0, math.log(mission.V_u) + 5.0
    ell_exit = b.var("log_V_exit", N, ell_lo, ell_hi, math.log(mission.V_l)).T
    ell_ret = b.var("log_V_return", N, ell_lo, ell_hi, math.log(mission.V_u)).T

    if geo.segments is not None:
        # Each arc end as a point of its own straight segment, kept on it (see _polyline_segments).
        pts, units, lens, cum = path._geom
        L = path.length
        qs, rs, on_seg = [], [], []
        for i, (ks, ws, ke, we) in enumerate(geo.segments):
            a_loc = s[:, i] - ws * L - cum[ks]
            e_loc = s[:, i] + delta[:, i] - we * L - cum[ke]
            qs.append(ca.DM(pts[ks]) + ca.DM(units[ks]) * a_loc)
            rs.append(ca.DM(pts[ke]) + ca.DM(units[ke]) * e_loc)
            on_seg += [a_loc, lens[ks] - a_loc, e_loc, lens[ke] - e_loc]
        q, rr = ca.horzcat(*qs), ca.horzcat(*rs)
    else:
        q = path.casadi_point(s)  # where U1 reaches the path, (p, N)
        rr = path.casadi_point(s + delta)  # where U3 leaves it
    geometry_groups = []  # (name, expr, lb, ub, unit), added after the speed constraints
    if geo.kind == "disk":
        cg = np.asarray(gps.center, float)
        Rg = gps.radius
        if settings.free_points:
            theta = b.var("exit_angle", N, -inf, inf, 0.0).T
            exit_pt = ca.vertcat(cg[0] + Rg * ca.cos(theta), cg[1] + Rg * ca.sin(theta))
            cushion = ca.reshape(b.var("cushion", 2 * N, -inf, inf, 0.0), 2, N)
            # U1 leaves ∂X_a outwards, so the straight segment stays in X_u (the disk is convex).
            outward = exit_pt - ca.repmat(ca.DM(cg), 1, N)
            geometry_groups.append(("U1_outside", ca.sum1((q - exit_pt) * outward), 0.0, inf, "m²"))
            geometry_groups.append(("cushion_depth", ca.sqrt(_sum_sq(cushion - ca.repmat(ca.DM(cg), 1, N)) + 1e-12) - (Rg - depth), -inf, 0.0, "m"))
        else:
            # eq. (27): the boundary point nearest the arc's start; the cushion below the one nearest its end.
            exit_pt = ca.repmat(ca.DM(cg), 1, N) + Rg * _unit_from(cg, q)
            cushion = ca.repmat(ca.DM(cg), 1, N) + (Rg - depth) * _unit_from(cg, rr)

        def depth_rows(pos, radius):
            """≤ 0 where the columns of pos are at least ``radius`` deep inside X_a."""
            return ca.sqrt(_sum_sq(pos - ca.repmat(ca.DM(cg), 1, N)) + 1e-12) + radius - Rg
    elif geo.kind == "free":
        disk_cycles = [i for i in range(N) if _leaf_kind(leaves[geo.exit_member[i]]) == "disk"]
        face_cycles = [i for i in range(N) if i not in disk_cycles]
        theta = b.var("exit_angle", len(disk_cycles), -inf, inf, 0.0) if disk_cycles else None
        xb = ca.reshape(b.var("exit_point", p * len(face_cycles), -inf, inf, 0.0), p, len(face_cycles)) if face_cycles else None
        cushion = ca.reshape(b.var("cushion", p * N, -inf, inf, 0.0), p, N)
        cols = []
        on_face, in_region, outside, cushion_rows = [], [], [], []
        for i in range(N):
            leaf = leaves[geo.exit_member[i]]
            qi = q[:, i]
            if i in disk_cycles:
                j = disk_cycles.index(i)
                c0, R0 = np.asarray(leaf.center, float), leaf.radius
                e = ca.vertcat(c0[0] + R0 * ca.cos(theta[j]), c0[1] + R0 * ca.sin(theta[j]))
                outside.append(ca.dot(qi - e, e - ca.DM(c0)))
            else:
                e = xb[:, face_cycles.index(i)]
                faces = _faces(leaf)
                n_j, o_j = faces[geo.exit_face[i]]
                on_face.append(ca.dot(ca.DM(n_j), e) - o_j)
                others = [f for k, f in enumerate(faces) if k != geo.exit_face[i]]
                if others:
                    in_region.append(_face_rows(others, e))
                outside.append(o_j - ca.dot(ca.DM(n_j), qi))  # the path point lies beyond the exit face
            cols.append(e)
            ret = leaves[geo.return_member[i]]
            ci = cushion[:, i]
            if _leaf_kind(ret) == "disk":
                cushion_rows.append((ret.radius - depth) - ca.sqrt(_sum_sq(ci - ca.DM(ret.center)) + 1e-12))
            else:
                cushion_rows.append(_face_rows(_faces(ret), ci, depth))
        exit_pt = ca.horzcat(*cols)
        if on_face:
            geometry_groups.append(("exit_on_boundary", ca.vertcat(*on_face), 0.0, 0.0, "m"))
        if in_region:
            geometry_groups.append(("exit_in_region", ca.vertcat(*in_region), 0.0, inf, "m"))
        geometry_groups.append(("U1_outside", ca.vertcat(*outside), 0.0, inf, "m or m²"))
        geometry_groups.append(("cushion_depth", ca.vertcat(*cushion_rows), 0.0, inf, "m"))
        if len(leaves) > 1:
            # U1 must not cross the other GPS regions: sampled points outside each of them.
            clear = []
            for i in range(N):
                pts = ca.horzcat(*[exit_pt[:, i] + t * (q[:, i] - exit_pt[:, i]) for t in U1_SAMPLES])
                for k, leaf in enumerate(leaves):
                    if k != geo.exit_member[i]:
                        clear.append(ca.vec(leaf.casadi_depth(pts)))
            if clear:
                geometry_groups.append(("U1_clear_of_other_regions", ca.vertcat(*clear), -inf, 0.0, "m"))

        def depth_rows(pos, radius):
            rows = []
            for i in range(N):
                leaf = leaves[geo.exit_member[i]]
                if _leaf_kind(leaf) == "disk":
                    rows.append(ca.sqrt(_sum_sq(pos[:, i] - ca.DM(leaf.center)) + 1e-12) + radius[:, i] - leaf.radius)
                else:
                    rows.append(-_face_rows(_faces(leaf), pos[:, i], radius[:, i]))
            return ca.vertcat(*rows)
    else:
        exit_pt = ca.DM(np.array(geo.exits, float).T)
        cushion = ca.DM(np.array(geo.cushions, float).T)
        starts_np = np.vstack([np.asarray(mission.x_hat0[:p], float)] + [np.asarray(c, float) for c in geo.cushions[:-1]])
        profiles = []
        grid = np.linspace(0.0, 1.0, 401)
        for i in range(N):
            seg = starts_np[i][None, :] + grid[:, None] * (np.asarray(geo.exits[i]) - starts_np[i])[None, :]
            d = -leaves[geo.exit_member[i]].signed_distance(seg)
            profiles.append(ca.interpolant(f"depth_profile_{N}_{i}", "linear", [grid], d))

        def depth_rows(pos, radius, S=None):
            return ca.vertcat(*[radius[:, i] - profiles[i](S[:, i]) for i in range(N)])

    x0_pos = ca.DM(np.asarray(mission.x_hat0[:p], float))
    a_start = ca.horzcat(x0_pos, cushion[:, : N - 1]) if N > 1 else x0_pos

    # Linkage of ln V̄ (eqs. 22, 24): ℓ_exit ≥ ℓ_in − λ_a T_A;  ln(V̄_ret + c) ≥ ln(V̄_exit + c) + λ_u T_U.
    # Inequalities: a larger V̄ is still a bound, so the NLP may only be conservative (it is tight at
    # the optimum wherever it matters); the table carries the exact propagation.
    ell_in = ca.horzcat(ca.DM([[math.log(mission.V0)]]), ell_ret[:, : N - 1]) if N > 1 else ca.DM([[math.log(mission.V0)]])
    c = r.c
    TU = TU1 + TU2 + TU3
    log_exit_c = ca.log(ca.exp(ell_exit) + c)
    b.group("V_growth", ca.log(ca.exp(ell_ret) + c) - log_exit_c - r.lambda_u * TU, 0.0, inf, "ln V̄")
    if settings.certified:
        # GPS certain on [0, ρ*·T_A] of A; the tail of A counts as possibly without GPS.
        rho = b.var("rho_certain", N, 0.0, 1.0, 0.85).T
        ell_gps = b.var("log_V_certain", N, ell_lo, ell_hi, math.log(mission.V_l)).T
        b.group("V_decay", ell_gps - (ell_in - r.lambda_a * rho * TA), 0.0, inf, "ln V̄")
        log_gps_c = ca.log(ca.exp(ell_gps) + c)
        b.group("V_tail", log_exit_c - log_gps_c - r.lambda_u * (1.0 - rho) * TA, 0.0, inf, "ln V̄")
        # The reference is at least r(V̄) deep at sampled points of [0, ρ*] (V̄ decaying there).
        factor = math.sqrt(2.0) if settings.certificate == "tracked" else 2.0
        rows = []
        for sigma in CERTIFY_SIGMA:
            rho_j = sigma * rho
            S_j = rho_j**3 * (10.0 + rho_j * (-15.0 + 6.0 * rho_j))
            pos = a_start + ca.repmat(S_j, p, 1) * (exit_pt - a_start)
            radius = factor * ca.exp(0.5 * (ell_in - r.lambda_a * rho_j * TA)) * (1.0 + CERTIFY_MARGIN)
            rows.append(depth_rows(pos, radius, S_j) if geo.kind == "fixed" else depth_rows(pos, radius))
        b.group("certified_depth", ca.vertcat(*rows), -inf, 0.0, "m")
        ell_leave, uncertain, log_leave_c = ell_gps, TU + (1.0 - rho) * TA, log_gps_c
    else:
        b.group("V_decay", ell_exit - (ell_in - r.lambda_a * TA), 0.0, inf, "ln V̄")
        ell_leave, uncertain, log_leave_c = ell_exit, TU, log_exit_c

    # Dwell (18): V̄ ≤ V_l when GPS is (last certainly) left, written in seconds of missing time in X_a.
    if settings.exit_level in ("fixed", "below_V_l"):
        b.group("dwell_a", (ell_leave - math.log(mission.V_l)) / r.lambda_a + MARGIN, -inf, 0.0, "s")
    # Dwell (19): (V̄_leave + c)·exp(λ_u T_uncertain) − c ≤ V_u, written as T_uncertain − allowance in seconds.
    start_level = math.log(mission.V_l + c) if settings.exit_level == "fixed" else log_leave_c
    allowance = (math.log(mission.V_u + c) - start_level) / r.lambda_u
    b.group("dwell_u", uncertain * (1.0 + MARGIN) - allowance, -inf, 0.0, "s")

    # Peak speed on every segment (squared, in s²: (15/8 · d / v_max)² − T² ≤ 0).
    k = PEAK_RATE * (1.0 + MARGIN)
    straight = {"A": (a_start, exit_pt, TA), "U1": (exit_pt, q, TU1), "U3": (rr, cushion, TU3)}
    for name, (x_from, x_to, T) in straight.items():
        b.group(f"v_max_{name}", k**2 * _sum_sq(x_to - x_from) / v_max**2 - T**2, -inf, 0.0, "s²")
    b.group("v_max_U2", k * delta / v_max - TU2, -inf, 0.0, "s")

    if settings.a_max is not None:
        # Straight: 10/√3 · d / T² ≤ a_max, written T ≥ (10/√3 · d / a_max)^½ in seconds.
        for name, (x_from, x_to, T) in straight.items():
            dist = ca.sqrt(_sum_sq(x_to - x_from) + _EPS_M**2)
            b.group(f"a_max_{name}", ca.sqrt((1.0 + MARGIN) * PEAK_ACCEL * dist / a_max) - T, -inf, 0.0, "s")
        # On the arc the acceleration is s̈ t̂ + κ ṡ² n with s̈ = δ S″/T², ṡ = δ S′/T: both terms scale
        # as 1/T², so |a(ρ)| ≤ a_max is exactly T ≥ ((δ S″)² + κ²(δ S′)⁴)^¼ / √a_max, sampled in ρ.
        kappa = _max_curvature(path)
        rows = [
            ((delta * _S(rho, 2)) ** 2 + kappa**2 * (delta * _S(rho, 1)) ** 4 + _EPS_M**4) ** 0.25
            * math.sqrt(1.0 + MARGIN) / ca.sqrt(a_max) - TU2
            for rho in ACCEL_RHO
        ]
        b.group("a_max_U2", ca.vertcat(*rows), -inf, 0.0, "s")

    if settings.u_max is not None:
        # Nominal control u = ẋ̄_d − A x̄_d, sampled in ρ; the non-position components of x̄_d rest.
        # Written ‖T·u‖ / u_max ≤ T (seconds; homogeneous in T, so long and short phases weigh alike).
        Amat = np.array(mission.A, float)
        rest = np.asarray(mission.x_hat0[p:], float)
        rows = []

        def control_time(pos, vel_times_T, T):
            full_pos = ca.vertcat(pos, ca.repmat(ca.DM(rest), 1, pos.shape[1])) if rest.size else pos
            u_T = -ca.mtimes(ca.DM(Amat), full_pos) * ca.repmat(T, full_pos.shape[0], 1)
            u_T[:p, :] = u_T[:p, :] + vel_times_T
            return ca.sqrt(ca.sum1(u_T**2) + _EPS_M**2) / u_max - T

        for rho in SAMPLE_RHO:
            for x_from, x_to, T in straight.values():
                d = x_to - x_from
                rows.append(control_time(x_from + _S(rho) * d, _S(rho, 1) * d, T))
            sk = s + _S(rho) * delta
            vel_T = path.casadi_tangent(sk) * ca.repmat(delta * _S(rho, 1), p, 1)
            rows.append(control_time(path.casadi_point(sk), vel_T, TU2))
        b.group("u_max", ca.vertcat(*rows), -inf, 0.0, "s")

    for name, expr, lb, ub, unit in geometry_groups:
        b.group(name, expr, lb, ub, unit)

    # The arcs tile the whole path (an open one from the end the plan starts at, inside [0, L]).
    if N > 1:
        if geo.reverse:
            b.group("arc_contiguous", s[:, :-1] - s[:, 1:] - delta[:, 1:], 0.0, 0.0, "m")
        else:
            b.group("arc_contiguous", s[:, 1:] - s[:, :-1] - delta[:, :-1], 0.0, 0.0, "m")
    if not path.closed:
        b.group("arc_in_path", s + delta - path.length, -inf, 0.0, "m")
    if geo.segments is not None:
        b.group("arc_end_segments", ca.vertcat(*on_seg), 0.0, inf, "m")
    b.group("arc_coverage", ca.sum2(delta) - path.length, 0.0, 0.0, "m")

    total = ca.sum2(TA + TU)
    objective = total
    if settings.objective == "time_energy":
        energy = sum(ENERGY_RATE * _sum_sq(x_to - x_from) / T for x_from, x_to, T in straight.values())
        energy = energy + ENERGY_RATE * delta**2 / TU2
        objective = total + w_energy * ca.sum2(energy)

    x = ca.vertcat(*b.x)
    g = ca.vertcat(*b.g)
    pv = ca.vertcat(*b.params)
    solver = ca.nlpsol(f"designer_nlp_{N}", "ipopt", {"x": x, "p": pv, "f": objective, "g": g}, dict(_IPOPT))
    named = {"exit": exit_pt, "cushion": cushion, "q": q, "r": rr, "mission_time": total, "g": g}
    evaluate = ca.Function("evaluate", [x, pv], list(named.values()), ["x", "p"], list(named.keys()))
    return Problem(
        cycles=N, solver=solver, variables=b.variables, groups=b.groups, units=b.units,
        lbx=np.concatenate(b.lbx), ubx=np.concatenate(b.ubx), x0=np.concatenate(b.x0),
        lbg=np.concatenate(b.lbg), ubg=np.concatenate(b.ubg),
        param_names=b.param_names, evaluate=evaluate, build_time=time.perf_counter() - start_clock, geometry=geo,
    )


# --------------------------------------------------------------------------- guesses


def _parameters(mission: Mission) -> dict:
    """The numeric settings passed to a built problem as parameters (unused ones get a harmless 1)."""
    d = mission.design
    values = {
        "v_max": d.v_max,
        "a_max": d.a_max if d.a_max is not None else 1.0,
        "u_max": d.u_max if d.u_max is not None else 1.0,
        "energy_weight": d.energy_weight,
        "cushion_depth": d.cushion_depth,
    }
    return values


def _exit_variables(exits: np.ndarray, mission: Mission, geo: Plan) -> dict:
    """The exit decision values of points ``exits`` (N, p): angles for disk members, points otherwise."""
    leaves = members(mission.gps)
    if geo.kind == "disk":
        cg = np.asarray(mission.gps.center, float)
        return {"exit_angle": np.unwrap(np.arctan2(exits[:, 1] - cg[1], exits[:, 0] - cg[0]))}
    if geo.kind != "free":
        return {}
    angles, points = [], []
    for i, e in enumerate(exits):
        leaf = leaves[geo.exit_member[i]]
        if _leaf_kind(leaf) == "disk":
            angles.append(math.atan2(e[1] - leaf.center[1], e[0] - leaf.center[0]))
        else:
            points.extend(np.asarray(e, float).tolist())
    return {"exit_angle": np.unwrap(angles) if angles else [], "exit_point": points}


def _guess_from_design(design: Design, mission: Mission, geo: Plan | None = None) -> dict:
    """Decision values read from a phase table (used to warm-start from the heuristic)."""
    geo = plan(mission, design.cycles) if geo is None else geo
    by_kind = {k: [ph for ph in design.phases if ph.kind == k] for k in ("A", "U1", "U2", "U3")}
    exits = np.array([ph.end for ph in by_kind["A"]])
    return {
        "T_A": [ph.duration for ph in by_kind["A"]],
        "T_U1": [ph.duration for ph in by_kind["U1"]],
        "T_U2": [ph.duration for ph in by_kind["U2"]],
        "T_U3": [ph.duration for ph in by_kind["U3"]],
        "s": [ph.arc_start for ph in by_kind["U2"]],
        "delta": [ph.arc_length for ph in by_kind["U2"]],
        "log_V_exit": [math.log(ph.V_end) for ph in by_kind["A"]],
        "log_V_return": [math.log(ph.V_end) for ph in by_kind["U3"]],
        **_exit_variables(exits, mission, geo),
        "cushion": np.ravel(np.array([ph.end for ph in by_kind["U3"]]), order="C"),
    }


def _segment_time(distance: float, mission: Mission) -> float:
    """Least duration of a straight segment of ``distance`` m under v_max (and a_max), s."""
    d = mission.design
    t = PEAK_RATE * distance / d.v_max
    if d.a_max is not None:
        t = max(t, math.sqrt(PEAK_ACCEL * distance / d.a_max))
    return t


def _arc_time(delta: float, mission: Mission) -> float:
    """Least duration of U2 over an arc of ``delta`` m under v_max (and a_max with the centripetal term), s."""
    d = mission.design
    t = PEAK_RATE * delta / d.v_max
    if d.a_max is not None:
        kappa = float(np.max(mission.path.curvature(np.zeros(1))))
        S1 = 30.0 * ACCEL_RHO**2 * (1.0 - ACCEL_RHO) ** 2
        S2 = 60.0 * ACCEL_RHO * (1.0 - ACCEL_RHO) * (1.0 - 2.0 * ACCEL_RHO)
        t = max(t, float(np.max(((delta * S2) ** 2 + kappa**2 * (delta * S1) ** 4) ** 0.25)) / math.sqrt(d.a_max))
    return t


def _constructed_guess(mission: Mission, N: int, geo: Plan | None = None) -> dict:
    """Equal arcs from the plan's start (the path point nearest x̂(0), or the nearer end of an open
    path), through the plan's exit and cushion points, each segment as fast as the limits allow."""
    r = rates(mission)
    path, p = mission.path, mission.p
    geo = plan(mission, N) if geo is None else geo
    delta = geo.delta
    here = np.asarray(mission.x_hat0[:p], float)
    V = mission.V0
    out = {k: [] for k in ("T_A", "T_U1", "T_U2", "T_U3", "s", "delta", "log_V_exit", "log_V_return", "cushion")}
    for i in range(N):
        s = geo.starts[i]
        q, rr = path.point(s), path.point(s + delta)
        b = np.asarray(geo.exits[i], float)
        cushion = np.asarray(geo.cushions[i], float)
        t_a = max(r.dt_a_min(V), _segment_time(float(np.linalg.norm(b - here)), mission), 10 * T_MIN)
        V_exit = float(r.decay(V, t_a))
        t1 = max(_segment_time(float(np.linalg.norm(q - b)), mission), 10 * T_MIN)
        t2 = max(_arc_time(delta, mission), 10 * T_MIN)
        t3 = max(_segment_time(float(np.linalg.norm(cushion - rr)), mission), 10 * T_MIN)
        V_ret = float(r.growth(V_exit, t1 + t2 + t3))
        for key, value in (("T_A", t_a), ("T_U1", t1), ("T_U2", t2), ("T_U3", t3), ("s", s), ("delta", delta),
                           ("log_V_exit", math.log(V_exit)), ("log_V_return", math.log(max(V_ret, 1e-300)))):
            out[key].append(value)
        out["cushion"].extend(cushion.tolist())
        here, V = cushion, V_ret
    out.update(_exit_variables(np.array(geo.exits, float), mission, geo))
    return out


def _pack(prob: Problem, guess: dict) -> np.ndarray:
    """The decision vector of a warm start; variables it does not name keep the builder's guess."""
    x0 = prob.x0.copy()
    for name, sl in prob.variables.items():
        if name in guess:
            x0[sl] = np.asarray(guess[name], float)
    return np.clip(x0, prob.lbx, prob.ubx)


# --------------------------------------------------------------------------- necessary conditions


@dataclass(frozen=True)
class Bounds:
    """Cheap necessary conditions of a mission (DESIGN.md §4): what no design can beat.

    d_out : float, m, least distance from ∂X_a to the path (U1)
    d_back : float, m, least distance from the path to a cushion point (U3)
    dwell : float, s, the longest stay in X_u the exit-level accounting allows (19)
    least_cycles : int, fewest cycles that can cover the path at v_max (0 when none can)
    """

    d_out: float
    d_back: float
    dwell: float
    least_cycles: int


def necessary_bounds(mission: Mission) -> Bounds:
    """Least distances out and back, the longest dwell, and the fewest cycles.

    For a disk and a circle in closed form; otherwise ``d_out`` is the least signed distance of
    densely sampled path points from X_a (less half the sample spacing, so still a lower bound),
    and ``d_back = d_out + cushion_depth`` (the depth is 1-Lipschitz, so no point that deep lies
    nearer to the path).
    """
    r = rates(mission)
    gps, path = mission.gps, mission.path
    if isinstance(gps, Disk) and isinstance(path, Circle):
        dc = float(np.linalg.norm(np.subtract(path.center, gps.center)))
        nearest = abs(dc - path.radius)  # least distance of a path point from the disk's centre
        d_out = nearest - gps.radius
        d_back = nearest - (gps.radius - mission.design.cushion_depth)
    else:
        k = int(min(200_000, max(4001, math.ceil(path.length / 0.002) + 1)))
        d_out = max(0.0, float(np.min(gps.signed_distance(path.samples(k)))) - 0.5 * path.length / (k - 1))
        d_back = d_out + mission.design.cushion_depth
    if mission.design.exit_level == "fixed":
        dwell = r.dt_u_max(mission.V_l)
    elif r.c > 0:
        dwell = math.log((mission.V_u + r.c) / r.c) / r.lambda_u
    else:
        dwell = math.inf
    spare = dwell - _segment_time(d_out, mission) - _segment_time(d_back, mission)
    if spare <= 0 or _arc_time(path.length / mission.design.max_cycles, mission) > spare:
        return Bounds(d_out, d_back, dwell, 0)
    if _arc_time(path.length, mission) <= spare:
        return Bounds(d_out, d_back, dwell, 1)
    lo, hi = path.length / mission.design.max_cycles, path.length  # the longest arc one cycle can follow
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _arc_time(mid, mission) <= spare else (lo, mid)
    return Bounds(d_out, d_back, dwell, max(1, math.ceil(path.length / lo - 1e-9)))


def _rest_control(mission: Mission, positions: np.ndarray) -> np.ndarray:
    """‖A x̄_d‖ with the reference at rest at ``positions`` (k, p): the nominal control there."""
    rest = np.broadcast_to(np.asarray(mission.x_hat0[mission.p:], float), (len(positions), mission.n - mission.p))
    full = np.hstack([positions, rest])
    return np.linalg.norm(full @ np.array(mission.A, float).T, axis=1)


def _raise_if_hopeless(mission: Mission, bounds: Bounds, max_cycles: int) -> None:
    """Raise InfeasibleDesign when even ``max_cycles`` cycles cannot make the round trip in time,
    or when u_max cannot hold the reference at rest where every design stops (start, path)."""
    d = mission.design
    if d.u_max is not None:
        start = float(_rest_control(mission, np.array([mission.x_hat0[: mission.p]]))[0])
        if start > d.u_max:
            raise InfeasibleDesign(
                f"u_max {d.u_max:g} cannot hold the reference at rest at x̂(0): the nominal control there is "
                f"‖A x̂(0)‖ = {start:.4g}"
            )
        k = 4096
        spacing = mission.path.length / k
        on_path = float(_rest_control(mission, mission.path.samples(k + 1)).min()) - mission.L_f * spacing / 2
        if on_path > d.u_max:
            raise InfeasibleDesign(
                f"u_max {d.u_max:g} cannot hold the reference at rest on the path (where U1 ends): the "
                f"nominal control there is at least ‖A x̄_d‖ = {on_path:.4g}"
            )
    arc = mission.path.length / max_cycles
    D = bounds.dwell
    trip = f"(out {bounds.d_out:.4g} m, back {bounds.d_back:.4g} m, arc {arc:.4g} m per cycle with {max_cycles} cycles)"
    need_v = PEAK_RATE * (bounds.d_out + bounds.d_back + arc) / D
    if d.v_max < need_v * (1 - 1e-12):
        raise InfeasibleDesign(
            f"v_max {d.v_max:g} m/s cannot carry the agent out to the path and back within the dwell "
            f"bound {D:.4g} s: it needs at least {need_v:.4g} m/s {trip}"
        )
    if d.a_max is not None:
        # Under a_max alone every time is (a constant)/√a_max: the least a_max makes their sum D.
        unit_a = replace(mission, design=replace(d, v_max=math.inf, a_max=1.0))
        root_sum = _segment_time(bounds.d_out, unit_a) + _segment_time(bounds.d_back, unit_a) + _arc_time(arc, unit_a)
        need_a = (root_sum / D) ** 2
        if d.a_max < need_a * (1 - 1e-12):
            raise InfeasibleDesign(
                f"a_max {d.a_max:g} m/s² cannot carry the agent out to the path and back within the dwell "
                f"bound {D:.4g} s: it needs at least {need_a:.4g} m/s² {trip}"
            )
        t = _segment_time(bounds.d_out, mission) + _segment_time(bounds.d_back, mission) + _arc_time(arc, mission)
        if t > D * (1 + 1e-12):
            raise InfeasibleDesign(
                f"v_max {d.v_max:g} m/s with a_max {d.a_max:g} m/s² cannot carry the agent out to the path "
                f"and back within the dwell bound {D:.4g} s: the round trip takes at least {t:.4g} s {trip}"
            )


# --------------------------------------------------------------------------- solving


@dataclass
class Attempt:
    """One IPOPT solve of one cycle count."""

    cycles: int
    status: str
    success: bool
    iterations: int
    solve_time: float
    violation: float
    worst_group: str
    worst_violation: float
    mission_time: float
    x: np.ndarray
    warm_start: str
    problem: Problem
    lam_g: np.ndarray | None = None

    @property
    def feasible(self) -> bool:
        return self.success and self.violation <= _FEASIBLE_VIOLATION


def solve(mission: Mission, cycles: int, geometry: Plan | None = None) -> Attempt:
    """Solve the NLP for a fixed cycle count (see :func:`_solve_plan`); on a polyline, arc ends
    that the solution pushes against a vertex are moved to the neighbouring segment and the
    problem re-solved from the solution, up to :data:`SEGMENT_ROUNDS` times, while it gets faster."""
    first = _solve_plan(mission, cycles, geometry)
    best = first
    for _ in range(SEGMENT_ROUNDS):
        geo = best.problem.geometry
        if geo is None or geo.segments is None or not best.feasible:
            break
        moved = _moved_segments(mission, best)
        if moved is None:
            break
        trial_geo = replace(geo, segments=moved)
        guess = {n: best.x[sl] for n, sl in best.problem.variables.items()}
        trial = _solve_from(mission, cycles, guess, best.warm_start, trial_geo)
        if not (trial.feasible and trial.mission_time < best.mission_time - 1e-9):
            break
        best = trial
    return best


def _moved_segments(mission: Mission, attempt: Attempt):
    """Segments of the arc ends after moving those whose segment bound is binding (by its
    multiplier) across the vertex; None when none is."""
    prob = attempt.problem
    geo = prob.geometry
    sl = prob.groups["arc_end_segments"]
    lam = np.abs(attempt.lam_g[sl]).reshape(-1, 4)  # rows: start ≥ lower, start ≤ upper, end ≥ lower, end ≤ upper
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
    starts, ends = [], []
    for i in range(len(s)):
        pair = []
        for value in (s[i], s[i] + d[i]):
            key = round(float(value) / tol)
            pair.append(float(value) + (values[key][0] * 1e3 * tol if key in values else 0.0))
        starts.append(pair[0])
        ends.append(pair[1])
    moved = []
    for a, e, old in zip(starts, ends, geo.segments):
        ks, ws = _segment_of(path, a, True)
        ke, we = _segment_of(path, e, False)
        moved.append((ks, ws, ke, we))
    moved = tuple(moved)
    return None if moved == geo.segments else moved


def _solve_plan(mission: Mission, cycles: int, geometry: Plan | None = None) -> Attempt:
    """Solve the NLP for a fixed cycle count, warm-started from the heuristic or a constructed guess.

    A certified or exit-level-free problem starts from the solution of the paper's problem
    (uncertified, exit fixed at V_l) with the same count, whose variables it shares by name: its
    optimum is near, where the heuristic's often leads IPOPT astray. Only if that fails does it
    start from the heuristic or the constructed guess. ``geometry`` (default :func:`plan`) fixes
    the members and faces per cycle; the heuristic is used as a warm start only when it follows it.
    """
    default = plan(mission, cycles)
    geometry = default if geometry is None else geometry
    guess, source = None, "constructed"
    if geometry == default:
        try:
            h = heuristic_design(mission)
            if h.feasible and h.cycles == cycles:
                guess, source = _guess_from_design(h, mission, geometry), "heuristic"
        except (ValueError, ZeroDivisionError):
            pass
    if guess is None:
        guess = _constructed_guess(mission, cycles, geometry)
    d = mission.design
    if not d.certified and d.exit_level == "fixed":
        return _solve_from(mission, cycles, guess, source, geometry)
    base_mission = replace(mission, design=replace(d, certified=False, exit_level="fixed"))
    base = solve(base_mission, cycles, geometry)
    if base.feasible:
        from_base = _solve_from(mission, cycles, {n: base.x[sl] for n, sl in base.problem.variables.items()}, "paper_problem",
                                base.problem.geometry)
        if from_base.feasible:
            return from_base
    return _solve_from(mission, cycles, guess, source, geometry)


def _solve_from(mission: Mission, cycles: int, guess: dict, source: str, geometry: Plan | None = None) -> Attempt:
    prob = problem(mission, cycles, geometry)
    params = _parameters(mission)
    pv = np.array([params[name] for name in prob.param_names], float)
    clock = time.perf_counter()
    sol = prob.solver(x0=_pack(prob, guess), p=pv, lbx=prob.lbx, ubx=prob.ubx, lbg=prob.lbg, ubg=prob.ubg)
    interrupt.check()  # IPOPT may have swallowed a Ctrl-C
    elapsed = time.perf_counter() - clock
    stats = prob.solver.stats()
    x = np.array(sol["x"]).ravel()
    gval = np.array(sol["g"]).ravel()
    viol = np.maximum(np.maximum(prob.lbg - gval, gval - prob.ubg), 0.0)
    worst_group, worst = "", 0.0
    for name, sl in prob.groups.items():
        v = float(viol[sl].max()) if viol[sl].size else 0.0
        if v > worst:
            worst_group, worst = name, v
    return Attempt(
        cycles=cycles, status=str(stats.get("return_status", "?")), success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", -1)), solve_time=elapsed,
        violation=float(viol.max()) if viol.size else 0.0, worst_group=worst_group, worst_violation=worst,
        mission_time=float(sol["f"]) if mission.design.objective == "time" else float(
            prob.evaluate(x=x, p=pv)["mission_time"]),
        x=x, warm_start=source, problem=prob, lam_g=np.array(sol["lam_g"]).ravel(),
    )


def _design_from(mission: Mission, attempt: Attempt, candidates: list) -> Design:
    """The phase table of a solution, with V̄ propagated exactly from V(0) (eqs. 22, 24)."""
    prob, x = attempt.problem, attempt.x
    r: Rates = rates(mission)
    params = _parameters(mission)
    pv = np.array([params[name] for name in prob.param_names], float)
    named = prob.evaluate(x=x, p=pv)
    exits, cushions = np.array(named["exit"]), np.array(named["cushion"])
    qs, rs = np.array(named["q"]), np.array(named["r"])
    val = {name: x[sl] for name, sl in prob.variables.items()}
    p = mission.p
    nan = float("nan")
    phases: list[Phase] = []
    t, V = 0.0, mission.V0
    here = as_point(mission.x_hat0[:p])
    for i in range(prob.cycles):
        exit_point, cushion = as_point(exits[:, i]), as_point(cushions[:, i])
        on_path, leave = as_point(qs[:, i]), as_point(rs[:, i])
        s_i, d_i = float(val["s"][i]), float(val["delta"][i])
        segments = (
            ("A", here, exit_point, nan, nan, float(val["T_A"][i])),
            ("U1", exit_point, on_path, nan, nan, float(val["T_U1"][i])),
            ("U2", on_path, leave, s_i, d_i, float(val["T_U2"][i])),
            ("U3", leave, cushion, nan, nan, float(val["T_U3"][i])),
        )
        for kind, a, b, arc_start, arc_length, duration in segments:
            V_end = float(r.decay(V, duration) if kind == "A" else r.growth(V, duration))
            phases.append(Phase(kind, i, t, duration, a, b, arc_start, arc_length, V, V_end))
            t, V = t + duration, V_end
        here = cushion
    solver = {
        "status": attempt.status,
        "iterations": attempt.iterations,
        "solve_time": sum(c["solve_time"] for c in candidates),  # every candidate of the search
        "constraint_violation": attempt.violation,
        "cycles": prob.cycles,
        "warm_start": attempt.warm_start,
        "build_time": sum(c["build_time"] for c in candidates),
        "exit_level": mission.design.exit_level,
        "certified": mission.design.certified,
        "geometry": prob.geometry.kind if prob.geometry else None,
        "return_regions": list(prob.geometry.return_member) if prob.geometry else None,
        "candidates": candidates,
    }
    rest = as_point(mission.x_hat0[p:])
    return Design("optimised", tuple(phases), rest, feasible=attempt.feasible, solver=solver, certified=mission.design.certified)


def _row(attempt: Attempt, build_time: float) -> dict:
    return {
        "cycles": attempt.cycles,
        "status": attempt.status,
        "feasible": attempt.feasible,
        "mission_time": attempt.mission_time if attempt.feasible else None,
        "iterations": attempt.iterations,
        "solve_time": attempt.solve_time,
        "build_time": build_time,
        "worst_group": attempt.worst_group or None,
        "worst_violation": attempt.worst_violation,
    }


def optimised_design(mission: Mission, cycles: int | None = None) -> Design:
    """Design the switching trajectory by the multi-phase NLP (DESIGN.md §4).

    Parameters
    ----------
    mission : Mission
    cycles : int or None, pin the number of cycles; by default they are searched upward from the
        least count the speed limit allows, up to ``mission.design.max_cycles``, stopping once two
        consecutive counts are worse than the best

    Returns
    -------
    Design, kind "optimised", with ``solver`` = {"status", "iterations", "solve_time" (s, all
    candidates), "constraint_violation", "cycles", "warm_start", "build_time", "candidates": [one
    row per count tried: cycles, status, feasible, mission_time, ...]}

    Raises
    ------
    InfeasibleDesign
        When no candidate count is feasible; the message names the constraint group and by how much.
    """
    max_cycles = mission.design.max_cycles if cycles is None else cycles
    bounds = necessary_bounds(mission)
    _raise_if_hopeless(mission, bounds, max_cycles)
    candidates: list[dict] = []
    attempts: dict[int, Attempt] = {}

    def attempt(n: int) -> Attempt:
        if n not in attempts:
            cached = (n, _structure(mission)) in _CACHE
            prob = problem(mission, n)
            build = 0.0 if cached else prob.build_time
            attempts[n] = solve(mission, n)
            candidates.append(_row(attempts[n], build))
        return attempts[n]

    if cycles is not None:
        best = attempt(cycles)
        if not best.feasible:
            raise InfeasibleDesign(_failure_message(mission, [best]))
        return _design_from(mission, best, candidates)

    n = max(1, bounds.least_cycles)
    best: Attempt | None = None
    worse, failures = 0, 0
    while n <= max_cycles:
        a = attempt(n)
        if a.feasible:
            if best is None or a.mission_time < best.mission_time - 1e-9:
                best, worse = a, 0
            else:
                worse += 1
                if worse >= 2:
                    break
            n += 1
            continue
        if best is not None:
            worse += 1
            if worse >= 2:
                break
            n += 1
            continue
        failures += 1
        if failures >= 3 and n < max_cycles:
            # Feasibility grows with the count (a cycle with an empty arc is always possible once
            # one round trip is): probe upward geometrically, then find the least feasible count.
            hi = n
            while hi < max_cycles:
                hi = min(max_cycles, 2 * hi)
                if attempt(hi).feasible:
                    break
            if not attempt(hi).feasible:
                break
            lo = n
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if attempt(mid).feasible:
                    hi = mid
                else:
                    lo = mid
            n = hi
            failures = 0
            continue
        n += 1
    if best is None:
        raise InfeasibleDesign(_failure_message(mission, sorted(attempts.values(), key=lambda a: a.cycles)))
    candidates.sort(key=lambda row: row["cycles"])
    best = _member_search(mission, best, candidates)
    return _design_from(mission, best, candidates)


def _member_search(mission: Mission, best: "Attempt", candidates: list) -> "Attempt":
    """With several GPS regions, choose the region each cycle returns to (DESIGN.md: the one that
    makes the mission fastest). The count search used the nearest region per cycle (the
    heuristic's rule); at the best count, one greedy pass tries every other region for each cycle
    in turn and keeps a change that shortens the mission. Not an exhaustive search over all
    ``M^N`` assignments."""
    leaves = members(mission.gps)
    geo = best.problem.geometry
    if len(leaves) < 2 or geo is None or geo.kind != "free":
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
            if any(_leaf_kind(leaves[k]) == "other" for k in g.return_member):
                continue
            cached = (N, _structure(mission), g) in _CACHE
            a = solve(mission, N, g)
            row = _row(a, 0.0 if cached else a.problem.build_time)
            row["return_regions"] = list(g.return_member)
            candidates.append(row)
            if a.feasible and a.mission_time < best.mission_time - 1e-9:
                best, returns = a, trial
    return best


def _failure_message(mission: Mission, tried: list[Attempt]) -> str:
    worst = min(tried, key=lambda a: a.worst_violation if a.worst_group else math.inf)
    counts = sorted({a.cycles for a in tried})
    span = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    unit = worst.problem.units.get(worst.worst_group, "")
    return (
        f"no feasible design with {span} cycles (v_max {mission.design.v_max:g} m/s): at best "
        f"({worst.cycles} cycles) IPOPT ends with status {worst.status} and constraint group "
        f"'{worst.worst_group or '?'}' violated by {worst.worst_violation:.3g}" + (f" (in {unit})" if unit else "")
    )
