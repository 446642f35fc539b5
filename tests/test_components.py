"""The component-wise law of the held correction (designer.prove.components), against integrations
of the held dynamics made here, the closed form of r_* for the sharp law, and the digital loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.mission.model import load_mission
from designer.prove.components import component_law

PAPER = "problems/paper.yaml"


def _held_period(a, k, gbar, E, g, h, substeps=2000):
    """|e(s)| over one period of ė = a e + g − k E − ḡ sgn E from e(0) = E (exact for constant g),
    by the closed form of a linear scalar ODE with a constant input, at ``substeps`` times."""
    s = np.linspace(0.0, h, substeps + 1)
    drive = g - k * E - gbar * np.sign(E)
    growth = np.exp(a * s)
    phi = s if a == 0.0 else np.expm1(a * s) / a
    return np.abs(growth * E + phi * drive)


@pytest.mark.parametrize("rate", [1000, 100, 50, 20])
def test_floor_and_contraction_bound_one_held_period(rate):
    m = load_mission(PAPER).replace("simulation.control_rate", rate)
    law = component_law(m)
    h, gbar, a, k = 1.0 / rate, m.disturbance.gbar, 0.5, 3.0
    phi = math.expm1(a * h) / a
    beta = math.exp(a * h) - k * phi
    assert law.beta == pytest.approx(beta, rel=1e-12)
    assert law.floor == pytest.approx(math.sqrt(3) * 2 * gbar * phi, rel=1e-12)
    F = 2 * gbar * phi
    worst = 0.0
    for E in np.concatenate([np.linspace(-0.05, 0.05, 41), [0.0, F / 2, -F]]):
        for g in np.linspace(-gbar, gbar, 9):
            e = _held_period(a, k, gbar, E, g, h)
            bound = max(beta * abs(E), F)
            assert e[-1] <= bound * (1 + 1e-12) + 1e-15  # at the next sample
            assert e.max() <= max(abs(E), F) * (1 + 1e-12) + 1e-15  # within the period
            worst = max(worst, e[-1] / bound)
    assert worst > 0.999  # the bound is attained (g = −ḡ sgn E from a small E reaches F)


def _entry_closed_form(gbar, mu, h, n):
    """r_* of the sharp law with identical components: the root of (e^{μs}ρ + ḡφ)² = ρ² + R_c², a
    quadratic in ρ, largest over s ∈ (0, h]."""
    s = np.linspace(h / 1000, h, 1000)
    phi = np.expm1(mu * s) / mu
    qa, qb, qc = np.expm1(2 * mu * s), 2 * np.exp(mu * s) * gbar * phi, (gbar * phi) ** 2 - n * (2 * gbar * phi) ** 2
    return float(np.max((-qb + np.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa)))


@pytest.mark.parametrize("rate", [1000, 100, 50])
def test_entry_level_matches_the_sharp_laws_closed_form(rate):
    m = load_mission(PAPER).replace("simulation.control_rate", rate)
    law = component_law(m)
    assert law.entry == pytest.approx(_entry_closed_form(m.disturbance.gbar, 0.5, 1.0 / rate, 3), rel=1e-6)


def test_entry_level_is_where_a_held_period_stops_outgrowing_the_growth_law():
    m = load_mission(PAPER).replace("simulation.control_rate", 50)
    law = component_law(m)
    h, gbar, mu = 0.02, m.disturbance.gbar, 0.5
    s = np.linspace(h / 500, h, 500)
    phi = np.expm1(mu * s) / mu
    Rc2 = 3 * (2 * gbar * phi) ** 2
    grown = lambda rho: np.exp(mu * s) * rho + gbar * phi  # noqa: E731  sharp law, ‖e1‖ without GPS
    assert np.all(law.entry**2 + Rc2 <= grown(law.entry) ** 2 * (1 + 1e-9))
    assert np.any((0.98 * law.entry) ** 2 + Rc2 > grown(0.98 * law.entry) ** 2)


def test_stretch_bound_holds_in_the_digital_loop_under_adversarial_constants():
    """Flag on throughout (the first 1.2 s of the first A, inside a GPS disk of 40 m): ‖e1‖ of the
    real loop against √(β^{2j} r0² + R_c²) in period j, under constant vectors and the e1-aligned adversary."""
    from designer.simulation.loop import simulate
    from designer.planning.heuristic import heuristic_design

    m = (load_mission(PAPER).replace("simulation.control_rate", 50)
         .replace("field.domain", [[-50.0, 50.0], [-50.0, 50.0]]).replace("path.radius", 45.0).replace("gps.radius", 40.0)
         .replace("design.kind", "heuristic").replace("design.v_max", 200.0))
    law = component_law(m)
    d = heuristic_design(m)
    gbar = m.disturbance.gbar
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(12, 3))
    dirs = gbar * dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    run = simulate(m, d, [0], disturbance="signal", signal=dirs[:, None, :].repeat(40, axis=1))
    keep = run.t <= 1.2
    assert run.gps[:, keep].all()
    r0 = float(np.linalg.norm(np.subtract(m.x0, m.x_hat0)))
    periods = np.floor(run.t[keep] / law.period - 1e-9).clip(0)
    bound = law.within(r0, periods)
    e1 = np.linalg.norm(run.e1[:, keep], axis=2)
    assert np.all(e1 <= bound * (1 + 1e-9))
    assert np.max(e1 / bound) > 0.5  # not loose by orders of magnitude
    worst_e1 = simulate(m, d, [0], disturbance="worst_e1")
    assert np.all(np.linalg.norm(worst_e1.e1[0, keep], axis=1) <= bound * (1 + 1e-9))


def test_component_law_applies_only_where_its_argument_holds():
    m = load_mission(PAPER)
    assert component_law(m.replace("simulation.loop", "continuous")) is None
    assert component_law(m.replace("dynamics.A", [[0.5, 0.1, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]])) is None
    assert component_law(m.replace("gains.k1", [[3.0, 0.2, 0.0], [0.2, 3.0, 0.0], [0.0, 0.0, 3.0]])) is None
    assert component_law(m.replace("dynamics.A", -0.5)) is None  # a shrinking growth law
    assert component_law(m) is not None


@pytest.mark.parametrize("rate, seconds", [(100, 6.3955), (50, 8.1779)])
def test_the_paper_is_certified_at_the_rates_robots_run(rate, seconds):
    """Issue 21: paper.yaml got no certified design at 100 Hz or 50 Hz; with the chord feed-forward
    and the component law it is certified (README's table), and its worst cases pass every check."""
    from designer.pipeline import assessed_design
    from designer.prove.validation import validate_run
    from designer.simulation.loop import simulate

    m = load_mission(PAPER).replace("simulation.control_rate", rate)
    a = assessed_design(m)
    assert a.claim is not None and a.certificate.margin > 0
    assert a.design.mission_time == pytest.approx(seconds, abs=5e-4)
    for disturbance in ("worst_e1", "outward"):
        run = simulate(m, a.design, [0], disturbance=disturbance)
        assert all(c.passed for c in validate_run(m, run, 0, a.exit_levels, a.claim))


@pytest.mark.parametrize("rate", [1000, 50])
def test_stretch_bound_rate_and_entry_are_their_closed_forms(rate):
    # √(β^{2j} r0² + R_c²) in period j of a stretch (the start term falls by β² a period, i.e. at
    # −ln β / h); after certain GPS the growth starts from √(r_w² + R_c²), never below r_*. β, R_c
    # written out for the paper: a = 0.5, k = 3, n = 3.
    m = load_mission(PAPER).replace("simulation.control_rate", rate)
    law = component_law(m)
    h, gbar = 1.0 / rate, m.disturbance.gbar
    phi = math.expm1(0.5 * h) / 0.5
    beta, Rc = math.exp(0.5 * h) - 3.0 * phi, math.sqrt(3) * 2 * gbar * phi
    j = np.arange(0, 400, 7)
    for r0 in (0.0, 1e-3, 0.3):
        assert law.within(r0, j) == pytest.approx(np.sqrt(beta ** (2 * j) * r0**2 + Rc**2), rel=1e-12)
    assert law.rate == pytest.approx(-math.log(beta) / h, rel=1e-12)
    for window in (0.0, 0.5 * law.entry, law.entry, 0.02, 0.4):
        assert law.entering(window) == pytest.approx(max(math.hypot(window, Rc), law.entry), rel=1e-12)
    assert law.entering(0.4) > 0.4  # the straddling period's R_c is added


def test_an_overshooting_held_correction_has_no_component_law():
    # h = 0.5 s: β = e^{ah} − k(e^{ah} − 1)/a = −0.42 < 0 (the held correction overshoots), no law;
    # h = 0.2 s: β = 0.47 and it applies.
    from factories import mission

    assert component_law(mission(simulation__dt=0.1, simulation__control_rate=2.0, sensor__rate=1.0)) is None
    law = component_law(mission(simulation__dt=0.1, simulation__control_rate=5.0, sensor__rate=2.0))
    assert law.beta == pytest.approx(math.exp(0.1) - 3.0 * math.expm1(0.1) / 0.5, rel=1e-12)
