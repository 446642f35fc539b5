"""The constraint groups of the NLP (designer.planning.optimise.constraints) against closed forms."""

from __future__ import annotations

import math

import pytest

from designer.planning.dwell import rates
from designer.planning.optimise.constraints import growth_law
from factories import mission


@pytest.mark.parametrize("T", [1e-3, 0.3, 2.0])
@pytest.mark.parametrize("V", [1e-6, 1e-4, 0.1])
def test_growth_law_is_eq_24(V, T):
    # The NLP's log form against eq. (24) written out: (V + c)·e^{λ_u T} − c, λ_u = 2, c = 0.0027.
    law = growth_law(rates(mission(dwell__bound="paper")))
    expected = (V + 0.0027) * math.exp(2.0 * T) - 0.0027
    assert math.exp(float(law.log_grown(math.log(V), T))) == pytest.approx(expected, rel=1e-12)
    assert float(law.log_q(math.log(V))) == pytest.approx(math.log(V))


@pytest.mark.parametrize("a", [0.0, -0.5, 0.3])  # drift A = a·I: μ(A) = a, zero, stable or not
@pytest.mark.parametrize("T", [1e-3, 0.3, 2.0])
def test_growth_law_is_the_sharp_bound(a, T):
    # The comparison lemma on r1 = √(2V) written out: r1(T) = e^{aT} r1 + ḡ(e^{aT} − 1)/a (ḡ T at a = 0).
    m = mission(dynamics__A=a)
    law = growth_law(rates(m))
    V, gbar = 1e-3, m.disturbance.gbar
    r1 = math.exp(a * T) * math.sqrt(2 * V) + (gbar * T if a == 0 else gbar * math.expm1(a * T) / a)
    assert float(law.log_grown(math.log(V), T)) == pytest.approx(math.log(r1), rel=1e-12)
    assert law.ell_of_log_q(law.log_q(math.log(V))) == pytest.approx(math.log(V))


# ---- Each constraint row against an independent computation -------------------------------------
# A cycle of numbers (CasADi DM) instead of symbols: every group then evaluates to its rows' values,
# which are compared with finite differences of the motion each row describes, written out here
# (the smoother step S(ρ) = 10ρ³ − 15ρ⁴ + 6ρ⁵, a circle of radius R), or with eqs. (22) and (24).

import casadi as ca
import numpy as np

from designer.planning.optimise.constraints import (
    ACCEL_RHO, MARGIN, SAMPLE_RHO, CERTIFY_MARGIN, Cycle, Decay, Radius, acceleration, control, dwell, energy,
    linkage, speed,
)

FINE = np.linspace(-1e-3, 1.0 + 1e-3, 40_003)  # ρ, a little past both ends (S is a polynomial)


def _S(rho):
    return 10 * rho**3 - 15 * rho**4 + 6 * rho**5


def _cycle(**kw):
    col = lambda *v: ca.DM(list(v))  # noqa: E731
    values = dict(T_A=2.0, T_U1=1.5, T_U2=3.0, T_U3=1.2, s=0.5, delta=4.0, ell_in=math.log(0.01),
                  ell_exit=math.log(0.004), ell_return=math.log(0.02), rho=None, ell_certain=None,
                  a_start=col(0.1, 0.2), exit=col(1.5, 0.3), q=col(2.5, -0.4), r=col(2.0, 1.0), cushion=col(0.5, 0.5),
                  v_max=3.0, a_max=10.0, u_max=20.0, energy_weight=1.0, depth=0.5, hold_e2=0.0, hold_V=0.0)
    values.update(kw)
    return Cycle(**values)


def _rows(groups):
    return {name: np.array(ca.DM(expr)).ravel() for name, expr, *_ in groups}


def _straight(c):
    """name → (start, end, duration) of the cycle's straight segments, as numpy."""
    return {name: (np.array(a).ravel(), np.array(b).ravel(), float(T)) for name, (a, b, T) in c.straight().items()}


def _fd(x, dt, order):
    """Central differences of positions x (shape (k, p)) at the interior points."""
    if order == 1:
        return (x[2:] - x[:-2]) / (2 * dt)
    return (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2


def test_speed_rows_are_the_peak_speed_by_finite_differences():
    # v_max_X = k·d/v_max − T ≤ 0 ⟺ the segment's peak speed ≤ v_max; the peak scales as 1/T, so
    # row + T = T · peak/v_max with the peak measured on the motion a + S(t/T)(b − a).
    c = _cycle()
    rows = _rows(speed(c))
    for name, (a, b, T) in _straight(c).items():
        x = a + _S(FINE)[:, None] * (b - a)
        peak = np.max(np.linalg.norm(_fd(x, (FINE[1] - FINE[0]) * T, 1), axis=1))
        assert rows[f"v_max_{name}"][0] + T == pytest.approx(T * peak / 3.0, rel=1e-6)
    peak = np.max(np.abs(_fd(4.0 * _S(FINE)[:, None], (FINE[1] - FINE[0]) * 3.0, 1)))  # arc length on U2
    assert rows["v_max_U2"][0] + 3.0 == pytest.approx(3.0 * peak / 3.0, rel=1e-6)


def test_straight_acceleration_rows_are_the_peak_by_second_differences():
    # a_max_X = T* − T with T* the duration at which the peak acceleration is a_max; it scales as
    # 1/T², so T* = T·√(peak/a_max).
    c = _cycle()
    rows = _rows(acceleration(c, 0.0))
    for name, (a, b, T) in _straight(c).items():
        x = a + _S(FINE)[:, None] * (b - a)
        peak = np.max(np.linalg.norm(_fd(x, (FINE[1] - FINE[0]) * T, 2), axis=1))
        assert rows[f"a_max_{name}"][0] + T == pytest.approx(T * math.sqrt(peak / 10.0), rel=1e-5)


@pytest.mark.parametrize("radius", [0.5, 2.0, 40.0])
def test_arc_acceleration_rows_are_second_differences_on_a_circle(radius):
    # U2 runs δ = 4 m along a circle of radius R = 1/κ: at each sampled ρ, T*(ρ) = T·√(|a(ρ)|/a_max)
    # with |a(ρ)| the second difference of the position R(cos(s/R), sin(s/R)), s = s0 + δ S(ρ).
    c = _cycle()
    arc = _rows(acceleration(c, 1.0 / radius))["a_max_U2"]
    T, eps = 3.0, 1e-4
    rho = np.concatenate([ACCEL_RHO - eps, ACCEL_RHO, ACCEL_RHO + eps])
    s = 0.5 + 4.0 * _S(rho)
    x = radius * np.column_stack([np.cos(s / radius), np.sin(s / radius)])
    k = ACCEL_RHO.size
    accel = np.linalg.norm((x[2 * k :] - 2 * x[k : 2 * k] + x[:k]) / (eps * T) ** 2, axis=1)
    # compared as accelerations, a_max (T*/T)² = |a| (m/s²): at ρ = 0 and 1 both are 0, where the row's
    # fourth root would magnify the differences' rounding
    assert 10.0 * ((arc + T) / T) ** 2 == pytest.approx(accel, rel=1e-6, abs=1e-6)


def test_control_rows_are_the_nominal_control_by_finite_differences():
    # u = ẋ̄_d − A x̄_d (the controller's with e1 = e2 = 0), its position velocity by central
    # differences; u_max rows = T·‖u‖/u_max − T, ordered per ρ: A, U1, U3, then the arc on the path.
    m = mission()
    A, rest = np.array(m.A), np.array([0.3])
    c = _cycle()
    rows = _rows(control(c, m.path, A, rest))["u_max"]
    eps, want = 1e-6, []
    segments = list(_straight(c).values())
    for rho in SAMPLE_RHO:
        near = np.array([rho - eps, rho, rho + eps])
        motions = [(a + _S(near)[:, None] * (b - a), T) for a, b, T in segments]
        motions.append((m.path.point(0.5 + 4.0 * _S(near)), 3.0))
        for x, T in motions:
            vel = (x[2] - x[0]) / (2 * eps * T)
            u = np.concatenate([vel, np.zeros(1)]) - A @ np.concatenate([x[1], rest])
            want.append(T * np.linalg.norm(u) / 20.0 - T)
    assert rows == pytest.approx(np.array(want), rel=1e-6, abs=1e-7)


def test_energy_is_the_integral_of_the_squared_speed():
    c = _cycle()
    total = 0.0
    for a, b, T in [*_straight(c).values(), (np.zeros(1), np.array([4.0]), 3.0)]:
        t = FINE[1:-1] * T
        speed2 = np.sum(_fd(a + _S(FINE)[:, None] * (b - a), (FINE[1] - FINE[0]) * T, 1) ** 2, axis=1)
        inside = (t >= 0) & (t <= T)
        total += np.trapezoid(speed2[inside], t[inside])
    assert float(energy(c)) == pytest.approx(total, rel=1e-6)


def test_linkage_rows_are_eqs_22_and_24():
    # Uncertified: V_decay = ln V_exit − ln(V_in e^{−λ_a T_A}) (eq. 22, λ_a = 5); V_growth =
    # ln V_return − ln((V_exit + c) e^{λ_u T_U} − c) (eq. 24, λ_u = 2, c = 0.0027).
    law = growth_law(rates(mission(dwell__bound="paper")))
    c = _cycle()
    rows = _rows(linkage(c, law, Decay(2.5)))
    grown = lambda V, T: (V + 0.0027) * math.exp(2.0 * T) - 0.0027  # noqa: E731
    assert rows["V_decay"][0] == pytest.approx(math.log(0.004) - math.log(0.01 * math.exp(-5.0 * 2.0)), rel=1e-12)
    assert rows["V_growth"][0] == pytest.approx(math.log(0.02) - math.log(grown(0.004, 5.7)), rel=1e-12)
    # Certified, GPS certain on the first ρ* = 0.6 of A: the decay over 1.2 s, the tail's growth over 0.8 s.
    c = _cycle(rho=0.6, ell_certain=math.log(0.001))
    rows = _rows(linkage(c, law, Decay(2.5)))
    assert rows["V_decay"][0] == pytest.approx(math.log(0.001) - math.log(0.01 * math.exp(-5.0 * 1.2)), rel=1e-12)
    assert rows["V_tail"][0] == pytest.approx(math.log(0.004) - math.log(grown(0.001, 0.8)), rel=1e-12)


@pytest.mark.parametrize("exit_level", ["fixed", "free"])
def test_dwell_rows_are_eqs_18_and_19(exit_level):
    # dwell_a: the time V̄ still needs to decay (eq. 22) from V_exit to V_l, in s; dwell_u: eq. (24)
    # grown over T_U from V_l (the fixed exit level, the paper's eq. 19) or from V_exit (free), against
    # V_u − hold_V. V_exit = 0.004 differs from V_l = 1e-4, so the two starts differ.
    m = mission(dwell__bound="paper")
    law = growth_law(rates(m))
    c = _cycle(hold_V=0.01)
    rows = _rows(dwell(c, law, Decay(2.5), exit_level, m.V_l, m.V_u))
    if exit_level == "fixed":
        assert rows["dwell_a"][0] == pytest.approx((math.log(0.004) - math.log(m.V_l)) / 5.0 + MARGIN, rel=1e-12)
    else:
        assert "dwell_a" not in rows
    start = m.V_l if exit_level == "fixed" else 0.004
    grown = (start + 0.0027) * math.exp(2.0 * 5.7 * (1 + MARGIN)) - 0.0027
    assert rows["dwell_u"][0] == pytest.approx(math.log(grown) - math.log(m.V_u - 0.01), rel=1e-12)


@pytest.mark.parametrize("V_in", [1e-4, 0.01, 0.15])
def test_continuous_certified_radius_is_the_error_radius_of_the_decayed_bound(V_in):
    # Continuous loop, tracked: r(V̄) = √(2V̄) with V̄(t) = V_in e^{−λ_a t} (eq. 22, λ_a = 5), times
    # the sampled constraint's margin.
    radius = Radius(math.sqrt(2.0), Decay(2.5))
    t = np.linspace(0.0, 1.5, 7)
    got = radius(math.log(V_in), t, 0.3, 2.0, 1.5, 0.0, exp=np.exp)
    assert got == pytest.approx((1 + CERTIFY_MARGIN) * np.sqrt(2.0 * V_in * np.exp(-5.0 * t)), rel=1e-12)
