"""The mission's figures (designer.report.plots_mission): what each shows, checked against the data it was drawn from."""

from __future__ import annotations

import numpy as np
import pytest

from designer.mission.model import load_mission
from designer.planning.heuristic import heuristic_design
from designer.report import plots_mission
from designer.simulation.loop import simulate
from factories import ROOT, mission


@pytest.fixture(scope="module")
def lawnmower():
    m = load_mission(ROOT / "problems" / "lawnmower_field.yaml")
    d = heuristic_design(m)
    return m, d, simulate(m, d)


def test_trajectory_frames_the_gps_pad_start_and_cushions(lawnmower):
    m, d, run = lawnmower
    ax = plots_mission.trajectory(m, d, run)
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


def test_trajectory_zooms_on_a_mission_too_large_for_its_errors(heuristic_paper, lawnmower):
    assert not plots_mission.trajectory(*heuristic_paper).child_axes  # the heuristic_paper's errors show at full scale
    m, d, run = lawnmower
    zoom = plots_mission.trajectory(m, d, run).child_axes
    assert len(zoom) == 1
    (x0, x1), (y0, y1) = zoom[0].get_xlim(), zoom[0].get_ylim()
    err = np.linalg.norm(run.x[0, :, :2] - run.x_hat[0, :, :2], axis=1)
    blind = ~run.gps[0]
    k = np.flatnonzero(blind)[np.argmax(err[blind])]
    assert x0 < run.x[0, k, 0] < x1 and y0 < run.x[0, k, 1] < y1
    assert x1 - x0 == pytest.approx(12 * err[k])  # ± 6 × the error it shows


def test_field_surface_keeps_the_domain_proportions_and_names_the_unit():
    m = mission(field__domain=[[-10.0, 10.0], [-5.0, 5.0]], field__units="ppm")
    surface, top = plots_mission.field_surface(m)
    aspect = surface.get_box_aspect()
    assert aspect[0] / aspect[1] == pytest.approx(2.0)
    assert top.get_aspect() == 1.0
    bar = top.child_axes[-1]  # attached to the map, at its height
    assert bar.get_ylabel() == "h (ppm)"
    assert len(bar.get_yticks()) <= 8
    assert surface.get_zlabel() == ""  # the bar names the height: a z label would collide with the map's y label
    top.figure.canvas.draw()
    box, bar_box = top.get_window_extent(), bar.get_window_extent()
    assert bar_box.y0 == pytest.approx(box.y0, abs=1.5) and bar_box.y1 == pytest.approx(box.y1, abs=1.5)
    assert 0 < bar_box.x0 - box.x1 < 0.06 * box.width


@pytest.mark.parametrize("domain, stacked", [([[-5.0, 5.0], [-5.0, 5.0]], False), ([[-4.0, 14.0], [-3.0, 3.0]], True)])
def test_field_surface_stacks_the_views_of_a_wide_domain(domain, stacked):
    surface, top = plots_mission.field_surface(mission(field__domain=domain))
    top.figure.canvas.draw()
    s, t = surface.get_window_extent(), top.get_window_extent()
    assert (s.y0 >= t.y1 - 1) == stacked and (s.x1 <= t.x0 + 1) == (not stacked)


def test_trajectory_numbers_each_cycle_and_shows_the_direction(heuristic_paper):
    m, d, run = heuristic_paper
    ax = plots_mission.trajectory(m, d, run)
    texts = [t for t in ax.texts if t.get_text().isdigit()]
    assert sorted(int(t.get_text()) for t in texts) == list(range(d.cycles))  # from 0, as phases.csv
    arrows = [t for t in ax.texts if t.arrow_patch is not None and t.get_text() == ""]
    assert len(arrows) == 3 * d.cycles  # U1, U2, U3 of every cycle
    for arrow in arrows:  # each points along the reference's velocity where it sits
        (x0, y0), (x1, y1) = arrow.xyann, arrow.xy
        k = int(np.argmin(np.hypot(run.x_d[:, 0] - 0.5 * (x0 + x1), run.x_d[:, 1] - 0.5 * (y0 + y1))))
        v = run.x_d[min(k + 1, run.t.size - 1), :2] - run.x_d[max(k - 1, 0), :2]
        assert np.dot(v, [x1 - x0, y1 - y0]) > 0


def test_the_legend_of_a_flat_mission_clears_the_x_label():
    m = load_mission(ROOT / "problems" / "pipeline_inspection.yaml")
    d = heuristic_design(m)
    ax = plots_mission.trajectory(m, d, simulate(m, d))
    ax.figure.canvas.draw()
    renderer = ax.figure.canvas.get_renderer()
    assert ax.get_legend().get_window_extent().y1 <= ax.xaxis.label.get_window_extent(renderer).y0
    zoom = ax.child_axes[0]
    labels = [t for t in zoom.get_xticklabels() if t.get_text()]
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert all(a.x1 < b.x0 for a, b in zip(boxes, boxes[1:]))  # the inset's tick labels do not run together
