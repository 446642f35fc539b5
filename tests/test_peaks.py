"""The reference's peaks (designer.planning.peaks) against closed forms and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.geometry import Circle
from designer.mission.model import load_mission
from designer.planning.heuristic import heuristic_design
from designer.planning.peaks import describe_flown, describe_peaks, reference_peaks, segment_peak_acceleration
from designer.planning.phases import PEAK_ACCEL
from designer.planning.trajectory import reference, smoother_step
from factories import ROOT, mission

from test_fillet import field


def test_straight_segment_peaks_at_the_closed_form():
    assert segment_peak_acceleration(3.0, 2.0) == pytest.approx(PEAK_ACCEL * 3.0 / 4.0, rel=1e-6)


def test_curved_segment_matches_second_differences_of_the_motion():
    # progress δ·S(t/T) along a circle of radius R, differentiated twice numerically
    R, delta, T = 1.5, 4.0, 2.5
    t = np.linspace(0.0, T, 200_001)
    h = t[1] - t[0]
    phi = delta * smoother_step(t / T) / R
    P = R * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    second = np.linalg.norm(P[2:] - 2 * P[1:-1] + P[:-2], axis=1) / h**2
    assert segment_peak_acceleration(delta, T, 1.0 / R) == pytest.approx(second.max(), rel=1e-5)


def test_paper_heuristic_peaks_match_finite_differences():
    m = mission()
    design = heuristic_design(m)
    peaks = reference_peaks(design, m.path)
    assert peaks.speed == pytest.approx(design.peak_speed, rel=1e-9)
    worst = 0.0
    for ph in design.phases:
        t = np.linspace(ph.t0, ph.t1, 4001)
        pos = reference(design, m.path, t)[0][:, : m.p]
        worst = max(worst, float(np.max(np.linalg.norm(pos[2:] - 2 * pos[1:-1] + pos[:-2], axis=1))) / (t[1] - t[0]) ** 2)
    assert peaks.acceleration == pytest.approx(worst, rel=1e-4)
    assert peaks.sharp_corners == 0
    # the jerk of a straight smoother step peaks at |S‴(0)| = 60 times distance / T³
    straight = max(60.0 * ph.distance / ph.duration**3 for ph in design.phases if ph.kind != "U2")
    assert peaks.jerk == pytest.approx(straight, rel=5e-3)  # first differences: within 0.2 % on 2001 samples
    assert isinstance(m.path, Circle)


def test_sharp_corners_make_the_acceleration_unbounded():
    m = load_mission(ROOT / "problems" / "lawnmower_field.yaml")
    peaks = reference_peaks(heuristic_design(m), m.path)
    assert peaks.acceleration is None and peaks.jerk is None and peaks.sharp_corners > 0
    assert "unbounded" in describe_peaks(peaks.to_dict())


def test_rounded_corners_keep_the_acceleration_continuous():
    from designer.mission.model import parse_mission

    m = parse_mission(field(30.0, 15.0, 3.0, weights=[0.1, 0.8, 0.1]))
    design = heuristic_design(m)
    peaks = reference_peaks(design, m.path)
    assert peaks.sharp_corners == 0 and math.isfinite(peaks.jerk)
    # the normal part alone peaks at (peak speed)²/r at most
    fastest = max(15.0 / 8.0 * ph.arc_length / ph.duration for ph in design.phases if ph.kind == "U2")
    assert peaks.acceleration <= max(fastest**2 / m.path.least_radius * 1.5, 1.0) + 10.0
    text = describe_flown(m.path.summary())
    assert "corners rounded" in text and f"{m.path.least_radius:.4g} m" in text


def _arc_design(arc_start, arc_length):
    """A design of one U2 phase of 4 s along ``[arc_start, arc_start + arc_length]`` (m)."""
    from designer.planning.phases import Design, Phase

    U2 = Phase("U2", 0, 0.0, 4.0, (0.0, 0.0), (0.0, 0.0), arc_start, arc_length, 0.0, 0.0)
    return Design("heuristic", (U2,), (0.0,), True)


# An open polyline with interior vertices at arc lengths 10 (a 90° turn) and 20 (45°); a closed one,
# starting mid-side so that its first joint (s = 0 = 40) is straight, with corners at 5, 15, 25, 35.
OPEN = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (10.0 + 10.0 / math.sqrt(2), 10.0 + 10.0 / math.sqrt(2)))
CLOSED = ((5.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0), (0.0, 0.0))


@pytest.mark.parametrize("points, closed, arc, corners", [
    (OPEN, False, (10.0, 10.0), 0),  # from vertex to vertex: the reference rests at both
    (OPEN, False, (10.0, 15.0), 1),  # the 45° turn inside, the 90° one at the start
    (OPEN, False, (5.0, 20.0), 2),
    (OPEN, False, (0.0, 9.0), 0),
    (CLOSED, True, (30.0, 17.0), 2),  # 35 and, a lap on, 45 = 5; the straight joint at 40 is no corner
    (CLOSED, True, (35.0, 10.0), 0),  # from corner to corner across the straight joint
    (CLOSED, True, (38.0, 4.0), 0),  # across the straight joint only
    (CLOSED, True, (0.0, 85.0), 8),  # two laps and a bit: 5, 15, 25, 35, 45, 55, 65, 75
    (CLOSED, True, (-12.0, 10.0), 1),  # s in [−12, −2]: the corner at 35 a lap back, −5
])
def test_sharp_corners_are_the_vertices_strictly_inside_an_arc(points, closed, arc, corners):
    from designer.geometry.polyline import Polyline

    peaks = reference_peaks(_arc_design(*arc), Polyline(points, closed))
    assert peaks.sharp_corners == corners
    assert (peaks.acceleration is None) == (corners > 0)
