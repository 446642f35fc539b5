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
    bar = top.figure.axes[-1]
    assert bar.get_ylabel() == "h (ppm)"
    assert len(bar.get_yticks()) <= 8
