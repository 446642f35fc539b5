"""The paper's heuristic design (docs/design.md §3): fixed weights, dwell times at their bounds.

Each cycle stays in ``X_a`` just long enough for ``V̄`` to fall to ``V_l``, then spends the whole
allowed ``Δt_u`` outside, split by the weights ``(w0, w1, w2)`` between U1, U2 and U3. The arc
per cycle is the largest that keeps U2 within ``v_max``; ``N = ⌈L/δ_max⌉`` cycles of equal arcs
cover the path, starting at the path point nearest the start. A weight split that makes U1 or U3
break ``v_max`` makes the design infeasible; it is reported, never stretched.

Any region and path (designer.geometry):

* **Arcs.** On a closed path the arcs start at the path point nearest ``x̂(0)`` (the paper). On
  an open path they tile ``[0, L]`` from the end nearer ``x̂(0)``: forwards from ``s = 0``
  (cycle ``i`` follows ``[iδ, (i+1)δ]``), or, when the end ``s = L`` is nearer, from that end
  (cycle ``i`` follows ``[L − (i+1)δ, L − iδ]``, each arc still traversed forwards), so every arc
  lies inside ``[0, L]``.
* **Exit points (the member rule).** Each cycle leaves ``X_a`` from the region member that holds
  the agent — the one containing the previous cushion (or ``x̂(0)``) — at that member's boundary
  point nearest the arc's start (eq. 27 applied to one member). For a convex member segment A
  then stays inside the member and U1 leaves it outwards. Where that straight A would leave the
  member, or U1 would cross ``X_a`` (a non-convex polygon, another member of a union in the way),
  the exit is instead the boundary sample of the member (720 of them) that keeps both segments
  valid with the least total length A + U1; if none does, the design is reported infeasible with
  the segment that fails.
* **Cushions.** Each cycle returns to the member nearest the arc's end (in a union: the nearest
  GPS region, so the heuristic always takes the nearest), at its boundary point nearest the arc's
  end pushed ``cushion_depth`` along the inward normal; where that is not deep enough (near a
  corner of a box or polygon) the point is pushed further from the nearest boundary until it is.
"""

from __future__ import annotations

import math

import numpy as np

from designer.geometry import union_members
from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.peaks import segment_peak_acceleration
from designer.planning.phases import PEAK_RATE, Design, InfeasibleDesign, Phase, as_point

#: Points at which a straight segment is checked to lie inside (A) or outside (U1) X_a.
SEGMENT_SAMPLES = 201
#: Boundary samples of a member searched for an exit when the projection's segments fail.
EXIT_CANDIDATES = 720
#: Tolerance of those checks, m.
GEOMETRY_TOL = 1e-9


def member_of(region, point) -> int:
    """Index (into :func:`designer.geometry.union_members`) of the member containing ``point``, or the nearest one."""
    leaves = union_members(region)
    x = np.asarray(point, float)
    return int(np.argmin([float(m.signed_distance(x)) for m in leaves]))


def _segment(a, b, k: int = SEGMENT_SAMPLES) -> np.ndarray:
    t = np.linspace(0.0, 1.0, k)[:, None]
    return (1.0 - t) * np.asarray(a, float) + t * np.asarray(b, float)


def segment_depth(region, a, b) -> float:
    """Least depth (m, negative outside) of the sampled straight segment a → b inside ``region``."""
    return -float(np.max(region.signed_distance(_segment(a, b))))


def segment_clearance(region, a, b) -> float:
    """Least distance (m, negative inside) of the sampled segment a → b outside ``region``."""
    return float(np.min(region.signed_distance(_segment(a, b))))


def exit_point(region, here, target) -> tuple[np.ndarray, int]:
    """The exit point of a cycle that starts at ``here`` (in X_a) and joins the path at ``target``,
    and the member it belongs to (see the module's member rule)."""
    leaves = union_members(region)
    k = member_of(region, here)
    member = leaves[k]
    target = np.asarray(target, float)
    b = np.asarray(member.closest_boundary_point(target), float)

    def valid(points):
        ins = np.max(member.signed_distance(np.stack([_segment(here, p) for p in points])), axis=1)
        out = np.min(region.signed_distance(np.stack([_segment(p, target) for p in points])), axis=1)
        return (ins <= GEOMETRY_TOL) & (out >= -GEOMETRY_TOL)

    if valid(b[None, :])[0]:
        return b, k
    try:
        candidates = np.asarray(member.boundary_samples(EXIT_CANDIDATES), float)
    except (ValueError, TypeError):
        return b, k
    ok = valid(candidates)
    if not np.any(ok):
        return b, k
    c = candidates[ok]
    total = np.linalg.norm(c - np.asarray(here, float), axis=1) + np.linalg.norm(c - target, axis=1)
    return c[int(np.argmin(total))], k


def cushion_point(region, leave, depth: float) -> np.ndarray:
    """The cushion below the boundary point of the member nearest ``leave``, at least ``depth`` deep."""
    member = union_members(region)[member_of(region, leave)]
    b = np.asarray(member.closest_boundary_point(np.asarray(leave, float)), float)
    c = b + depth * np.asarray(member.inward_normal(b), float)
    for _ in range(200):
        sd = float(member.signed_distance(c))
        if -sd >= depth * (1.0 - 1e-12):
            break
        nb = np.asarray(member.closest_boundary_point(c), float)
        c = c + (depth * (1.0 + 1e-9) + sd) * np.asarray(member.inward_normal(nb), float)
    return c


def arc_starts(path, start, delta: float, cycles: int) -> list[float]:
    """Arc start per cycle (see the module docstring): from the nearest path point on a closed path;
    from the nearer end of an open one."""
    if path.closed:
        s_first = path.closest_arclength(np.asarray(start, float))
        return [s_first + i * delta for i in range(cycles)]
    ends = path.point(np.array([0.0, path.length]))
    d = np.linalg.norm(ends - np.asarray(start, float), axis=1)
    if d[1] < d[0]:
        return [max(0.0, path.length - (i + 1) * delta) for i in range(cycles)]
    return [min(i * delta, path.length - delta) for i in range(cycles)]


#: Most cycles of a heuristic design (each is a few phases; far more is a mission that cannot be flown).
MAX_CYCLES = 10_000


def heuristic_design(mission: Mission) -> Design:
    """Design the paper's fixed-weight switching trajectory for ``mission``.

    Returns a :class:`Design` whose ``feasible`` is False (with ``problems`` naming each segment
    that breaks ``v_max`` and the ``v_max`` it would need, or a segment that would leave its
    region) when the weights or the geometry cannot meet the constraints.
    """
    r = rates(mission)
    gps, path, v_max = mission.gps, mission.path, mission.design.v_max
    w0, w1, w2 = mission.design.weights
    p = mission.p
    depth = mission.design.cushion_depth
    # a_max bounds the tangential and the normal acceleration together (the NLP's rows, validation).
    a_max = mission.design.a_max
    kappa = path.max_curvature() if a_max is not None else 0.0

    # The arc per cycle: U2 is given w1 of the shortest dwell Δt_u (the one starting from V_l).
    delta_max = v_max * w1 * r.dt_u_max(r.V_l) / PEAK_RATE
    if not path.length / delta_max <= MAX_CYCLES:
        raise InfeasibleDesign(f"{mission.source}: the heuristic design needs {path.length / delta_max:.3g} cycles "
                               f"(arcs of {delta_max:.3g} m within the dwell bound {r.dt_u_max(r.V_l):.4g} s), more "
                               f"than designer allows ({MAX_CYCLES}): raise design.v_max or lower the disturbance")
    cycles = max(1, math.ceil(path.length / delta_max - 1e-9))
    delta = path.length / cycles
    # A bound that never reaches V_u (the sharp bound of a stable drift) allows any stay: U2 then
    # runs the whole path at v_max, and the stay is w1 of that, not infinite.
    unbounded = PEAK_RATE * delta / (w1 * v_max)
    starts = arc_starts(path, mission.x_hat0[:p], delta, cycles)

    phases: list[Phase] = []
    problems: list[tuple[float, str]] = []  # (how bad, what): geometry first, then the fastest segments
    t, V = 0.0, mission.V0
    here = as_point(mission.x_hat0[:p])
    nan = float("nan")
    for i in range(cycles):
        s = starts[i]
        on_path = as_point(path.point(s))
        exit_np, k = exit_point(gps, here, on_path)
        exit_point_ = as_point(exit_np)
        member = union_members(gps)[k]
        inside = segment_depth(member, here, exit_point_)
        if inside < -GEOMETRY_TOL:
            problems.append((math.inf, f"cycle {i} segment A: the straight move to the exit point leaves GPS region {k} by {-inside:.3g} m"))
        outside = segment_clearance(gps, exit_point_, on_path)
        if outside < -GEOMETRY_TOL:
            problems.append((math.inf, f"cycle {i} segment U1: the straight move from the exit point to the path enters X_a by {-outside:.3g} m"))
        # A: long enough for V̄ to reach V_l (eq. 18) and for the move at v_max.
        travel = PEAK_RATE * float(np.linalg.norm(np.subtract(exit_point_, here))) / v_max
        dt_a = max(r.dt_a_min(V), travel)
        V_exit = float(r.decay(V, dt_a))
        phases.append(Phase("A", i, t, dt_a, here, exit_point_, nan, nan, V, V_exit))
        t, V = t + dt_a, V_exit

        dt_u = r.dt_u_max(V)  # eq. (19) at its bound
        dt_u = unbounded if math.isinf(dt_u) else dt_u
        leave = as_point(path.point(s + delta))
        cushion = as_point(cushion_point(gps, leave, depth))
        legs = (
            ("U1", exit_point_, on_path, nan, nan, w0),
            ("U2", on_path, leave, s, delta, w1),
            ("U3", leave, cushion, nan, nan, w2),
        )
        for kind, a, b, arc_start, arc_length, w in legs:
            duration = w * dt_u
            V_end = float(r.growth(V, duration))
            phase = Phase(kind, i, t, duration, a, b, arc_start, arc_length, V, V_end)
            problems += _segment_problems(i, phase, w, dt_u, v_max, a_max, kappa)
            phases.append(phase)
            t, V = t + duration, V_end
        here = cushion

    rest = as_point(mission.x_hat0[p:])
    # Worst first; needs equal to 6 digits keep their time order (the sort is stable).
    ordered = tuple(text for _, text in sorted(problems, key=lambda item: -float(f"{item[0]:.6g}")))
    return Design("heuristic", tuple(phases), rest, feasible=not problems, problems=ordered)


def _segment_problems(i: int, phase: Phase, w: float, dt_u: float, v_max: float, a_max: float | None,
                      kappa: float) -> list[tuple[float, str]]:
    """(how bad, what) for each limit that segment ``phase`` of cycle ``i`` (weight ``w`` of Δt_u =
    ``dt_u`` s) breaks: v_max, and a_max on the tangential and normal acceleration together (the
    path's curvature at most ``kappa`` 1/m on U2), as the optimiser's rows and the validation count it."""
    kind, duration, out = phase.kind, phase.duration, []
    if a_max is not None:
        bend = kappa if kind == "U2" else 0.0
        peak_a = segment_peak_acceleration(phase.distance, duration, bend)
        if peak_a > a_max * (1 + 1e-9):
            out.append((peak_a * v_max / a_max,
                        f"cycle {i} segment {kind}: {duration:.4g} s for {phase.distance:.4g} m peaks at "
                        f"{peak_a:.4g} m/s² (tangential and normal, curvature ≤ {bend:.4g} 1/m), "
                        f"over design.a_max {a_max:g} m/s²"))
    if phase.peak_speed > v_max * (1 + 1e-9):
        out.append((phase.peak_speed,
                    f"cycle {i} segment {kind}: weight {w:g} of Δt_u = {dt_u:.4g} s gives {duration:.4g} s "
                    f"for {phase.distance:.4g} m, which needs v_max ≥ {phase.peak_speed:.4g} m/s "
                    f"(mission has {v_max:g} m/s)"))
    return out


#: Most tries of :func:`feasible_weights` (each one heuristic design, a tenth of a second or so).
WEIGHT_TRIES = 4
#: Relative width to which :func:`least_v_max` narrows the least feasible speed.
SPEED_TOL = 1e-3


def _designed(mission: Mission) -> Design | None:
    """The heuristic design of ``mission``, or None where it cannot be made at all (too many cycles)."""
    try:
        return heuristic_design(mission)
    except InfeasibleDesign:
        return None


def least_weights(mission: Mission, design: Design) -> tuple[float, float]:
    """The least U1 and U3 weights at ``design``'s distances and the mission's ``v_max``: a segment
    of weight ``w`` peaking at ``v`` needs ``w · v / v_max``."""
    v_max, (w0, _, w2) = mission.design.v_max, mission.design.weights
    need = lambda kind, w: max(w * ph.peak_speed / v_max for ph in design.phases if ph.kind == kind)  # noqa: E731
    return need("U1", w0), need("U3", w2)


def feasible_weights(mission: Mission, design: Design) -> tuple[float, float, float] | None:
    """Weights ``(w0, w1, w2)`` (multiples of 0.001, summing to 1) with which the heuristic is
    feasible at the mission's ``v_max``, or None when none is found.

    Each try gives U1 and U3 their least weights (:func:`least_weights`, rounded up) and U2 the
    rest; a smaller U2 weight means shorter arcs and more cycles, which move the path points and
    so the distances, so each try is designed and checked, and the next starts from its distances.
    None when U1 and U3 alone need the whole stay, or no try is feasible.
    """
    for _ in range(WEIGHT_TRIES):
        w0, w2 = (math.ceil(w * 1000 - 1e-9) / 1000 for w in least_weights(mission, design))
        if w0 + w2 > 0.999:  # nothing left for U2: no split of the stay carries both segments
            return None
        weights = (w0, round(1.0 - w0 - w2, 3), w2)
        mission = mission.replace("design.weights", list(weights))
        design = _designed(mission)
        if design is None:
            return None
        if design.feasible:
            return weights
    return None


def least_v_max(mission: Mission) -> float | None:
    """The least ``v_max`` (m/s, to :data:`SPEED_TOL`) at which the heuristic with the mission's
    weights is feasible, found by doubling the mission's until feasible and then bisecting; None
    when no speed up to designer's limit on ``design.v_max`` is."""
    from designer.mission.limits import LIMITS

    feasible = lambda v: (d := _designed(mission.replace("design.v_max", v))) is not None and d.feasible  # noqa: E731
    lo, hi, top = 0.0, mission.design.v_max, LIMITS["design.v_max"][1]
    while not feasible(hi):
        if hi >= top:
            return None
        lo, hi = hi, min(2.0 * hi, top)
    while hi - lo > SPEED_TOL * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def _speed_fix(mission: Mission, design: Design) -> str:
    """What would make a too-slow heuristic feasible: weights that sum to 1 and are feasible, or
    that none are, and the least ``v_max`` with the mission's weights."""
    weights = feasible_weights(mission, design)
    least = least_v_max(mission)
    speed = (f"raise design.v_max to ≥ {least:.4g} m/s" if least is not None
             else "no v_max up to designer's limit makes the heuristic feasible")
    now = "/".join(f"{w:g}" for w in mission.design.weights)
    if weights is not None:
        return f"Fix: {speed}, or give design.weights [{', '.join(f'{w:g}' for w in weights)}] (now {now}), or use the optimised design"
    w0, w2 = least_weights(mission, design)
    return (f"Fix: {speed}; no design.weights summing to 1 can work at {mission.design.v_max:g} m/s "
            f"(U1 and U3 alone need {w0:.3g} + {w2:.3g} of the stay); or use the optimised design")


def explain(mission: Mission, design: Design, worst: int = 3) -> str:
    """Why a heuristic design is infeasible, in one short line: a summary naming the limit and what
    would fix it (:func:`_speed_fix`: only weights that sum to 1 and are feasible, checked by
    designing with them), then the ``worst`` worst problems (``design.problems`` has them all,
    worst first).
    """
    v_max = mission.design.v_max
    fast = sorted((ph for ph in design.phases if ph.kind != "A" and ph.peak_speed > v_max * (1 + 1e-9)),
                  key=lambda ph: -float(f"{ph.peak_speed:.6g}"))
    geometric = [text for text in design.problems if "segment A:" in text or "enters X_a" in text]
    parts, clauses = [], list(geometric)
    if fast:
        kinds = {kind: sum(ph.kind == kind for ph in fast) for kind in ("U1", "U2", "U3")}
        outside = sum(ph.kind != "A" for ph in design.phases)
        parts.append(
            f"{len(fast)} of {outside} segments outside GPS break v_max {v_max:g} m/s "
            f"({', '.join(f'{k} ×{n}' for k, n in kinds.items() if n)}), the fastest needs v_max ≥ {design.peak_speed:.4g} m/s. "
            + _speed_fix(mission, design))
        clauses += [f"cycle {ph.cycle} {ph.kind}, {ph.distance:.4g} m in {ph.duration:.4g} s: {ph.peak_speed:.4g} m/s"
                    for ph in fast]
    accelerating = [text for text in design.problems if "over design.a_max" in text]
    if accelerating:
        parts.append(f"{len(accelerating)} segments break design.a_max {mission.design.a_max:g} m/s² (the heuristic times its "
                     "segments by v_max alone). Fix: raise design.a_max or path.corner_radius, or use the optimised design")
        clauses += accelerating
    if geometric:
        parts.append(f"{len(geometric)} straight moves cross a region boundary: the optimised design can move the "
                     "exit and cushion points")
    more = f" (and {len(clauses) - worst} more)" if len(clauses) > worst else ""
    return ". ".join(parts) + f". Worst: {'; '.join(clauses[:worst])}{more}"
