"""How one cycle count's NLP treats the geometry, fixed outside the NLP (docs/design.md §4).

A :class:`Plan` names, per cycle, the GPS member the agent leaves (and through which face), the
member it returns to, and the warm start's arcs, exit and cushion points. Its ``kind``:

    "disk"   a single 2-D disk: the exit point moves along the circle (the paper's problem)
    "free"   convex members (disk, box, convex polygon, half-space) and unions of them: each cycle
             leaves its member through an assigned face or circle; its cushion lies in an assigned
             member
    "fixed"  anything else (a non-convex polygon, a 3-D ball, ``free_points: false`` outside the
             2-D disk): the heuristic's exit and cushion points and arcs are held; only the timing
             is optimised

How the NLP writes each member and the path is the shapes' own (designer.geometry:
``nlp_kind``, ``faces``, ``arc_segments``, ``max_curvature``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from designer.geometry import union_members
from designer.mission.model import Mission
from designer.planning.heuristic import arc_starts, cushion_point, exit_point, member_of
from designer.planning.phases import as_point


@dataclass(frozen=True)
class Plan:
    """How one cycle count's NLP treats the geometry.

    kind : "disk", "free" or "fixed" (see the module docstring)
    exit_member, exit_face : per cycle, the member A runs in and leaves (its face, −1 for a disk)
    return_member : per cycle, the member U3 returns to (the next cycle's exit member)
    reverse : open path swept from its end s = L (arcs in decreasing order)
    starts, delta : the warm start's arc starts (m) and their common length (m)
    exits, cushions : per cycle, the warm start's exit and cushion points (those of "fixed")
    segments : polyline only: per arc, (segment, wrap) of its start and of its end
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

    @property
    def cycles(self) -> int:
        return len(self.exit_member)


def plan(mission: Mission, N: int, returns: tuple[int, ...] | None = None) -> Plan:
    """The geometry plan for ``N`` equal arcs from the heuristic's start (designer.planning.heuristic):
    each cycle leaves from the member holding the agent, at its boundary point nearest the arc's
    start, and returns to ``returns[i]`` (default: the member nearest the arc's end)."""
    gps, path, p = mission.gps, mission.path, mission.p
    leaves = union_members(gps)
    kinds = [leaf.nlp_kind for leaf in leaves]
    if gps.nlp_kind == "disk":  # a single 2-D disk (a union is "other")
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
            face = int(np.argmin([abs(float(n @ b) - o) for n, o in leaves[e_m].faces()]))
        r_m = member_of(gps, r_) if returns is None else int(returns[i])
        cushion = cushion_point(leaves[r_m], r_, mission.design.cushion_depth)
        em.append(e_m), ef.append(face), rm.append(r_m)
        exits.append(as_point(b)), cushions.append(as_point(cushion))
        here, e_m = cushion, r_m
    segments = path.arc_segments(starts, delta) if kind != "fixed" else None
    return Plan(kind, tuple(em), tuple(ef), tuple(rm), bool(reverse), tuple(float(x) for x in starts), float(delta),
                tuple(exits), tuple(cushions), segments)
