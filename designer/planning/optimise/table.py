"""The phase table of one solve of the NLP, and the rows of the counts tried (designer.planning.optimise.search reports both)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.optimise.solve import Attempt
from designer.planning.phases import Design, Phase, as_point
from designer.planning.trajectory import velocity

#: Samples per moving phase for its stored peak speed (Phase.speed_peak).
PEAK_SAMPLES = 2001


def phase_table(mission: Mission, attempt: Attempt) -> tuple[Phase, ...]:
    """The phases A, U1, U2, U3 of every cycle of ``attempt``'s solution, back to back from t = 0,
    with V̄ propagated exactly from V(0) along their durations (eqs. 22, 24), and the junction
    speeds of free junctions (U1's end and U3's start are U2's; each moving phase's peak speed
    from :data:`PEAK_SAMPLES` samples of its blend)."""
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
    speeds = {end: val[name] if name in val else np.zeros(prob.cycles) for end, name in (("in", "u_in"), ("out", "u_out"))}
    for i in range(prob.cycles):
        u_in, u_out = float(speeds["in"][i]), float(speeds["out"][i])
        junction = {"A": (0.0, 0.0), "U1": (0.0, u_in), "U2": (u_in, u_out), "U3": (u_out, 0.0)}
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
            phases.append(Phase(kind, i, t, duration, a, b, arc_start, arc_length, V, V_end, *junction[kind]))
            t, V = t + duration, V_end
        here = cushion
    return with_peaks(tuple(phases), mission.path)


def with_peaks(phases: tuple[Phase, ...], path) -> tuple[Phase, ...]:
    """``phases`` with each moving phase's ``speed_peak`` (m/s) sampled from its blend."""
    if not any(ph.moving for ph in phases):
        return phases
    draft = Design("optimised", phases, (), False)
    out = []
    for ph in phases:
        if ph.moving:
            t = np.linspace(ph.t0, ph.t1, PEAK_SAMPLES)
            ph = replace(ph, speed_peak=float(np.max(np.linalg.norm(velocity(draft, path, t), axis=1))))
        out.append(ph)
    return tuple(out)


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
