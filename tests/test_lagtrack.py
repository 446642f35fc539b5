"""The lag's bound followed in time (designer/prove/lagtrack.py), each piece against an independent
computation: the convolution against a direct loop over matrix powers and against input sequences
run through the recursion, the NLP's envelopes against the sums they bound (computed term by term),
and the certificate's Δ_k on problems/paper_lagged.yaml against the uniform bound and the simulated
lagged loop under random and worst-case disturbances."""

from __future__ import annotations

import bisect
import math

import numpy as np
import pytest

from designer.mission.model import load_mission
from designer.planning.optimise.hold import allowance
from designer.planning.optimise.search import optimised_design
from designer.prove.certificate import certify, hold_terms, loop_constants
from designer.planning.trajectory import reference
from designer.prove.lag import Lag, gains, lag_start, period_maps
from designer.prove.lagtrack import (decay_envelope, envelope, followed, initial_m, least_stay, responses,
                                     sample_levels, tail_envelope)
from designer.simulation.loop import simulate
from factories import ROOT

LAGGED = ROOT / "problems" / "paper_lagged.yaml"


def _small():
    """A 2-state loop with coupled A and k2, its Lag (a_max large) and Responses."""
    A = ((0.3, 0.1), (-0.2, 0.4))
    k2 = ((3.0, 0.2), (0.1, 2.5))
    tau, h = 0.05, 0.01
    resp = responses(A, k2, tau, h)
    A_, k2_ = np.array(A), np.array(k2)
    Phi, Gamma, Gamma_phi = period_maps(A_, k2_, tau, h)
    J = np.vstack([np.zeros((2, 2)), -np.eye(2)])
    outs = (np.hstack([np.eye(2), np.zeros((2, 2))]), np.hstack([np.zeros((2, 2)), np.eye(2)]),
            np.hstack([-(A_ + k2_), -np.eye(2)]))
    d, mm, gap = gains(Phi, (Gamma, Gamma_phi + h * J, J), outs)
    alpha = float(np.linalg.norm(A_, 2))
    lag = Lag(tau, 1e6, h, d, mm, gap, 1.0, alpha, math.exp(alpha * h), float(np.linalg.norm(k2_, 2)),
              float(np.linalg.norm(A_ + k2_, 2)))
    return A_, k2_, Phi, Gamma, lag, resp, outs


def test_convolution_matches_a_direct_loop_over_matrix_powers():
    A, k2, Phi, Gamma, lag, resp, outs = _small()
    rng = np.random.default_rng(1)
    P = 300
    B = rng.uniform(0.0, 2.0, P) * (rng.random(P) < 0.7)
    delta, W = followed(lag, resp, B, (0.0, 0.0), 0.0, 0.0)
    # Independent: Σ_{i<k} ‖X Φ^i Γ‖ B_{k−1−i} with the powers built one by one, no FFT.
    direct = np.zeros((3, P))
    for k in range(P):
        Pw = np.eye(4)
        for i in range(k):
            for r, X in enumerate(outs):
                direct[r, k] += np.linalg.norm(X @ Pw @ Gamma, 2) * B[k - 1 - i]
            Pw = Phi @ Pw
    d_s = delta  # rebuild Δ from the direct sums as lagtrack's docstring states
    M = np.maximum(direct[1], B + lag.closed * direct[0])
    expect = lag.gamma * direct[0] + lag.period * lag.gamma * (M + B)
    slack = 1e-8 * B.max()
    assert np.all(d_s >= expect - 1e-12) and np.all(d_s <= expect + slack)
    np.testing.assert_allclose(W, direct[2] + B, atol=slack)


def test_sequences_run_through_the_recursion_stay_within_the_sample_bound():
    # Inputs with ‖v_k‖ = B_k in random directions from ξ_0 = (0, −v_0): ‖δ_k‖ ≤ Δ_s,k ≤ Δ_k.
    A, k2, Phi, Gamma, lag, resp, outs = _small()
    rng = np.random.default_rng(2)
    P = 400
    B = np.where(np.arange(P) < 150, 1.5, 0.0) + 0.2
    delta, _ = followed(lag, resp, B, (B[0], 0.0), 0.0, 0.0)
    for _ in range(20):
        v = rng.normal(size=(P, 2))
        v *= (B / np.linalg.norm(v, axis=1))[:, None]
        xi = np.concatenate([np.zeros(2), -v[0]])
        for k in range(P - 1):
            xi = Phi @ xi + Gamma @ v[k]
            assert np.linalg.norm(xi[:2]) <= delta[k + 1]


def test_time_varying_bound_is_at_most_the_uniform_one_on_a_certified_design(certified):
    m, d, cert = certified
    hold = hold_terms(m, d)
    uniform = hold.e2 - hold.base
    followed_delta = cert.hold.e2 - cert.hold.base
    assert np.all(followed_delta <= uniform + 1e-12)
    assert followed_delta.max() < uniform.max()
    # Late in a stay in X_u the lag's share has decayed to a few millimetres.
    assert np.min(followed_delta) < 0.1 * uniform.max()


@pytest.fixture(scope="module")
def certified():
    m = load_mission(LAGGED)
    d = optimised_design(m, quiet_progress=True)
    cert = certify(m, d)
    assert cert.certified
    return m, d, cert


def _gaps(m, d, cert):
    lag = loop_constants(m).lag
    h = m.simulation.control_period
    levels = sample_levels(m, d, cert.t, cert.r1, cert.hold.e2, h)
    return followed(lag, responses(m.A, m.k2, lag.tau, h), levels, initial_m(m, d, lag),
                    cert.hold.inputs[1], cert.hold.inputs[2])


@pytest.mark.parametrize("disturbance", ["random", "worst_e1", "outward"])
def test_simulated_e2_and_command_gap_stay_within_the_followed_bound(certified, disturbance):
    m, d, cert = certified
    run = simulate(m, d, [0, 1] if disturbance == "random" else [0], disturbance=disturbance)
    h = m.simulation.control_period
    within = run.t <= d.mission_time
    k = np.minimum((run.t[within] / h + 1e-9).astype(int), cert.hold.e2.size - 1)
    e2 = np.linalg.norm(run.e2[:, within], axis=2)
    assert np.all(e2 <= cert.hold.e2[k][None, :])
    _, W = _gaps(m, d, cert)
    assert np.all(run.command_gap[:, within] <= W[k][None, :])
    assert W.max() <= loop_constants(m).lag.tau * m.vehicle.a_max


def test_the_vehicle_needs_the_a_max_the_mission_states(certified):
    m, d, cert = certified
    _, W = _gaps(m, d, cert)
    need = W.max() / m.vehicle.velocity_lag
    assert 80.0 < need < m.vehicle.a_max  # the GPS return's jump: W ≈ 2B, B ≈ 2 m/s, τ = 0.05 s


def test_tail_envelope_bounds_the_tail_sums_at_every_time():
    A, k2, Phi, Gamma, lag, resp, outs = _small()
    g, h = resp.level[0], 0.01
    c, mu = tail_envelope(g, resp.q, h)
    for s in np.random.default_rng(3).uniform(0.0, g.size * h, 500):
        tail = sum(g[i] for i in range(math.ceil(s / h - 1e-12), g.size))
        assert c * math.exp(-mu * s) >= tail - 1e-15


def test_decay_envelope_bounds_the_weighted_sums_term_by_term():
    A, k2, Phi, Gamma, lag, resp, outs = _small()
    g, h, rate = resp.level[0], 0.01, 2.5
    nu, t0 = decay_envelope(g, rate, h)
    assert 0.0 < nu < rate
    G = g.sum()
    for k in range(1, min(g.size, 400)):
        S = sum(g[i] * math.exp(-rate * (k - 1 - i) * h) for i in range(k)) + g[k:].sum()
        s = (k - 1) * h
        assert S <= G * math.exp(-nu * s * s / (s + t0)) * (1 + 1e-9)


def test_least_stay_is_two_legs_out_to_the_path_and_back():
    m = load_mission(LAGGED)  # path 1 m outside X_a: each leg ≥ √(10·1/(√3·20)) s at a_max 20
    assert least_stay(m, 10.0, 20.0) == pytest.approx(2.0 * math.sqrt(10.0 / (math.sqrt(3.0) * 20.0)), rel=1e-2)
    assert least_stay(m, 1.0, 1e6) == pytest.approx(2.0 * 15.0 / 8.0, rel=1e-2)


def test_the_nlp_keeps_the_envelope_and_the_uniform_bound_for_the_dwell():
    m = load_mission(LAGGED)
    a = allowance(m)
    loop = loop_constants(m)
    env = a.radius.vehicle
    assert env is not None and a.dwell_e2 == pytest.approx(loop.e2_bound(m.design.v_max, m.design.a_max))
    assert a.e2 < a.dwell_e2 and a.V == pytest.approx(0.5 * a.dwell_e2**2)
    # At the stay's start the envelope is about the uniform Δ; two seconds on it has decayed.
    uniform = a.dwell_e2 - a.e2
    r1 = math.sqrt(2.0 * m.V_u)
    assert env(r1, 0.0) == pytest.approx(uniform, rel=0.05)
    assert env(r1, 2.0) < 0.25 * uniform
    lag = loop.lag
    assert envelope(m, lag, a.decay.rate, a.decay.floor, 10.0, 20.0, a.e2) == env


def test_unstable_or_saturated_gives_no_bound():
    A, k2, Phi, Gamma, lag, resp, outs = _small()
    B = np.full(50, 1.0)
    assert np.all(np.isinf(followed(lag, None, B, (0.0, 0.0), 0.0, 0.0)[0]))
    B[30:] = 100.0
    _, W = followed(lag, resp, B, (0.0, 0.0), 0.0, 0.0)  # W does not depend on a_max
    assert W[:30].max() < 0.9 * W[30]
    # τ a_max at 90 % of W_30: the saturation could bind at period 30 first, and Δ is infinite from there on
    weak = Lag(lag.tau, 0.9 * W[30] / lag.tau, lag.period, lag.delta, lag.m, lag.gap, lag.level, lag.alpha,
               lag.gamma, lag.k2_norm, lag.closed)
    delta, _ = followed(weak, resp, B, (0.0, 0.0), 0.0, 0.0)
    assert np.all(np.isfinite(delta[:30])) and np.all(np.isinf(delta[30:]))


def test_the_nlps_envelope_is_above_the_certificates_delta_through_every_stay_in_x_a(certified):
    # The envelope's claim against the per-period Δ_k the certificate proved (5 % candidate slack
    # included): from r̄1 at each certain stretch's start, written as the NLP writes it.
    m, d, cert = certified
    a, h = allowance(m), m.simulation.control_period
    env, dec = a.radius.vehicle, a.decay
    lag_part = cert.hold.e2 - cert.hold.base
    g = cert.with_gps
    starts = np.flatnonzero(np.r_[g[0], ~g[:-1] & g[1:]])
    ends = np.flatnonzero(np.r_[g[:-1] & ~g[1:], g[-1]])
    assert starts.size == ends.size >= 3
    for s0, e0 in zip(starts, ends):
        r1_in = cert.r1[s0] * math.exp(dec.rate * (h + dec.lag)) + dec.floor
        ts = cert.t[s0:e0 + 1] - cert.t[s0]
        k = np.minimum((cert.t[s0:e0 + 1] / h + 1e-9).astype(int), lag_part.size - 1)
        assert np.all(lag_part[k] <= env(r1_in, ts))


def test_sample_levels_take_the_larger_grid_end_and_vanish_only_where_surely_outside(certified):
    # Against a point-by-point computation on a random, non-monotone r̄1 grid and random e2 bounds:
    # B_k = κ1 max(r̄1 at the grid points around t_k) + ḡ√n, and 0 only where the reference is outside
    # X_a by more than r̄1 + e2_k.
    m, d, _ = certified
    h = m.simulation.control_period
    rng = np.random.default_rng(5)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.0, d.mission_time, 298)), [d.mission_time]])
    r1 = rng.uniform(0.05, 0.6, t.size)
    P = int(d.mission_time / h)
    e2 = rng.uniform(0.0, 0.4, P)
    B = sample_levels(m, d, t, r1, e2, h)
    kappa1 = float(np.linalg.norm(np.array(m.k1, float), 2))
    low = m.disturbance.gbar * math.sqrt(m.n)
    expect = np.empty(P)
    for k in range(P):
        tk = k * h
        j = bisect.bisect_left(t, tk)
        r = max(r1[min(j, t.size - 1)], r1[max(j - 1, 0)])
        x = reference(d, m.path, np.array([min(tk, t[-1])]))[0][0, : m.p]
        outside = float(m.gps.signed_distance(x[None, :])[0])
        expect[k] = 0.0 if outside > r + e2[k] else kappa1 * r + low
    np.testing.assert_allclose(B, expect, rtol=1e-12, atol=0.0)
    assert (B == 0.0).sum() > 10 and (B > 0.0).sum() > 10


def test_the_start_share_is_the_first_periods_chord_feed_forward(certified):
    # φ_0 = (c_1 − c_0)/h − A c_0 from the chords of the reference over the first two periods.
    m, d, _ = certified
    lag = loop_constants(m).lag
    h = lag.period
    x = [reference(d, m.path, np.array([k * h]))[0][0] for k in range(3)]
    c0, c1 = (x[1] - x[0]) / h, (x[2] - x[1]) / h
    phi = (c1 - c0) / h - np.array(m.A, float) @ c0
    v0, share = initial_m(m, d, lag)
    assert v0 == lag_start(m)
    assert share > 0.0 and share == pytest.approx(lag.tau * float(np.linalg.norm(phi)), rel=1e-9)


def test_tail_envelope_holds_for_a_response_that_rises_first():
    # A response that starts at zero (δ builds up behind the command): Σ_{i≥k} g_i stays at G for the
    # first periods while e^{−μs} falls, so c must be above G.
    h = 0.01
    g = np.concatenate([[0.0, 0.0, 0.0], np.exp(-0.05 * np.arange(400))])
    c, mu = tail_envelope(g, 1e-10, h)
    assert c > g.sum()
    for k in range(g.size):
        assert c * math.exp(-mu * k * h) >= g[k:].sum() * (1 - 1e-12)


def test_the_envelopes_r1_part_bounds_the_weighted_sums_over_each_whole_period():
    # Envelope: r1_gain · f(t) ≥ γ κ1 S_k for every t in [kh, (k+1)h), S_k summed term by term
    # (Envelope's docstring); f falls within the period, so its end is where it binds.
    m = load_mission(LAGGED)
    a = allowance(m)
    env, rate = a.radius.vehicle, a.decay.rate
    lag = loop_constants(m).lag
    h = lag.period
    g = responses(m.A, m.k2, lag.tau, h).level[0]
    kappa1 = float(np.linalg.norm(np.array(m.k1, float), 2))
    f = lambda t: math.exp(-env.nu * t * t / (t + env.t0))  # noqa: E731
    weights = np.exp(-rate * h * np.arange(g.size))
    for k in range(1, min(g.size, 600)):
        S = float(g[:k] @ weights[:k][::-1]) + float(g[k:].sum())
        assert env.r1_gain * f((k + 1) * h - 1e-12) >= lag.gamma * kappa1 * S * (1 - 1e-9)
