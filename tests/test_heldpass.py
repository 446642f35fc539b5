"""The fast step recursion of the digital loop's certificate against the step-by-step one, written here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.planning.dwell import expm1_ratio, rates
from designer.planning.heuristic import heuristic_design
from designer.prove.certificate import certify, hold_terms
from designer.prove.heldpass import e2_windows
from designer.planning.trajectory import reference
from factories import mission


def stepwise(m, design, hold):
    """r̄1 and the GPS flag of the digital loop's certificate, one step at a time (the recursion of
    designer.prove.certificate's docstring, as it was computed before designer.prove.heldpass)."""
    r = rates(m)
    steps = max(1, math.ceil(design.mission_time / m.simulation.dt))
    t = np.linspace(0.0, design.mission_time, steps + 1)
    h = t[1] - t[0]
    back = math.ceil(hold.period / h - 1e-9)
    depth = -m.gps.signed_distance(reference(design, m.path, t)[0][:, : m.p])
    padded = np.concatenate([np.full(back, depth[0]), depth])
    window = [min(padded[k: k + back + 2]) for k in range(steps)]
    e2 = [hold.e2_over(t[max(0, k - back)], t[min(k + 1, steps)]) for k in range(steps + 1)]
    down = math.exp(-hold.rate * h)
    up, push = math.exp(r.grow * h), r.push * h * expm1_ratio(r.grow * h)
    law = hold.components
    r1 = [math.sqrt(2.0 * m.V0)]
    flags, stretch = [], None
    for k in range(steps):
        worst = max(r1[max(0, k - back): k + 1])
        radius = worst + e2[k] if m.design.certificate == "tracked" else 2.0 * math.sqrt(0.5 * worst**2 + 0.5 * e2[k] ** 2)
        safe = window[k] >= radius
        if safe:
            if stretch is None:
                stretch = (worst, math.floor(t[k] / hold.period + 1e-9) * hold.period)
            best = hold.floor + (max(r1[k], hold.floor) - hold.floor) * down if math.isfinite(hold.floor) else math.inf
            if law is not None:
                j = max(0, math.floor((t[k + 1] - stretch[1]) / law.period - 1e-9))
                best = min(best, float(law.within(stretch[0], j)))
            r1.append(best)
        else:
            start = max(r1[k], hold.floor)
            if law is not None and law.entry <= hold.floor:
                start = min(start, law.entering(worst) if stretch is not None else max(r1[k], law.entry))
            V1 = float(r.level(r.carried(0.5 * start**2) * up + push))
            r1.append(max(math.sqrt(2.0 * max(V1, 0.0)), start))
            stretch = None
        flags.append(safe)
    return np.array(r1), np.array(flags)


CASES = [
    dict(simulation__control_rate=1000.0),
    dict(simulation__control_rate=100.0, dwell__bound="paper"),
    dict(simulation__control_rate=50.0, design__certificate="worst_case", gps__radius=50.0, path__radius=60.0),
    dict(simulation__control_rate=200.0, gps__radius=50.0, path__radius=60.0, initial__x=[0.2, 0.3, math.pi / 6]),
    dict(simulation__control_rate=200.0, dynamics__A=-0.5),  # a stable plant: the growth law shrinks (e^{grow·h} < 1)
]


@pytest.mark.parametrize("overrides", CASES)
def test_certificate_matches_the_stepwise_recursion(overrides):
    m = mission(simulation__loop="digital", **overrides)
    design = heuristic_design(m)
    cert = certify(m, design)
    r1, flags = stepwise(m, design, hold_terms(m, design))
    np.testing.assert_array_equal(cert.with_gps, flags)
    np.testing.assert_allclose(cert.r1, r1, rtol=1e-12, atol=0)
    assert flags.any() and not flags.all()  # both kinds of step were met


def test_e2_windows_match_the_hold_per_window():
    m = mission(simulation__loop="digital", simulation__control_rate=125.0)
    hold = hold_terms(m, heuristic_design(m))
    rng = np.random.default_rng(3)
    t0 = np.sort(rng.uniform(-0.1, hold.e2.size * hold.period + 0.2, 500))
    t1 = t0 + rng.uniform(0.0, 3.5 * hold.period, 500)
    expected = [hold.e2_over(a, b) for a, b in zip(t0, t1)]
    np.testing.assert_array_equal(e2_windows(hold.e2, hold.period, t0, t1), expected)
    assert np.all(e2_windows(hold.e2, 0.0, t0, t1) == 0.0)


def test_reference_peaks_by_blocks_match_the_whole_mission_at_once(monkeypatch):
    import designer.prove.certificate as certificate
    from designer.planning.trajectory import velocity

    m = mission(simulation__loop="digital", simulation__control_rate=250.0)
    design = heuristic_design(m)
    h, S = m.simulation.control_period, certificate.PEAK_SAMPLES
    periods = math.ceil(design.mission_time / h) + 1
    # The whole mission sampled at once, each difference widened to its neighbours (written here).
    v = velocity(design, m.path, np.arange(periods * S + 1) * (h / S))
    norm = np.linalg.norm(v, axis=1)
    step = np.linalg.norm(np.diff(v, axis=0), axis=1) / (h / S)
    wide = np.max([np.r_[step[:1], step[:-1]], step, np.r_[step[1:], step[-1:]]], axis=0)
    speed = np.maximum(norm[:-1].reshape(periods, S).max(axis=1), norm[S::S])
    accel = wide.reshape(periods, S).max(axis=1)
    for block in (1, 7, periods + 5):
        monkeypatch.setattr(certificate, "PEAK_BLOCK", block)
        got = certificate.reference_peaks(m, design, h, periods)
        np.testing.assert_allclose(got[0], speed * (1 + certificate.PEAK_ALLOWANCE), rtol=1e-13)
        np.testing.assert_allclose(got[1], accel * (1 + certificate.PEAK_ALLOWANCE), rtol=1e-13)
