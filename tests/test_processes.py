"""Disturbance processes (designer/simulation/processes.py): every sample path stays in the
mission's box (so in the ball ḡ the certificate covers), each process has the statistics it
claims, and white noise is the draws designer always made."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from designer.simulation.processes import COMPONENTS, PROCESSES, VALIDATE_WEIGHTS, Process, ProcessError, choose, for_validation, sample

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False)


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(PROCESSES), a=finite, b=finite, n=st.integers(1, 4), steps=st.integers(1, 400),
       dt=st.floats(1e-4, 0.5), tau=st.floats(1e-3, 1e3), rate=st.floats(1e-3, 1e3), seed=st.integers(0, 2**32 - 1))
def test_every_sample_path_stays_in_the_box_and_so_in_the_ball(kind, a, b, n, steps, dt, tau, rate, seed):
    low, high = min(a, b), max(a, b)
    g = sample(Process(kind, tau, rate), low, high, n, steps, dt, np.random.default_rng([seed, 0]))
    assert g.shape == (steps, n) and np.all(np.isfinite(g))
    assert np.all(g >= low) and np.all(g <= high)
    # ‖g‖ ≤ ḡ = √n·max(|low|, |high|), the derived ḡ of designer.mission.readers (scaled by
    # max(|low|, |high|) first, so that squaring tiny entries cannot underflow)
    scale = max(abs(low), abs(high)) or 1.0
    assert np.all(np.linalg.norm(g / scale, axis=1) <= math.sqrt(n) * (1 + 1e-12))


def test_white_is_the_uniform_draw_designer_always_made():
    rng = lambda: np.random.default_rng([7, 0])  # noqa: E731
    assert np.array_equal(sample(Process("white"), 0.0, 0.06, 3, 500, 1e-3, rng()), rng().uniform(0.0, 0.06, (500, 3)))


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(PROCESSES), a=finite, b=finite, n=st.integers(1, 4), steps=st.integers(1, 300),
       seed=st.integers(0, 2**32 - 1))
def test_a_sample_written_into_a_buffer_is_the_sample(kind, a, b, n, steps, seed):
    # The batched loop has every run write into its slot of one array: the numbers must not change.
    low, high, process = min(a, b), max(a, b), Process(kind, 0.01, 50.0)
    buf = np.full((steps, n), np.nan)
    got = sample(process, low, high, n, steps, 1e-3, np.random.default_rng([seed, 0]), out=buf)
    assert got is buf
    np.testing.assert_array_equal(buf, sample(process, low, high, n, steps, 1e-3, np.random.default_rng([seed, 0])))
    if kind == "white":  # numpy's own uniform draw, from the same generator
        np.testing.assert_array_equal(buf, np.random.default_rng([seed, 0]).uniform(low, high, (steps, n)))


@pytest.mark.parametrize("weights", [VALIDATE_WEIGHTS, (("ou", 1.0),), (("white", 0.5), ("piecewise", 0.5)),
                                     (("constant", 1 / 3), ("ou", 0.0), ("white", 2 / 3))])
def test_the_mixture_chooses_its_component_as_numpy_choice_does(weights):
    # The same component from the same generator as rng.choice(len, p=weights), and the generator
    # left where choice leaves it (the component's draws that follow are the same).
    process = Process("mixture", weights=weights)
    p = np.array([w for _, w in weights])
    for seed in range(300):
        mine, theirs = np.random.default_rng([seed, 0]), np.random.default_rng([seed, 0])
        assert choose(process, mine) == theirs.choice(len(weights), p=p / p.sum())
        assert mine.random() == theirs.random()


def test_constant_holds_one_uniform_draw():
    g = sample(Process("constant"), -1.0, 2.0, 3, 100, 1e-3, np.random.default_rng(1))
    assert np.array_equal(g, np.tile(np.random.default_rng(1).uniform(-1.0, 2.0, 3), (100, 1)))


def test_ou_is_uniform_in_the_box_with_the_autocorrelation_of_its_time():
    tau, dt = 0.05, 1e-3
    g = sample(Process("ou", correlation_time=tau), 0.0, 1.0, 1, 400_000, dt, np.random.default_rng(3))[:, 0]
    # The bounded map Φ(z) of a stationary N(0,1) is uniform: mean 1/2, variance 1/12.
    assert abs(g.mean() - 0.5) < 0.01 and abs(g.var() - 1 / 12) < 0.005
    # Back through Φ⁻¹ the lag-τ/dt autocorrelation of an OU process is e^{-1}.
    from scipy.special import ndtri

    z = ndtri(g)
    lag = int(round(tau / dt))
    assert abs(np.corrcoef(z[:-lag], z[lag:])[0, 1] - math.exp(-1)) < 0.02


def test_piecewise_switches_at_the_poisson_rate():
    rate, dt, steps = 20.0, 1e-3, 200_000  # 200 s: about 4000 switches
    g = sample(Process("piecewise", switch_rate=rate), 0.0, 1.0, 2, steps, dt, np.random.default_rng(4))
    switches = int(np.count_nonzero(np.any(np.diff(g, axis=0) != 0, axis=1)))
    expected = rate * steps * dt
    assert abs(switches - expected) < 4 * math.sqrt(expected)  # Poisson: sd √mean
    assert np.all(np.diff(g[:, 0])[np.diff(g[:, 1]) == 0] == 0)  # both components switch together


@pytest.mark.parametrize("rate, steps", [(20.0, 3000), (1.0, 6751), (1e-3, 50), (900.0, 400)])
def test_piecewise_holds_at_each_step_the_draw_of_the_switches_before_it(rate, steps):
    # Against the definition: step k holds level #{switches at or before k·dt}, with the switches
    # and levels drawn from the run's generator as the process draws them (gaps 64 at a time).
    dt, n = 1e-3, 3
    g = sample(Process("piecewise", switch_rate=rate), 0.0, 1.0, n, steps, dt, np.random.default_rng([9, 0]))
    rng, gaps = np.random.default_rng([9, 0]), []
    while sum(map(float, map(np.sum, gaps))) < steps * dt:
        gaps.append(rng.exponential(1.0 / rate, 64))
    instants = np.cumsum(np.concatenate(gaps))
    instants = instants[instants < steps * dt]
    levels = rng.uniform(0.0, 1.0, (instants.size + 1, n))
    want = np.array([levels[np.count_nonzero(instants <= k * dt)] for k in range(steps)])
    np.testing.assert_array_equal(g, want)


def test_mixture_picks_its_components_in_proportion():
    mix = Process("mixture", weights=(("constant", 0.25), ("white", 0.75)))
    kinds = []
    for seed in range(2000):
        g = sample(mix, 0.0, 1.0, 1, 20, 1e-3, np.random.default_rng([seed, 0]))
        kinds.append("constant" if np.all(g == g[0]) else "white")
    share = kinds.count("constant") / len(kinds)
    assert abs(share - 0.25) < 4 * math.sqrt(0.25 * 0.75 / 2000)


@pytest.mark.parametrize("kwargs, message", [
    ({"kind": "pink"}, "process: must be one of white, constant, ou, piecewise, mixture, got 'pink'"),
    ({"kind": "ou", "correlation_time": 0.0}, "correlation_time: must be a finite number > 0, got 0.0"),
    ({"kind": "ou", "correlation_time": float("nan")}, "correlation_time: must be a finite number > 0, got nan"),
    ({"kind": "piecewise", "switch_rate": -1.0}, "switch_rate: must be a finite number > 0, got -1.0"),
    ({"kind": "mixture", "weights": (("ou", 0.5),)}, "weights: must be ≥ 0 and sum to 1, got [0.5]"),
    ({"kind": "mixture", "weights": (("ou", 1.5), ("white", -0.5))}, "weights: must be ≥ 0 and sum to 1, got [1.5, -0.5]"),
    ({"kind": "mixture", "weights": (("mixture", 1.0),)}, "weights: must map distinct processes of "
     f"{', '.join(COMPONENTS)} to probabilities, got ['mixture']"),
])
def test_a_wrong_process_is_refused_naming_its_field(kwargs, message):
    with pytest.raises(ProcessError) as info:
        Process(**kwargs)
    assert str(info.value) == message


def test_validate_simulates_the_override_else_the_named_process_else_the_mixture():
    ou = Process("ou", correlation_time=0.3)
    assert for_validation(ou, named=True) == ou
    assert for_validation(ou, named=False) == Process("mixture", correlation_time=0.3)
    assert for_validation(ou, named=True, override="white") == Process("white", correlation_time=0.3)
    with pytest.raises(ProcessError, match="process: must be one of"):
        for_validation(ou, named=True, override="pink")


def test_a_run_is_simulated_under_the_missions_process():
    # The constant process's run is the run under its one draw held as a signal (designer.simulation.loop).
    from designer.planning.heuristic import heuristic_design
    from designer.simulation.loop import simulate
    from factories import mission

    m = mission(design__kind="heuristic", simulation__dt=0.01, disturbance__process="constant")
    d = heuristic_design(m)
    draw = np.random.default_rng([5, 0]).uniform(m.disturbance.low, m.disturbance.high, m.n)
    run = simulate(m, d, [5])
    held = simulate(m, d, [5], disturbance="signal", signal=draw[None, None, :])
    np.testing.assert_array_equal(run.V, held.V)
    assert not np.array_equal(run.V, simulate(mission(design__kind="heuristic", simulation__dt=0.01), d, [5]).V)


def test_ou_starts_from_its_stationary_law():
    # z[0] ~ N(0, 1), so the first sample of every run is uniform on the box however slow the process
    # (τ = 1000 s: its later samples barely move from the first); Kolmogorov–Smirnov over 4000 runs.
    from scipy.stats import kstest

    first = [sample(Process("ou", correlation_time=1e3), -1.0, 3.0, 2, 3, 1e-3, np.random.default_rng([s, 0]))[0]
             for s in range(2000)]
    u = (np.ravel(first) + 1.0) / 4.0
    assert kstest(u, "uniform").pvalue > 1e-3
