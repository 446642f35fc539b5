"""Degenerate cycles: a cycle whose U2 arc is next to nothing (an elastic solve of N cycles that
needs only N − 1 parks a cycle as a hop out of the GPS region and back, a U2 of a millisecond
over ~1e-10 m, which costs its A, U1 and U3: seconds). Such a solve is never a count's answer;
the solution of fewer cycles built from it (the hops dropped, the other cycles kept as they are)
is a start of the smaller count (designer.planning.optimise.search)."""

from __future__ import annotations

import numpy as np

from designer.planning.optimise.guesses import Start, without
from designer.mission.model import Mission
from designer.planning.optimise.solve import Attempt, failure_message

#: A cycle whose U2 arc is shorter than this (m) is degenerate: it maps nothing, and no design
#: reported by ``run`` or ``compare`` has one. 1 mm is far below any path's sampling and far above
#: the ~1e-10 m an elastic solve leaves on a collapsed arc.
MIN_ARC = 1e-3


def degenerate_cycles(attempt: Attempt) -> np.ndarray:
    """Indices (ascending) of the solve's cycles whose U2 arc δ_i is under :data:`MIN_ARC`."""
    delta = np.asarray(attempt.x[attempt.problem.variables["delta"]], float)
    return np.flatnonzero(delta < MIN_ARC)


def rebuilt(attempt: Attempt) -> Start | None:
    """The start of fewer cycles built from ``attempt``: its degenerate cycles dropped, the others
    kept; None when it has none, or when nothing but degenerate cycles would be left."""
    drop = degenerate_cycles(attempt)
    if drop.size == 0 or drop.size == attempt.cycles:
        return None
    n = attempt.cycles - drop.size
    return without(attempt.as_start(""), drop, f"from {attempt.cycles} cycles, {drop.size} degenerate dropped → {n}")


def why_not(mission: Mission, solves: list[Attempt], pinned: int | None) -> str:
    """Why no count is the answer (of ``solves``, every solve of the search): the pinned count's
    solves that cover the path all leave degenerate cycles, or (:func:`failure_message`) the solve
    closest to feasible, of the pinned count when one is pinned."""
    own = [a for a in solves if pinned is None or a.cycles == pinned]
    hops = [degenerate_cycles(a).size for a in own if a.feasible and not a.paper_problem]
    if pinned is not None and hops and all(hops):
        return (f"design.cycles: {pinned}: every solve that covers the path leaves {min(hops)} cycle(s) with a U2 arc "
                f"under {MIN_ARC * 1e3:g} mm (a hop that maps nothing); pin {pinned - min(hops)} cycles")
    return failure_message(mission, own or solves)
