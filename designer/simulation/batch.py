"""The batched closed loop: many random runs at once, keeping only what their checks read.

:func:`traces` simulates the seeds of one batch together and returns, per run, V and the GPS flag
at every plant step and the real position (the signals designer.prove.validation.validate_run
reads), never the estimates, the measurements or the reference per run. The batch's size is chosen
from a memory budget (:func:`batch_size`), so a campaign of 10⁶ runs holds one batch at a time.

The digital loop of the paper's ideal agent (``simulation.loop: digital`` without ``vehicle:``)
is stepped here with the runs on the LAST axis, ``(n, K)``, where a 3 × 3 matrix product costs
no more than an addition (with the runs first, numpy's small products are the loop's bottleneck).
Its equations are those of designer.simulation.loop, sampled in the same way: at each sample
``t_k`` the flag from the true position, ``v_r = k1 e1 + ḡ sgn(e1)`` (0 without GPS) and
``u = c_k − A x̂ − k2 e2 − v_r`` with the chord feed-forward ``c_k``, held until the next sample.
Under held inputs one RK4 step of ``ẋ = A x + w`` (``w`` constant over the step) is the linear map

    x ← P x + Q w,   P = I + B + B²/2 + B³/6 + B⁴/24,   Q = dt (I + B/2 + B²/6 + B³/24),   B = dt A

(expand the four stages), applied here once per step to plant (``w = u + g``) and observer
(``w = u + v_r``): the same numbers as the stage-by-stage RK4 of the single run up to rounding
(about 1e-15 relative per step; tests/test_batch.py compares them run by run).

The observer does not read the true state, so x̂ and its drive are computed once for the batch
(:func:`estimates`), and the drive of the plant without GPS, ``Q (u + v_r) + Q g``, for every
step at once. What is left step by step is ``x ← P x + drive − Q v_r``, with ``v_r`` nonzero only
for the runs with GPS: the loop runs ahead with every run's GPS flag held, and computes the flags
of a stretch of steps together (:func:`_run_ahead`), block by block of steps (:data:`TIME_BLOCK`):
the drives, states, flags and V of a block are computed while its states are in the cache.

The continuous loop and the lagged vehicle (whose saturation is not linear) are simulated by
designer.simulation.loop.simulate itself, vectorised across the batch in the same way.

Every run draws its disturbance from its own generator ``(seed, 0)`` through
designer.simulation.processes.sample, as the single run does, so its numbers do not depend on the
batch it is in.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy._core import multiarray

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.simulation.loop import check_finite, checked_steps, chords, simulate
from designer.simulation.processes import sample

#: Bytes one batch may hold (its draws, V, the GPS flag and the positions of its runs, and the
#: checks' work arrays); the batch size follows from it (:func:`batch_size`). A batch's own work
#: (x̂, the reference, the path samples' candidate steps) is shared by its runs: 2741 runs of
#: paper.yaml spend half as much on it per run as 1371 do (about 0.5 s a batch).
BATCH_MEMORY = 2**30
#: Most runs in one batch: beyond a few thousand, numpy's arrays leave the cache and a bigger
#: batch is no faster.
MOST_RUNS = 4096


@dataclass(frozen=True)
class Traces:
    """What the run checks read of ``K`` simulated runs.

    Time first and runs last, as the loop computes them (step by step for all runs; the positions
    at a set of steps are one gather):

    t : ndarray, shape (N+1,), s
    V : ndarray, shape (N+1, K), the Lyapunov function ½‖e1‖² + ½‖e2‖², m²
    gps : ndarray of bool, shape (N+1, K), whether the true position is in X_a
    position : ndarray, shape (N+1, p, K), m, the true position (of the digital loop, a view of
        its states)
    seeds : tuple of int, one per run
    """

    t: np.ndarray
    V: np.ndarray
    gps: np.ndarray
    position: np.ndarray
    seeds: tuple[int, ...]


def bytes_per_run(mission: Mission, steps: int) -> float:
    """Bytes :func:`traces` and the checks hold per run of ``steps`` plant steps: the states,
    which first hold the draws (8 n a step; the position is a view of them), V (8), the flag (1)
    and the checks' work arrays (about 24 a step, estimated: they work in blocks of steps or
    runs, but for the flags' switches and the stays' rows)."""
    n, p = mission.n, mission.p
    # simulate() keeps x and x̂ too, V and the flag runs first, and the position and V, flag are copied
    fallback = 16 * n + 8 * p + 9 if _fallback(mission) else 0
    return float(steps + 1) * (8 * n + 8 + 1 + 24 + fallback)


def batch_size(mission: Mission, steps: int, budget: float = BATCH_MEMORY) -> int:
    """Runs per batch: as many as ``budget`` bytes hold, between 1 and :data:`MOST_RUNS`."""
    return int(max(1, min(MOST_RUNS, budget // bytes_per_run(mission, steps))))


def _fallback(mission: Mission) -> bool:
    """Whether the batch is simulated by designer.simulation.loop.simulate (the continuous loop and
    the lagged vehicle) rather than by the linear-map loop of this module."""
    return mission.simulation.loop != "digital" or mission.vehicle is not None


#: glibc's mallopt parameters: the size from which a block is mapped afresh from the kernel, and
#: the free memory at the heap's top past which it is given back.
M_MMAP_THRESHOLD, M_TRIM_THRESHOLD = -3, -1
#: Largest block glibc lets come from its heap (its own ceiling for M_MMAP_THRESHOLD on 64 bits).
HEAP_BLOCKS = 32 * 2**20


@functools.lru_cache(maxsize=1)
def keep_freed_memory() -> bool:
    """Let this process reuse the memory of the loop's and the checks' work arrays (a few MB each,
    freed and allocated again at every block of steps) instead of mapping them afresh; once per
    process, True when glibc took the settings.

    Dask's worker processes start with MALLOC_TRIM_THRESHOLD_=65536, which also pins glibc's
    threshold for mapping a block at 128 kB: every work array was mapped, page-faulted in and
    unmapped again, and the kernel's zeroing of those pages cost more CPU than the loop's
    arithmetic (1.7 ms of system time a run of paper.yaml in a batch of 2741, 0.5 with glibc's
    blocks kept). numpy's transparent huge pages for large arrays are turned off too: the
    kernel's compaction for them cost another 0.3 ms a run (0.2–0.3 left), more than they save.
    The memory held stays that of one batch: the arrays above HEAP_BLOCKS are still mapped and
    given back, and the work arrays are the same sizes batch after batch."""
    hugepage = getattr(multiarray, "_set_madvise_hugepage", None)  # numpy's switch, where it has one
    if hugepage is not None:
        hugepage(False)
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (AttributeError, OSError, TypeError):  # not glibc: its own allocator's defaults
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, HEAP_BLOCKS)) and bool(mallopt(M_TRIM_THRESHOLD, BATCH_MEMORY))


def traces(mission: Mission, design: Design, seeds: Sequence[int]) -> Traces:
    """Simulate the runs ``seeds`` under the mission's disturbance process ("random") together.

    Returns
    -------
    Traces of the runs, in the order of ``seeds``

    Raises
    ------
    MissionError
        When the simulation has too many steps or diverges (as designer.simulation.loop.simulate).
    """
    seeds = tuple(int(s) for s in seeds)
    keep_freed_memory()
    if _fallback(mission):
        run = simulate(mission, design, seeds, disturbance="random")
        position = np.ascontiguousarray(run.x[:, :, : mission.p].transpose(1, 2, 0))
        return Traces(run.t, np.ascontiguousarray(run.V.T), np.ascontiguousarray(run.gps.T), position, run.seeds)
    steps = checked_steps(mission, design, 1, record=False)
    t = np.arange(steps + 1) * mission.simulation.dt
    V, gps, position = _digital(mission, design, seeds, steps, t)
    check_finite(mission, t, V.T)
    return Traces(t, V, gps, position, seeds)


#: Runs whose draws are made together before they are put in step order (their block of the
#: transposition fits the cache, where writing one run at a time across all steps would not).
DRAW_GROUP = 64


def draws(mission: Mission, seeds: tuple[int, ...], steps: int, out: np.ndarray | None = None) -> np.ndarray:
    """The disturbance of every step of every run, shape (steps, n, K), each run from its own
    generator ``(seed, 0)`` (designer.simulation.processes.sample, as the single run draws it),
    written into ``out`` when given."""
    d, n = mission.disturbance, mission.n
    out = np.empty((steps, n, len(seeds))) if out is None else out
    group = np.empty((min(DRAW_GROUP, len(seeds)), steps, n))
    for start in range(0, len(seeds), DRAW_GROUP):
        size = min(DRAW_GROUP, len(seeds) - start)
        for i in range(size):
            sample(d.process, d.low, d.high, n, steps, mission.simulation.dt,
                   np.random.default_rng([seeds[start + i], 0]), out=group[i])
        out[:, :, start : start + size] = group[:size].transpose(1, 2, 0)
    return out


def rk4_maps(A: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Q)`` with one RK4 step of ``ẋ = A x + w`` under a held ``w`` equal to ``P x + Q w``.

    A : ndarray, shape (n, n), 1/s; dt : float, s
    """
    n = A.shape[0]
    B, eye = dt * A, np.eye(n)
    B2 = B @ B
    B3 = B2 @ B
    return eye + B + B2 / 2.0 + B3 / 6.0 + B3 @ B / 24.0, dt * (eye + B / 2.0 + B2 / 6.0 + B3 / 24.0)


def estimates(mission: Mission, design: Design, t: np.ndarray, chord: np.ndarray,
              P: np.ndarray, Q: np.ndarray, xd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The digital loop's estimate x̂ at every step, shape (N+1, n), and the held observer drive
    ``Q (u + v_r)`` of every step, shape (N, n): the same for every run. (With held inputs
    ``u + v_r = c_k − A x̂ − k2 (x̂ − x̄_d)``: the observer's input does not depend on the true
    state, so neither the disturbance nor the GPS flag moves x̂.)

    xd : the reference at ``t`` (computed here when not given), shape (N+1, n)

    Each step is an affine map of ``z_k = [x̂_k; h_{k−1}]`` (``h`` the held drive): at a sample
    ``h_k = Q (c − A x̂_k − k2 (x̂_k − x̄_d,k))``, between samples ``h_k = h_{k−1}``, and
    ``x̂_{k+1} = P x̂_k + h_k``; their compositions from step 0 come from a prefix scan
    (:func:`compose`) instead of a step-by-step loop (the same numbers to rounding).
    """
    A, k2 = np.array(mission.A, float), np.array(mission.k2, float)
    every, steps, n = mission.simulation.substeps, t.size - 1, mission.n
    xd = reference(design, mission.path, t)[0] if xd is None else xd
    G, eye = Q @ (A + k2), np.eye(n)
    F, f = np.zeros((steps, 2 * n, 2 * n)), np.zeros((steps, 2 * n))
    sample = np.arange(steps) % every == 0
    F[sample, :n, :n], F[sample, n:, :n] = P - G, -G
    F[~sample, :n, :n], F[~sample, :n, n:], F[~sample, n:, n:] = P, eye, eye
    held = (chord[np.arange(steps)[sample] // every] + xd[:steps][sample] @ k2.T) @ Q.T  # Q (c + k2 x̄_d)
    f[sample, :n], f[sample, n:] = held, held
    M, m = compose(F, f)
    z = M[:, :, :n] @ np.asarray(mission.x_hat0, float) + m  # h_{−1} does not matter: step 0 is a sample
    return np.vstack([np.asarray(mission.x_hat0, float)[None], z[:, :n]]), z[:, n:]


def compose(F: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The affine maps ``z ↦ M_k z + m_k`` of steps 0 to k, from those of each step
    ``z_{k+1} = F_k z_k + f_k`` (shapes (N, d, d), (N, d)): a Hillis–Steele prefix scan, each
    pass composing every map with the one ``2^i`` steps earlier (log₂ N passes of products)."""
    M, m = F.copy(), f.copy()
    span = 1
    while span < M.shape[0]:
        M_new = M[span:] @ M[:-span]
        m_new = (M[span:] @ m[:-span, :, None])[:, :, 0] + m[span:]
        M[span:], m[span:] = M_new, m_new
        span *= 2
    return M, m


#: Most plant steps the loop runs ahead with the GPS flags held (module docstring); after a flag
#: changed it runs ahead one step and doubles the stretch with each stretch that held.
AHEAD = 64
#: Plant steps whose drives, states, flags and V are computed one after the other before the next
#: steps' (their work arrays stay in the cache between these passes: each pass over the whole
#: batch's states would read them from memory again).
TIME_BLOCK = 64


def _digital(mission: Mission, design: Design, seeds: tuple[int, ...], steps: int,
             t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """V, the GPS flag and the position of the digital loop's runs (module docstring), with the
    runs on the last axis of the state: ``x ← P x + Q (u + g)`` with ``u + v_r`` from
    :func:`estimates` and the seed's ``v_r = k1 e1 + ḡ sgn(e1)`` held from each sample.

    The states of every step are kept in one array, shape (N+1, n, K), which first holds the
    draws; block by block of :data:`TIME_BLOCK` steps they become the drives
    ``Q (u + v_r) + Q g`` of the runs without GPS, then the states (:func:`_run_ahead`), whose V
    is computed while they are in the cache. The position returned is a view of the states."""
    K, n, p = len(seeds), mission.n, mission.p
    P, Q = rk4_maps(np.array(mission.A, float), mission.simulation.dt)
    xd = reference(design, mission.path, t)[0]
    xh, drive_h = estimates(mission, design, t, chords(mission, design, t), P, Q, xd)
    x = np.empty((steps + 1, n, K))
    draws(mission, seeds, steps, out=x[1:])
    x[0] = np.asarray(mission.x0, float)[:, None]
    gps = np.empty((steps + 1, K), bool)
    gps[0] = mission.gps.contains(x[0, :p].T)
    e2 = xh - xd
    e2_sq = (e2 * e2).sum(axis=1)
    V = np.empty((steps + 1, K))
    # Q v_r = [Q k1, ḡ Q] [e1; sgn e1]: one product of the stacked error and its sign.
    gains = np.hstack([Q @ np.array(mission.k1, float), rates(mission).gbar * Q])
    state = (1, gps[0], np.zeros((n, K)))  # run ahead one step first, no flag held on, v_r = 0
    for lo in range(0, steps, TIME_BLOCK):
        hi = min(steps, lo + TIME_BLOCK)
        block = x[1 + lo : 1 + hi]  # x[k+1] ← Q (u + v_r)_k + Q g_k: the drive without GPS
        np.add(np.matmul(Q, block), drive_h[lo:hi, :, None], out=block)
        state = _run_ahead(mission, x, xh, gps, lo, hi, state, P, gains)
        _energy(x, xh, e2_sq, V, lo, hi)
    _energy(x, xh, e2_sq, V, steps, steps + 1)
    return V, gps, x[:, :p]


def _energy(x: np.ndarray, xh: np.ndarray, e2_sq: np.ndarray, V: np.ndarray, lo: int, hi: int) -> None:
    """``V[lo:hi] = ½ (‖x − x̂‖² + ‖e2‖²)`` of the steps ``lo`` to ``hi − 1`` (runs last)."""
    e1 = x[lo:hi] - xh[lo:hi, :, None]
    np.multiply(e1, e1, out=e1)
    sq = V[lo:hi]
    np.copyto(sq, e1[:, 0])
    for c in range(1, e1.shape[1]):  # the squares summed in order, as a sum over their axis adds them
        sq += e1[:, c]
    sq += e2_sq[lo:hi, None]
    sq *= 0.5


def _run_ahead(mission: Mission, x: np.ndarray, xh: np.ndarray, gps: np.ndarray, k: int, stop: int,
               state: tuple, P: np.ndarray, gains: np.ndarray) -> tuple:
    """Step the runs in place from step ``k`` to ``stop``, ``x[j+1] ← P x[j] + x[j+1] − Q v_r``
    (``x[j+1]`` holding the drive without GPS), and write those steps' GPS flags into ``gps``
    (shape (N+1, K)). ``state`` is ``(ahead, flags held, Q v_r held)`` where the last call left
    them; returned for the next.

    Each run's flag changes at a few steps of the mission, so the loop runs up to :data:`AHEAD`
    steps at a time with every run's flag held at its value at the last sample, then computes the
    flags of those steps together; from the first sample whose flags differ from those held it
    runs again, from the drives it saved."""
    every, p = mission.simulation.substeps, mission.p
    ahead, on, held = state
    while k < stop:
        end = min(stop, k + ahead)
        saved = x[k + 1 : end + 1].copy()
        held = _stretch(x, xh, k, end, every, on, held, P, gains)
        flags = mission.gps.contains(x[k + 1 : end + 1, :p].transpose(0, 2, 1))  # shape (end − k, K)
        steps_ahead = np.arange(k + 1, end + 1)
        changed = np.nonzero(((flags != on).any(axis=1)) & (steps_ahead % every == 0))[0]
        if not changed.size:
            gps[k + 1 : end + 1] = flags
            k, ahead = end, min(2 * ahead, AHEAD)
            continue
        first = int(changed[0])  # the sample k + 1 + first: its state is right, the later are not
        gps[k + 1 : k + 2 + first] = flags[: first + 1]
        x[k + 2 + first : end + 1] = saved[first + 1 :]
        k, ahead, on = k + 1 + first, 1, flags[first]  # a sample: the next stretch computes v_r afresh
    return ahead, on, held


def _stretch(x: np.ndarray, xh: np.ndarray, k: int, end: int, every: int, on: np.ndarray,
             held: np.ndarray, P: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """Steps ``k`` to ``end − 1`` in place with the GPS flags ``on`` (shape (K,)) held; returns the
    held ``Q v_r`` after them. Without GPS for any run a step is one product and one sum (v_r = 0)."""
    n = x.shape[1]
    if not on.any():
        for j in range(k, end):
            x[j + 1] += P @ x[j]
        return np.zeros_like(held)
    error = np.empty((2 * n, x.shape[2]))  # [e1; sgn e1], the runs without GPS zeroed
    mask = None if on.all() else on
    for j in range(k, end):
        if j % every == 0:  # a sample: compute and hold v_r
            np.subtract(x[j], xh[j][:, None], out=error[:n])
            np.sign(error[:n], out=error[n:])
            if mask is not None:
                error *= mask
            held = gains @ error
        x[j + 1] -= held
        x[j + 1] += P @ x[j]
    return held
