"""A quick feasibility estimate: what no design of the mission can beat (``designer check``).

The argument, for any design of the four-segment family (heuristic or optimised, certified or not):

1. Each cycle leaves ``X_a`` (U1 starts at an exit point in the closure of ``X_a``), reaches the
   path, follows an arc of length ``δ`` (U2), and returns to a cushion at least ``cushion_depth``
   deep inside a GPS region (U3).
2. The signed distance ``sd`` to ``∂X_a`` is 1-Lipschitz, so U1 spans at least
   ``d_out = min over the path of sd`` and U3 at least ``d_back = d_out + cushion_depth``.
3. A smoother-step segment over a distance ``d`` in a time ``T`` peaks at ``15/8 · d / T``
   (docs/design.md §3), so under ``v_max`` it takes at least ``15/8 · d / v_max``.
4. U1, U2 and U3 count as time without GPS in either accounting, so together they last at most
   ``D = Δt_u`` from ``V̄ = 0`` to ``V_u`` (eq. 19, or the sharp bound): no exit level is lower.
   (The optimiser with ``exit_level: fixed`` counts its dwell from ``V_l``, shorter; the heuristic
   counts from its actual exit level, which a long move inside ``X_a`` can take below ``V_l``.)
5. The arcs cover the path, so with at most ``N`` cycles one arc is at least ``L / N`` long.

The optimiser with ``exit_level: fixed`` counts every stay outside from ``V_l`` (the paper's
accounting): for it ``D = Δt_u`` from ``V_l``, shorter, and the bound is the one it checks before
solving. :func:`necessary_bounds` takes that level as ``level``.

6. Some stay reaches the path point farthest from ``X_a``, ``d_far`` away: out at least ``d_far``
   and back at least ``d_far + cushion_depth`` within ``D``, so ``v_max ≥ 15/8 · (2 d_far +
   cushion_depth) / D`` (the optimiser refuses such a mission before any solve too,
   designer.planning.optimise.bounds).

Hence ``v_max ≥ 15/8 · (d_out + d_back) / D`` for any number of cycles, and
``v_max ≥ 15/8 · (d_out + d_back + L/N) / D`` with at most ``N = design.max_cycles`` cycles (the
optimiser's cap). Under ``a_max`` alone a segment takes at least ``√(10/√3 · d / a_max)`` (the
peak of ``|S″|`` is ``10/√3``), which gives a least ``a_max`` the same way. These are necessary,
not sufficient: a design may need more (the heuristic's fixed weights, the certified accounting).

With ``design.junctions: free`` the optimiser's U1, U2 and U3 need not stop between them (only at
the exit and the cushion), so step 3 becomes: the whole trip out, along and back, at least
``d_out + d_back (+ L/N)`` long, starts and ends at rest, and no reference covers a distance ``d``
in a time ``T`` without ``d ≤ v_max·T`` and, from rest to rest, ``d ≤ a_max·T²/4`` (bang-bang).
Hence ``v_max ≥ (d_out + d_back) / D`` and ``a_max ≥ 4 (d_out + d_back) / D²``: weaker bounds,
still necessary for the rest-to-rest family too.

The distances and ``L`` are those of the path flown (``mission.path``: a polyline's corners rounded
by ``path.corner_radius``, designer.geometry.fillet). On the path the acceleration is the
tangential part ``s̈`` and the normal part ``ṡ²κ`` together; the normal part only adds to it, so the
bounds from ``|S″|`` stay necessary for the acceleration the optimiser, the heuristic and the
validation all count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.phases import PEAK_ACCEL, PEAK_RATE


@dataclass(frozen=True)
class Necessary:
    """Necessary conditions of a mission (see the module docstring for the proof).

    d_out : float, m, least distance from X_a to the path (every U1 is at least this long)
    d_back : float, m, least distance from the path to a cushion point (every U3)
    arc : float, m, the least longest arc with at most ``max_cycles`` cycles, ``L / max_cycles``
    max_cycles : int, the cycle cap (``design.max_cycles``)
    level : float, the bound V̄ the longest stay outside GPS is counted from (0, or V_l)
    dwell : float, s, the longest stay outside GPS, from ``level`` to V_u (``math.inf``: unbounded)
    v_max_any : float, m/s, least v_max with any number of cycles
    v_max_capped : float, m/s, least v_max with at most ``max_cycles`` cycles
    a_max_any : float, m/s², least a_max with any number of cycles (without a speed limit)
    d_far : float, m, distance from X_a of the path point farthest from it
    v_max_far : float, m/s, least v_max that reaches the farthest point and comes back (item 6)
    """

    d_out: float
    d_back: float
    arc: float
    max_cycles: int
    level: float
    dwell: float
    v_max_any: float
    v_max_capped: float
    a_max_any: float
    d_far: float = 0.0
    v_max_far: float = 0.0

    @property
    def v_max_least(self) -> float:
        """m/s, the largest of the bounds on v_max with at most ``max_cycles`` cycles."""
        return max(self.v_max_capped, self.v_max_far)

    def problems(self, mission: Mission) -> list[str]:
        """The mission's limits that break these conditions, each with what would fix it."""
        d = mission.design
        trip = (f"out {self.d_out:.4g} m and back {self.d_back:.4g} m within the dwell bound "
                f"Δt_u = {self.dwell:.4g} s (from V̄ = {self.level:g})")
        out = []
        if d.v_max < self.v_max_any * (1 - 1e-12):
            out.append(f"design.v_max {d.v_max:g} m/s is too slow: a round trip {trip} needs v_max ≥ "
                       f"{self.v_max_any:.4g} m/s; raise design.v_max, or lower design.cushion_depth, or allow a "
                       f"longer stay outside GPS (a larger bounds.V_u, a smaller disturbance)")
        elif d.v_max < self.v_max_capped * (1 - 1e-12):
            out.append(f"design.v_max {d.v_max:g} m/s is too slow for at most {self.max_cycles} cycles: "
                       f"{trip} plus an arc of {self.arc:.4g} m needs v_max ≥ {self.v_max_capped:.4g} m/s; "
                       f"raise design.v_max or design.max_cycles")
        elif d.v_max < self.v_max_far * (1 - 1e-12):  # the round trips fit: the farthest point does not
            out.append(f"design.v_max {d.v_max:g} m/s cannot reach the path's farthest point ({self.d_far:.4g} m from the "
                       f"GPS region) and come back within the dwell bound Δt_u = {self.dwell:.4g} s (from V̄ = "
                       f"{self.level:g}): it needs v_max ≥ {self.v_max_far:.4g} m/s; raise design.v_max, or move the "
                       f"path closer to the GPS region")
        # a_max binds both designs: the optimiser keeps to it, the heuristic reports the segments that break it.
        if d.a_max is not None and d.a_max < self.a_max_any * (1 - 1e-12):
            out.append(f"design.a_max {d.a_max:g} m/s² is too low: a round trip {trip} needs a_max ≥ "
                       f"{self.a_max_any:.4g} m/s²; raise design.a_max")
        return out


def trip_time(distance: float, v_max: float, a_max: float | None) -> float:
    """Least time of any motion over ``distance`` m from rest to rest with speed at most ``v_max``
    (m/s) and acceleration at most ``a_max`` (m/s², None: unbounded), s: cruise at v_max between a
    full brake and a full stop when the distance allows it, else bang-bang."""
    if a_max is None:
        return distance / v_max
    if distance >= v_max**2 / a_max:
        return distance / v_max + v_max / a_max
    return 2.0 * math.sqrt(distance / a_max)


def longest_stay(mission: Mission, level: float) -> float:
    """The longest stay outside GPS from ``V̄ = level`` up to V_u by (19) or the sharp bound, s
    (``math.inf`` without disturbance: V̄ = 0 never grows)."""
    try:
        return float(rates(mission).dt_u_max(level))
    except (ZeroDivisionError, ValueError):
        return math.inf


def necessary_bounds(mission: Mission, level: float = 0.0) -> Necessary:
    """The least ``v_max`` (and ``a_max``) any design of ``mission`` needs, from distances and the dwell bound.

    Parameters
    ----------
    level : the bound V̄ from which a stay outside GPS is counted: 0 (the default) holds for every
        design; :func:`optimiser_bounds` gives the optimiser's

    Returns
    -------
    Necessary, with the distances (m), the longest dwell (s) and the least limits (m/s, m/s²).
    """
    d_out, d_back, d_far = mission.gps.path_distances(mission.path, mission.design.cushion_depth)
    dwell = longest_stay(mission, level)
    cap = mission.design.max_cycles
    arc = mission.path.length / cap
    if mission.design.junctions == "free":  # one trip from rest to rest (see the module docstring)
        v_any, v_capped = (d_out + d_back) / dwell, (d_out + d_back + arc) / dwell
        a_any = 4.0 * (d_out + d_back) / dwell**2
        v_far = (2.0 * d_far + mission.design.cushion_depth) / dwell  # its mean speed, at most v_max
        return Necessary(d_out, d_back, arc, cap, level, dwell, v_any, v_capped, a_any, d_far, v_far)
    v_any = PEAK_RATE * (d_out + d_back) / dwell
    v_capped = PEAK_RATE * (d_out + d_back + arc) / dwell
    a_any = (math.sqrt(PEAK_ACCEL * d_out) + math.sqrt(PEAK_ACCEL * d_back)) ** 2 / dwell**2
    v_far = PEAK_RATE * (2.0 * d_far + mission.design.cushion_depth) / dwell
    return Necessary(d_out, d_back, arc, cap, level, dwell, v_any, v_capped, a_any, d_far, v_far)


def optimiser_bounds(mission: Mission) -> Necessary:
    """:func:`necessary_bounds` under the optimiser's accounting: with ``exit_level: fixed`` it
    counts every stay outside GPS from ``V_l``, otherwise from the actual exit level (≥ 0)."""
    return necessary_bounds(mission, mission.V_l if mission.design.exit_level == "fixed" else 0.0)
