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
(about 1e-15 relative per step; tests/test_batch.py compares them run by run). The continuous
loop and the lagged vehicle (whose saturation is not linear) are simulated by
designer.simulation.loop.simulate itself, vectorised across the batch in the same way.

Every run draws its disturbance from its own generator ``(seed, 0)`` through
designer.simulation.processes.sample, as the single run does, so its numbers do not depend on the
batch it is in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.simulation.loop import check_finite, checked_steps, chords, simulate
from designer.simulation.processes import sample

#: Bytes one batch may hold (its draws, V, the GPS flag and the positions of its runs, and the
#: checks' work arrays); the batch size follows from it (:func:`batch_size`).
BATCH_MEMORY = 512 * 2**20
#: Most runs in one batch: beyond a few thousand, numpy's arrays leave the cache and a bigger
#: batch is no faster.
MOST_RUNS = 4096


@dataclass(frozen=True)
class Traces:
    """What the run checks read of ``K`` simulated runs.

    t : ndarray, shape (N+1,), s
    V : ndarray, shape (K, N+1), the Lyapunov function ½‖e1‖² + ½‖e2‖², m²
    gps : ndarray of bool, shape (K, N+1), whether the true position is in X_a
    position : ndarray, shape (N+1, p, K), m, the true position (time first, so that the
        positions at a set of steps are one gather; runs last, as the loop holds them)
    seeds : tuple of int, one per run
    """

    t: np.ndarray
    V: np.ndarray
    gps: np.ndarray
    position: np.ndarray
    seeds: tuple[int, ...]


def bytes_per_run(mission: Mission, steps: int) -> float:
    """Bytes :func:`traces` and the checks hold per run of ``steps`` plant steps: the draws
    (8 n a step), V (8), the flag (1), the position (8 p) and the checks' work arrays (about
    24 a step: the excess over the certified bound and a mask, estimated; a batch of 1089 runs of
    paper.yaml peaked at 517 MiB resident with the interpreter's 150 MiB)."""
    n, p = mission.n, mission.p
    fallback = 16 * n if _fallback(mission) else 0  # simulate() keeps x and x̂ too
    return float(steps + 1) * (8 * n + 8 + 1 + 8 * p + 24 + fallback)


def batch_size(mission: Mission, steps: int, budget: float = BATCH_MEMORY) -> int:
    """Runs per batch: as many as ``budget`` bytes hold, between 1 and :data:`MOST_RUNS`."""
    return int(max(1, min(MOST_RUNS, budget // bytes_per_run(mission, steps))))


def _fallback(mission: Mission) -> bool:
    """Whether the batch is simulated by designer.simulation.loop.simulate (the continuous loop and
    the lagged vehicle) rather than by the linear-map loop of this module."""
    return mission.simulation.loop != "digital" or mission.vehicle is not None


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
    if _fallback(mission):
        run = simulate(mission, design, seeds, disturbance="random")
        position = np.ascontiguousarray(run.x[:, :, : mission.p].transpose(1, 2, 0))
        return Traces(run.t, run.V, run.gps, position, run.seeds)
    steps = checked_steps(mission, design, 1, record=False)
    t = np.arange(steps + 1) * mission.simulation.dt
    V, gps, position = _digital(mission, design, seeds, steps, t)
    check_finite(mission, t, V)
    return Traces(t, V, gps, position, seeds)


#: Runs whose draws are made together before they are put in step order (their block of the
#: transposition fits the cache, where writing one run at a time across all steps would not).
DRAW_GROUP = 64


def draws(mission: Mission, seeds: tuple[int, ...], steps: int) -> np.ndarray:
    """The disturbance of every step of every run, shape (steps, n, K), each run from its own
    generator ``(seed, 0)`` (designer.simulation.processes.sample, as the single run draws it)."""
    d, n = mission.disturbance, mission.n
    out = np.empty((steps, n, len(seeds)))
    for start in range(0, len(seeds), DRAW_GROUP):
        group = seeds[start : start + DRAW_GROUP]
        out[:, :, start : start + len(group)] = np.stack([
            sample(d.process, d.low, d.high, n, steps, mission.simulation.dt, np.random.default_rng([s, 0]))
            for s in group]).transpose(1, 2, 0)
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
              P: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The digital loop's estimate x̂ at every step, shape (N+1, n), and the held observer drive
    ``Q (u + v_r)`` of every step, shape (N, n): the same for every run. (With held inputs
    ``u + v_r = c_k − A x̂ − k2 (x̂ − x̄_d)``: the observer's input does not depend on the true
    state, so neither the disturbance nor the GPS flag moves x̂.)"""
    A, k2 = np.array(mission.A, float), np.array(mission.k2, float)
    every, steps = mission.simulation.substeps, t.size - 1
    xd = reference(design, mission.path, t)[0]
    xh = np.empty((steps + 1, mission.n))
    drive = np.empty((steps, mission.n))
    xh[0] = mission.x_hat0
    for k in range(steps):
        if k % every == 0:
            held = Q @ (chord[k // every] - A @ xh[k] - k2 @ (xh[k] - xd[k]))
        drive[k] = held
        xh[k + 1] = P @ xh[k] + held
    return xh, drive


def _digital(mission: Mission, design: Design, seeds: tuple[int, ...], steps: int,
             t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """V, the GPS flag and the position of the digital loop's runs (module docstring), with the
    runs on the last axis of the state: ``x ← P x + Q (u + g)`` with ``u + v_r`` from
    :func:`estimates` and the seed's ``v_r = k1 e1 + ḡ sgn(e1)`` held from each sample."""
    K, p = len(seeds), mission.p
    k1 = np.array(mission.k1, float)
    P, Q = rk4_maps(np.array(mission.A, float), mission.simulation.dt)
    gbar, region, every = rates(mission).gbar, mission.gps, mission.simulation.substeps
    xh, drive_h = estimates(mission, design, t, chords(mission, design, t), P, Q)
    e2 = xh - reference(design, mission.path, t)[0]
    e2_sq = (e2 * e2).sum(axis=1)
    g = draws(mission, seeds, steps)
    x = np.repeat(np.asarray(mission.x0, float)[:, None], K, axis=1)
    V, gps = np.empty((K, steps + 1)), np.empty((K, steps + 1), bool)
    position = np.empty((steps + 1, p, K))
    for k in range(steps + 1):
        on = region.contains(x[:p].T)
        e1 = x - xh[k][:, None]
        V[:, k] = 0.5 * ((e1 * e1).sum(axis=0) + e2_sq[k])
        gps[:, k] = on
        position[k] = x[:p]
        if k == steps:
            break
        if k % every == 0:  # a sample: read GPS, compute and hold v_r and u
            drive = drive_h[k][:, None] - Q @ (on * (k1 @ e1 + gbar * np.sign(e1)))
        x = P @ x + (drive + Q @ g[k])  # Q (u + g) = Q (u + v_r) − Q v_r + Q g
    return V, gps, position
