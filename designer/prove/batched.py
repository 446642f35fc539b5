"""The run checks of designer.prove.validation.validate_run, computed for a whole batch of runs at once.

:func:`verdicts` reads the :class:`designer.simulation.batch.Traces` of ``K`` runs and returns,
per check and run, the verdict and the margin ``validate_run`` gives (tests/test_batched.py
compares them run by run), with the stays of every run as rows (:class:`StayRows`) and what the
campaign's summary needs (largest V after the first exit, GPS flickers). The stays are split and
merged across flickers as designer.prove.validation.stays does, with array operations over all
runs' GPS switches instead of a loop per run.

The path-coverage check asks, per run, for the path sample farthest from the real trajectory.
The trajectory stays within ``r_k`` of the reference at step ``k`` (``r_k`` the batch's largest
distance there), so a path sample ``s`` is nearest to the trajectory at a step with
``‖x̄_d(k) − s‖ − r_k ≤ min_j (‖x̄_d(j) − s‖ + r_j)`` (triangle inequality): only those candidate
steps are measured, exactly. A campaign reads only the verdicts, the batch's least margin and the
failing runs' margins: with ``exact=False`` the other runs' margins are lower bounds, measured at
fewer steps (:func:`farthest_path_point`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.prove.certificate import Certificate
from designer.prove.validation import FLICKER, certified_envelope, CERTIFIED_RTOL
from designer.simulation.batch import Traces

#: As designer.prove.validation: a margin passes when at least −TOL (its checks' scale 1).
TOL = 1e-7
#: Path samples of the coverage check (as designer.prove.validation.validate_run).
PATH_SAMPLES = 1000
#: Candidate (path sample, step) pairs measured together: their positions fill about
#: ``PAIRS_AT_ONCE · K · p`` doubles.
PAIRS_AT_ONCE = 512


@dataclass(frozen=True)
class StayRows:
    """Every run's stays against their dwell bounds (designer.prove.validation.stay_margins), one
    row per stay, the runs in order and each run's stays in time order.

    run : ndarray of int, the run (index into the batch); outside : ndarray of bool, a stay in X_u
    t0, t1, V_start, bound, margin : ndarray of float (s, s, m², s, s)
    passed, early : ndarray of bool (``early``: a stay in X_a judged by the stay after it)
    """

    run: np.ndarray
    outside: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    V_start: np.ndarray
    bound: np.ndarray
    margin: np.ndarray
    passed: np.ndarray
    early: np.ndarray

    def of(self, index: int) -> list[dict]:
        """The rows of run ``index`` as validation.stay_margins writes them."""
        rows = []
        for i in np.nonzero(self.run == index)[0]:
            row = {"region": "X_u" if self.outside[i] else "X_a", "t0": float(self.t0[i]), "t1": float(self.t1[i]),
                   "duration": float(self.t1[i] - self.t0[i]), "V_start": float(self.V_start[i]),
                   "bound": float(self.bound[i]), "margin": float(self.margin[i]), "passed": bool(self.passed[i])}
            if self.early[i]:
                row["early"] = True
            rows.append(row)
        return rows


@dataclass(frozen=True)
class Verdicts:
    """The checks of ``K`` runs.

    names : tuple of str, the checks in validate_run's order
    passed : ndarray of bool, shape (checks, K); margin : ndarray, shape (checks, K), each in its check's unit
    max_V : ndarray, shape (K,), m², largest V after the first exit
    flickers : ndarray of int, shape (K,)
    stays : StayRows
    """

    names: tuple[str, ...]
    passed: np.ndarray
    margin: np.ndarray
    max_V: np.ndarray
    flickers: np.ndarray
    stays: StayRows


def verdicts(mission: Mission, design: Design, traces: Traces, levels, claim: Certificate | None,
             exact: bool = True) -> Verdicts:
    """validate_run's checks of every run of ``traces`` (``levels``, ``claim`` as it takes them).

    exact : False: path_covered's margin is exact only for the batch's least and for every failing
        run, a lower bound for the others (:func:`farthest_path_point`), and gps_where_certain's
        only for the runs whose GPS flag is off at a step it counts (0, a lower bound, for the
        others: their flags say the position is in X_a); every verdict is exact
    """
    t, V = traces.t, traces.V
    K = V.shape[1]
    merged, flickers = merged_stays(t, traces.gps)
    rows = _rows(mission, t, V, merged, levels, claim is not None)
    # The first exit: the start of each run's first merged stay in X_u (step 0 when there is none).
    outside = ~merged[1]
    max_V = _max_after(V, _first_start(K, merged[0][outside], merged[2][outside]))
    names, passed, margin = ["V_below_V_u"], [mission.V_u - max_V >= -TOL], [mission.V_u - max_V]
    for name, region in (("stays_in_X_u", True), ("stays_in_X_a", False)):
        least = _least(K, rows.run[rows.outside == region], rows.margin[rows.outside == region])
        names.append(name)
        margin.append(least)
        passed.append(least >= -TOL)
    if claim is not None:
        for name, (ok, m) in (("V_below_certified", _below_certified(traces, claim)),
                              ("gps_where_certain", _where_certain(mission, traces, claim, exact))):
            names.append(name)
            passed.append(ok)
            margin.append(m)
    covered = coverage_margins(mission, design, traces, exact)
    names.append("path_covered")
    passed.append(covered >= -TOL)
    margin.append(covered)
    return Verdicts(tuple(names), np.array(passed), np.array(margin), max_V, flickers, rows)


def _max_after(V: np.ndarray, first: np.ndarray) -> np.ndarray:
    """Per run, the largest V (shape (N+1, K)) at or after its step ``first``, shape (K,). The
    runs leave X_a first within a few steps of each other: the steps after the last of them are
    one reduction, only the window between the first and the last is masked."""
    lo, hi = int(first.min()), int(first.max())
    window = V[lo:hi]
    masked = np.where(np.arange(lo, hi)[:, None] >= first[None, :], window, -np.inf)
    return np.maximum(masked.max(axis=0, initial=-np.inf), V[hi:].max(axis=0))


def _first_start(K: int, runs: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """The least of ``starts`` per run (0 for a run with none)."""
    out = np.full(K, np.iinfo(np.int64).max)
    np.minimum.at(out, runs, starts)
    return np.where(out == np.iinfo(np.int64).max, 0, out)


def _least(K: int, runs: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The least of ``values`` per run, 0.0 for a run with none (validate_run's margin of no stays)."""
    out = np.full(K, np.inf)
    np.minimum.at(out, runs, values)
    return np.where(np.isinf(out) & (np.bincount(runs, minlength=K) == 0), 0.0, out)


def merged_stays(t: np.ndarray, gps: np.ndarray):
    """Every run's stays merged across flickers, as validation.stays splits one run.

    gps : ndarray of bool, shape (N+1, K)

    Returns ``((run, with_gps, start, end), flickers)``: arrays with a row per merged stay
    (start and end steps), the runs in order, and the flickers of each run, shape (K,).
    """
    K, last = gps.shape[1], t.size - 1
    step, run_of = np.nonzero(np.diff(gps.view(np.int8), axis=0))
    order = np.argsort(run_of, kind="stable")  # the switches run by run, each run's in time order
    step, run_of = step[order], run_of[order]
    counts = np.bincount(run_of, minlength=K)
    # The raw stays: run r has counts[r] + 1 of them, from step 0 to its switches to the last step.
    run = np.repeat(np.arange(K), counts + 1)
    first = np.zeros(run.size, bool)
    first[np.cumsum(counts + 1) - (counts + 1)] = True
    final = np.zeros(run.size, bool)
    final[np.cumsum(counts + 1) - 1] = True
    a = np.zeros(run.size, int)
    a[~first] = step + 1
    b = np.full(run.size, last)
    b[~final] = step + 1
    flag = gps[a, run]
    flicker = ~first & ~final & (t[b] - t[a] < FLICKER)
    # A stay that is no flicker starts a merged stay unless the last such stay before it (the one
    # its merged stay began with, or extended) had the same flag; flickers join the stay before.
    solid = np.nonzero(~flicker)[0]
    new = np.ones(solid.size, bool)
    new[1:] = (flag[solid[1:]] != flag[solid[:-1]]) | first[solid[1:]]
    starts = solid[new]
    ends = np.append(starts[1:] - 1, run.size - 1)
    merged = (run[starts], flag[starts], a[starts], b[ends])
    return merged, np.bincount(run[flicker], minlength=K)


def _rows(mission: Mission, t: np.ndarray, V: np.ndarray, merged, levels, covered: bool) -> StayRows:
    """The merged stays against their bounds (validation.stay_margins, run by run)."""
    r = rates(mission)
    run, with_gps, start, end = merged
    last = np.append(run[1:] != run[:-1], True)  # each run's last stay: in X_a it has no row
    keep = ~(with_gps & last)
    run, with_gps, start, end = run[keep], with_gps[keep], start[keep], end[keep]
    t0, t1, V0 = t[start], t[end], V[start, run]
    duration = t1 - t0
    # The k-th stay in X_a of its run is judged against levels[min(k, len − 1)] (V_l without levels).
    inside = with_gps.astype(int)
    before = np.cumsum(inside) - inside
    run_first = np.searchsorted(run, run)  # the first row of each row's run (rows are in run order)
    k = before - before[run_first]
    level = np.asarray(levels, float)[np.minimum(k, len(levels) - 1)] if levels else np.full(run.size, mission.V_l)
    bound = np.empty(run.size)
    bound[~with_gps] = [r.dt_u_max(float(v)) for v in V0[~with_gps]]
    bound[with_gps] = [r.dt_a_min(float(v), float(lv)) for v, lv in zip(V0[with_gps], level[with_gps])]
    margin = np.where(with_gps, duration - bound, bound - duration)
    passed = margin >= -TOL
    early = np.zeros(run.size, bool)
    if covered:
        # A short stay in X_a is judged by the stay in X_u after it (always the next row of its run).
        early = with_gps & ~passed
        nxt = np.nonzero(early)[0] + 1
        margin, passed = margin.copy(), passed.copy()
        margin[early], passed[early] = margin[nxt], passed[nxt]
    return StayRows(run, ~with_gps, t0, t1, V0, bound, margin, passed, early)


def _below_certified(traces: Traces, claim: Certificate) -> tuple[np.ndarray, np.ndarray]:
    """V_below_certified of every run: V ≤ V̄_c (1 + CERTIFIED_RTOL) at every sample of the mission."""
    inside, envelope = certified_envelope(traces, claim)
    # The samples within the certificate's grid are the first inside.size (the times increase),
    # reduced in blocks of steps whose work array fits the cache.
    limit = envelope * (1.0 + CERTIFIED_RTOL)
    worst = np.full(traces.V.shape[1], -np.inf)
    for lo in range(0, inside.size, STEPS_AT_ONCE):
        hi = min(inside.size, lo + STEPS_AT_ONCE)
        np.maximum(worst, (traces.V[lo:hi] - limit[lo:hi, None]).max(axis=0), out=worst)
    return worst <= 0.0, -worst


def _where_certain(mission: Mission, traces: Traces, claim: Certificate,
                   exact: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """gps_where_certain of every run: the least depth inside X_a of the real position on the steps
    the certificate counts as certainly with GPS (0 when there are none).

    exact : False: measured only for the runs whose GPS flag (the same region's ``contains`` of the
        same positions, depth ≥ 0) is off at one of those steps; the others pass with margin 0
    """
    inside, _ = certified_envelope(traces, claim)
    ct, certain, t = claim.t, claim.with_gps, traces.t[inside]
    before = np.clip(np.searchsorted(ct, t, side="left") - 1, 0, ct.size - 2)
    after = np.clip(np.searchsorted(ct, t, side="right") - 1, 0, ct.size - 2)
    sure = inside[certain[before] | certain[after]]
    K = traces.V.shape[1]
    if not sure.size:
        return np.ones(K, bool), np.zeros(K)
    runs = np.arange(K) if exact else np.nonzero(~traces.gps[sure].all(axis=0))[0]
    least = np.zeros(K)
    if runs.size:
        pos = traces.position[sure[:, None], :, runs[None, :]]  # one gather, shape (steps, runs, p)
        least[runs] = (-mission.gps.signed_distance(pos)).min(axis=0)
    return least >= -TOL, least


def _candidates(mission: Mission, design: Design, traces: Traces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path samples (shape (m, p)) and the (sample, step) pairs at which a run's trajectory
    can be nearest to each sample (module docstring), grouped by sample: ``(samples, j, k)``."""
    samples = mission.path.samples(PATH_SAMPLES)
    ref = reference(design, mission.path, traces.t)[0][:, : mission.p]
    pos = traces.position
    reach = np.empty(ref.shape[0])  # r_k, in blocks of steps whose work arrays fit the cache
    for lo in range(0, reach.size, STEPS_AT_ONCE):
        part = slice(lo, lo + STEPS_AT_ONCE)
        reach[part] = np.sqrt(sum((pos[part, c] - ref[part, c, None]) ** 2 for c in range(mission.p)).max(axis=1))
    pairs_j, pairs_k = [], []
    for lo in range(0, len(samples), SAMPLES_AT_ONCE):
        s = samples[lo : lo + SAMPLES_AT_ONCE]
        d = np.sqrt(sum((ref[None, :, c] - s[:, c, None]) ** 2 for c in range(mission.p)))  # (samples, steps)
        # The slack covers the rounding of d and r_k (far below any margin that matters).
        j, k = np.nonzero(d - reach <= (d + reach).min(axis=1, keepdims=True) + 1e-9)
        pairs_j.append(j + lo)
        pairs_k.append(k)
    return samples, np.concatenate(pairs_j), np.concatenate(pairs_k)


def _nearest(samples: np.ndarray, jj: np.ndarray, kk: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Per path sample and run, the least squared distance to the positions at the pairs'
    steps, shape (m, K) (inf for a sample without pairs): ``min_k Σ_c (x_c(t_k) − s_c)²``."""
    K = position.shape[2]
    nearest = np.full((len(samples), K), np.inf)
    for lo in range(0, jj.size, PAIRS_AT_ONCE):
        j, k = jj[lo : lo + PAIRS_AT_ONCE], kk[lo : lo + PAIRS_AT_ONCE]
        sq = sum((position[k, c] - samples[j, c, None]) ** 2 for c in range(samples.shape[1]))
        first = np.nonzero(np.diff(j, prepend=-1))[0]  # the pairs are grouped by sample
        np.minimum.at(nearest, j[first], np.minimum.reduceat(sq, first, axis=0))
    return nearest


#: Candidate steps of which :func:`farthest_path_point` measures one in this many for its bounds
#: (on paper.yaml, 32 leaves 2 of 1000 samples to measure in full in 2 of 1089 runs; 64, most).
STRIDE = 32
#: Path samples whose distances to the reference are computed together.
SAMPLES_AT_ONCE = 50
#: Steps whose distances to the reference (and whose V against the certified envelope) are
#: computed together, for all runs.
STEPS_AT_ONCE = 64


def farthest_path_point(mission: Mission, design: Design, traces: Traces, exact: bool = True) -> np.ndarray:
    """Per run, the distance of the path sample farthest from its real trajectory, m, shape (K,):
    ``max_s min_k ‖x(t_k) − s‖`` over :data:`PATH_SAMPLES` path samples (module docstring).

    exact : False: exact for the batch's farthest run and for every run whose bound exceeds
        2√V_u (its verdict needs it); for the others an upper bound, at most the batch's largest.
        The verdicts and the batch's least margin are then exactly the exact computation's, for a
        fraction of its cost: a sample's distance measured at every :data:`STRIDE`-th candidate
        step is an upper bound, and only the (sample, run) whose bound exceeds the farthest exact
        distance found are measured at every candidate.
    """
    samples, jj, kk = _candidates(mission, design, traces)
    pos = traces.position
    if exact:
        return np.sqrt(_nearest(samples, jj, kk, pos).max(axis=0))
    keep = (np.arange(jj.size) - np.searchsorted(jj, jj)) % STRIDE == 0
    upper = _nearest(samples, jj[keep], kk[keep], pos)  # squared, ≥ the exact, shape (m, K)
    j, r = np.unravel_index(int(np.argmax(upper)), upper.shape)
    low = _nearest(samples, *_of(jj, kk, [j]), pos[:, :, [r]])[j, 0]  # the batch's farthest is at least this
    rows, runs = np.nonzero(upper > low)
    rows, runs = np.unique(np.append(rows, j)), np.unique(np.append(runs, r))
    part = _nearest(samples, *_of(jj, kk, rows), pos[:, :, runs])[rows].max(axis=0)
    worst = float(part.max())
    far = np.minimum(upper.max(axis=0), worst)
    far[runs[int(np.argmax(part))]] = worst
    tol = (2.0 * math.sqrt(mission.V_u) + TOL) ** 2
    unsure = np.nonzero(far > tol)[0]  # may fail: measured in full
    if unsure.size:
        far[unsure] = _nearest(samples, jj, kk, pos[:, :, unsure]).max(axis=0)
    return np.sqrt(far)


def _of(jj: np.ndarray, kk: np.ndarray, chosen) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of the samples ``chosen``."""
    mine = np.isin(jj, chosen)
    return jj[mine], kk[mine]


def coverage_margins(mission: Mission, design: Design, traces: Traces, exact: bool = True) -> np.ndarray:
    """path_covered's margin of every run, ``2√V_u −`` :func:`farthest_path_point`, m, shape (K,)
    (with ``exact`` False, a lower bound but for the batch's least and every failing run's)."""
    return 2.0 * math.sqrt(mission.V_u) - farthest_path_point(mission, design, traces, exact)
