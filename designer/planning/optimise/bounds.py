"""Necessary conditions of a mission (docs/design.md §4): what no design can beat, and the missions
that no cycle count can fly (raised before any NLP is built)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from designer.mission.model import Mission
from designer.planning.feasibility import optimiser_bounds, trip_time
from designer.planning.optimise.guesses import arc_time, segment_time
from designer.planning.phases import PEAK_RATE, InfeasibleDesign


@dataclass(frozen=True)
class Bounds:
    """Cheap necessary conditions of a mission.

    d_out : float, m, least distance from ∂X_a to the path (U1)
    d_back : float, m, least distance from the path to a cushion point (U3)
    d_far : float, m, distance from X_a of the path point farthest from it
    dwell : float, s, the longest stay in X_u the exit-level accounting allows (19)
    least_cycles : int, fewest cycles that can cover the path at v_max (0 when none can)
    """

    d_out: float
    d_back: float
    dwell: float
    least_cycles: int
    d_far: float = 0.0


def necessary_bounds(mission: Mission) -> Bounds:
    """Least distances out and back, the longest dwell (designer.planning.feasibility.optimiser_bounds),
    and the fewest cycles.

    Every cycle's stay outside X_a covers U1 (at least ``d_out``), its arc and U3 (at least
    ``d_back``) within ``dwell``, each at most at v_max (and a_max): the arcs one stay can cover
    are bounded, hence the count (a certified design counts even more time as outside).
    """
    path = mission.path
    n = optimiser_bounds(mission)
    d_out, d_back, d_far, dwell = n.d_out, n.d_back, n.d_far, n.dwell
    if mission.design.junctions == "free":
        return Bounds(d_out, d_back, dwell, _free_least_cycles(mission, d_out + d_back, dwell), d_far)
    spare = dwell - segment_time(d_out, mission) - segment_time(d_back, mission)
    if spare <= 0 or arc_time(path.length / mission.design.max_cycles, mission) > spare:
        return Bounds(d_out, d_back, dwell, 0, d_far)
    if arc_time(path.length, mission) <= spare:
        return Bounds(d_out, d_back, dwell, 1, d_far)
    lo, hi = path.length / mission.design.max_cycles, path.length  # the longest arc one cycle can follow
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if arc_time(mid, mission) <= spare else (lo, mid)
    return Bounds(d_out, d_back, dwell, max(1, math.ceil(path.length / lo - 1e-9)), d_far)


def _free_least_cycles(mission: Mission, out_and_back: float, dwell: float) -> int:
    """Fewest cycles of free junctions: each stay's trip (``out_and_back`` m plus its arc) runs from
    rest to rest within ``dwell`` s (designer.planning.feasibility.trip_time); 0 when none can."""
    d, L = mission.design, mission.path.length
    fits = lambda arc: trip_time(out_and_back + arc, d.v_max, d.a_max) <= dwell  # noqa: E731
    if not fits(L / d.max_cycles):
        return 0
    if fits(L):
        return 1
    lo, hi = L / d.max_cycles, L  # the longest arc one cycle can follow
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return max(1, math.ceil(L / lo - 1e-9))


def _rest_control(mission: Mission, positions: np.ndarray) -> np.ndarray:
    """‖A x̄_d‖ with the reference at rest at ``positions`` (k, p): the nominal control there."""
    rest = np.broadcast_to(np.asarray(mission.x_hat0[mission.p:], float), (len(positions), mission.n - mission.p))
    full = np.hstack([positions, rest])
    return np.linalg.norm(full @ np.array(mission.A, float).T, axis=1)


def raise_if_hopeless(mission: Mission, bounds: Bounds, max_cycles: int) -> None:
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
    if d.junctions == "free":
        _raise_if_hopeless_free(mission, bounds, arc, trip)
        return
    need_v = PEAK_RATE * (bounds.d_out + bounds.d_back + arc) / D
    if d.v_max < need_v * (1 - 1e-12):
        raise InfeasibleDesign(
            f"v_max {d.v_max:g} m/s cannot carry the agent out to the path and back within the dwell "
            f"bound {D:.4g} s: it needs at least {need_v:.4g} m/s {trip}"
        )
    # Some stay must reach the path's farthest point and come back to the cushion depth: at least
    # d_far out and d_far + depth back, each stretch at most at v_max (15/8 · distance / time).
    far = PEAK_RATE * (2.0 * bounds.d_far + d.cushion_depth) / D
    if d.v_max < far * (1 - 1e-12):
        raise InfeasibleDesign(
            f"v_max {d.v_max:g} m/s cannot reach the path's farthest point ({bounds.d_far:.4g} m from the GPS "
            f"region) and come back within the dwell bound {D:.4g} s: it needs at least {far:.4g} m/s"
        )
    if d.a_max is not None:
        # Under a_max alone every time is (a constant)/√a_max: the least a_max makes their sum D.
        unit_a = replace(d, v_max=math.inf, a_max=1.0)
        root_sum = (segment_time(bounds.d_out, mission, unit_a) + segment_time(bounds.d_back, mission, unit_a)
                    + arc_time(arc, mission, unit_a))
        need_a = (root_sum / D) ** 2
        if d.a_max < need_a * (1 - 1e-12):
            raise InfeasibleDesign(
                f"a_max {d.a_max:g} m/s² cannot carry the agent out to the path and back within the dwell "
                f"bound {D:.4g} s: it needs at least {need_a:.4g} m/s² {trip}"
            )
        t = segment_time(bounds.d_out, mission) + segment_time(bounds.d_back, mission) + arc_time(arc, mission)
        if t > D * (1 + 1e-12):
            raise InfeasibleDesign(
                f"v_max {d.v_max:g} m/s with a_max {d.a_max:g} m/s² cannot carry the agent out to the path "
                f"and back within the dwell bound {D:.4g} s: the round trip takes at least {t:.4g} s {trip}"
            )


def _raise_if_hopeless_free(mission: Mission, bounds: Bounds, arc: float, trip: str) -> None:
    """:func:`raise_if_hopeless`'s round trips for free junctions: one trip from rest to rest each
    (designer.planning.feasibility.trip_time), the farthest point's at most at v_max."""
    d, D = mission.design, bounds.dwell
    length = bounds.d_out + bounds.d_back + arc
    t = trip_time(length, d.v_max, d.a_max)
    if t > D * (1 + 1e-12):
        limits = f"v_max {d.v_max:g} m/s" + (f" with a_max {d.a_max:g} m/s²" if d.a_max is not None else "")
        raise InfeasibleDesign(
            f"{limits} cannot carry the agent out to the path and back within the dwell bound {D:.4g} s, "
            f"even without stopping at the path: the round trip takes at least {t:.4g} s {trip}"
        )
    far = (2.0 * bounds.d_far + d.cushion_depth) / D
    if d.v_max < far * (1 - 1e-12):
        raise InfeasibleDesign(
            f"v_max {d.v_max:g} m/s cannot reach the path's farthest point ({bounds.d_far:.4g} m from the GPS "
            f"region) and come back within the dwell bound {D:.4g} s: it needs at least {far:.4g} m/s"
        )
