"""The paper's heuristic at its best: the weights ``(w0, w1, w2)`` that make it fastest.

The heuristic splits the longest stay outside GPS between U1, U2 and U3 by fixed weights; the
paper's 0.2/0.6/0.2 is one point of the simplex ``w0 + w1 + w2 = 1``. Comparing the optimiser with
that one point is not fair to the heuristic, so :func:`best_weights` searches the simplex grid
(:func:`simplex`, which the sweeps' ``simplex:STEP`` walks too) for the fastest feasible weights.
"""

from __future__ import annotations

from designer.mission.limits import check_work
from designer.mission.model import Mission
from designer.planning.heuristic import heuristic_design
from designer.planning.phases import Design, InfeasibleDesign


def tidy(x: float) -> float:
    """A computed grid value to 12 significant digits (0.3, not 0.30000000000000004)."""
    return float(f"{x:.12g}")


def simplex(step: float) -> list[tuple[float, float, float]]:
    """Every ``(w0, w1, w2)`` with ``w_i = k_i · step``, each ``k_i ≥ 1`` and ``Σ w_i = 1``.

    ``1/step`` must be a whole number ≥ 3 (so the paper's 0.2/0.6/0.2 lies on the grids of 0.2,
    0.1, 0.05, …).
    """
    if not step > 0:
        raise ValueError(f"STEP must be > 0, got {step:g}")
    count = round(1.0 / step)
    if count < 3 or abs(count * step - 1.0) > 1e-9:
        raise ValueError(f"1/STEP must be a whole number ≥ 3, got 1/{step:g} = {1.0 / step:g}")
    check_work("", "sweep", (count - 1) * (count - 2) // 2, f"C({count - 1:.3g}, 2) points")
    return [(tidy(i / count), tidy(j / count), tidy((count - i - j) / count))
            for i in range(1, count - 1) for j in range(1, count - i)]


def speed_key(mission_time: float, peak_speed: float) -> tuple[float, float]:
    """Order of designs by speed: the shorter mission, and among missions equally long (to 1 ns;
    the heuristic's time has plateaus, one per cycle count) the lower peak speed, which leaves
    more of ``v_max`` in reserve."""
    return round(mission_time, 9), peak_speed


def best_weights(mission: Mission, step: float = 0.05) -> tuple[tuple[float, float, float], Design]:
    """The weights of the fastest feasible heuristic design of ``mission``, and that design.

    Every point of the simplex grid of spacing ``step`` (each weight ≥ ``step``) is tried, and the
    mission's own weights beside them.

    Raises
    ------
    InfeasibleDesign
        When no weights tried give a feasible design.
    """
    best = None
    for weights in (tuple(mission.design.weights), *simplex(step)):
        design = heuristic_design(mission.replace("design.weights", list(weights)))
        if design.feasible and (best is None or speed_key(design.mission_time, design.peak_speed)
                                < speed_key(best[1].mission_time, best[1].peak_speed)):
            best = weights, design
    if best is None:
        raise InfeasibleDesign(f"{mission.source}: no heuristic weights on the simplex grid of spacing {step:g} "
                               f"are feasible at v_max {mission.design.v_max:g} m/s")
    return best
