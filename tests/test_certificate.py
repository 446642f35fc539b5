"""The certified accounting against an event-based second computation, and its soundness in simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from designer.certificate import certify, error_radius
from designer.dwell import rates
from designer.heuristic import heuristic_design
from designer.simulation import simulate
from factories import paper_bound


def event_based_bound(m, design):
    """The certified bound at each phase end, by locating the moment in each A phase where the
    reference comes within the error radius of X_u (root finding on the smoother-step profile).

    Independent of certify(): no time stepping; closed-form growth and decay laws written here.
    Valid for radial A segments on a disk, where the depth decreases monotonically near the exit.
    """
    lam_a = 2 * min(3.0 - 0.5, 3.0)  # DESIGN.md §2 with k1 = k2 = 3 I, L_f = 0.5
    lam_u = 2 * 0.5 + 1
    c = m.disturbance.gbar**2 / (2 * lam_u)
    decay = lambda V, dt: V * math.exp(-lam_a * dt)  # noqa: E731
    growth = lambda V, dt: (V + c) * math.exp(lam_u * dt) - c  # noqa: E731
    S = lambda r: 6 * r**5 - 15 * r**4 + 10 * r**3  # noqa: E731
    R = m.gps.radius
    V, ends = m.V0, []
    for ph in design.phases:
        a, b = np.array(ph.start), np.array(ph.end)
        depth = lambda tau: R - np.linalg.norm(a + S(tau / ph.duration) * (b - a))  # noqa: E731
        if ph.kind == "A":  # deep at the cushion, shallow at the exit: decay, then growth
            gap = lambda tau: depth(tau) - math.sqrt(2 * decay(V, tau))  # noqa: E731
            assert gap(0.0) > 0 and gap(ph.duration) < 0
            tau = brentq(gap, 0.0, ph.duration, xtol=1e-12)
            V = growth(decay(V, tau), ph.duration - tau)
        elif ph.kind == "U3":  # outside, then ever deeper inside: growth, then decay once deep enough
            gap = lambda tau: depth(tau) - math.sqrt(2 * growth(V, tau))  # noqa: E731
            if gap(ph.duration) > 0:
                tau = brentq(gap, 0.0, ph.duration, xtol=1e-12)
                V = decay(growth(V, tau), ph.duration - tau)
            else:
                V = growth(V, ph.duration)
        else:  # U1, U2: outside X_a
            V = growth(V, ph.duration)
        ends.append(V)
    return np.array(ends)


def test_certified_bound_matches_the_event_based_computation():
    m = paper_bound(design__kind="heuristic")
    d = heuristic_design(m)
    cert = certify(m, d, dt=2e-5)
    ends = np.interp([ph.t1 for ph in d.phases], cert.t, cert.V_bar)
    np.testing.assert_allclose(ends, event_based_bound(m, d), rtol=2e-3)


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
    m = paper_bound(design__kind="heuristic")
    d = heuristic_design(m)
    cert = certify(m, d)
    run = simulate(m, d, [3], disturbance=disturbance, record=False)
    V = np.interp(cert.t, run.t, run.V[0])
    assert np.all(V <= cert.V_bar * (1 + 1e-6) + 1e-12)


def test_rates_match_those_used_by_the_certificate():
    r = rates(paper_bound())
    assert (r.lambda_a, r.lambda_u) == (5.0, 2.0)
