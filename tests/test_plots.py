"""The figures: what each shows is checked against the data it was drawn from, and the output
formats (``--format``, dpi) against the files' own headers."""

from __future__ import annotations

import struct
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from designer import plots
from designer.cli import main
from designer.dwell import rates
from designer.fieldmap import fit_map
from designer.heuristic import heuristic_design
from designer.mapstudy import METRICS, MapStudy
from designer.mission import load_mission
from designer.report import write_files
from designer.simulation import Run, simulate
from factories import PAPER, ROOT, mission


@pytest.fixture(scope="module")
def paper():
    m = mission()
    d = heuristic_design(m)
    return m, d, simulate(m, d)


@pytest.fixture(scope="module")
def lawnmower():
    m = load_mission(ROOT / "problems" / "lawnmower_field.yaml")
    d = heuristic_design(m)
    return m, d, simulate(m, d)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _png_size(path) -> tuple[int, int]:
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


# --------------------------------------------------------------------------- formats and dpi


def test_parse_formats():
    assert plots.parse_formats("png") == ("png",)
    assert plots.parse_formats(" PDF, svg ,pdf") == ("png", "pdf", "svg")  # png always, once each
    with pytest.raises(ValueError, match="unknown format 'jpg'"):
        plots.parse_formats("png,jpg")


def test_save_writes_every_format_at_the_dpi(tmp_path):
    def figure():
        fig, ax = plt.subplots(figsize=(4, 2))
        ax.plot([0, 1], [0, 1])
        return ax

    with plots.output(("pdf", "svg"), dpi=100):
        plots.save(figure(), tmp_path / "a.png")
    assert (tmp_path / "a.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (tmp_path / "a.svg").read_bytes()[:2000]
    with plots.output(dpi=200):
        plots.save(figure(), tmp_path / "b.png")
    assert not (tmp_path / "b.pdf").exists()
    (w1, h1), (w2, h2) = _png_size(tmp_path / "a.png"), _png_size(tmp_path / "b.png")
    assert w2 / w1 == pytest.approx(2.0, rel=0.03) and h2 / h1 == pytest.approx(2.0, rel=0.03)
    # The settings come back after the block: the default dpi, PNG only.
    plots.save(figure(), tmp_path / "c.png")
    assert _png_size(tmp_path / "c.png")[0] / w1 == pytest.approx(plots.DEFAULT_DPI / 100, rel=0.03)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pdf", "a.png", "a.svg", "b.png", "c.png"]


def test_write_files_moves_every_format_into_place(tmp_path):
    def draw(path):
        fig, ax = plt.subplots()
        plots.save(ax, path)

    with plots.output(("svg",)):
        write_files(tmp_path, {"fig_x.png": draw})
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != ".designer-results") == ["fig_x.png", "fig_x.svg"]


def test_cli_rejects_an_unknown_format(capsys):
    assert main(["run", str(PAPER), "--format", "png,jpeg"]) == 2
    assert "--format: unknown format 'jpeg'" in capsys.readouterr().err
    assert main(["run", str(PAPER), "--dpi", "5"]) == 2


# --------------------------------------------------------------------------- helpers


def test_levels_are_round():
    for lo, hi in ((0.0, 7.7), (0.77, 15.4), (-0.031, 0.031), (3.0, 3.0)):
        levels = plots._levels(lo, hi)
        step = np.diff(levels)
        assert np.allclose(step, step[0])
        mantissa = step[0] / 10 ** np.floor(np.log10(step[0]))
        assert min(abs(mantissa - v) for v in (1, 2, 2.5, 5, 10)) < 1e-9
        assert levels[0] <= lo + 1e-12 and levels[-1] >= min(hi, lo + 1.0) - 1e-12
        assert np.allclose(levels / step[0], np.round(levels / step[0]))  # multiples of the step


# --------------------------------------------------------------------------- the figures


def test_trajectory_frames_the_gps_pad_start_and_cushions(lawnmower):
    m, d, run = lawnmower
    ax = plots.trajectory(m, d, run)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    lower, upper = m.gps.lower, m.gps.upper  # the lawn-mower's pad is a box beside the field
    assert x0 <= lower[0] and upper[0] <= x1 and y0 <= lower[1] and upper[1] <= y1
    points = [m.x0[:2]] + [ph.end[:2] for ph in d.phases if ph.kind == "U3"]
    assert all(x0 < px < x1 and y0 < py < y1 for px, py in points)
    legend = ax.get_legend()
    assert "start $x_0$" in [t.get_text() for t in legend.get_texts()]
    ax.figure.canvas.draw()
    # The legend lies under the axes, so it covers none of the data.
    assert legend.get_window_extent().y1 <= ax.get_window_extent().y0


def test_trajectory_zooms_on_a_mission_too_large_for_its_errors(paper, lawnmower):
    assert not plots.trajectory(*paper).child_axes  # the paper's errors show at full scale
    m, d, run = lawnmower
    zoom = plots.trajectory(m, d, run).child_axes
    assert len(zoom) == 1
    (x0, x1), (y0, y1) = zoom[0].get_xlim(), zoom[0].get_ylim()
    err = np.linalg.norm(run.x[0, :, :2] - run.x_hat[0, :, :2], axis=1)
    blind = ~run.gps[0]
    k = np.flatnonzero(blind)[np.argmax(err[blind])]
    assert x0 < run.x[0, k, 0] < x1 and y0 < run.x[0, k, 1] < y1
    assert x1 - x0 == pytest.approx(12 * err[k])  # ± 6 × the error it shows


def test_errors_split_position_from_heading_and_explain_e2(paper):
    m, d, run = paper
    axes = plots.errors(run, m.p)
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
    # A tracking error that is not zero is drawn, not explained away.
    shifted = replace(run, x_hat=run.x_hat + 0.01)
    top = plots.errors(shifted, m.p)[0]
    assert len(top.get_lines()) == 2 and r"\equiv 0" not in top.get_title()


def test_phase_timeline_draws_every_phase_where_the_table_puts_it(paper):
    m, d, run = paper
    strip, v_ax, gps_ax, cycles = plots.phase_timeline(m, d, run, rates(m))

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
    expected = sorted(((ph.t0 - starts[ph.cycle], ph.duration, ph.cycle + 0.6) for ph in d.phases), key=lambda b: (b[2], b[0]))
    np.testing.assert_allclose(by_cycle, expected, atol=1e-9)
    # V̄(t) is the design's bound, V(t) the run's, and the GPS flag the run's.
    sim, bound = v_ax.get_lines()[:2]
    np.testing.assert_allclose(bound.get_ydata(), d.bound(rates(m), run.t))
    np.testing.assert_allclose(sim.get_ydata(), np.maximum(run.V[0], 1e-16))
    np.testing.assert_array_equal(gps_ax.get_lines()[0].get_ydata(), run.gps[0].astype(float))


def test_field_surface_keeps_the_domain_proportions_and_names_the_unit():
    m = mission(field__domain=[[-10.0, 10.0], [-5.0, 5.0]], field__units="ppm")
    surface, top = plots.field_surface(m)
    aspect = surface.get_box_aspect()
    assert aspect[0] / aspect[1] == pytest.approx(2.0)
    assert top.get_aspect() == 1.0
    bar = top.figure.axes[-1]
    assert bar.get_ylabel() == "h (ppm)"
    assert len(bar.get_yticks()) <= 8


def test_validation_histogram_holds_every_run_and_the_worst_cases():
    from designer.montecarlo import RATIO_EDGES

    ratios = np.random.default_rng(1).uniform(0.02, 0.05, 200)
    counts, _ = np.histogram(ratios, RATIO_EDGES)  # as a campaign keeps them
    cases = {"worst_e1": 0.8, "outward": 0.3}
    ax = plots.worst_ratio_histogram(RATIO_EDGES, counts, cases)
    assert ax.get_xscale() == "log"
    lo, hi = ax.get_xlim()
    assert lo < ratios.min() and max(cases.values()) < hi and 1.0 < hi
    (steps,) = [p for p in ax.patches if hasattr(p, "get_data")]
    assert steps.get_data().values.sum() == ratios.size  # no run falls outside the bins
    assert ax.get_ylabel() == "random runs"


def test_map_study_panels_have_y_labels():
    names = ("true_positions", "estimated_positions", "noisy_input")
    rng = np.random.default_rng(0)
    study = MapStudy((0, 1, 2), {n: rng.uniform(0.01, 1.0, (3, len(METRICS))) for n in names}, "observed")
    assert all(ax.get_ylabel() for ax in plots.map_study(study))


def _entry(passed: bool, **kw) -> dict:
    return {"kind": "heuristic", "certified_accounting": False, "mission_time": 8.0, "min_feasible_v_max": 3.0,
            "worst_V_ratio": 0.5, "passed": passed, "map": {"estimated_positions": {"nrmse_band": 0.05}}, **kw}


def test_comparison_titles_marks_and_states_the_seeds():
    table = {"seeds": [0, 1, 2], "max_cycles": 100, "heuristic": _entry(True), "optimised": _entry(False, kind="optimised")}
    axes = plots.comparison(table)
    assert "3 disturbance seeds" in axes[0].figure._suptitle.get_text()
    ticks = [t.get_text() for t in axes[0].get_xticklabels()]
    assert "✓ passed" in ticks[0] and "✗ failed" in ticks[1]


def test_comparison_when_no_design_can_fly_shows_the_v_max_each_needs():
    table = {"seeds": [0, 1, 2], "max_cycles": 50,
             "heuristic": {"kind": "heuristic", "error": "…", "passed": False, "min_feasible_v_max": 4.6},
             "optimised": {"kind": "optimised", "error": "…", "passed": False, "min_feasible_v_max": 3.1}}
    ax = plots.comparison(table)
    assert not isinstance(ax, np.ndarray) and len(ax.figure.axes) == 1
    assert [p.get_height() for p in ax.patches] == [4.6, 3.1]
    assert "least feasible v_max" in ax.get_ylabel() and "50 cycles" in ax.get_title()


def test_a_long_timeline_shows_three_cycles_around_the_critical_one():
    # 22 cycles of the heuristic on a 30 m loop; a made-up run whose V is the planned bound, halved,
    # except in cycle 12 (index 11), where it peaks highest.
    m = mission(gps__radius=28.8, path__radius=30.0, field__domain=[[-32.0, 32.0], [-32.0, 32.0]])
    d = heuristic_design(m)
    assert d.cycles > plots.TIMELINE_CYCLES
    t = np.linspace(0.0, d.mission_time + 0.5, 20_001)
    V = 0.5 * d.bound(rates(m), t)
    u1 = {ph.cycle: ph.t0 for ph in d.phases if ph.kind == "U1"}
    end = {ph.cycle: ph.t1 for ph in d.phases if ph.kind == "U3"}
    V[(t >= u1[11]) & (t < end[11])] *= 1.5
    gps = np.zeros(t.size, bool)
    for ph in d.phases:
        gps |= (t >= ph.t0) & (t < ph.t1) & (ph.kind == "A")
    run = Run(t, None, None, np.zeros((t.size, m.n)), V[None], gps[None], (0,), "random", ())
    t0, t1, worst = plots.timeline_window(d, run)
    assert worst == 11
    start = {ph.cycle: ph.t0 for ph in d.phases if ph.kind == "A"}
    typical = np.median([end[c] - start[c] for c in range(d.cycles)])
    assert t0 < u1[11] < end[11] < t1 and t1 - t0 == pytest.approx(3 * typical, rel=1e-6)
    strip, v_ax, gps_ax, _ = plots.phase_timeline(m, d, run, rates(m))
    assert v_ax.get_xlim() == pytest.approx((t0, t1)) and strip.get_xlim() == pytest.approx((t[0], t[-1]))


def _clear_of_axes(ax, legend) -> bool:
    """Whether the legend's box lies wholly outside the axes' box (so it covers no data)."""
    ax.figure.canvas.draw()
    a, b = ax.get_window_extent(), legend.get_window_extent()
    return b.x0 >= a.x1 or b.x1 <= a.x0 or b.y0 >= a.y1 or b.y1 <= a.y0


def test_legends_of_fig5_fig6_fig7_are_off_the_data(paper):
    m, d, run = paper
    fmap = fit_map(m, run.measurements[0])
    ax = plots.measurements(m, fmap)
    assert _clear_of_axes(ax, ax.get_legend())
    ax = plots.lyapunov(m, d, run, rates(m))
    assert _clear_of_axes(ax, ax.get_legend())
    axes = plots.map_metrics(fmap)
    assert all(_clear_of_axes(a, a.get_legend()) for a in axes[:2])
    # The calibration's value labels sit inside their bars, clear of the ideal line at 0.954.
    bars = axes[1].patches
    labels = [t for t in axes[1].texts]
    assert len(labels) == len(bars)
    axes[1].figure.canvas.draw()
    ideal = axes[1].transData.transform((0.0, 0.9545))[1]
    for bar, text in zip(bars, labels):
        tb, bb = text.get_window_extent(), bar.get_window_extent()
        assert bb.y0 <= tb.y0 and tb.y1 <= bb.y1 and tb.y1 < ideal
