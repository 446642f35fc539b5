"""Throughput of the batched closed loop beside today's per-run loop; prints, never asserts.

    python bench/bench_batch.py [--mission problems/paper.yaml] [--seeds 2000] [--reference-seeds 100]

Both simulate and check the same random runs of the mission's design under ``designer validate``'s
disturbance process, in this process: the batched loop (designer.simulation.montecarlo.tally_seeds:
designer.simulation.batch and designer.prove.batched, batches from the memory budget) and the
per-run one (tally_batch: designer.simulation.loop.simulate in batches of 100, then validate_run run by
run), each on its own seeds from the mission's seed up. Printed: seeds per second of wall-clock and of
CPU time, user and system (the machine is shared: the load average is printed too; run it with
``MALLOC_TRIM_THRESHOLD_=65536``, as Dask starts its workers, to see their system time), their ratio, the process's peak
resident memory after each (the per-run loop first, the smaller), the extrapolated time of 10⁶
seeds on 2 cores, and how one batch's CPU time splits between the draws, the rest of the loop and
the checks.
"""

from __future__ import annotations

import argparse
import os
import time
import resource
from pathlib import Path

from designer.mission.model import load_mission
from designer.pipeline import assessed_design
from designer.prove.batched import verdicts
from designer.simulation.batch import batch_size, draws, traces
from designer.simulation.loop import plant_steps
from designer.simulation.montecarlo import BATCH, merge, tally_batch, tally_seeds, validation_mission

PAPER = Path(__file__).resolve().parents[1] / "problems" / "paper.yaml"


def measure(fn, mission, design, seeds, size, assessment):
    """Run ``fn`` on ``seeds`` in batches of ``size``; (wall s, CPU s, of it system s, peak resident
    bytes so far, merged Tally)."""
    wall, start = time.perf_counter(), os.times()
    total = None
    for lo in range(0, len(seeds), size):
        args = (mission, design, seeds[lo : lo + size])
        part = fn(*args, assessment.exit_levels, assessment.claim)
        total = part if total is None else merge(total, part)
    wall, end = time.perf_counter() - wall, os.times()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0  # KiB on Linux
    system = end.system - start.system
    return wall, end.user - start.user + system, system, peak, total


def split(mission, design, seeds, assessment) -> tuple[float, float, float]:
    """CPU seconds of one batch's draws, of the rest of its loop and of its checks."""
    seeds = tuple(seeds)
    start = time.process_time()
    draws(mission, seeds, plant_steps(mission, design))
    drawn = time.process_time()
    tr = traces(mission, design, seeds)  # draws again, then steps the loop
    looped = time.process_time()
    verdicts(mission, design, tr, assessment.exit_levels, assessment.claim, exact=False)
    checked = time.process_time()
    return drawn - start, (looped - drawn) - (drawn - start), checked - looped


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default=str(PAPER))
    ap.add_argument("--seeds", type=int, default=2000, help="runs of the batched loop")
    ap.add_argument("--reference-seeds", type=int, default=100, help="runs of the per-run loop")
    args = ap.parse_args()
    mission = validation_mission(load_mission(args.mission))
    assessment = assessed_design(mission, None, certify_any=True)
    design = assessment.design
    steps = plant_steps(mission, design)
    size = batch_size(mission, steps)
    start = mission.simulation.seed
    print(f"{mission.name}: {design.kind} design, {steps} plant steps a run, process {mission.disturbance.process.kind}; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rows = {}
    per_run = lambda m, d, s, levels, claim: tally_batch(m, d, s, "random", levels, claim)  # noqa: E731
    for name, fn, count, batch in (("per-run", per_run, args.reference_seeds, BATCH), ("batched", tally_seeds, args.seeds, size)):
        wall, cpu, system, peak, t = measure(fn, mission, design, range(start, start + count), batch, assessment)
        rows[name] = (count / wall, count / cpu)
        print(f"  {name:8s} {count:6d} seeds in batches of {batch:5d}: {count / wall:8.1f} seeds/s wall, "
              f"{count / cpu:8.1f} seeds/s CPU ({1e3 * cpu / count:.2f} ms a seed, {100 * system / cpu:.0f} % of it system), "
              f"peak resident {peak / 2**20:7.1f} MiB; "
              f"{t.passed}/{t.runs} passed, worst V/V_u {t.worst[0]:.4f}")
    (bw, bc), (rw, rc) = rows["batched"], rows["per-run"]
    print(f"  ratio batched/per-run: {bw / rw:.1f}× wall, {bc / rc:.1f}× CPU")
    print(f"  10⁶ seeds at this CPU rate on 2 cores: about {1e6 / bc / 2 / 60:.1f} min (per-run loop: {1e6 / rc / 2 / 3600:.1f} h)")
    parts = split(mission, design, range(start, start + size), assessment)
    print(f"  one batch of {size} runs, CPU ms a run: " + ", ".join(
        f"{name} {1e3 * s / size:.2f}" for name, s in zip(("draws", "rest of the loop", "checks"), parts)))


if __name__ == "__main__":
    main()
