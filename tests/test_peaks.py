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
