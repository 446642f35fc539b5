"""The certified accounting against an event-based second computation, and its soundness in simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from designer.planning.dwell import rates
from designer.planning.heuristic import heuristic_design
from designer.planning.phases import Design, Phase
from designer.prove.certificate import certify, error_radius
from designer.simulation.loop import simulate
from factories import mission, paper_bound


def laws(bound, gbar):
    """The decay and growth laws of V̄ (docs/design.md §2, §2b with k1 = k2 = 3 I, A = 0.5 I), written here."""
    lam_a = 5.0  # 2·min(3 − 0.5, 3) for the paper; −2 μ(A − k1) = 5 for the sharp bound
    decay = lambda V, dt: V * math.exp(-lam_a * dt)  # noqa: E731
    if bound == "paper":
        c = gbar**2 / (2 * 2.0)  # λ_u = 2 L_f + 1 = 2
        return decay, lambda V, dt: (V + c) * math.exp(2.0 * dt) - c
    mu = 0.5  # μ(A)
    return decay, lambda V, dt: 0.5 * (math.exp(mu * dt) * math.sqrt(2 * V) + gbar * math.expm1(mu * dt) / mu) ** 2


def event_based_bound(m, design):
    """The certified bound as a function of time, by locating the moment in each A and U3 phase where
    the reference comes within the error radius of X_u (root finding on the smoother-step profile).

    Independent of certify(): no time stepping; closed-form growth and decay laws written here.
    Valid for straight A and U3 segments on a disk (the depth is concave along them, so each
    crosses the radius once). Returns ``V_bar(t)`` for t in [0, mission time].
    """
    decay, growth = laws(m.dwell_bound, m.disturbance.gbar)
    S = lambda r: 6 * r**5 - 15 * r**4 + 10 * r**3  # noqa: E731
    R = m.gps.radius
    V, pieces = m.V0, []  # (t0, t1, switch time, V at t0, decays first)
    for ph in design.phases:
        a, b = np.array(ph.start), np.array(ph.end)
        depth = lambda tau: R - np.linalg.norm(a + S(tau / ph.duration) * (b - a))  # noqa: E731
        if ph.kind == "A":  # deep at the cushion, shallow at the exit: decay, then growth
            gap = lambda tau: depth(tau) - math.sqrt(2 * decay(V, tau))  # noqa: E731
            assert gap(0.0) > 0 and gap(ph.duration) < 0
            tau = brentq(gap, 0.0, ph.duration, xtol=1e-13)
            pieces.append((ph.t0, ph.t1, tau, V, True))
            V = growth(decay(V, tau), ph.duration - tau)
        elif ph.kind == "U3":  # outside, then ever deeper inside: growth, then decay once deep enough
            gap = lambda tau: depth(tau) - math.sqrt(2 * growth(V, tau))  # noqa: E731
            tau = brentq(gap, 0.0, ph.duration, xtol=1e-13) if gap(ph.duration) > 0 else ph.duration
            pieces.append((ph.t0, ph.t1, tau, V, False))
            V = decay(growth(V, tau), ph.duration - tau)
        else:  # U1, U2: outside X_a
            pieces.append((ph.t0, ph.t1, ph.duration, V, False))
            V = growth(V, ph.duration)

    def V_bar(t):
        out = []
        for tk in np.atleast_1d(t):
            t0, t1, tau, V0, decays = next(p for p in pieces if tk <= p[1] + 1e-12)
            s = tk - t0
            first, second = (decay, growth) if decays else (growth, decay)
            out.append(first(V0, s) if s <= tau else second(first(V0, tau), s - tau))
        return np.array(out)

    return V_bar


@pytest.mark.parametrize("bound", ["paper", "sharp"])
def test_certified_bound_matches_the_event_based_computation(bound):
    m = mission(dwell__bound=bound, design__kind="heuristic", simulation__loop="continuous")
    d = heuristic_design(m)
    cert = certify(m, d, dt=2e-5)
    ends = [ph.t1 for ph in d.phases]
    np.testing.assert_allclose(np.interp(ends, cert.t, cert.V_bar), event_based_bound(m, d)(ends), rtol=2e-3)


@pytest.mark.parametrize("bound", ["paper", "sharp"])
@pytest.mark.parametrize("dt", [3e-4, 1e-3, 4e-3, 0.0123, 0.05])
def test_certificate_is_conservative_at_every_step(bound, dt):
    # Time stepping may only lose: at every grid point the stepped bound is at least the exact one
    # (a step counts as with GPS only if both its ends are deep enough for the radius at its start).
    m = mission(dwell__bound=bound, design__kind="heuristic", simulation__loop="continuous")
    d = heuristic_design(m)
    cert = certify(m, d, dt=dt)
    exact = event_based_bound(m, d)(cert.t)
    assert np.all(cert.V_bar >= exact * (1 - 1e-9) - 1e-15), (cert.V_bar - exact).min()
    if dt >= 0.01:  # a coarse step is strictly more conservative somewhere (the test can tell)
        assert np.max(cert.V_bar - exact) > 1e-4


def test_error_radius_tracked_and_worst_case():
    # e2 ≡ 0 (reference starts at x̂(0), eq. 17): ‖e1‖ ≤ √(2V); for unknown e2: ‖e1‖ + ‖e2‖ ≤ 2√V.
    assert error_radius(paper_bound(), 0.18) == pytest.approx(math.sqrt(0.36))
    assert error_radius(paper_bound(design__certificate="worst_case"), 0.18) == pytest.approx(2 * math.sqrt(0.18))


def test_the_paper_heuristic_is_not_certified():
    # Its A segments end on the boundary and its dwell in X_u is at the bound: once the tail of A
    # counts as possibly without GPS, the bound exceeds V_u.
    m = paper_bound(design__kind="heuristic")
    cert = certify(m, heuristic_design(m))
    assert not cert.certified and cert.V_bar.max() > m.V_u


def test_worst_case_radius_cannot_certify_the_paper_start():
    # x̂(0) = (0.2, 0.3) lies 1 − √0.13 = 0.639 m inside the GPS disk, less than 2√V(0) = 0.767 m:
    # with the worst-case radius the very first step already counts as possibly without GPS.
    m = paper_bound(design__kind="heuristic", design__certificate="worst_case")
    cert = certify(m, heuristic_design(m))
    assert not cert.with_gps[0]
    assert 1 - math.sqrt(0.13) < 2 * math.sqrt(m.V0)


@pytest.mark.parametrize("disturbance", ["random", "worst_e1", "outward"])
def test_simulated_V_stays_under_the_certified_bound(disturbance):
    # The certificate is a bound on V for every disturbance within ḡ (by induction over the steps).
    m = paper_bound(design__kind="heuristic", simulation__loop="continuous")
    d = heuristic_design(m)
    cert = certify(m, d)
    run = simulate(m, d, [3], disturbance=disturbance, record=False)
    V = np.interp(cert.t, run.t, run.V[0])
    assert np.all(V <= cert.V_bar * (1 + 1e-6) + 1e-12)


def test_the_certificate_uses_the_dwell_rates():
    # The paper's rates (docs/design.md §2: λ_a = 5, λ_u = 2) drive the certificate: a reference that rests
    # deep inside X_a decays the bound by exactly e^{−λ_a t}; one that rests outside grows it by eq. (24).
    r = rates(paper_bound())
    assert (r.lambda_a, r.lambda_u) == (5.0, 2.0)
    m = paper_bound(simulation__loop="continuous")
    nan = float("nan")
    inside = Design("heuristic", (Phase("A", 0, 0.0, 1.0, (0.2, 0.3), (0.2, 0.3), nan, nan, m.V0, m.V0),), (0.5,), True)
    cert = certify(m, inside, dt=0.01)
    assert cert.with_gps.all()
    np.testing.assert_allclose(cert.V_bar, m.V0 * np.exp(-5.0 * cert.t), rtol=1e-12)
    outside = Design("heuristic", (Phase("U1", 0, 0.0, 0.5, (3.0, 0.0), (3.0, 0.0), nan, nan, m.V0, m.V0),), (0.5,), True)
    cert = certify(m, outside, dt=0.01)
    c = (0.06 * math.sqrt(3)) ** 2 / 4
    assert not cert.with_gps.any()
    np.testing.assert_allclose(cert.V_bar, (m.V0 + c) * np.exp(2.0 * cert.t) - c, rtol=1e-12)


# --------------------------------------------------------------------------- the digital loop's hold


@pytest.mark.parametrize("bound", ["paper", "sharp"])
@pytest.mark.parametrize("rate", [1000.0, 100.0])
def test_simulated_V_stays_under_the_held_bound(bound, rate):
    # Digital loop: u, v_r (with sgn e1) and the GPS flag held for 1 ms or 10 ms. Every disturbance
    # must keep V under the certified bound with the hold's terms, and ‖e2‖ under its bound.
    m = mission(dwell__bound=bound, design__kind="heuristic", simulation__control_rate=rate)
    d = heuristic_design(m)
    cert = certify(m, d)
    assert cert.hold.floor > 0 and cert.hold.e2.max() > 0
    periods = np.arange(cert.hold.e2.size) * cert.hold.period
    for disturbance in ("random", "worst_e1", "outward"):
        run = simulate(m, d, [5], disturbance=disturbance)
        V = np.interp(cert.t, run.t, run.V[0])
        assert np.all(V <= cert.V_bar * (1 + 1e-9) + 1e-12), (disturbance, (cert.V_bar - V).min())
        during = run.t < d.mission_time
        held = cert.hold.e2[np.minimum(np.floor(run.t[during] / cert.hold.period + 1e-9).astype(int), periods.size - 1)]
        assert np.all(np.linalg.norm(run.e2[0][during], axis=1) <= held * (1 + 1e-9))


@pytest.mark.parametrize("dt", [1e-3, 0.01, 0.05])
def test_held_certificate_is_conservative_at_every_step(dt):
    m = mission(design__kind="heuristic", simulation__control_rate=200.0)
    d = heuristic_design(m)
    cert = certify(m, d, dt=dt)
    run = simulate(m, d, [1], disturbance="outward", record=False)
    assert np.all(np.interp(cert.t, run.t, run.V[0]) <= cert.V_bar * (1 + 1e-9))
    assert cert.hold.period == 0.005 and cert.t[1] - cert.t[0] == pytest.approx(dt, rel=0.01)


def test_held_sliding_term_floor_against_a_hand_written_loop():
    # e1 alone, ė1 = (A − k1) e1 + g − ḡ sgn(e1(t_k)) with the sign held over h = 10 ms, A = 0.5 I,
    # k1 = 3 I, ḡ = 0.06√3 in R³, against two adversaries: g = ḡ e1/‖e1‖ (re-aimed every 0.1 ms) and
    # g = ḡ·sgn(e1)/√3 (against the held sign). ‖e1‖ must stay under R + (r0 − R) e^{−ℓ t}.
    from designer.prove.certificate import hold_terms

    m = mission(design__kind="heuristic", simulation__control_rate=100.0)
    hold = hold_terms(m, heuristic_design(m))
    gbar, h, fine = 0.06 * math.sqrt(3), 0.01, 100
    for aim in ("e1", "sign"):
        e1 = np.array([0.05, 0.012, -0.008])
        r0, worst = np.linalg.norm(e1), 0.0
        for k in range(300):  # 3 s
            held = gbar * np.sign(e1)
            for j in range(fine):
                g = gbar * e1 / np.linalg.norm(e1) if aim == "e1" else gbar * np.sign(e1) / math.sqrt(3)
                e1 = e1 + (h / fine) * (-2.5 * e1 + g - held)  # Euler at 0.1 ms: the hold dominates
                t = k * h + (j + 1) * h / fine
                worst = max(worst, np.linalg.norm(e1) - (hold.floor + (r0 - hold.floor) * math.exp(-hold.rate * t)))
        assert worst <= 0.0, (aim, worst)
        assert np.linalg.norm(e1) > 1e-4  # the hold does leave a floor (the bound is not vacuous)


def test_hold_floor_scales_with_the_root_of_the_period():
    from designer.prove.certificate import hold_terms

    terms = [hold_terms(mission(design__kind="heuristic", simulation__control_rate=rate), heuristic_design(mission()))
             for rate in (250.0, 1000.0)]
    # R ≈ b√(h/ℓ) + c/ℓ: four times the period, twice the floor and a little more (the term c ∝ h)
    assert 2.0 < terms[0].floor / terms[1].floor < 2.3
    assert terms[0].e2.max() / terms[1].e2.max() == pytest.approx(4.0, rel=0.05)  # r2 ≈ h·a/(2 λ(k2))
    cont = hold_terms(mission(simulation__loop="continuous"), heuristic_design(mission()))
    assert cont.floor == 0.0 and cont.e2.size == 0 and cont.rate == 2.5


@pytest.mark.parametrize("bound", ["sharp", "paper"])
def test_certified_designs_stay_certified_under_the_1kHz_loop(bound):
    # The NLP's certified design (made under either loop: the NLP does not see the hold) keeps a
    # non-negative margin once the hold's terms are included, and the digital runs stay under V̄.
    from designer.pipeline import make_design

    m = mission(dwell__bound=bound)
    d = make_design(m)
    assert d.certified and m.simulation.control_rate == 1000.0
    held, ideal = certify(m, d), certify(mission(dwell__bound=bound, simulation__loop="continuous"), d)
    assert held.margin >= 0.0 and held.margin <= ideal.margin + 1e-12
    for disturbance in ("worst_e1", "outward"):
        run = simulate(m, d, [0], disturbance=disturbance, record=False)
        assert np.all(np.interp(held.t, run.t, run.V[0]) <= held.V_bar * (1 + 1e-9) + 1e-12)


# --------------------------------------------------------------------------- the hold's terms in closed form

H = 0.01  # a 100 Hz loop


def _held_mission(**overrides):
    return mission(simulation__control_rate=1 / H, **overrides)


def _straight(a, b, T):
    nan = float("nan")
    return Design("heuristic", (Phase("A", 0, 0.0, T, a, b, nan, nan, 0.1, 0.1),), (math.pi / 6,), True)


def _e2_recursion(a, b, T, periods):
    """‖e2‖ per control period for one straight smoother-step move, from the docstring's recursion
    with the move's analytic speed S′d/T and acceleration S″d/T² (A = 0.5 I, k2 = 3 I), written here:
    the samples driven by the speed alone (the chord feed-forward), the acceleration's h²/8 within."""
    d = np.linalg.norm(np.subtract(b, a))
    alpha, gamma = 0.5, math.exp(0.5 * H)
    theta = (1 - 3 * H) + 0.5 * H**2 * alpha * gamma * 3
    out, rho = [], 0.0
    for k in range(periods):
        r = np.clip(np.linspace(k * H, (k + 1) * H, 101) / T, 0, 1)
        v = float(np.max(30 * r**2 * (1 - r) ** 2)) * d / T
        acc = float(np.max(np.abs(60 * r * (1 - r) * (1 - 2 * r)))) * d / T**2
        drive = 0.5 * H**2 * alpha * gamma * v
        out.append(rho + 0.5 * H**2 * alpha * gamma * (3 * rho + v) + acc * H**2 / 8)
        rho = theta * rho + drive
    return np.array(out)


def _floor_and_rate():
    """R and ℓ of the docstring for the paper's gains at h = 10 ms: π = ‖A − k1‖ = 2.5, κ1 = 3, n = 3."""
    gbar, gamma = 0.06 * math.sqrt(3), math.exp(0.5 * H)
    b = gbar * (1 + math.sqrt(3))
    kappa = H * gamma / (1 - H * gamma * 2.5)
    ell = 5.0 / 2 - kappa * 2.5 * 3
    c = kappa * b * (2.5 + 3)
    return (c + math.sqrt(c * c + 4 * ell * kappa * b * b)) / (2 * ell), ell


def _component_floor_and_beta():
    """R_c = √3·2ḡφ(h) and β = e^{ah} − kφ(h) of designer.prove.components for the paper's A = 0.5 I,
    k1 = 3 I at h = 10 ms, φ(h) = (e^{ah} − 1)/a."""
    gbar, phi = 0.06 * math.sqrt(3), math.expm1(0.5 * H) / 0.5
    return math.sqrt(3) * 2 * gbar * phi, math.exp(0.5 * H) - 3 * phi


@pytest.mark.parametrize("bound", ["sharp", "paper"])
def test_hold_terms_in_closed_form(bound):
    from designer.prove.certificate import hold_terms

    m = _held_mission(dwell__bound=bound, **BIG_DISK)
    a, b, T = (0.2, 0.3), (20.0, 5.0), 2.0
    hold = hold_terms(m, _straight(a, b, T))
    R, ell = _floor_and_rate()
    assert hold.floor == pytest.approx(R, rel=1e-12) and hold.rate == pytest.approx(ell, rel=1e-12)
    expected = _e2_recursion(a, b, T, hold.e2.size)
    # The code samples the acceleration 4 times a period and widens each difference to its
    # neighbours (up to h/4 into the next period): a little above the exact peaks, never below.
    assert np.all(hold.e2 >= expected * (1 - 1e-9))
    np.testing.assert_allclose(hold.e2, expected, rtol=0.15, atol=1e-12)


BIG_DISK = dict(gps__radius=50.0, path__radius=60.0)


def test_held_bound_rests_on_its_floor_when_the_estimate_starts_exact():
    # x(0) = x̂(0): ‖e1‖ starts at 0 but is only sure to stay under the floors, R (norm) and R_c
    # (components, far smaller): V̄ = ½R_c² + ½ r2² from the first step on.
    m = _held_mission(initial__x=[0.2, 0.3, math.pi / 6], **BIG_DISK)
    assert m.V0 == 0.0
    d = _straight((0.2, 0.3), (20.0, 5.0), 2.0)
    cert = certify(m, d)
    R, _ = _floor_and_rate()
    Rc, _ = _component_floor_and_beta()
    assert Rc < R / 5
    assert cert.with_gps.all()
    above = cert.V_bar - 0.5 * Rc**2
    assert above[0] < 0  # at t = 0, V̄ = V(0) = 0
    e2 = cert.hold.e2[np.minimum((cert.t / H + 1e-9).astype(int), cert.hold.e2.size - 1)]
    assert np.all(above[1:] >= 0.5 * e2[1:] ** 2 * (1 - 1e-9))  # e2 counted in V̄ at every step
    assert np.all(above <= 0.5 * cert.hold.e2.max() ** 2 * (1 + 1e-9))


def test_held_certificate_loses_gps_where_the_window_says():
    # A radial move out to the boundary of the unit disk (paper.yaml), then on outwards: GPS is
    # certain up to the first step whose window [t_k − h, t_{k+1}] comes within r̄1 + r2 of X_u,
    # with r̄1 stepped as the smaller of the norm law (towards R at rate ℓ, from the last bound) and
    # the component law √(β^{2j} r̄1(0)² + R_c²) in period j while it is certain, the depth 1 − ‖p‖.
    m = _held_mission()
    start = np.array([0.2, 0.3])
    edge = start / np.linalg.norm(start)
    T = 1.5
    nan = float("nan")
    d = Design("heuristic", (Phase("A", 0, 0.0, T, tuple(start), tuple(edge), nan, nan, 0.1, 0.1),
                             Phase("U1", 0, T, 0.5, tuple(edge), tuple(2 * edge), nan, nan, 0.1, 0.1)), (math.pi / 6,), True)
    cert = certify(m, d)
    R, ell = _floor_and_rate()
    t = cert.t
    S = lambda r: 6 * r**5 - 15 * r**4 + 10 * r**3  # noqa: E731
    rad = np.where(t <= T, np.linalg.norm(start) + S(np.clip(t / T, 0, 1)) * (1 - np.linalg.norm(start)), 1 + S(np.clip((t - T) / 0.5, 0, 1)))
    depth = 1 - rad
    Rc, beta = _component_floor_and_beta()
    r0 = math.sqrt(2 * m.V0)
    r1 = np.empty(t.size)
    r1[0] = r0
    for k in range(t.size - 1):
        j = max(math.floor(t[k + 1] / H - 1e-9), 0)
        norm = R + (max(r1[k], R) - R) * math.exp(-ell * (t[k + 1] - t[k]))
        r1[k + 1] = min(norm, math.sqrt(beta ** (2 * j) * r0**2 + Rc**2))
    back = round(H / (t[1] - t[0]))
    e2 = cert.hold.e2
    first = None
    for k in range(t.size - 1):
        lo = max(0, k - back)
        p0, p1 = min(int(t[lo] / H), e2.size - 1), min(math.ceil(t[k + 1] / H) + 1, e2.size)
        if depth[lo : k + 2].min() < r1[lo] + e2[p0:p1].max():
            first = k
            break
    assert first is not None and 0.5 < t[first] < T
    assert cert.with_gps[:first].all() and not cert.with_gps[first], (first, np.argmin(cert.with_gps))


def test_margin_is_taken_at_the_largest_bound():
    # A reference resting deep inside X_a: V̄ only decays, so its largest value is V(0) and the margin
    # V_u − V(0) — not V_u minus the last value.
    m = paper_bound(simulation__loop="continuous")
    nan = float("nan")
    inside = Design("heuristic", (Phase("A", 0, 0.0, 1.0, (0.2, 0.3), (0.2, 0.3), nan, nan, m.V0, m.V0),), (0.5,), True)
    assert certify(m, inside).margin == pytest.approx(m.V_u - m.V0, rel=1e-12)
    assert certify(mission(), inside).margin == pytest.approx(m.V_u - m.V0, rel=1e-12)
