"""Throughput of the Monte Carlo simulation beside a solve_ivp reference loop; prints, never asserts.

    python bench/bench_montecarlo.py [--runs 1000] [--reference-runs 2] [--jobs 1]

The reference integrates the same closed loop (GPS decided by the true position at each 1 ms step,
disturbance held over the step, sliding-mode observer, controller) with
``scipy.integrate.solve_ivp`` (RK45) one step at a time, one run at a time, at tolerances
(rtol 1e-3, atol 1e-6) that give it the same accuracy as our fixed-step RK4: both are compared
with a tight solve (rtol 1e-6, atol 1e-9) on the first cycle, and the differences printed.
Targets (issue 4): 1000 runs of paper.yaml at 1 ms under 60 s;
at least 20× the reference's throughput (simulated seconds per wall-clock second).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from designer.cluster import open_pool
from designer.mission.model import load_mission
from designer.mission.settings import DESIGN_KINDS
from designer.pipeline import make_design
from designer.planning.dwell import rates
from designer.planning.trajectory import reference
from designer.simulation.loop import simulate
from designer.simulation.montecarlo import campaign

SAME, TIGHT = (1e-3, 1e-6), (1e-6, 1e-9)  # (rtol, atol) of solve_ivp
PAPER = Path(__file__).resolve().parents[1] / "problems" / "paper.yaml"


def reference_run(mission, design, seed: int, tolerances=SAME) -> np.ndarray:
    """V(t) of one run integrated by solve_ivp step by step; same disturbance draws as simulate()."""
    n, p, dt = mission.n, mission.p, mission.simulation.dt
    steps = int(np.ceil((design.mission_time + mission.simulation.settle) / dt))
    A, k1, k2 = (np.array(m) for m in (mission.A, mission.k1, mission.k2))
    gbar = rates(mission).gbar
    draws = np.random.default_rng([seed, 0]).uniform(mission.disturbance.low, mission.disturbance.high, (steps, n))

    def rhs(t, y, on, g):
        x, xh = y[:n], y[n:]
        xd, vd = (a[0] for a in reference(design, mission.path, np.array([t])))
        e1 = x - xh
        v_r = on * (k1 @ e1 + gbar * np.sign(e1))
        u = vd - A @ xh - k2 @ (xh - xd) - v_r
        return np.concatenate([A @ x + u + g, A @ xh + u + v_r])

    y = np.concatenate([mission.x0, mission.x_hat0]).astype(float)
    V = np.empty(steps + 1)
    for k in range(steps + 1):
        xd = reference(design, mission.path, np.array([k * dt]))[0][0]
        e1, e2 = y[:n] - y[n:], y[n:] - xd
        V[k] = 0.5 * (e1 @ e1 + e2 @ e2)
        if k == steps:
            break
        on = float(mission.gps.contains(y[:p]))
        sol = solve_ivp(rhs, (k * dt, (k + 1) * dt), y, args=(on, draws[k]), method="RK45", rtol=tolerances[0], atol=tolerances[1])
        y = sol.y[:, -1]
    return V


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mission", nargs="?", default=str(PAPER))
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--reference-runs", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--design", choices=DESIGN_KINDS)
    args = parser.parse_args()

    mission = load_mission(args.mission)
    design = make_design(mission, args.design)
    horizon = design.mission_time + mission.simulation.settle

    with open_pool(args.jobs) as pool:
        start = time.perf_counter()
        result = campaign(mission, design, range(args.runs), pool=pool)
        ours = time.perf_counter() - start
    ours_rate = args.runs * horizon / ours

    start = time.perf_counter()
    for seed in range(args.reference_runs):
        reference_run(mission, design, seed)
    theirs = time.perf_counter() - start
    ref_rate = args.reference_runs * horizon / theirs

    # Accuracy on the first cycle, against a tight solve of the same closed loop.
    first = replace(design, phases=design.phases[:4])
    short = replace(mission, simulation=replace(mission.simulation, settle=0.0))
    tight = reference_run(short, first, 0, TIGHT)
    err_ours = float(np.max(np.abs(simulate(short, first, [0], record=False).V[0] - tight)))
    err_ref = float(np.max(np.abs(reference_run(short, first, 0, SAME) - tight)))

    print(f"{args.mission}: {design.kind} design, horizon {horizon:.3f} s at dt {mission.simulation.dt:g} s, jobs {args.jobs}")
    print(f"  ours       {args.runs} runs (+2 worst cases, checked) in {ours:8.2f} s  ->  {ours_rate:10.1f} simulated s / s")
    print(f"  solve_ivp  {args.reference_runs} runs in {theirs:8.2f} s  ->  {ref_rate:10.1f} simulated s / s")
    print(f"  ratio      {ours_rate / ref_rate:.1f}x   (target ≥ 20x); 1000-run time {1000 * horizon / ours_rate:.1f} s (target < 60 s)")
    print(f"  accuracy   max |V − V_tight| over the first cycle: ours {err_ours:.2e}, solve_ivp {err_ref:.2e} (max V {float(tight.max()):.3g})")
    print(f"  all runs passed validation: {result.passed}")


if __name__ == "__main__":
    main()
