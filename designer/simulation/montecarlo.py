"""Proof under disturbance: many random runs and the worst cases, each checked like a single run.

Random runs are simulated in batches by the batched loop (designer.simulation.batch, vectorised
across the runs of a batch, sized from a memory budget) and checked together
(designer.prove.batched); the worst cases run the per-run loop (designer.simulation.loop) and
validate_run. The batches are tasks of a :class:`designer.cluster.Pool`, in this process or on a
Dask cluster. Every run draws its
disturbance from its own seed, and a batch returns only the running summary of its runs
(:class:`Tally`), merged in seed order: the result does not depend on how the runs were split or
where they ran, and the memory held does not grow with the number of runs.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Callable, Sequence

import numpy as np

from designer.cluster import ClusterError, Pool
from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.prove.certificate import Certificate
from designer.prove.confidence import CONFIDENCE, upper_bound
from designer.prove.validation import exit_levels, run_summary, validate_run
from designer.prove.batched import Verdicts, verdicts
from designer.simulation.batch import Traces, batch_size, traces
from designer.simulation.loop import plant_steps, simulate
from designer.simulation.processes import for_validation

#: The worst cases simulated beside the random draws (see designer.simulation.loop.simulate).
WORST_CASES = ("worst_e1", "outward")

#: Runs per batch of the per-run path (the worst cases, and simulate_batch's callers).
BATCH = 100


@dataclass(frozen=True)
class RunReport:
    """One simulated run, as the proof needs it.

    seed : int; disturbance : str
    max_V_ratio : float, largest V/V_u after the first exit
    passed : bool
    failures : tuple of dict, each {check, time, margin}
    summary : dict, designer.prove.validation.run_summary of the run (its stays against their bounds)
    coverage_margin : float, m, 2√V_u − farthest path point from the real trajectory
    checks : tuple of str, the names of every check the run was put to
    """

    seed: int
    disturbance: str
    max_V_ratio: float
    passed: bool
    failures: tuple[dict, ...]
    summary: dict
    coverage_margin: float
    checks: tuple[str, ...] = ()


def _failure_time(check: str, mission: Mission, t: np.ndarray, V: np.ndarray, summary: dict) -> float:
    """When a failed check first went wrong in a run (its V at the times ``t``), s: V crossing V_u,
    the dwell bound of a stay in X_u running out, or the early exit ending a stay in X_a."""
    if check == "V_below_V_u":
        over = np.nonzero(V > mission.V_u)[0]
        return float(t[over[0]]) if over.size else float("nan")
    if check == "stays_in_X_u":
        return next((row["t0"] + row["bound"] for row in summary["stays"] if row["region"] == "X_u" and not row["passed"]), float("nan"))
    if check == "stays_in_X_a":
        return next((row["t1"] for row in summary["stays"] if row["region"] == "X_a" and not row["passed"]), float("nan"))
    return float("nan")


def simulate_batch(mission: Mission, design: Design, seeds: Sequence[int], disturbance: str,
                   levels: Sequence[float] | None = None, claim: Certificate | None = None) -> list[RunReport]:
    """Simulate ``seeds`` together under ``disturbance`` and check every run.

    levels : the design's exit levels (designer.prove.assessment.Assessment.exit_levels; planned here when not given)
    claim : the certificate the design claims (designer.prove.assessment.Assessment.claim), which the runs
        are also checked against (designer.prove.validation.certificate_checks)
    """
    run = simulate(mission, design, seeds, disturbance=disturbance)
    levels = exit_levels(mission, design) if levels is None else levels
    reports = []
    for i, seed in enumerate(run.seeds):
        checks = validate_run(mission, run, i, levels, claim)
        summary = run_summary(mission, run, i, levels, claim)
        failures = tuple(
            {"check": c.name, "time": _failure_time(c.name, mission, run.t, run.V[i], summary), "margin": c.margin}
            for c in checks if not c.passed
        )
        coverage = next(c.margin for c in checks if c.name == "path_covered")
        reports.append(RunReport(seed, disturbance, summary["max_V_ratio"], not failures, failures, summary, coverage,
                                 tuple(c.name for c in checks)))
    return reports


#: Bins of the largest V/V_u of a run: 1600 geometric bins from 1e-6 to 100, each 1.2 % wide,
#: so a campaign keeps the distribution of its runs in fixed memory (ratios outside are clipped in).
RATIO_EDGES = np.geomspace(1e-6, 1e2, 1601)

#: Failed checks kept per case for the report (all are counted).
FAILURES_KEPT = 1000


@dataclass(frozen=True)
class Tally:
    """The running summary of the runs of one disturbance case: what the report needs, in memory
    that does not grow with the number of runs.

    runs, passed : int
    worst : (max V/V_u, seed) of the worst run (on a tie, the lowest seed)
    ratio_sum : Fraction, the exact sum of the runs' max V/V_u (so the mean does not depend on how
        the runs were split into batches)
    histogram : ndarray of int, shape (1600,), runs per bin of :data:`RATIO_EDGES`
    stays_u, stays_a : (count, violations, (least margin s, seed) or None) of the stays in X_u, X_a
    flickers : (total, max) GPS flickers
    coverage : float, m, least path-coverage margin
    failures : tuple of dict, the first :data:`FAILURES_KEPT` failed checks in seed order, each
        {check, time, margin, seed, disturbance}; failure_count counts them all
    worst_stays : the stays of the worst run
    check_failures : tuple of (check, runs that failed it), every check the runs were put to
    """

    runs: int
    passed: int
    worst: tuple[float, int]
    ratio_sum: Fraction
    histogram: np.ndarray
    stays_u: tuple
    stays_a: tuple
    flickers: tuple[int, int]
    coverage: float
    failures: tuple[dict, ...]
    failure_count: int
    worst_stays: tuple[dict, ...]
    check_failures: tuple[tuple[str, int], ...] = ()


def _count_checks(*counts: tuple[tuple[str, int], ...]) -> tuple[tuple[str, int], ...]:
    """Runs failing each check, summed over ``counts`` (the checks in order of first appearance)."""
    total: dict[str, int] = {}
    for pairs in counts:
        for name, k in pairs:
            total[name] = total.get(name, 0) + k
    return tuple(total.items())


def _stays(reports: Sequence[RunReport], region: str) -> tuple:
    rows = [(row["margin"], r.seed, row["passed"]) for r in reports for row in r.summary["stays"] if row["region"] == region]
    least = min((m, s) for m, s, _ in rows) if rows else None
    return len(rows), sum(not ok for _, _, ok in rows), least


def tally(reports: Sequence[RunReport]) -> Tally:
    """The summary of ``reports`` (runs of one disturbance case, in seed order)."""
    ratios = np.array([r.max_V_ratio for r in reports])
    k = max(range(len(reports)), key=lambda i: (ratios[i], -reports[i].seed))
    bins = np.clip(np.searchsorted(RATIO_EDGES, ratios, side="right") - 1, 0, RATIO_EDGES.size - 2)
    failures = [{**f, "seed": r.seed, "disturbance": r.disturbance} for r in reports for f in r.failures]
    return Tally(
        runs=len(reports), passed=sum(r.passed for r in reports), worst=(float(ratios[k]), reports[k].seed),
        ratio_sum=sum((Fraction(float(x)) for x in ratios), Fraction(0)),
        histogram=np.bincount(bins, minlength=RATIO_EDGES.size - 1),
        stays_u=_stays(reports, "X_u"), stays_a=_stays(reports, "X_a"),
        flickers=(sum(r.summary["gps_flickers"] for r in reports), max(r.summary["gps_flickers"] for r in reports)),
        coverage=min(r.coverage_margin for r in reports),
        failures=tuple(failures[:FAILURES_KEPT]), failure_count=len(failures),
        worst_stays=tuple(reports[k].summary["stays"]),
        check_failures=_count_checks(*(
            tuple((name, int(any(f["check"] == name for f in r.failures))) for name in r.checks) for r in reports)),
    )


def merge(a: Tally, b: Tally) -> Tally:
    """The summary of the runs of ``a`` followed by those of ``b`` (later seeds)."""
    def least(x, y):
        return min(v for v in (x, y) if v is not None) if (x or y) else None

    def stays(x, y):
        return x[0] + y[0], x[1] + y[1], least(x[2], y[2])

    b_worse = (b.worst[0], -b.worst[1]) > (a.worst[0], -a.worst[1])
    return Tally(
        runs=a.runs + b.runs, passed=a.passed + b.passed, worst=b.worst if b_worse else a.worst,
        ratio_sum=a.ratio_sum + b.ratio_sum, histogram=a.histogram + b.histogram,
        stays_u=stays(a.stays_u, b.stays_u), stays_a=stays(a.stays_a, b.stays_a),
        flickers=(a.flickers[0] + b.flickers[0], max(a.flickers[1], b.flickers[1])),
        coverage=min(a.coverage, b.coverage),
        failures=(a.failures + b.failures)[:FAILURES_KEPT], failure_count=a.failure_count + b.failure_count,
        worst_stays=b.worst_stays if b_worse else a.worst_stays,
        check_failures=_count_checks(a.check_failures, b.check_failures),
    )


def tally_batch(mission: Mission, design: Design, seeds: Sequence[int], disturbance: str,
                levels: Sequence[float] | None = None, claim: Certificate | None = None) -> Tally:
    """Simulate and check the runs ``seeds`` under ``disturbance``; only their summary comes back."""
    return tally(simulate_batch(mission, design, seeds, disturbance, levels, claim))


def tally_seeds(mission: Mission, design: Design, seeds: Sequence[int], levels: Sequence[float] | None = None,
                claim: Certificate | None = None) -> Tally:
    """The random runs ``seeds`` simulated by the batched loop (designer.simulation.batch) and
    checked together (designer.prove.batched): the :class:`Tally` :func:`tally_batch` gives of
    them, to rounding, from memory that holds one batch's V, flags and positions, never its states."""
    levels = exit_levels(mission, design) if levels is None else levels
    tr = traces(mission, design, seeds)
    # Only the batch's least coverage margin and the failing runs' are read: exact=False.
    return tally_verdicts(mission, tr, verdicts(mission, design, tr, levels, claim, exact=False))


def _failures_of(mission: Mission, tr: Traces, v: Verdicts, index: int) -> list[dict]:
    """The failed checks of run ``index``, each {check, time, margin} (as :func:`simulate_batch`)."""
    summary = {"stays": v.stays.of(index)}
    return [{"check": v.names[c], "time": _failure_time(v.names[c], mission, tr.t, tr.V[:, index], summary),
             "margin": float(v.margin[c, index])} for c in np.nonzero(~v.passed[:, index])[0]]


def _least_stay(v: Verdicts, outside: bool, seeds: np.ndarray) -> tuple:
    """(count, violations, (least margin, seed) or None) of the stays in X_u (``outside``) or X_a."""
    mine = v.stays.outside == outside
    margin, seed = v.stays.margin[mine], seeds[v.stays.run[mine]]
    if not margin.size:
        return 0, 0, None
    i = np.lexsort((seed, margin))[0]  # the least margin, on a tie the lowest seed
    return int(margin.size), int(np.count_nonzero(~v.stays.passed[mine])), (float(margin[i]), int(seed[i]))


def tally_verdicts(mission: Mission, tr: Traces, v: Verdicts) -> Tally:
    """The :class:`Tally` of the random runs ``tr`` with their checks ``v``."""
    seeds = np.asarray(tr.seeds)
    ratios = v.max_V / mission.V_u
    ok = v.passed.all(axis=0)
    k = int(np.lexsort((seeds, -ratios))[0])  # the largest ratio, on a tie the lowest seed
    bins = np.clip(np.searchsorted(RATIO_EDGES, ratios, side="right") - 1, 0, RATIO_EDGES.size - 2)
    failures = [{**f, "seed": int(seeds[i]), "disturbance": "random"}
                for i in np.nonzero(~ok)[0][:FAILURES_KEPT] for f in _failures_of(mission, tr, v, int(i))]
    return Tally(
        runs=len(seeds), passed=int(ok.sum()), worst=(float(ratios[k]), int(seeds[k])),
        ratio_sum=sum((Fraction(float(x)) for x in ratios), Fraction(0)),
        histogram=np.bincount(bins, minlength=RATIO_EDGES.size - 1),
        stays_u=_least_stay(v, True, seeds), stays_a=_least_stay(v, False, seeds),
        flickers=(int(v.flickers.sum()), int(v.flickers.max())),
        coverage=float(v.margin[v.names.index("path_covered")].min()),
        failures=tuple(failures[:FAILURES_KEPT]), failure_count=int((~v.passed).sum()),
        worst_stays=tuple(v.stays.of(k)),
        check_failures=tuple((name, int((~v.passed[c]).sum())) for c, name in enumerate(v.names)),
    )


def percentile(t: Tally, q: float) -> float:
    """An upper bound (within 1.2 %) on the ``q``-th percentile of the runs' max V/V_u: the upper
    edge of the :data:`RATIO_EDGES` bin holding it, or the largest run's where that is lower (no
    percentile exceeds the maximum; a single run's percentiles are its value)."""
    k = int(np.searchsorted(np.cumsum(t.histogram), q / 100.0 * t.runs, side="left"))
    return min(float(RATIO_EDGES[min(k, RATIO_EDGES.size - 2) + 1]), float(t.worst[0]))


@dataclass(frozen=True)
class Campaign:
    """A validation campaign: the summary of the random runs and of each worst case.

    confidence : float, the confidence of the failure bound (designer.prove.confidence)
    process : str, the disturbance process of the random runs (designer.simulation.processes)
    """

    cases: dict[str, Tally]
    certified_margin: float
    confidence: float = CONFIDENCE
    process: str = "white"

    @property
    def passed(self) -> bool:
        return all(t.passed == t.runs for t in self.cases.values())

    @property
    def worst(self) -> tuple[str, int, float]:
        """(disturbance, seed, max V/V_u) of the worst run of the campaign."""
        case, t = max(self.cases.items(), key=lambda kv: kv[1].worst[0])
        return case, t.worst[1], t.worst[0]


def campaign(
    mission: Mission,
    design: Design,
    seeds: Sequence[int],
    *,
    pool: Pool | None = None,
    batch: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    assessment=None,
    confidence: float = CONFIDENCE,
    target: float | None = None,
) -> Campaign:
    """Simulate the random runs ``seeds`` and the worst cases, and check each.

    Every batch of ``batch`` seeds (default: as many as designer.simulation.batch.BATCH_MEMORY
    holds) is one task of ``pool`` (default: this process), simulated by the batched loop
    (:func:`tally_seeds`); its summary is merged into the campaign's in seed order, so the result is the same whichever worker ran which
    batch and in what order, and the memory held does not grow with ``len(seeds)``.

    seeds : a sequence of int (a ``range`` costs no memory)
    progress : called as ``progress(done, total)`` after each batch
    assessment : the design's designer.prove.assessment.Assessment with its certificate (made here when not given)
    confidence : float in (0, 1), of the Clopper–Pearson bound on the random runs' failure probability
    target : with it, stop after the first batch (in seed order) that leaves the bound below
        ``target`` or holds a failure; ``seeds`` is then the cap
    """
    if assessment is None:
        from designer.prove.assessment import assess

        assessment = assess(mission, design, certify_any=True)
    pool = pool or Pool()
    levels, claim = assessment.exit_levels, assessment.claim
    # The worst cases first, so that a campaign stopped early (``target``) still has them.
    tasks = [(mission, design, [mission.simulation.seed], case, levels, claim) for case in WORST_CASES]
    batch = batch or batch_size(mission, plant_steps(mission, design))
    tasks += [(mission, design, seeds[i : i + batch], "random", levels, claim) for i in range(0, len(seeds), batch)]
    total, done = len(seeds) + len(WORST_CASES), 0
    random_part, ready, next_batch, enough = None, {}, len(WORST_CASES), False
    cases: dict[str, Tally] = {}
    for i, result, error in pool.imap(_task, tasks):
        if error is not None:
            raise ClusterError(f"validation batch {i} ({len(tasks[i][2])} runs from seed {tasks[i][2][0]}) not run: {error}")
        done += result.runs
        if i < len(WORST_CASES):
            cases[tasks[i][3]] = result
        else:
            # Merge the random batches in seed order; hold only those that finished early.
            ready[i] = result
            while next_batch in ready and not enough:
                part = ready.pop(next_batch)
                random_part = part if random_part is None else merge(random_part, part)
                next_batch += 1
                # Stopped at a batch in seed order, so the runs kept do not depend on the cluster's timing.
                enough = target is not None and (random_part.passed < random_part.runs
                                                 or upper_bound(0, random_part.runs, confidence) < target)
        if progress:
            progress(done, total)
        if enough and len(cases) == len(WORST_CASES):
            break
    ordered = ({"random": random_part} if random_part is not None else {}) | {case: cases[case] for case in WORST_CASES}
    return Campaign(ordered, assessment.certified_margin, confidence, mission.disturbance.process.kind)


def _task(mission: Mission, design: Design, seeds: Sequence[int], disturbance: str, levels, claim) -> Tally:
    """One task of a campaign: a batch of random runs by the batched loop (:func:`tally_seeds`), a
    worst case by the per-run one (:func:`tally_batch`)."""
    if disturbance == "random":
        return tally_seeds(mission, design, seeds, levels, claim)
    return tally_batch(mission, design, seeds, disturbance, levels, claim)


#: Batches of random runs from which ``designer validate`` spreads them over a local Dask cluster
#: of one worker process per core when ``--jobs`` is not given: from there the cluster's start (a
#: few seconds) is small beside the runs.
CLUSTER_FROM = 8


def default_jobs(runs: int, batch: int) -> int:
    """The worker processes ``designer validate`` runs ``runs`` random runs on without ``--jobs``:
    one per core when they fill :data:`CLUSTER_FROM` batches of ``batch`` runs, else 1 (this process)."""
    return (os.cpu_count() or 1) if runs >= CLUSTER_FROM * batch else 1


def validation_mission(mission: Mission, override: str | None = None) -> Mission:
    """``mission`` with the disturbance process ``designer validate`` simulates
    (designer.simulation.processes.for_validation; ``override`` is ``--process``)."""
    d = mission.disturbance
    return replace(mission, disturbance=replace(d, process=for_validation(d.process, d.process_named, override)))


def print_progress(done: int, total: int) -> None:
    """Progress on stderr: one line rewritten in place on a terminal, a line per batch elsewhere."""
    if sys.stderr.isatty():
        print(f"\r  simulated {done}/{total} runs", end="\n" if done == total else "", file=sys.stderr, flush=True)
    else:
        print(f"  simulated {done}/{total} runs", file=sys.stderr, flush=True)


def report(mission: Mission, design: Design, result: Campaign) -> dict:
    """The content of ``validation.json``."""
    def stays(counts):
        count, violations, least = counts
        return {"count": count, "violations": violations,
                "least_margin": least[0] if least else None, "seed": least[1] if least else None}

    cases = {}
    for disturbance, t in result.cases.items():
        cases[disturbance] = {
            "runs": t.runs,
            "passed": t.passed,
            "failed": t.runs - t.passed,
            "max_V_ratio": {"max": t.worst[0], "mean": float(t.ratio_sum / t.runs),
                            "p50": percentile(t, 50), "p99": percentile(t, 99), "worst_seed": t.worst[1]},
            "stays_in_X_u": stays(t.stays_u),
            "stays_in_X_a": stays(t.stays_a),
            "gps_flickers": {"total": t.flickers[0], "max": t.flickers[1]},
            "path_coverage_least_margin": t.coverage,
        }
        if disturbance != "random":
            cases[disturbance]["stays"] = list(t.worst_stays)
    return {
        "mission": mission.name,
        "design": {"kind": design.kind, "cycles": design.cycles, "mission_time": design.mission_time,
                   "certified_accounting": design.certified, "certificate": mission.design.certificate},
        "certified_margin": result.certified_margin,
        "certified": result.certified_margin >= 0.0,
        "passed": result.passed,
        "cases": cases,
        "failures": [f for t in result.cases.values() for f in t.failures],
        "failure_count": sum(t.failure_count for t in result.cases.values()),
        "confidence": confidence_report(result),
    }


def confidence_report(result: Campaign) -> dict | None:
    """The random runs' failures k of n, for the whole run and per check, each with its one-sided
    Clopper–Pearson upper bound on the failure probability (designer.prove.confidence); None
    without random runs. The worst cases are single deterministic runs, not samples: not counted."""
    t = result.cases.get("random")
    if t is None:
        return None
    c = result.confidence
    return {
        "level": c, "process": result.process, "runs": t.runs, "failures": t.runs - t.passed,
        "p_fail_upper": upper_bound(t.runs - t.passed, t.runs, c),
        "checks": {name: {"failures": k, "p_fail_upper": upper_bound(k, t.runs, c)} for name, k in t.check_failures},
        "note": "a bound on failures under the sampled disturbance process only; a design is certified by its "
                "certificate, not by the sample",
    }


def bound_line(c: dict) -> str:
    """The printed failure bound (a :func:`confidence_report`): k of n random runs, overall and per
    check, and what it does not say."""
    checks = ", ".join(f"{name} {v['failures']} (≤ {v['p_fail_upper']:.2g})" for name, v in c["checks"].items())
    return (f"{c['failures']} of {c['runs']} random runs ({c['process']}) failed: p_fail ≤ {c['p_fail_upper']:.2g} at "
            f"{100 * c['level']:g} % (Clopper–Pearson; per check: {checks}); this bounds the sampled process only: "
            "a design is certified by its certificate, not by the sample")
