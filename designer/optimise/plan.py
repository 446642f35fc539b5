"""How one cycle count's NLP treats the geometry, fixed outside the NLP (DESIGN.md §4).

A :class:`Plan` names, per cycle, the GPS member the agent leaves (and through which face), the
member it returns to, and the warm start's arcs, exit and cushion points. Its ``kind``:

    "disk"   a single 2-D disk: the exit point moves along the circle (the paper's problem)
    "free"   convex members (disk, box, convex polygon, half-space) and unions of them: each cycle
             leaves its member through an assigned face or circle; its cushion lies in an assigned
             member
    "fixed"  anything else (a non-convex polygon, a 3-D ball, ``free_points: false`` outside the
             2-D disk): the heuristic's exit and cushion points and arcs are held; only the timing
             is optimised
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.geometry import Box, Circle, Disk, HalfSpace, Polygon, Polyline
from designer.heuristic import arc_starts, cushion_point, exit_point, member_of, members
from designer.mission import Mission
from designer.phases import as_point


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


def leaf_kind(leaf) -> str:
    """How the NLP writes one member: "disk" (2-D, exit along its circle), "faces" (box, convex
    polygon, half-space: an intersection of half-planes) or "other" (not convex or not supported:
    the NLP then keeps the heuristic's points and arcs)."""
    if isinstance(leaf, Disk) and leaf.dim == 2:
        return "disk"
    if isinstance(leaf, (Box, HalfSpace)) or (isinstance(leaf, Polygon) and leaf.is_convex):
        return "faces"
    return "other"


def faces(leaf) -> list[tuple[np.ndarray, float]]:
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


def segment_of(path, value: float, at_start: bool) -> tuple[int, int]:
    """Segment index and wrap count of arc length ``value`` (m) on a polyline: at a vertex the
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


def polyline_segments(path, starts, deltas) -> tuple | None:
    """For a polyline: per arc, the segment (and wrap) holding its start and its end, so that the
    NLP writes each end as a point of one straight segment (smooth; the kinks of the clamped
    expression stall IPOPT). None for smooth paths."""
    if not isinstance(path, Polyline):
        return None
    deltas = np.broadcast_to(np.asarray(deltas, float), (len(starts),))
    return tuple(segment_of(path, float(s0), True) + segment_of(path, float(s0 + d), False) for s0, d in zip(starts, deltas))


def max_curvature(path) -> float:
    """Largest curvature of the path (sampled; a polyline's corners are not counted), 1/m."""
    if isinstance(path, Circle):
        return 1.0 / path.radius
    return float(np.max(path.curvature(np.linspace(0.0, path.length, 4001))))


def plan(mission: Mission, N: int, returns: tuple[int, ...] | None = None) -> Plan:
    """The geometry plan for ``N`` equal arcs from the heuristic's start (designer.heuristic):
    each cycle leaves from the member holding the agent, at its boundary point nearest the arc's
    start, and returns to ``returns[i]`` (default: the member nearest the arc's end)."""
    gps, path, p = mission.gps, mission.path, mission.p
    leaves = members(gps)
    kinds = [leaf_kind(leaf) for leaf in leaves]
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
            face = int(np.argmin([abs(float(n @ b) - o) for n, o in faces(leaves[e_m])]))
        r_m = member_of(gps, r_) if returns is None else int(returns[i])
        cushion = cushion_point(leaves[r_m], r_, mission.design.cushion_depth)
        em.append(e_m), ef.append(face), rm.append(r_m)
        exits.append(as_point(b)), cushions.append(as_point(cushion))
        here, e_m = cushion, r_m
    segments = polyline_segments(path, starts, delta) if kind != "fixed" else None
    return Plan(kind, tuple(em), tuple(ef), tuple(rm), bool(reverse), tuple(float(x) for x in starts), float(delta),
                tuple(exits), tuple(cushions), segments)
