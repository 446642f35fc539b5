"""Time the map stage of `designer run` (input_noise + fit_map) on a survey-scale loop; prints, never asserts.

The mission is the paper's agent on a 150 m circle around a GPS disk of radius 148.8 m (the paper's
field scaled by 75 to the loop), heuristic design with weights [0.3, 0.4, 0.3], ``simulation.dt``
0.002 s. It is designed and simulated once at a sensor rate high enough for the largest size; each
size takes every k-th measurement of that run (a lower sensor rate, same run). ``--root`` puts
another checkout first on the path, to time an older version of the map on the same mission::

    python bench/bench_map.py [--sizes 500 2000 5000] [--root /work/main] [--stages input_noise fit_map]
    python bench/bench_map.py --compare /work/main [--budget 600]   # and the ratios old / new

With ``--compare`` the other checkout runs first in a subprocess (killed after ``--budget`` seconds;
the sizes it finished are compared), then this one.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 5000])
parser.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."),
                    help="checkout whose designer/ is timed (default: this one)")
parser.add_argument("--stages", nargs="+", default=["input_noise", "fit_map"], choices=["input_noise", "fit_map"])
parser.add_argument("--compare", metavar="ROOT", help="time ROOT's designer first and print the ratios ROOT / this")
parser.add_argument("--budget", type=float, default=600.0, help="seconds given to --compare's run")
args = parser.parse_args()
sys.path.insert(0, os.path.abspath(args.root))

from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402

import designer  # noqa: E402
from designer.mapping.fieldmap import fit_map, input_noise  # noqa: E402
from designer.mission.model import parse_mission  # noqa: E402
from designer.pipeline import make_design  # noqa: E402
from designer.simulation.loop import simulate  # noqa: E402

SCALE = 75.0  # the paper's 2 m loop → 150 m


def loop_mission(rate: float):
    s = SCALE
    data = {
        "name": "loop150",
        "field": {"sources": [[-2 * s, 0, 5], [2 * s, 0, 5], [0, 2 * s, 4], [0, -2 * s, 4]],
                  "gamma": 0.5 / s**2, "domain": [[-2.6 * s, 2.6 * s], [-2.6 * s, 2.6 * s]]},
        "gps": {"shape": "disk", "center": [0, 0], "radius": 148.8},
        "path": {"shape": "circle", "center": [0, 0], "radius": 150.0},
        "dynamics": {"A": 0.5},
        "disturbance": {"kind": "uniform", "low": 0.0, "high": 0.06},
        "gains": {"k1": 3.0, "k2": 3.0},
        "bounds": {"V_u": 0.2025, "V_l": 1.0e-4},
        "initial": {"x": [148.0, 0.2, 1.5707963], "x_hat": [148.1, 0.3, 1.6]},
        "dwell": {"bound": "sharp"},
        "design": {"kind": "heuristic", "weights": [0.3, 0.4, 0.3], "v_max": 10.0},
        "sensor": {"sigma": 0.05, "rate": rate},
        "simulation": {"dt": 0.002, "seed": 0, "settle": 0.5},
        "map": {"restarts": 3, "mean": "zero", "grid": 50, "band": 0.5 * s / 4},
    }
    return parse_mission(data, source="bench_map", name="loop150")


def subsample(run, keep: np.ndarray):
    meas = run.measurements[0]
    sub = replace(meas, **{f: getattr(meas, f)[keep] for f in ("t", "true", "estimated", "z", "V")})
    return replace(run, measurements=(sub,) + run.measurements[1:])


def compare() -> dict[int, list[float]]:
    """Run this script on ``--compare``'s checkout; its rows by sample count (input_noise, fit_map, total s)."""
    import subprocess

    command = [sys.executable, os.path.abspath(__file__), "--root", args.compare, "--sizes", *map(str, args.sizes),
               "--stages", *args.stages]
    try:
        out = subprocess.run(command, capture_output=True, text=True, timeout=args.budget).stdout
    except subprocess.TimeoutExpired as stopped:
        out = (stopped.stdout or b"").decode()
    print(out, end="")
    rows = {}
    for line in out.splitlines():
        cells = line.split()
        if len(cells) >= 4 and cells[0].isdigit():
            rows[int(cells[0])] = [float(c) for c in cells[1:4]]
    return rows


def main() -> None:
    before = compare() if args.compare else {}
    print(f"designer from {os.path.dirname(designer.__file__)}")
    t0 = time.perf_counter()
    design = make_design(loop_mission(20.0))
    designed = time.perf_counter()
    # About 177 samples per Hz on this loop (3547 at 20 Hz): one simulation serves every size.
    rate = max(20.0, max(args.sizes) / 177.0 * 1.05)
    mission = loop_mission(rate)
    run = simulate(mission, design)
    available = run.measurements[0].z.size
    print(f"loop150: {design.cycles} cycles, mission {design.mission_time:.1f} s, {run.t.size - 1} steps; "
          f"simulated at {rate:.1f} Hz → {available} samples "
          f"(design {designed - t0:.1f} s, simulation {time.perf_counter() - designed:.1f} s)")
    print(f"{'samples':>8}{'input_noise s':>15}{'fit_map s':>11}{'total s':>10}  models (approximation)")
    for size in args.sizes:
        keep = np.unique(np.linspace(0, available - 1, min(size, available)).round().astype(int))
        sub = subsample(run, keep)
        times = {}
        start = time.perf_counter()
        noise = None
        if "input_noise" in args.stages:
            noise = input_noise(mission, design, sub)[mission.map.input_noise]
        times["input_noise"] = time.perf_counter() - start
        start = time.perf_counter()
        kinds = ""
        if "fit_map" in args.stages:
            fmap = fit_map(mission, sub.measurements[0], noise)
            kinds = ", ".join(f"{k} ({m.gp.approximation_}, nrmse_band {m.metrics.nrmse_band:.3f})"
                              for k, m in fmap.models.items())
        times["fit_map"] = time.perf_counter() - start
        print(f"{keep.size:>8}{times['input_noise']:>15.2f}{times['fit_map']:>11.2f}"
              f"{sum(times.values()):>10.2f}  {kinds}", flush=True)
        if keep.size in before:
            old = before[keep.size]
            ratios = [o / max(n, 1e-9) for o, n in zip(old, [times["input_noise"], times["fit_map"], sum(times.values())])]
            print(f"{'old/new':>8}" + "".join(f"{r:>{w}.1f}×" for r, w in zip(ratios, (14, 10, 9))), flush=True)
        elif args.compare:
            print(f"{'old/new':>8}  (the other checkout did not finish this size in {args.budget:g} s)", flush=True)


if __name__ == "__main__":
    main()
