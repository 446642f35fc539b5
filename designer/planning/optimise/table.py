"""The phase table of one solve of the NLP, and the rows of the counts tried (designer.planning.optimise.search reports both)."""

from __future__ import annotations

import numpy as np

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.optimise.solve import Attempt
from designer.planning.phases import Phase, as_point


def phase_table(mission: Mission, attempt: Attempt) -> tuple[Phase, ...]:
    """The phases A, U1, U2, U3 of every cycle of ``attempt``'s solution, back to back from t = 0,
    with V̄ propagated exactly from V(0) along their durations (eqs. 22, 24)."""
    prob, x = attempt.problem, attempt.x
    r = rates(mission)
    named = prob.evaluate(x=x, p=attempt.params)
    exits, cushions = np.array(named["exit"]), np.array(named["cushion"])
    qs, rs = np.array(named["q"]), np.array(named["r"])
    val = {name: x[ix] for name, ix in prob.variables.items()}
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
    return tuple(phases)


def candidate_rows(best: dict, solves: list[Attempt]) -> list[dict]:
    """Per count tried (``best``: count → its best feasible solve or None; ``solves``: every solve),
    ascending: feasible, its mission time (s), status, and the iterations, seconds and number of its solves."""
    rows = []
    for n in sorted(best):
        a = best[n]
        tried = [s for s in solves if s.cycles == n]
        rows.append({"cycles": n, "feasible": a is not None, "mission_time": a.mission_time if a else None,
                     "status": a.status if a else tried[-1].status if tried else "?",
                     "iterations": sum(s.iterations for s in tried), "solve_time": sum(s.solve_time for s in tried),
                     "build_time": sum(s.build_time for s in tried), "solves": len(tried)})
    return rows
