"""The run's figures (designer.report.plots_run): what each shows, checked against the run and the design it was drawn from."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from designer.planning.dwell import rates
from designer.planning.heuristic import heuristic_design
from designer.report import plots_run
from designer.simulation.loop import Run
from factories import clear_of_axes, mission


def test_errors_split_position_from_heading_and_explain_e2(heuristic_paper):
    m, d, run = heuristic_paper
    axes = plots_run.errors(run, m.p)
    assert len(axes) == 2  # position (m), then the heading component apart
    top = axes[0]
    line, *tracking = top.get_lines()
    np.testing.assert_allclose(line.get_ydata(), np.linalg.norm(run.e1[0][:, :2], axis=1))
    # e2 is drawn only when it is not ≈ 0 (the digital loop's hold makes it small but non-zero)
    e2 = np.linalg.norm(run.e2[0][:, :2], axis=1)
    if tracking:
        np.testing.assert_allclose(tracking[0].get_ydata(), e2)
    else:
        assert "not drawn" in top.get_title()
    assert top.get_ylabel() == "position error (m)"
    np.testing.assert_allclose(axes[1].get_lines()[0].get_ydata(), np.abs(run.e1[0][:, 2]))
    assert axes[1].get_ylabel() == "heading error |θ − θ̂| (rad)"  # the paper's [px, py, θ]
    # A tracking error that is not zero is drawn, not explained away.
    shifted = replace(run, x_hat=run.x_hat + 0.01)
    top = plots_run.errors(shifted, m.p)[0]
    assert len(top.get_lines()) == 2 and r"\equiv 0" not in top.get_title()


def test_errors_draw_the_bound_that_keeps_them_and_say_whether_it_is_proven(heuristic_paper):
    m, d, run = heuristic_paper
    radius = np.sqrt(2.0 * d.bound(rates(m), run.t))
    top = plots_run.errors(run, m.p, bound=(run.t, radius))[0]
    line = next(l for l in top.get_lines() if "planned bound" in l.get_label())
    np.testing.assert_allclose(line.get_ydata(), radius)
    assert "not proven" in line.get_label() and top.get_yscale() == "log"
    top = plots_run.errors(run, m.p, bound=(run.t, radius), certified=True)[0]
    assert any("certified bound" in l.get_label() for l in top.get_lines())


def test_lyapunov_leaves_out_the_rounding_noise_far_below_V_l(heuristic_paper):
    m, d, run = heuristic_paper
    ax = plots_run.lyapunov(m, d, run, rates(m))
    assert ax.get_ylim()[0] >= m.V_l * 1e-3 * (1 - 1e-12)


def test_phase_timeline_draws_every_phase_where_the_table_puts_it(heuristic_paper):
    m, d, run = heuristic_paper
    strip, v_ax, gps_ax, cycles = plots_run.phase_timeline(m, d, run, rates(m))

    def boxes(ax):
        out = []
        for coll in ax.collections:
            for path in coll.get_paths():
                v = path.vertices
                out.append((v[:, 0].min(), v[:, 0].max() - v[:, 0].min(), v[:, 1].min()))
        return out

    strip_boxes = sorted(boxes(strip))
    assert len(strip_boxes) == len(d.phases)
    for (t0, width, _), ph in zip(strip_boxes, d.phases):
        assert (t0, width) == pytest.approx((ph.t0, ph.duration))
    by_cycle = sorted(boxes(cycles), key=lambda b: (b[2], b[0]))
    starts = {c: min(ph.t0 for ph in d.phases if ph.cycle == c) for c in range(d.cycles)}
    # each cycle's bar centred on its number, counted from 0 as in phases.csv
    expected = sorted(((ph.t0 - starts[ph.cycle], ph.duration, ph.cycle - 0.4) for ph in d.phases), key=lambda b: (b[2], b[0]))
    np.testing.assert_allclose(by_cycle, expected, atol=1e-9)
    assert [t.get_text() for t in strip.texts] == ["cycle 0"] + [str(c) for c in range(1, d.cycles)]
    # V̄(t) is the design's bound, V(t) the run's, and the GPS flag the run's.
    sim, bound = v_ax.get_lines()[:2]
    np.testing.assert_allclose(bound.get_ydata(), d.bound(rates(m), run.t))
    np.testing.assert_allclose(sim.get_ydata(), np.maximum(run.V[0], 1e-16))
    np.testing.assert_array_equal(gps_ax.get_lines()[0].get_ydata(), run.gps[0].astype(float))


def test_cycle_labels_of_short_cycles_do_not_overlap():
    # a long first A (200 s: from deep inside a large GPS region, say), then four short cycles:
    # labelled only where there is room for a label
    m = mission(gps__radius=4.6, path__radius=5.0, field__domain=[[-6.0, 6.0], [-6.0, 6.0]])
    d = heuristic_design(m)
    longer = 200.0
    d = replace(d, phases=tuple(replace(ph, duration=ph.duration + longer) if i == 0 else replace(ph, t0=ph.t0 + longer)
                                for i, ph in enumerate(d.phases)))
    assert 2 <= d.cycles <= plots_run.TIMELINE_CYCLES
    t = np.linspace(0.0, d.mission_time, 5001)
    run = Run(t, None, None, np.zeros((t.size, m.n)), np.full((1, t.size), 1e-3), np.zeros((1, t.size), bool), (0,), "random", ())
    strip = plots_run.phase_timeline(m, d, run, rates(m))[0]
    strip.figure.canvas.draw()
    renderer = strip.figure.canvas.get_renderer()
    boxes = sorted((t.get_window_extent(renderer) for t in strip.texts), key=lambda b: b.x0)
    assert boxes and all(a.x1 < b.x0 for a, b in zip(boxes, boxes[1:]))


def test_a_long_timeline_shows_three_cycles_around_the_critical_one():
    # 22 cycles of the heuristic on a 30 m loop; a made-up run whose V is the planned bound, halved,
    # except in cycle 12 (index 11), where it peaks highest.
    m = mission(gps__radius=28.8, path__radius=30.0, field__domain=[[-32.0, 32.0], [-32.0, 32.0]])
    d = heuristic_design(m)
    assert d.cycles > plots_run.TIMELINE_CYCLES
    t = np.linspace(0.0, d.mission_time + 0.5, 20_001)
    V = 0.5 * d.bound(rates(m), t)
    u1 = {ph.cycle: ph.t0 for ph in d.phases if ph.kind == "U1"}
    end = {ph.cycle: ph.t1 for ph in d.phases if ph.kind == "U3"}
    V[(t >= u1[11]) & (t < end[11])] *= 1.5
    gps = np.zeros(t.size, bool)
    for ph in d.phases:
        gps |= (t >= ph.t0) & (t < ph.t1) & (ph.kind == "A")
    run = Run(t, None, None, np.zeros((t.size, m.n)), V[None], gps[None], (0,), "random", ())
    t0, t1, worst = plots_run.timeline_window(d, run)
    assert worst == 11
    start = {ph.cycle: ph.t0 for ph in d.phases if ph.kind == "A"}
    typical = np.median([end[c] - start[c] for c in range(d.cycles)])
    assert t0 < u1[11] < end[11] < t1 and t1 - t0 == pytest.approx(3 * typical, rel=1e-6)
    strip, v_ax, gps_ax, _ = plots_run.phase_timeline(m, d, run, rates(m))
    assert v_ax.get_xlim() == pytest.approx((t0, t1)) and strip.get_xlim() == pytest.approx((t[0], t[-1]))


def test_legend_of_fig7_is_off_the_data(heuristic_paper):
    m, d, run = heuristic_paper
    ax = plots_run.lyapunov(m, d, run, rates(m))
    assert clear_of_axes(ax, ax.get_legend())
