"""The phase table (designer/planning/phases.py): the planned bound Design.bound against the closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.planning.dwell import rates
from designer.planning.heuristic import heuristic_design
from factories import mission

GBAR = 0.06 * math.sqrt(3)


def planned(bound, V0, kind, tau):
    """V̄ after τ s of a phase started at V0: eq. (22) in A; without GPS eq. (24) (paper: λ_u = 2,
    c = ḡ²/4) or the comparison lemma on √(2V̄) (sharp: μ(A) = 0.5), docs/design.md §2, §2b."""
    if kind == "A":
        return V0 * math.exp(-5.0 * tau)
    if bound == "paper":
        c = GBAR**2 / 4
        return (V0 + c) * math.exp(2.0 * tau) - c
    r = math.exp(0.5 * tau) * math.sqrt(2 * V0) + GBAR * math.expm1(0.5 * tau) / 0.5
    return 0.5 * r * r


@pytest.mark.parametrize("bound", ["paper", "sharp"])
def test_design_bound_follows_the_table(bound):
    m = mission(dwell__bound=bound, design__kind="heuristic")
    d = heuristic_design(m)
    r = rates(m)
    times, expected = [], []
    for ph in d.phases:
        for frac in (0.0, 0.3, 0.999):
            times.append(ph.t0 + frac * ph.duration)
            expected.append(planned(bound, ph.V_start, ph.kind, frac * ph.duration))
    end = d.mission_time
    times += [end + 0.2]
    expected += [d.phases[-1].V_end * math.exp(-5.0 * 0.2)]  # after the end: at rest in X_a, decaying
    np.testing.assert_allclose(d.bound(r, np.array(times)), expected, rtol=1e-10)
    # and the table itself is consistent: each phase ends where its law takes it
    for ph in d.phases:
        assert ph.V_end == pytest.approx(planned(bound, ph.V_start, ph.kind, ph.duration), rel=1e-10)


@pytest.mark.parametrize("bound", ["paper", "sharp"])
def test_design_bound_meets_the_table_at_every_phase_end(bound):
    # Issue 27: Design.bound at each phase's end is the table's V_end (the heuristic carries V̄
    # through the table by eqs. 22, 24 itself), and the curve is continuous at every phase start:
    # just before it, the previous phase's end value; at it, the phase's V_start.
    m = mission(dwell__bound=bound, design__kind="heuristic")
    d = heuristic_design(m)
    r = rates(m)
    eps = 1e-9
    ends = np.array([ph.t1 - eps for ph in d.phases])
    np.testing.assert_allclose(d.bound(r, ends), [ph.V_end for ph in d.phases], rtol=1e-6)
    starts = np.array([ph.t0 for ph in d.phases])
    np.testing.assert_allclose(d.bound(r, starts), [ph.V_start for ph in d.phases], rtol=1e-12)
    before = np.array([ph.t0 - eps for ph in d.phases[1:]])
    np.testing.assert_allclose(d.bound(r, before), [ph.V_start for ph in d.phases[1:]], rtol=1e-6)
    np.testing.assert_allclose(d.bound(r, np.array([0.0])), [m.V0], rtol=1e-12)


def test_a_rest_table_has_no_junction_columns_and_a_moving_one_has_them():
    from designer.planning.phases import JUNCTION_COLUMNS, table_columns
    from factories import moving_cycle

    rest = heuristic_design(mission())
    assert not rest.junctions and not any(k.startswith("speed") for k in rest.phases[0].to_row())
    assert list(rest.to_rows()[0]) == list(table_columns(2))
    _, moving = moving_cycle()
    assert moving.junctions and [ph.moving for ph in moving.phases] == [False, True, True, True]
    assert list(moving.to_rows()[0]) == list(table_columns(2, True))
    assert table_columns(2, True)[-2:] == JUNCTION_COLUMNS
    assert [(r["speed_start_m_s"], r["speed_end_m_s"]) for r in moving.to_rows()] == [(0, 0), (0, 3), (3, 2.5), (2.5, 0)]
    row = moving.phases[2].to_row()
    assert (row["speed_start"], row["speed_end"]) == (3.0, 2.5)


def test_a_moving_phases_peak_speed_is_its_sampled_peak_not_the_closed_form():
    from factories import moving_cycle

    m, d = moving_cycle()
    u2 = d.phases[2]
    closed = 15 / 8 * u2.distance / u2.duration
    assert u2.peak_speed == u2.speed_peak and u2.peak_speed != pytest.approx(closed)
    # Between the junction speeds 3 and 2.5 over 1.5 m in 0.8 s (mean 1.875 m/s), the progress slows mid-arc.
    assert 3.0 <= u2.peak_speed <= 3.0 * (1 + 1e-6)
    assert d.phases[0].peak_speed == pytest.approx(15 / 8 * d.phases[0].distance / d.phases[0].duration)
