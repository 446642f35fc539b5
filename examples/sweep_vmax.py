"""Sweep the speed limit v_max of the paper's mission and plot the mission time of the heuristic design.

Run from the repository root:  python examples/sweep_vmax.py [--out sweep_vmax.png]

Each design takes milliseconds (the heuristic; ``kind="optimised"`` takes seconds to minutes per
point). Below the least feasible v_max the heuristic is infeasible; the dashed line is the
necessary bound of ``designer check``, below which no design of any kind exists.
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import designer

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--mission", default="problems/paper.yaml")
parser.add_argument("--out", default="sweep_vmax.png")
args = parser.parse_args()

mission = designer.load_mission(args.mission)
speeds = np.linspace(2.0, 16.0, 29)  # m/s
times, cycles = [], []
for v_max in speeds:
    try:
        d = designer.design(mission.replace("design.v_max", float(v_max)), kind="heuristic")
        times.append(d.mission_time)
        cycles.append(d.cycles)
    except designer.InfeasibleDesign:
        times.append(np.nan)
        cycles.append(0)
    print(f"v_max {v_max:5.2f} m/s: " + (f"{cycles[-1]} cycles, {times[-1]:.3f} s" if cycles[-1] else "infeasible"))

fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(speeds, times, "o-", label="heuristic design")
ax.axvline(designer.necessary_bounds(mission).v_max_any, ls="--", c="grey", label="necessary v_max (any design)")
ax.set_xlabel("v_max (m/s)")
ax.set_ylabel("mission time (s)")
ax.set_title(f"{mission.name}: mission time against the speed limit")
ax.legend()
fig.savefig(args.out, dpi=150, bbox_inches="tight")
print(f"wrote {args.out}")
