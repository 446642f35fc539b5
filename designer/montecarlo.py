"""Proof under disturbance: many random runs and the worst cases, each checked like a single run.

Runs are simulated in batches (vectorised across the runs of a batch); batches may be spread over
processes. Every run draws its disturbance from its own seed, so the numbers of a run do not depend
on how the runs were split.
"""

from __future__ import annotations

import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from designer.certificate import certify
from designer.mission import Mission
from designer.phases import Design
from designer.simulation import simulate
from designer.validation import exit_levels, run_summary, validate_run

#: The worst cases simulated beside the random draws (see designer.simulation.simulate).
WORST_CASES = ("worst_e1", "outward")

BATCH = 100


@dataclass(frozen=True)
class RunReport:
    """One simulated run, as the proof needs it.

    seed : int; disturbance : str
    max_V_ratio : float, largest V/V_u after the first exit
    passed : bool
    failures : tuple of dict, each {check, time, margin}
    summary : dict, designer.validation.run_summary of the run (its stays against their bounds)
    coverage_margin : float, m, 2√V_u − farthest path point from the real trajectory
    """

    seed: int
    disturbance: str
    max_V_ratio: float
    passed: bool
    failures: tuple[dict, ...]
    summary: dict
    coverage_margin: float


def _failure_time(check: str, mission: Mission, run, index: int, summary: dict) -> float:
    """When a failed check first went wrong in run ``index``, s: V crossing V_u, the dwell bound
    of a stay in X_u running out, or the early exit ending a stay in X_a."""
    if check == "V_below_V_u":
        over = np.nonzero(run.V[index] > mission.V_u)[0]
        return float(run.t[over[0]]) if over.size else float("nan")
    if check == "stays_in_X_u":
        return next((row["t0"] + row["bound"] for row in summary["stays"] if row["region"] == "X_u" and not row["passed"]), float("nan"))
    if check == "stays_in_X_a":
        return next((row["t1"] for row in summary["stays"] if row["region"] == "X_a" and not row["passed"]), float("nan"))
    return float("nan")


def simulate_batch(mission: Mission, design: Design, seeds: Sequence[int], disturbance: str) -> list[RunReport]:
    """Simulate ``seeds`` together under ``disturbance`` and check every run."""
    run = simulate(mission, design, seeds, disturbance=disturbance)
    levels = exit_levels(mission, design)
    reports = []
    for i, seed in enumerate(run.seeds):
        checks = validate_run(mission, run, i, levels)
        summary = run_summary(mission, run, i, levels)
        failures = tuple(
            {"check": c.name, "time": _failure_time(c.name, mission, run, i, summary), "margin": c.margin}
            for c in checks if not c.passed
        )
        coverage = next(c.margin for c in checks if c.name == "path_covered")
        reports.append(RunReport(seed, disturbance, summary["max_V_ratio"], not failures, failures, summary, coverage))
    return reports


def _ignore_ctrl_c() -> None:
    """In a worker: Ctrl-C is the parent's to handle (it stops the pool), not a traceback per worker."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _batch(args) -> list[RunReport]:
    return simulate_batch(*args)


@dataclass(frozen=True)
class Campaign:
    """The runs of a validation campaign, random first, then the worst cases."""

    runs: tuple[RunReport, ...]
    certified_margin: float

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.runs)

    def of(self, disturbance: str) -> list[RunReport]:
        return [r for r in self.runs if r.disturbance == disturbance]


def campaign(
    mission: Mission,
    design: Design,
    seeds: Sequence[int],
    *,
    jobs: int = 1,
    batch: int = BATCH,
    progress: Callable[[int, int], None] | None = None,
) -> Campaign:
    """Simulate the random runs ``seeds`` and the worst cases, and check each.

    jobs : int, processes to spread the batches over (1: in this process)
    progress : called as ``progress(done, total)`` after each batch
    """
    tasks = [(mission, design, list(seeds[i : i + batch]), "random") for i in range(0, len(seeds), batch)]
    tasks += [(mission, design, [mission.simulation.seed], case) for case in WORST_CASES]
    total, done, reports = len(seeds) + len(WORST_CASES), 0, []
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_ctrl_c) as pool:
            for task, out in zip(tasks, pool.map(_batch, tasks)):
                reports += out
                done += len(task[2])
                if progress:
                    progress(done, total)
    else:
        for task in tasks:
            reports += _batch(task)
            done += len(task[2])
            if progress:
                progress(done, total)
    return Campaign(tuple(reports), certify(mission, design).margin)


def print_progress(done: int, total: int) -> None:
    """Progress on stderr: one line rewritten in place on a terminal, a line per batch elsewhere."""
    if sys.stderr.isatty():
        print(f"\r  simulated {done}/{total} runs", end="\n" if done == total else "", file=sys.stderr, flush=True)
    else:
        print(f"  simulated {done}/{total} runs", file=sys.stderr, flush=True)


def report(mission: Mission, design: Design, result: Campaign) -> dict:
    """The content of ``validation.json``."""
    def worst_stay(runs, region, key):
        rows = [(row[key], r.seed) for r in runs for row in r.summary["stays"] if row["region"] == region]
        return min(rows) if rows else (None, None)

    cases = {}
    for disturbance in ("random",) + WORST_CASES:
        runs = result.of(disturbance)
        if not runs:
            continue
        ratios = np.array([r.max_V_ratio for r in runs])
        worst = runs[int(np.argmax(ratios))]
        margin_u, seed_u = worst_stay(runs, "X_u", "margin")
        margin_a, seed_a = worst_stay(runs, "X_a", "margin")
        cases[disturbance] = {
            "runs": len(runs),
            "passed": sum(r.passed for r in runs),
            "failed": len(runs) - sum(r.passed for r in runs),
            "max_V_ratio": {"max": float(ratios.max()), "mean": float(ratios.mean()),
                            "p50": float(np.percentile(ratios, 50)), "p99": float(np.percentile(ratios, 99)),
                            "worst_seed": worst.seed},
            "stays_in_X_u": {"count": sum(row["region"] == "X_u" for r in runs for row in r.summary["stays"]),
                             "violations": sum(row["region"] == "X_u" and not row["passed"] for r in runs for row in r.summary["stays"]),
                             "least_margin": margin_u, "seed": seed_u},
            "stays_in_X_a": {"count": sum(row["region"] == "X_a" for r in runs for row in r.summary["stays"]),
                             "violations": sum(row["region"] == "X_a" and not row["passed"] for r in runs for row in r.summary["stays"]),
                             "least_margin": margin_a, "seed": seed_a},
            "gps_flickers": {"total": sum(r.summary["gps_flickers"] for r in runs),
                             "max": max(r.summary["gps_flickers"] for r in runs)},
            "path_coverage_least_margin": min(r.coverage_margin for r in runs),
        }
        if disturbance != "random":
            cases[disturbance]["stays"] = runs[0].summary["stays"]
    failures = [{**f, "seed": r.seed, "disturbance": r.disturbance} for r in result.runs for f in r.failures]
    return {
        "mission": mission.name,
        "design": {"kind": design.kind, "cycles": design.cycles, "mission_time": design.mission_time,
                   "certified_accounting": design.certified, "certificate": mission.design.certificate},
        "certified_margin": result.certified_margin,
        "certified": result.certified_margin >= 0.0,
        "passed": result.passed,
        "cases": cases,
        "failures": failures,
    }
