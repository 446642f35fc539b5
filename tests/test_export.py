"""designer export (designer/report/export.py): the reference sampled for a controller."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from designer.mission.model import load_mission
from designer.planning.heuristic import heuristic_design
from designer.prove.certificate import certify
from designer.report.export import columns, design_from_summary, reference_samples, write_samples
from factories import ROOT, mission


@pytest.fixture(scope="module", params=["paper", "underwater_thermal"])
def planned(request):
    m = mission() if request.param == "paper" else load_mission(ROOT / "problems" / f"{request.param}.yaml")
    return m, heuristic_design(m)


def _axes(samples, prefix, unit, p):
    return np.stack([samples[f"{prefix}{a}_{unit}"] for a in "xyz"[:p]], axis=1)


SPLINE_PATH = {"shape": "spline", "closed": True, "waypoints": [[2.0, 0.0], [0.0, 2.5], [-2.0, 0.0], [0.0, -2.5]]}


@pytest.mark.parametrize("path", ["circle", "spline"])
def test_velocities_and_accelerations_match_finite_differences(path):
    # (A polyline's tangent jumps at a vertex inside an arc, so its velocity is not differentiable
    # there: the smooth paths are the ones to difference.)
    m = mission() if path == "circle" else mission(path=SPLINE_PATH)
    d = heuristic_design(m)
    rate = 2000.0
    s = reference_samples(m, d, rate)
    p = m.p
    pos, vel, acc = _axes(s, "", "m", p), _axes(s, "v", "m_s", p), _axes(s, "a", "m_s2", p)
    h = 1.0 / rate
    inner = slice(1, -2)  # the last step is shorter: the mission time is the last sample
    fd_v = (pos[2:-1] - pos[:-3]) / (2 * h)
    fd_a = (vel[2:-1] - vel[:-3]) / (2 * h)
    scale_v, scale_a = np.abs(vel).max(), np.abs(acc).max()
    # Central differences are O(h²) (jerk·h²/6 ≲ 1e-4 of the scale here), except across a joint,
    # where the jerk jumps: there the acceleration is checked to vanish (the reference is C²).
    t = s["t_s"][inner]
    joints = np.array([ph.t0 for ph in d.phases[1:]])
    away = np.min(np.abs(t[:, None] - joints[None, :]), axis=1) > 2 * h
    np.testing.assert_allclose(vel[inner], fd_v, atol=2e-4 * scale_v)
    np.testing.assert_allclose(acc[inner][away], fd_a[away], atol=2e-3 * scale_a)
    at_joints = reference_samples(m, d, rate)  # the analytic acceleration at the joints themselves
    from designer.planning.trajectory import acceleration

    np.testing.assert_allclose(acceleration(d, m.path, joints)[:, :p], 0.0, atol=1e-9 * scale_a)
    assert at_joints["t_s"].size == t.size + 3
    assert scale_v > 0.5 and scale_a > 0.5 and away.sum() > 0.9 * t.size  # not vacuous


def test_samples_match_the_phase_table(planned):
    m, d = planned
    s = reference_samples(m, d, 50.0)
    t = s["t_s"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(d.mission_time, abs=1e-12)
    assert np.all(np.diff(t) > 0) and np.allclose(np.diff(t)[:-1], 0.02)
    for ph in d.phases:
        inside = (t >= ph.t0) & (t < ph.t1)
        assert set(s["phase"][inside]) <= {ph.kind} and set(s["cycle"][inside]) <= {ph.cycle}
        assert np.all(s["gps_expected"][inside] == (ph.kind == "A"))
    # At each phase's start (sampled exactly) the reference is at the phase's start point, at rest.
    exact = reference_samples(m, d, 1.0 / d.phases[0].duration)  # one sample per first phase: t = 0 and t = T_A
    assert [exact["x_m"][1], exact["y_m"][1]] == pytest.approx(d.phases[0].end[:2], abs=1e-12)
    assert exact["vx_m_s"][1] == pytest.approx(0.0, abs=1e-12)
    end = d.phases[-1].end
    assert [s["x_m"][-1], s["y_m"][-1]] == pytest.approx(end[:2], abs=1e-12)


def test_error_radius_is_the_certificates(planned):
    m, d = planned
    s = reference_samples(m, d, 10.0)
    cert = certify(m, d)
    V = np.interp(s["t_s"], cert.t, cert.V_bar)
    radius = np.sqrt(2 * V) if m.design.certificate == "tracked" else 2 * np.sqrt(V)
    np.testing.assert_allclose(s["error_radius_m"], radius, rtol=1e-12)
    assert s["error_radius_m"][0] == pytest.approx(math.sqrt(2 * m.V0))
    # Where the certificate counts GPS as certain, the reference is at least the radius deep in X_a
    # (up to the motion within one certificate step, ≤ v_max · dt).
    pos = _axes(s, "", "m", m.p)
    depth = -m.gps.signed_distance(pos)
    certain = s["gps_certain"]
    assert certain.any() and not certain.all()
    assert np.all(depth[certain] >= s["error_radius_m"][certain] - m.design.v_max * m.simulation.dt)


def test_csv_round_trip_and_summary_design(tmp_path):
    m = mission()
    d = heuristic_design(m)
    s = reference_samples(m, d, 25.0)
    path = tmp_path / "ref.csv"
    write_samples(path, s, {}, "csv")
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(columns(2)) and len(rows) == s["t_s"].size
    assert float(rows[7]["vy_m_s"]) == s["vy_m_s"][7] and rows[7]["phase"] == s["phase"][7]
    # The design read back from a summary's phase table is the design.
    from designer.report.files import design_summary

    stored = json.loads(json.dumps({"design": design_summary(d, m)}))
    again = design_from_summary(stored, m)
    assert again.to_rows() == d.to_rows() and again.rest == d.rest  # rows: NaN arcs as None, comparable
    with pytest.raises(ValueError, match="rate must be a positive number"):
        reference_samples(m, d, 0.0)
