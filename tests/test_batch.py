"""The batched closed loop (designer/simulation/batch.py) against the single run, run by run."""

from __future__ import annotations

import platform

import numpy as np
import pytest

from designer.planning.heuristic import heuristic_design
from designer.simulation.batch import (
    BATCH_MEMORY, MOST_RUNS, batch_size, bytes_per_run, compose, draws, estimates, keep_freed_memory, rk4_maps, traces,
)
from designer.simulation.loop import chords, simulate
from designer.simulation.processes import PROCESSES, sample
from factories import mission

SEEDS = [0, 3, 11]
#: Agreement of the batched loop with the single run: V in m², positions in m.
CLOSE = 1e-12


def _agree(m, seeds=SEEDS):
    """The batched traces of ``seeds`` against the single run (simulate) of each seed alone."""
    d = heuristic_design(m)
    batch = traces(m, d, seeds)
    assert batch.seeds == tuple(seeds)
    for i, seed in enumerate(seeds):
        one = simulate(m, d, [seed])
        np.testing.assert_array_equal(batch.t, one.t)
        np.testing.assert_allclose(batch.V[:, i], one.V[0], rtol=0, atol=CLOSE)
        np.testing.assert_array_equal(batch.gps[:, i], one.gps[0])
        np.testing.assert_allclose(batch.position[:, :, i], one.x[0, :, : m.p], rtol=0, atol=CLOSE)
    return batch


@pytest.mark.parametrize("process", PROCESSES)
def test_the_batched_loop_equals_the_single_run_under_every_process(process):
    # The paper's digital loop (one plant step a sample) under each process kind; validate's
    # default, the mixture, at the paper's own 1 ms, the others at 2 ms to keep the test short.
    dt = 0.001 if process == "mixture" else 0.002
    _agree(mission(disturbance__process=process, simulation__dt=dt, simulation__control_rate=1 / dt, simulation__settle=0.2))


def test_the_batched_loop_holds_the_inputs_over_a_control_period():
    # 10 plant steps a sample: u and v_r held, the chord feed-forward of each period.
    _agree(mission(simulation__control_rate=100.0, disturbance__process="ou"))


def test_the_batched_loop_with_a_full_drift_matrix():
    # A not diagonal: the RK4 maps P and Q are full matrices.
    A = [[0.5, 0.2, 0.0], [-0.1, 0.3, 0.05], [0.0, 0.1, 0.4]]
    _agree(mission(dynamics__A=A, simulation__control_rate=200.0, disturbance__process="piecewise"))


def test_the_lagged_vehicle_and_the_continuous_loop_are_batched_bit_for_bit():
    # Their batches run designer.simulation.loop itself: the same numbers exactly.
    for m in (mission(vehicle={"velocity_lag": 0.05, "a_max": 100.0}, disturbance__process="mixture", simulation__settle=0.1),
              mission(simulation__loop="continuous", simulation__dt=0.002, disturbance__process="constant")):
        d = heuristic_design(m)
        batch, one = traces(m, d, [5, 6]), simulate(m, d, [6])
        np.testing.assert_array_equal(batch.V[:, 1], one.V[0])
        np.testing.assert_array_equal(batch.position[:, :, 1], one.x[0, :, : m.p])


def test_a_run_does_not_depend_on_its_batch():
    m = mission(disturbance__process="mixture", simulation__dt=0.005)
    d = heuristic_design(m)
    alone, together = traces(m, d, [7]), traces(m, d, [2, 7, 9])
    np.testing.assert_array_equal(alone.V[:, 0], together.V[:, 1])
    np.testing.assert_array_equal(alone.position[:, :, 0], together.position[:, :, 1])


def test_running_ahead_with_the_flags_held_changes_no_number(monkeypatch):
    # The loop runs up to AHEAD steps with the GPS flags held and steps back to the first sample
    # where one changed: the numbers are those of stepping one step at a time, exactly, also with
    # the inputs held over several steps (a flag changing between samples is no change).
    from designer.simulation import batch

    for m in (mission(disturbance__process="mixture", simulation__dt=0.002, simulation__control_rate=500.0),
              mission(disturbance__process="ou", simulation__dt=0.002, simulation__control_rate=125.0)):
        d, seeds = heuristic_design(m), list(range(12))
        ahead = traces(m, d, seeds)
        monkeypatch.setattr(batch, "AHEAD", 1)
        one = traces(m, d, seeds)
        monkeypatch.undo()
        assert np.count_nonzero(np.diff(one.gps, axis=0)) > len(seeds)  # flags change in every run
        np.testing.assert_array_equal(ahead.V, one.V)
        np.testing.assert_array_equal(ahead.gps, one.gps)
        np.testing.assert_array_equal(ahead.position, one.position)


def test_rk4_maps_are_one_rk4_step_of_the_held_linear_system():
    rng = np.random.default_rng(4)
    A, dt = rng.normal(size=(4, 4)), 0.03
    x, w = rng.normal(size=4), rng.normal(size=4)
    f = lambda y: A @ y + w  # noqa: E731
    a1 = f(x)
    a2 = f(x + 0.5 * dt * a1)
    a3 = f(x + 0.5 * dt * a2)
    a4 = f(x + dt * a3)
    P, Q = rk4_maps(A, dt)
    np.testing.assert_allclose(P @ x + Q @ w, x + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4), rtol=1e-14, atol=1e-15)


def test_the_estimate_is_the_same_for_every_run():
    # x̂ moves with the reference alone: the single run's x̂ of any seed is it.
    m = mission(simulation__control_rate=250.0, disturbance__process="white", simulation__dt=0.002)
    d = heuristic_design(m)
    run = simulate(m, d, [1, 8])
    P, Q = rk4_maps(np.array(m.A, float), m.simulation.dt)
    xh, drive = estimates(m, d, run.t, chords(m, d, run.t), P, Q)
    assert drive.shape == (run.t.size - 1, m.n)
    for r in range(2):
        np.testing.assert_allclose(xh, run.x_hat[r], rtol=0, atol=CLOSE)


def test_compose_is_the_maps_applied_one_after_the_other():
    # The prefix scan against applying each step's affine map in turn, over lengths around powers of 2.
    rng = np.random.default_rng(9)
    for steps in (1, 2, 7, 64, 65, 300):
        F, f = rng.normal(scale=0.5, size=(steps, 4, 4)), rng.normal(size=(steps, 4))
        M, m = compose(F, f)
        z0 = rng.normal(size=4)
        z = z0
        for k in range(steps):
            z = F[k] @ z + f[k]
            np.testing.assert_allclose(M[k] @ z0 + m[k], z, rtol=1e-12, atol=1e-12)


def test_the_draws_are_each_seeds_own_process_in_step_order():
    m = mission(disturbance__process="mixture")
    d, steps = m.disturbance, 50
    seeds = tuple(range(70))  # more than one group of draws
    g = draws(m, seeds, steps)
    assert g.shape == (steps, m.n, len(seeds))
    into = np.empty((steps + 1, m.n, len(seeds)))[1:]  # the loop's state array, its first step left out
    assert draws(m, seeds, steps, out=into) is into
    np.testing.assert_array_equal(into, g)
    for i in (0, 63, 64, 69):
        one = sample(d.process, d.low, d.high, m.n, steps, m.simulation.dt, np.random.default_rng([seeds[i], 0]))
        np.testing.assert_array_equal(g[:, :, i], one)
    assert g.min() >= d.low and g.max() <= d.high


def test_the_batch_size_follows_the_memory_budget():
    m = mission()
    for steps in (10, 6751, 1_000_000):
        k = batch_size(m, steps)
        assert 1 <= k <= MOST_RUNS
        assert k == MOST_RUNS or (k * bytes_per_run(m, steps) <= BATCH_MEMORY < (k + 1) * bytes_per_run(m, steps)) or k == 1
    assert batch_size(m, 6751, budget=2 * bytes_per_run(m, 6751)) == 2
    assert batch_size(m, 10**9) == 1  # never 0, however long the run
    lagged = mission(vehicle={"velocity_lag": 0.05, "a_max": 100.0})
    assert bytes_per_run(lagged, 100) > bytes_per_run(m, 100)  # the fallback keeps x and x̂ too


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="the settings are glibc's")
def test_a_batch_keeps_its_freed_work_arrays_for_the_next_block():
    # Under Dask's MALLOC_TRIM_THRESHOLD_ every work array of the loop was mapped and unmapped
    # again: after a batch glibc keeps blocks up to HEAP_BLOCKS on its heap, and numpy asks for no
    # huge pages (its switch returns the value it had).
    m = mission(simulation__dt=0.01)
    traces(m, heuristic_design(m), [0])
    assert keep_freed_memory() is True
    from numpy._core import multiarray

    assert multiarray._set_madvise_hugepage(False) is False
