"""Sweeps and validation on Dask: this process against a local cluster; prints, never asserts.

    python bench/bench_sweep.py [--points 20] [--seeds 10000] [--jobs 2] [--validate-dt S] [--design heuristic|optimised|both]

1. A sweep of ``--points`` values of design.v_max (8 to 12 m/s) on problems/paper.yaml, in this
   process and on a LocalCluster of ``--jobs`` workers (cluster start-up timed apart).
2. ``validate`` of ``--seeds`` random runs and the worst cases of the heuristic design, in this
   process and on the same cluster: runs per second, and that both give the same report.

``--validate-dt`` overrides simulation.dt for part 2 (default: the mission's 1 ms), to keep 10⁴
runs short on a shared machine; the ratios are what matter.
Targets (issue 15): the sweep at least 1.7× faster on 2 workers of a 2-core machine.
"""

from __future__ import annotations

import argparse
import pickle
import tempfile
import time
from pathlib import Path

from designer.campaign.sweep import make_spec, run_sweep
from designer.cluster import open_pool
from designer.mission.model import load_mission
from designer.mission.settings import DESIGN_KINDS
from designer.pipeline import make_design
from designer.simulation.montecarlo import campaign, report

PAPER = Path(__file__).resolve().parents[1] / "problems" / "paper.yaml"


def _rows(sweep):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in sweep.rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=10_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--validate-dt", type=float)
    parser.add_argument("--design", choices=(*DESIGN_KINDS, "both"), default="heuristic")
    args = parser.parse_args()

    mission = load_mission(PAPER).replace("design.kind", "heuristic")
    spec = make_spec([f"design.v_max=8:12:{args.points}"], design=args.design)
    print(f"sweep: {args.points} points of design.v_max × {args.design}, simulation.dt {mission.simulation.dt:g} s")
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        serial = run_sweep(mission, spec, Path(tmp) / "serial")
        t_serial = time.perf_counter() - start
        start = time.perf_counter()
        with open_pool(args.jobs) as pool:
            t_up = time.perf_counter() - start
            start = time.perf_counter()
            cluster = run_sweep(mission, spec, Path(tmp) / "cluster", pool=pool)
            t_cluster = time.perf_counter() - start

            print(f"  this process        {t_serial:8.2f} s")
            print(f"  {args.jobs} local workers     {t_cluster:8.2f} s  (+ {t_up:.2f} s to start the cluster)")
            print(f"  speed-up            {t_serial / t_cluster:8.2f}×  ({t_serial / (t_cluster + t_up):.2f}× with the start-up)")
            print(f"  same rows           {_rows(serial) == _rows(cluster)}")

            if args.validate_dt:
                mission = mission.replace("simulation.dt", args.validate_dt)
            design = make_design(mission, "heuristic")
            seeds = range(mission.simulation.seed, mission.simulation.seed + args.seeds)
            print(f"validate: {args.seeds} random runs + 2 worst cases, heuristic design, {design.mission_time:.3f} s each, "
                  f"simulation.dt {mission.simulation.dt:g} s")
            start = time.perf_counter()
            on_cluster = campaign(mission, design, seeds, pool=pool)
            t_vc = time.perf_counter() - start
        start = time.perf_counter()
        here = campaign(mission, design, seeds)
        t_vs = time.perf_counter() - start
    runs = args.seeds + 2
    print(f"  this process        {t_vs:8.2f} s  {runs / t_vs:8.1f} runs/s")
    print(f"  {args.jobs} local workers     {t_vc:8.2f} s  {runs / t_vc:8.1f} runs/s")
    print(f"  speed-up            {t_vs / t_vc:8.2f}×")
    print(f"  same report         {report(mission, design, here) == report(mission, design, on_cluster)}")
    small = campaign(mission, design, range(mission.simulation.seed, mission.simulation.seed + 100))
    print(f"  what a campaign keeps: {len(pickle.dumps(here))} bytes for {args.seeds} seeds, "
          f"{len(pickle.dumps(small))} bytes for 100")


if __name__ == "__main__":
    main()
