"""Dwell-time theory (designer/planning/dwell.py) against docs/design.md §2 and hand-computed closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from designer.planning.dwell import expm1_ratio, log_norm, rates
from factories import mission

GBAR = 0.06 * math.sqrt(3)  # docs/design.md §1: ‖g‖ ≤ 0.06·√3 for components uniform in [0, 0.06]
V_U, V_L = 0.2025, 1e-4  # problems/paper.yaml, docs/design.md §2


@pytest.fixture(scope="module")
def r():
    """The paper's rates under the paper's bound, eq. (24)."""
    return rates(mission(dwell__bound="paper"))


def test_paper_rates(r):
    # docs/design.md §2: λ_a = 2 min(3 − 0.5, 3) = 5, λ_u = 2·0.5 + 1 = 2 for the paper.
    assert r.lambda_a == pytest.approx(5.0, rel=1e-14)
    assert r.lambda_u == pytest.approx(2.0, rel=1e-14)
    assert r.gbar == pytest.approx(GBAR, rel=1e-14)
    # c = ḡ²/(2 λ_u) = 0.0108/4 = 0.0027
    assert r.c == pytest.approx(GBAR**2 / (2 * 2.0), rel=1e-14)
    assert r.c == pytest.approx(0.0027, rel=1e-12)
    assert (r.V_u, r.V_l) == (V_U, V_L)


def test_paper_dwell_times_by_hand(r):
    c = GBAR**2 / 4.0
    # eq. (19) from V_l: (1/2) ln((0.2025 + 0.0027)/(1e-4 + 0.0027)) = 2.1472 s
    dt_u = math.log((V_U + c) / (V_L + c)) / 2.0
    assert round(dt_u, 4) == 2.1472
    assert r.dt_u_max(V_L) == pytest.approx(dt_u, rel=1e-13)
    # eq. (18) from V_u: (1/5) ln(0.2025/1e-4) = ln(2025)/5 = 1.5227 s
    dt_a = math.log(V_U / V_L) / 5.0
    assert round(dt_a, 4) == 1.5227
    assert r.dt_a_min(V_U) == pytest.approx(dt_a, rel=1e-13)
    # explicit targets
    assert r.dt_a_min(0.1, 0.01) == pytest.approx(math.log(10.0) / 5.0, rel=1e-13)
    assert r.dt_u_max(0.01, 0.1) == pytest.approx(math.log((0.1 + c) / (0.01 + c)) / 2.0, rel=1e-13)


def test_decay_and_growth_closed_forms(r):
    c = GBAR**2 / 4.0
    for V, dt in [(0.1, 0.3), (1e-4, 2.0), (0.2025, 0.0), (0.0, 1.0)]:
        assert r.decay(V, dt) == pytest.approx(V * math.exp(-5.0 * dt), rel=1e-14, abs=1e-300)
        assert r.growth(V, dt) == pytest.approx((V + c) * math.exp(2.0 * dt) - c, rel=1e-13)
    # vectorised
    V = np.array([0.1, 0.01]); dt = np.array([0.2, 0.5])
    np.testing.assert_allclose(r.decay(V, dt), V * np.exp(-5.0 * dt), rtol=1e-14)


@pytest.mark.parametrize("V", [1e-6, 1e-4, 3e-3, 0.05, 0.2])
def test_bounds_propagate_consistently(r, V):
    # Growing for exactly the allowed time lands on V_u; decaying from V_u for the least time lands on V_l.
    assert r.growth(V, r.dt_u_max(V)) == pytest.approx(V_U, rel=1e-12)
    assert r.decay(V_U, r.dt_a_min(V_U)) == pytest.approx(V_L, rel=1e-12)
    if V > V_L:
        assert r.decay(V, r.dt_a_min(V)) == pytest.approx(V_L, rel=1e-12)


def test_growth_bound_solves_the_ode(r):
    # eq. (24) is the solution of dV/dt = λ_u V + ḡ²/2 (docs/design.md §2); integrate it independently.
    lam, gbar = 2.0, GBAR
    for V0 in (0.0, 1e-4, 0.05):
        t = np.linspace(0.0, 2.5, 26)
        sol = solve_ivp(lambda _t, v: lam * v + gbar**2 / 2.0, (0.0, 2.5), [V0], t_eval=t, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(r.growth(V0, t), sol.y[0], rtol=1e-8, atol=1e-12)
    # and the decay bound solves dV/dt = −λ_a V
    sol = solve_ivp(lambda _t, v: -5.0 * v, (0.0, 2.0), [0.2], t_eval=t[:21], rtol=1e-11, atol=1e-16)
    np.testing.assert_allclose(r.decay(0.2, t[:21]), sol.y[0], rtol=1e-8)


@pytest.mark.parametrize("V", [0.0, 1e-8, 5e-5, V_L])
def test_dt_a_min_is_zero_below_V_l(r, V):
    assert r.dt_a_min(V) == 0.0


def test_dt_u_max_at_V_u_is_zero(r):
    assert r.dt_u_max(V_U) == pytest.approx(0.0, abs=1e-15)


def test_non_symmetric_gain_uses_the_symmetric_part():
    # k1 = [[3, 2, 0], [0, 3, 0], [0, 0, 4]] has eigenvalues 3, 3, 4, but its symmetric part
    # [[3, 1, 0], [1, 3, 0], [0, 0, 4]] has eigenvalues 2, 4, 4: e1ᵀ k1 e1 ≥ 2 ‖e1‖².
    k1 = [[3.0, 2.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 4.0]]
    r = rates(mission(gains__k1=k1, dwell__bound="paper"))
    assert r.lambda_a == pytest.approx(2.0 * min(2.0 - 0.5, 3.0), rel=1e-12)  # = 3, not 5
    # A skew part adds nothing: 3 I + skew → λ_min of the symmetric part = 3 → λ_a = 5.
    r = rates(mission(gains__k1=[[3.0, 1.0, 0.0], [-1.0, 3.0, 0.0], [0.0, 0.0, 3.0]], dwell__bound="paper"))
    assert r.lambda_a == pytest.approx(5.0, rel=1e-12)


def test_non_scalar_gains_and_dynamics():
    # k2 = diag(4, 1.5, 5): λ_min = 1.5 → λ_a = 2 min(3 − 0.5, 1.5) = 3
    r = rates(mission(gains__k2=[4.0, 1.5, 5.0], dwell__bound="paper"))
    assert r.lambda_a == pytest.approx(3.0, rel=1e-12)
    # A = [[0, 1, 0], [0, 0, 0], [0, 0, 0]]: ‖A‖₂ = 1 → λ_u = 3, λ_a = 2 min(3 − 1, 3) = 4
    r = rates(mission(dynamics__A=[[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], dwell__bound="paper"))
    assert r.lambda_u == pytest.approx(3.0, rel=1e-12)
    assert r.lambda_a == pytest.approx(4.0, rel=1e-12)
    assert r.c == pytest.approx(GBAR**2 / 6.0, rel=1e-12)


# --------------------------------------------------------------------------- the sharp bound (docs/design.md §2b)


def test_sharp_is_the_default_and_matches_design_md():
    r = rates(mission())
    assert r.bound == "sharp"
    # docs/design.md §2b: μ(0.5 I) = 0.5, r from √(2V_l) to √(2V_u): Δt_u = 2·ln(0.84425/0.22199) = 2.6716 s.
    q_l, q_u, off = math.sqrt(2 * V_L), math.sqrt(2 * V_U), GBAR / 0.5
    assert abs(q_u + off - 0.84425) < 1e-5 and abs(q_l + off - 0.22199) < 1e-5
    assert round(r.dt_u_max(V_L), 4) == 2.6716
    assert r.dt_u_max(V_L) == pytest.approx(2.0 * math.log((q_u + off) / (q_l + off)), rel=1e-13)
    # With GPS ‖e1‖ decays at −μ(A − k1) = 2.5, V at 5: the same Δt_a = 1.5227 s as the paper.
    assert r.lambda_a == pytest.approx(5.0, rel=1e-14)
    assert round(r.dt_a_min(V_U), 4) == 1.5227


def test_sharp_bound_with_no_drift_is_linear():
    # docs/design.md §2b: A = 0, ḡ = 0.01√2, V_u = 2, V_l = 1e-4: Δt_u = (2 − 0.01414)/0.01414 = 140.4 s,
    # against the paper's 9.21 s.
    over = dict(dynamics__A=0.0, initial__x=[0.1, 0.2], initial__x_hat=[0.2, 0.3], gains__k1=3.0, gains__k2=3.0,
                disturbance__low=-0.01, disturbance__high=0.01, bounds__V_u=2.0, bounds__V_l=1e-4,
                design__cushion_depth=0.0, gps__radius=5.0, path__radius=6.0)
    over.pop("design__cushion_depth")
    r = rates(mission(**over))
    gbar = 0.01 * math.sqrt(2)
    assert r.gbar == pytest.approx(gbar, rel=1e-14) and r.grow == 0.0
    assert r.dt_u_max(1e-4) == pytest.approx((2.0 - math.sqrt(2e-4)) / gbar, rel=1e-12)
    assert round(r.dt_u_max(1e-4), 1) == 140.4
    paper = rates(mission(**over, dwell__bound="paper"))
    assert round(paper.dt_u_max(1e-4), 2) == 9.21
    # growth is r + ḡ t, V = ½ r²
    assert r.growth(1e-4, 10.0) == pytest.approx(0.5 * (math.sqrt(2e-4) + gbar * 10.0) ** 2, rel=1e-13)


def test_sharp_bound_is_never_looser_than_the_paper():
    sharp, paper = rates(mission()), rates(mission(dwell__bound="paper"))
    for V in (0.0, 1e-6, 1e-4, 0.01, 0.1):
        for dt in (0.0, 0.1, 1.0, 3.0):
            assert sharp.growth(V, dt) <= paper.growth(V, dt) * (1 + 1e-12) + 1e-300


def test_sharp_growth_solves_the_norm_comparison_ode():
    # dr/dt = μ r + ḡ (docs/design.md §2b), integrated independently; V = ½ r².
    r = rates(mission())
    t = np.linspace(0.0, 3.0, 31)
    for V0 in (0.0, 1e-4, 0.05):
        sol = solve_ivp(lambda _t, q: 0.5 * q + GBAR, (0.0, 3.0), [math.sqrt(2 * V0)], t_eval=t, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(r.growth(V0, t), 0.5 * sol.y[0] ** 2, rtol=1e-8, atol=1e-14)


def test_sharp_bound_uses_the_log_norm_not_the_spectral_norm():
    # A = [[0, 2], [0, 0]] (nilpotent, non-symmetric): ‖A‖₂ = 2, μ(A) = λ_max([[0, 1], [1, 0]]) = 1.
    A = [[0.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    r = rates(mission(dynamics__A=A, gains__k1=4.0))
    assert r.grow == pytest.approx(1.0, rel=1e-12)
    assert rates(mission(dynamics__A=A, gains__k1=4.0, dwell__bound="paper")).lambda_u == pytest.approx(5.0, rel=1e-12)
    # and it holds: the worst over directions of the true ‖e1(t)‖ under ė1 = A e1 + g, ‖g‖ ≤ ḡ with
    # g = ḡ e1/‖e1‖ stays below the bound, from every start direction.
    M = np.array(A)[:2, :2]
    for angle in np.linspace(0.0, np.pi, 13):
        e0 = 0.01 * np.array([math.cos(angle), math.sin(angle)])
        rhs = lambda _t, e: M @ e + GBAR * e / np.linalg.norm(e)  # noqa: E731
        sol = solve_ivp(rhs, (0.0, 2.0), e0, t_eval=np.linspace(0, 2, 21), rtol=1e-10, atol=1e-13)
        bound = np.sqrt(2.0 * r.growth(0.5 * 0.01**2, sol.t))
        assert np.all(np.linalg.norm(sol.y, axis=0) <= bound * (1 + 1e-9))
    # the paper's ‖A‖₂ would be far looser at the same time
    assert r.dt_u_max(1e-4) > rates(mission(dynamics__A=A, gains__k1=4.0, dwell__bound="paper")).dt_u_max(1e-4)
    # with GPS: λ_a = −2 μ(A − k1), here μ([[−4, 2], [0, −4]] ⊕ −4) = −3
    assert r.lambda_a == pytest.approx(6.0, rel=1e-12)


def test_stable_drift_saturates():
    # μ(A) = −0.5: r1 tends to ḡ/0.5 = 0.2078; a V_u whose radius lies beyond it is never reached.
    r = rates(mission(dynamics__A=-0.5))
    assert r.dt_u_max(1e-4) == math.inf
    # and one below it is reached in the closed-form time
    r = rates(mission(dynamics__A=-0.5, bounds__V_u=0.01, bounds__V_l=1e-5, initial__x_hat=[0.1, 0.2, 0.0]))
    q0, q1, off = math.sqrt(2e-5), math.sqrt(0.02), GBAR / -0.5
    assert r.dt_u_max(1e-5) == pytest.approx(math.log((q1 + off) / (q0 + off)) / -0.5, rel=1e-12)
    assert r.growth(1e-5, r.dt_u_max(1e-5)) == pytest.approx(0.01, rel=1e-10)


def test_expm1_ratio():
    assert expm1_ratio(0.0) == 1.0
    for x in (1e-12, -1e-9, 1e-3, 0.7, -2.0):
        assert expm1_ratio(x) == pytest.approx(math.expm1(x) / x, rel=1e-12)


def test_log_norm():
    assert log_norm([[1.0, 3.0], [-3.0, 1.0]]) == pytest.approx(1.0, rel=1e-14)  # skew part adds nothing
    assert log_norm([[-1.0, 0.0], [0.0, 2.0]]) == pytest.approx(2.0, rel=1e-14)


