"""Closed-loop simulation (designer/simulation/loop.py) against the Lyapunov bounds of docs/design.md §2 and
independent numerical facts (RK4 order, batching, the sensor model of §6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.planning.heuristic import heuristic_design
from designer.planning.phases import Design, Phase
from designer.planning.trajectory import reference
from designer.simulation.loop import sample_steps, sample_times, simulate
from factories import mission

LA, LU = 5.0, 2.0  # docs/design.md §2, the paper's rates
GBAR = 0.06 * math.sqrt(3)  # docs/design.md §1
C = GBAR**2 / (2 * LU)


def field_eq33(xy):
    """The paper's field, eq. (33) as written in docs/design.md §6."""
    h = np.zeros(len(xy))
    for (x0, y0), I in zip([(-2, 0), (2, 0), (0, 2), (0, -2)], (5, 5, 4, 4)):
        h += I * np.exp(-0.5 * ((xy[:, 0] - x0) ** 2 + (xy[:, 1] - y0) ** 2))
    return h


def false_runs(flags):
    """Index ranges [a, b) where flags is False (independent of designer.prove.validation.stays)."""
    out, k, n = [], 0, len(flags)
    while k < n:
        if not flags[k]:
            a = k
            while k < n and not flags[k]:
                k += 1
            out.append((a, k))
        else:
            k += 1
    return out


@pytest.fixture(scope="module")
def paper():
    m = mission()
    return m, heuristic_design(m)


@pytest.fixture(scope="module")
def one_cycle(paper):
    """The paper's first cycle alone (A, U1, U2, U3): half the cost of a run."""
    m, d = paper
    return m, Design(d.kind, d.phases[:4], d.rest, True)


# --------------------------------------------------------------------------- (a) always with GPS, ḡ = 0


def _straight_design(points, durations, rest=(math.pi / 6,)):
    """A hand-made phase table of straight smoother-step moves through ``points`` (no path segment)."""
    nan = float("nan")
    phases, t = [], 0.0
    for i, (a, b, T) in enumerate(zip(points, points[1:], durations)):
        phases.append(Phase("A" if i % 2 == 0 else "U1", i // 2, t, T, a, b, nan, nan, 0.1, 0.1))
        t += T
    return Design("heuristic", tuple(phases), rest, True)


BIG_GPS = dict(gps__radius=50.0, path__radius=60.0, disturbance__low=0.0, disturbance__high=0.0)


def test_decay_bound_with_gps_everywhere():
    # GPS disk of radius 50 m, path of radius 60 m (the loader forbids a path inside GPS), ḡ = 0, and a
    # reference that wanders inside the disk (up to ~25 m from the centre, at up to ~30 m/s).
    # The continuous loop: its theory (the digital loop's hold adds the floor of designer.prove.certificate).
    m = mission(simulation__loop="continuous", **BIG_GPS)
    assert m.disturbance.gbar == 0.0
    pts = [(0.2, 0.3), (20.0, 5.0), (-5.0, 15.0), (-10.0, -20.0), (3.0, 1.0)]
    run = simulate(m, _straight_design(pts, [1.0, 1.5, 1.0, 0.8]), disturbance="none")
    assert run.gps.all()  # the agent never leaves X_a
    V = run.V[0]
    assert V[0] == pytest.approx(0.5 * (0.02 + (math.pi / 6) ** 2), rel=1e-12)  # V(0) = 0.147
    # With GPS and ḡ = 0: V̇ = e1ᵀ(A − k1)e1 − e2ᵀk2e2 ≤ −5 V (docs/design.md §2)
    assert np.all(V <= V[0] * np.exp(-LA * run.t) + 1e-12)
    # e1 obeys ė1 = (A − k1) e1 = −2.5 e1 exactly: its half-square is V(0)·e^{−5t} (the bound is tight)
    e1 = run.e1[0]
    np.testing.assert_allclose(0.5 * np.sum(e1**2, axis=1), V[0] * np.exp(-LA * run.t), rtol=1e-9)
    # and e2 stays ≈ 0 (e2(0) = 0, ė2 = −k2 e2): the feed-forward ẋ̄_d is exact
    assert np.abs(run.e2[0]).max() < 1e-8


# --------------------------------------------------------------------------- (b) without GPS


@pytest.mark.parametrize("kind", ["random", "worst_e1"])
def test_growth_bound_on_every_stay_without_gps(paper, kind):
    m, d = paper
    run = simulate(m, d, disturbance=kind, record=False)
    t, V = run.t, run.V[0]
    stretches = [(a, b) for a, b in false_runs(run.gps[0]) if t[min(b, t.size - 1)] - t[a] > 1.0]
    assert len(stretches) == 2  # one real stay in X_u per cycle
    checked = 0
    for a, b in false_runs(run.gps[0]):
        b = min(b, t.size - 1)  # V[b] ends the last step taken without GPS
        tau = t[a : b + 1] - t[a]
        bound = (V[a] + C) * np.exp(LU * tau) - C  # eq. (24) from the real V(t_u)
        assert np.all(V[a : b + 1] <= bound * (1 + 1e-10) + 1e-14), (kind, t[a])
        checked += b - a
    assert checked > 3000
    assert V.max() < m.V_u


@pytest.mark.parametrize("a", [0.5, 0.0])
def test_sharp_bound_is_attained_by_the_e1_adversary(a):
    # docs/design.md §2b: with A = a·I and g = ḡ e1/‖e1‖, ‖e1‖ obeys ṙ = a r + ḡ exactly, so the sharp
    # bound r(t) = e^{at} r0 + ḡ (e^{at} − 1)/a (r0 + ḡ t for a = 0) is attained in closed loop.
    from designer.planning.dwell import rates

    m = mission(dynamics__A=a)
    r = rates(m)
    assert r.bound == "sharp" and r.grow == a
    d = heuristic_design(m)
    run = simulate(m, d, disturbance="worst_e1")
    t, norm = run.t, np.linalg.norm(run.e1[0], axis=1)
    stays = [(i, j) for i, j in false_runs(run.gps[0]) if t[min(j, t.size - 1)] - t[i] > 1.0]
    assert stays
    for i, j in stays:
        tau = t[i:j] - t[i]
        r0 = norm[i]
        closed = np.exp(a * tau) * r0 + (GBAR * tau if a == 0 else GBAR * np.expm1(a * tau) / a)
        np.testing.assert_allclose(norm[i:j], closed, rtol=1e-3)
        # and the library's growth of V̄ = ½ r² is that closed form
        np.testing.assert_allclose(np.sqrt(2 * r.growth(0.5 * r0**2, tau)), closed, rtol=1e-12)
        assert norm[j - 1] == pytest.approx(closed[-1], rel=1e-3)


def test_worst_e1_grows_e1_fastest(one_cycle):
    m, d = one_cycle
    runs = {k: simulate(m, d, disturbance=k, record=False) for k in ("worst_e1", "none")}
    # the worst case pushes V higher than no disturbance at all, after the first exit
    assert runs["worst_e1"].V[0].max() > runs["none"].V[0][runs["none"].t > 1.5].max()


# --------------------------------------------------------------------------- (c) RK4 order


@pytest.mark.parametrize("loop", ["continuous", "digital"])
def test_rk4_fourth_order_convergence(loop):
    # Digital: the control rate stays 12.5 Hz (period 0.08 s, a whole number of every dt), so only the
    # plant's integration between samples changes with dt.
    design = _straight_design([(0.2, 0.3), (1.0, 0.5), (1.5, -0.5)], [0.5, 0.5])
    finals = []
    for dt in (0.04, 0.02, 0.01, 0.005):
        m = mission(simulation__dt=dt, simulation__settle=0.0, simulation__loop=loop, simulation__control_rate=12.5, **BIG_GPS)
        run = simulate(m, design, disturbance="none")
        assert run.t[-1] == pytest.approx(1.0, abs=1e-12)
        assert run.gps.all()  # smooth: no switching, no sliding term (ḡ = 0)
        finals.append(np.concatenate([run.x[0, -1], run.x_hat[0, -1]]))
    changes = [np.linalg.norm(b - a) for a, b in zip(finals, finals[1:])]
    ratios = [b / a for a, b in zip(changes, changes[1:])]
    # order 4: halving dt divides the change by 2⁴ = 16
    for q in ratios:
        assert 1 / 20 < q < 1 / 12, (changes, ratios)


# --------------------------------------------------------------------------- (d) batches and seeds


@pytest.fixture(scope="module")
def batch(paper):
    m, d = paper
    return simulate(m, d, seeds=[1, 2, 3])


def test_batched_runs_equal_single_runs(paper, batch):
    m, d = paper
    single = simulate(m, d, seeds=[2])
    np.testing.assert_array_equal(batch.t, single.t)
    np.testing.assert_allclose(batch.x[1], single.x[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch.x_hat[1], single.x_hat[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch.V[1], single.V[0], rtol=1e-10, atol=1e-15)
    np.testing.assert_array_equal(batch.gps[1], single.gps[0])
    mb, ms = batch.measurements[1], single.measurements[0]
    np.testing.assert_array_equal(mb.t, ms.t)
    np.testing.assert_allclose(mb.z, ms.z, rtol=0, atol=1e-12)
    assert batch.seeds == (1, 2, 3) and single.seeds == (2,)
    # the runs of a batch differ from each other
    assert not np.allclose(batch.x[0], batch.x[1])


def test_same_seed_same_numbers(one_cycle):
    m, d = one_cycle
    a = simulate(m, d, seeds=[4])
    b = simulate(m, d, seeds=[4, 4, m.simulation.seed])
    np.testing.assert_array_equal(b.x[0], b.x[1])
    np.testing.assert_allclose(a.x[0], b.x[0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.measurements[0].z, b.measurements[1].z)
    # the mission's seed is the default
    e = simulate(m, d, record=False)
    np.testing.assert_allclose(e.V[0], b.V[2], rtol=1e-10, atol=1e-15)


# --------------------------------------------------------------------------- (e) measurements


def test_measurements_only_on_the_path_at_the_sensor_rate(paper, batch):
    m, d = paper
    rate, dt = 20.0, 1e-3  # problems/paper.yaml
    u2 = [(ph.t0, ph.t1) for ph in d.phases if ph.kind == "U2"]
    for meas in batch.measurements:
        t = meas.t
        assert t.size > 0
        which = [np.nonzero((t >= t0 - dt / 2) & (t <= t1 + dt / 2))[0] for t0, t1 in u2]
        assert sum(w.size for w in which) == t.size  # no sample outside a U2 phase
        for (t0, t1), w in zip(u2, which):
            ts = t[w]
            np.testing.assert_allclose(np.diff(ts), 1 / rate, atol=dt)  # at the sensor rate
            assert ts[0] - t0 < 1 / rate + dt and t1 - ts[-1] < 1 / rate + dt  # from start to end
            assert w.size >= math.floor((t1 - t0) * rate)


def test_measurement_noise_and_positions(paper, batch):
    m, d = paper
    residuals = []
    for i, meas in enumerate(batch.measurements):
        k = np.rint(meas.t / 1e-3).astype(int)
        np.testing.assert_allclose(batch.t[k], meas.t, atol=1e-12)
        # recorded where the agent believes it is (x̂), taken where it really is (x)
        np.testing.assert_array_equal(meas.estimated, batch.x_hat[i, k, :2])
        np.testing.assert_array_equal(meas.true, batch.x[i, k, :2])
        np.testing.assert_array_equal(meas.V, batch.V[i, k])
        residuals.append(meas.z - field_eq33(meas.true))
    res = np.concatenate(residuals)
    assert res.size > 100
    # z = h(x_true) + N(0, σ²) with σ = 0.05 (problems/paper.yaml); loose: ±25% (≈ 4 standard errors)
    assert np.std(res) == pytest.approx(0.05, rel=0.25)
    assert abs(np.mean(res)) < 4 * 0.05 / math.sqrt(res.size)
    # the estimate is off the true position, so the two position sets differ
    assert not np.allclose(batch.measurements[0].true, batch.measurements[0].estimated)


# --------------------------------------------------------------------------- (f) "none"


def test_none_equals_random_with_a_zero_box():
    # same ḡ in the observer (set explicitly), a disturbance box [0, 0]
    m = mission(disturbance__low=0.0, disturbance__high=0.0, disturbance__gbar=GBAR)
    full = heuristic_design(m)
    d = Design(full.kind, full.phases[:4], full.rest, True)  # one cycle suffices
    a = simulate(m, d, disturbance="random", record=False)
    b = simulate(m, d, disturbance="none", record=False)
    np.testing.assert_array_equal(a.V, b.V)
    np.testing.assert_array_equal(a.gps, b.gps)


def test_unknown_disturbance_is_rejected(paper):
    m, d = paper
    with pytest.raises(ValueError):
        simulate(m, d, disturbance="gale")


# --------------------------------------------------------------------------- (e) the digital loop


def test_continuous_loop_reproduces_the_old_numbers(paper):
    # Golden numbers of the paper's heuristic (sharp bound), simulated before the digital loop
    # existed (main at 5adeb02), where every RK4 stage re-evaluated u, v_r and sgn(e1).
    # Regenerate: git checkout 5adeb02; simulate(mission(), heuristic_design(mission()), [0, 1]).
    m = mission(simulation__loop="continuous")
    d = heuristic_design(m)
    run = simulate(m, d, [0, 1])
    assert run.V[1, 3000] == pytest.approx(0.008002838739637355, rel=1e-12)
    np.testing.assert_allclose(run.x[0, -1], [0.05548767187885932, 0.08322243538436581, 0.5236000415795478], rtol=1e-12)
    worst = simulate(m, d, disturbance="worst_e1", record=False)
    assert worst.V[0][worst.t > 1.5].max() == pytest.approx(0.13907070148410022, rel=1e-12)


def test_digital_loop_against_the_exact_zero_order_hold(one_cycle):
    # Independent computation: with A = a·I and inputs held over each control period h, plant and
    # observer solve ż = a z + c exactly: z(t_k + s) = e^{as} z_k + (e^{as} − 1)/a · c. The GPS flag is
    # read at each sample from the true position against the unit disk, written out here.
    m0, d = one_cycle
    m = mission(simulation__control_rate=100.0)  # h = 10 ms = 10 plant steps of 1 ms
    assert m.simulation.substeps == 10
    g = np.array([0.03, -0.02, 0.01])  # held over the whole run, inside the box's ball
    run = simulate(m, d, disturbance="signal", signal=g[None, None, :])
    a, k1, k2, gbar = 0.5, 3.0, 3.0, 0.06 * math.sqrt(3)
    t = run.t
    xd, vd = reference(d, m.path, t)
    x, xh = np.array(m.x0), np.array(m.x_hat0)
    for k in range(0, t.size - 1, 10):
        on = float(np.hypot(x[0], x[1]) <= 1.0)
        e1 = x - xh
        v = on * (k1 * e1 + gbar * np.sign(e1))
        ahead = reference(d, m.path, np.array([t[k] + 0.01]))[0][0]
        u = (ahead - xd[k]) / 0.01 - a * xh - k2 * (xh - xd[k]) - v  # the chord to the next setpoint
        for j in range(0, min(11, t.size - k)):
            s = j * 1e-3
            grow, lift = math.exp(a * s), math.expm1(a * s) / a
            np.testing.assert_allclose(run.x[0, k + j], grow * x + lift * (u + g), atol=1e-11)
            np.testing.assert_allclose(run.x_hat[0, k + j], grow * xh + lift * (u + v), atol=1e-11)
        s = 10e-3
        x, xh = math.exp(a * s) * x + math.expm1(a * s) / a * (u + g), math.exp(a * s) * xh + math.expm1(a * s) / a * (u + v)
    assert (~run.gps[0]).any() and run.gps[0].any()  # the run does switch


def test_chord_feed_forward_lands_the_estimate_on_each_setpoint():
    # With A = 0, no disturbance and x(0) = x̂(0) = x̄_d(0), e1 ≡ 0 and over each held period
    # x̂(t_k + h) = x̂_k + h(c_k − k2 e2_k): with c_k the chord, e2_{k+1} = (1 − h k2) e2_k = 0 at every
    # sample, however hard the reference accelerates (holding ẋ̄_d(t_k) instead lags by ~ a h/(2 k2)).
    m = mission(dynamics__A=0.0, simulation__control_rate=50.0, initial__x=[0.2, 0.3, 0.5235987755982988])
    d = heuristic_design(m)
    run = simulate(m, d, disturbance="none")
    samples = np.arange(0, run.t.size, 20)
    e2 = np.linalg.norm(run.e2[0], axis=1)
    assert e2[samples].max() < 1e-9
    peak_a = 10 / math.sqrt(3) * max(np.linalg.norm(np.subtract(ph.end, ph.start)) / ph.duration**2 for ph in d.phases)
    assert 1e-4 < e2.max() <= peak_a * 0.02**2 / 8 * 1.01  # between samples: the chord's own error


def test_digital_loop_leaves_gps_earlier_than_the_continuous_one(one_cycle):
    # The held sgn(e1) and the 1 ms sampling of the GPS flag: the agent's first exit comes earlier
    # than the continuous loop's (issue 11 §2 measured 12–19 ms on the paper's mission), by less than
    # a few control periods' worth of error growth.
    m, d = one_cycle
    exits = {}
    for loop in ("digital", "continuous"):
        run = simulate(mission(simulation__loop=loop), d, record=False)
        exits[loop] = run.t[np.argmax(~run.gps[0])]
    assert 0.0 < exits["continuous"] - exits["digital"] < 0.05


def test_digital_control_rate_must_divide_the_step():
    from designer.mission.model import MissionError

    with pytest.raises(MissionError, match=r"simulation\.control_rate: the control period .* whole multiple of simulation\.dt"):
        mission(simulation__control_rate=300.0)
    with pytest.raises(MissionError, match=r"simulation\.control_rate: the control period"):
        mission(simulation__control_rate=2000.0)  # faster than the plant step
    with pytest.raises(MissionError, match=r"simulation\.loop: must be one of digital, continuous"):
        mission(simulation__loop="analog")
    assert mission().simulation.control_rate == pytest.approx(1000.0) and mission().simulation.loop == "digital"
    assert mission(simulation__control_rate=250.0).simulation.substeps == 4


def test_the_ideal_agent_is_simulated_bit_for_bit_as_before(one_cycle):
    # Without ``vehicle:`` the loop must be the paper's ideal agent exactly as before the lagged
    # vehicle existed: a hash of every run array and exact values, from 6beb32d (the digital loop with
    # the chord feed-forward, before the vehicle was merged).
    # Regenerate: git checkout 6beb32d; the two simulations below, hashing V, x, x_hat, gps in order.
    import hashlib

    m, d = one_cycle
    run = simulate(m, d, [0, 1])
    digest = hashlib.sha256()
    for a in (run.V, run.x, run.x_hat, run.gps):
        digest.update(np.ascontiguousarray(a).tobytes())
    assert digest.hexdigest() == "52599f30cee120c6f83b3f7a0a9d81ec7c23d5262935f3c6ace73c1ce82e82f8"
    assert run.V[1, 3000] == float.fromhex("0x1.083e6851eb597p-7") and run.command_gap is None
    assert simulate(m, d, disturbance="worst_e1", record=False).V.max() == float.fromhex("0x1.3086ab94b2835p-3")


@pytest.mark.parametrize("rate", [50.0, 1000.0])
def test_lagged_vehicle_with_its_feed_forward_against_the_exact_period_map(rate):
    # A lagged vehicle (τ = 0.05 s, a_max far above what it is asked for) with e1 ≡ 0 (x(0) = x̂(0) =
    # x̄_d(0), no disturbance, so v_r = 0): over each held period x̂̇ = A x̂ + v, τ v̇ = u_k − v from
    # v(0) = u_0, with u_k = c_k − A x̂_k − k2 e2_k + τ((c_{k+1} − c_k)/h − A c_k) and the chords
    # c_k = (x̄_d(t_k + h) − x̄_d(t_k))/h (designer.prove.lag §2), solved here exactly by the matrix
    # exponential of the linear ODE in (x̂, v, u_k) and compared with the RK4 loop at every sample.
    from scipy.linalg import expm

    m = mission(simulation__control_rate=rate, initial__x=[0.2, 0.3, 0.5235987755982988],
                vehicle={"velocity_lag": 0.05, "a_max": 1e4})
    d = heuristic_design(m)
    d = Design(d.kind, d.phases[:4], d.rest, True)
    run = simulate(m, d, disturbance="none")
    h, tau, n = 1.0 / rate, 0.05, m.n
    A, k2 = np.array(m.A), np.array(m.k2)
    every = round(h / m.simulation.dt)
    samples = np.arange(0, run.t.size, every)
    t = samples * m.simulation.dt
    xd = reference(d, m.path, np.append(t, t[-1] + h))[0]
    ahead = reference(d, m.path, np.append(t, t[-1] + h) + h)[0]
    c = (ahead - xd) / h
    I, Z = np.eye(n), np.zeros((n, n))
    step = expm(np.block([[A, I, Z], [Z, -I / tau, I / tau], [Z, Z, Z]]) * h)
    xh, v = np.array(m.x_hat0, float), None
    for k in range(samples.size):
        np.testing.assert_allclose(run.x_hat[0, samples[k]], xh, atol=1e-8)
        u = c[k] - A @ xh - k2 @ (xh - xd[k]) + tau * ((c[k + 1] - c[k]) / h - A @ c[k])
        v = u if v is None else v
        xh, v = np.split((step @ np.concatenate([xh, v, u]))[: 2 * n], 2)
    assert np.linalg.norm(run.e2[0], axis=1).max() > 1e-3  # the lag is felt: this is not the ideal agent's e2


def test_the_sensor_samples_at_the_steps_nearest_its_times():
    # sample_steps: each sample time moved onto the nearest plant step, as the run records it.
    from designer.planning.heuristic import heuristic_design

    m = mission(sensor__rate=7.3)
    d = heuristic_design(m)
    run = simulate(m, d, [0])
    k, times = sample_steps(m, d), sample_times(m, d)
    assert np.all(np.abs(run.t[k] - times) <= 0.5 * m.simulation.dt + 1e-12)
    np.testing.assert_array_equal(run.measurements[0].t, run.t[k])
