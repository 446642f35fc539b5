"""The lagged vehicle's bound (designer/prove/lag.py), each formula against an independent computation:
the period maps against an ODE solver, the gains against the closed-form L1 norms of the continuous
loop's impulse responses, the sums against the worst input sequence run through the recursion, and
the bound against the simulated lagged loop (designer/simulation/loop.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from designer.planning.heuristic import heuristic_design
from designer.planning.optimise.hold import allowance
from designer.planning.phases import Design, InfeasibleDesign
from designer.prove.certificate import hold_terms, loop_constants
from designer.prove.lag import gains, lag_constants, period_maps
from designer.simulation.loop import simulate
from factories import mission

LAGGED = {"velocity_lag": 0.05, "a_max": 1000.0}


def test_period_maps_match_an_ode_solver_over_one_period():
    # Independent: integrate δ̇ = Aδ + m + v_r, τṁ = −m − v_r − (A + k2)δ_k + τφ with scipy's RK45.
    rng = np.random.default_rng(3)
    A, k2 = rng.normal(size=(2, 2)) * 0.5, np.array([[3.0, 0.4], [0.1, 2.5]])
    tau, h = 0.05, 0.01
    d0, m0, vr, phi = (rng.normal(size=2) for _ in range(4))

    def rhs(_, y):
        d, m = y[:2], y[2:]
        return np.concatenate([A @ d + m + vr, (-m - vr - (A + k2) @ d0) / tau + phi])

    end = solve_ivp(rhs, (0.0, h), np.concatenate([d0, m0]), rtol=1e-12, atol=1e-14).y[:, -1]
    Phi, Gamma, Gamma_phi = period_maps(A, k2, tau, h)
    np.testing.assert_allclose(Phi @ np.concatenate([d0, m0]) + Gamma @ vr + Gamma_phi @ phi, end, atol=1e-10)


def _scalar(a, k, tau, h):
    Phi, Gamma, Gamma_phi = period_maps(np.array([[a]]), np.array([[k]]), tau, h)
    J = np.array([[0.0], [-1.0]])
    return Phi, (Gamma, Gamma_phi + h * J, J), np.array([[1.0, 0.0]])


def test_gains_tend_to_the_continuous_loops_l1_norms():
    # Continuous, scalar: δ/v_r = τs/P(s), δ/ρ̇ = −τ/P(s), P = τs² + (1 − aτ)s + k, overdamped. The
    # impulse response g of 1/P is (e^{p1 t} − e^{p2 t})/(τ(p1 − p2)) ≥ 0 and unimodal, so
    # ‖τ g'‖₁ = 2τ max g and ‖τ g‖₁ = τ/k. Jumps D = h ρ̇ per period: H·h → τ/k.
    a, k, tau, h = 0.5, 3.0, 0.05, 1e-4
    p1, p2 = np.roots([tau, 1 - a * tau, k])
    t_peak = math.log(p2 / p1) / (p1 - p2)
    g_peak = (math.exp(p1 * t_peak) - math.exp(p2 * t_peak)) / (tau * (p1 - p2))
    Phi, inputs, C = _scalar(a, k, tau, h)
    (delta,) = gains(Phi, inputs, (C,))
    assert delta.level == pytest.approx(2 * tau * g_peak, rel=2e-3)
    assert delta.jump * h == pytest.approx(tau / k, rel=2e-3)
    assert delta.feed < 1e-3 * tau / k  # the feed-forward cancels φ's drive to first order in h


def test_level_gain_is_attained_by_the_worst_input_sequence():
    # Independent of the sums: run ξ ← Φξ + Γ v_k with v_k = sign of the impulse response read
    # backwards (the input that maximises δ at step K); δ_K must reach the gain (less the tail).
    a, k, tau, h = 0.5, 3.0, 0.05, 1e-3
    Phi, inputs, C = _scalar(a, k, tau, h)
    (delta,) = gains(Phi, inputs, (C,))
    K, Gamma = 8000, inputs[0]
    response, P = [], np.eye(2)
    for _ in range(K):
        response.append(float((C @ P @ Gamma)[0, 0]))
        P = Phi @ P
    xi = np.zeros(2)
    for j in range(K):
        xi = Phi @ xi + Gamma[:, 0] * math.copysign(1.0, response[K - 1 - j])
    assert float((C @ xi)[0]) == pytest.approx(delta.level, rel=1e-6)


def test_unstable_period_map_gives_infinite_gains():
    Phi, inputs, C = _scalar(0.5, 3.0, 0.05, 1e-3)
    (g,) = gains(1.01 * np.eye(2), inputs, (C,))
    assert math.isinf(g.level) and math.isinf(g.jump)


@pytest.fixture(scope="module")
def lagged_cycle():
    m = mission(vehicle=LAGGED, design__a_max=20.0)
    d = heuristic_design(m)
    return m, Design(d.kind, d.phases[:4], d.rest, True)


def test_simulated_e2_and_command_gap_stay_within_the_bound(lagged_cycle):
    m, d = lagged_cycle
    run = simulate(m, d, [0, 1, 2])
    hold, lag = hold_terms(m, d), lag_constants(m)
    h = m.simulation.control_period
    k = np.minimum((run.t / h).astype(int), hold.e2.size - 1)
    e2 = np.linalg.norm(run.e2, axis=2)
    assert np.all(e2 <= hold.e2[k][None, :])
    # The command gap: W at the design's own peaks (hold_terms takes them the same way).
    from designer.prove.certificate import reference_peaks

    speed, accel = reference_peaks(m, d, h, hold.e2.size)
    W = lag.command_gap(float(speed.max()), float(accel.max()), float(hold.e2.max()))
    assert run.command_gap.max() <= W
    # The lag is felt: far more than the ideal agent's ‖e2‖ (< 3 mm on this cycle), and the command
    # jumps by ~k1 e1 when GPS returns, twenty times ḡ — no enlarged disturbance bound could hold it.
    assert e2.max() > 0.01 and run.command_gap.max() > 10 * m.disturbance.gbar


def test_e1_is_the_ideal_agents_while_gps_is_on(lagged_cycle):
    # Until the first exit from X_a both loops see the same GPS flag, and e1 obeys ė1 = A e1 + g − v_r
    # in both: the observer models the vehicle, so v cancels from e1 (module docstring §1).
    m, d = lagged_cycle
    ideal = mission(design__a_max=20.0)
    a, b = simulate(ideal, d), simulate(m, d)
    first = int(min(np.argmax(~a.gps[0]), np.argmax(~b.gps[0])))
    assert first > 100
    np.testing.assert_allclose(b.e1[0, :first], a.e1[0, :first], atol=1e-12)
    assert np.abs(b.e2[0, :first]).max() > 10 * np.abs(a.e2[0, :first]).max()
    # D bounds ε_k = −(A + k2)Δe2ⁱ_k, measured on the ideal run (one sample a step here).
    from designer.prove.certificate import reference_peaks

    hold, lag = hold_terms(ideal, d), lag_constants(m)
    speed, accel = reference_peaks(ideal, d, ideal.simulation.control_period, hold.e2.size)
    eps = np.linalg.norm(np.diff(a.e2[0], axis=0) @ (np.array(ideal.A) + np.array(ideal.k2)).T, axis=1)
    D = lag.jump(float(speed.max()), float(accel.max()), float(hold.e2.max()))
    assert eps.max() <= D < 20 * eps.max()


def test_a_vehicle_too_weak_for_the_commands_jumps_is_refused():
    m = mission(vehicle={"velocity_lag": 0.05, "a_max": 20.0}, design__a_max=20.0)
    lag = loop_constants(m).lag
    assert math.isinf(lag.e2(10.0, 20.0, 0.0)) and lag.a_needed(10.0, 20.0, 0.0) > 20.0
    with pytest.raises(InfeasibleDesign, match=r"vehicle\.a_max 20 m/s² is below the .* m/s² the lagged vehicle may be asked for"):
        allowance(m)
    # The simulation shows why: the saturated vehicle falls far behind.
    d = heuristic_design(m)
    run = simulate(m, Design(d.kind, d.phases[:4], d.rest, True), [0])
    assert np.linalg.norm(run.e2, axis=2).max() > 0.3


def test_ideal_agent_has_no_lag_terms():
    m = mission()
    assert lag_constants(m) is None and loop_constants(m).lag is None
    assert simulate(m, heuristic_design(m), record=False).command_gap is None


@pytest.mark.parametrize("speed, accel, e2_hold", [(10.0, 40.0, 0.01), (2.0, 0.0, 0.0), (30.0, 300.0, 0.05)])
def test_the_lags_bounds_are_the_docstrings_formulas(speed, accel, e2_hold):
    # §3–§4 written out for paper.yaml with τ = 0.05 s (A = 0.5 I, k1 = k2 = 3 I, n = 3, h = 1 ms):
    # B = max(κ1 √(2V_u) + ḡ√n, ‖v_r,0‖), Q = a + αv, D = ‖A + k2‖(h‖k2‖E + (h²/2)(αγ(v + ‖k2‖E) + a)),
    # W = gap(B, Q, D) + B + τQ, M = max(M_s, B + ‖A + k2‖Δ_s + τQ), Δ = γΔ_s + hγ(M + B); the gains
    # themselves are checked against an ODE solver above.
    m = mission(vehicle={"velocity_lag": 0.05, "a_max": 1e4})
    lag = lag_constants(m)
    h, tau, gbar = 1e-3, 0.05, m.disturbance.gbar
    alpha, gamma = 0.5, math.exp(0.5e-3)
    e1 = np.subtract(m.x0, m.x_hat0)
    B = max(3.0 * math.sqrt(2 * m.V_u) + gbar * math.sqrt(3), float(np.linalg.norm(3.0 * e1 + gbar * np.sign(e1))))
    Q = accel + alpha * speed
    D = 3.5 * (h * 3.0 * e2_hold + 0.5 * h * h * (alpha * gamma * (speed + 3.0 * e2_hold) + accel))
    assert lag.level == pytest.approx(B, rel=1e-12)
    assert lag.inputs(speed, accel, e2_hold) == pytest.approx((B, Q, D), rel=1e-12)
    gain = lambda g: g.level * B + g.feed * Q + g.jump * D  # noqa: E731
    W = gain(lag.gap) + B + tau * Q
    assert lag.command_gap(speed, accel, e2_hold) == pytest.approx(W, rel=1e-12)
    assert lag.a_needed(speed, accel, e2_hold) == pytest.approx(W / tau, rel=1e-12)
    d_s = gain(lag.delta)
    M = max(gain(lag.m), B + 3.5 * d_s + tau * Q)
    assert lag.e2(speed, accel, e2_hold) == pytest.approx(gamma * d_s + h * gamma * (M + B), rel=1e-12)
    # the saturation binds once a_max < W/τ: then nothing is certified
    weak = mission(vehicle={"velocity_lag": 0.05, "a_max": 0.99 * W / tau})
    assert math.isinf(lag_constants(weak).e2(speed, accel, e2_hold))
    strong = mission(vehicle={"velocity_lag": 0.05, "a_max": 1.01 * W / tau})
    assert math.isfinite(lag_constants(strong).e2(speed, accel, e2_hold))
