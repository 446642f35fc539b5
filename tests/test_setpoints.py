"""Heading, axes and the PX4 setpoint stream (designer.report.setpoints)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from designer.geometry.geodetic import enu_to_geodetic
from designer.planning.heuristic import heuristic_design
from designer.report.export import reference_samples
from designer.report.setpoints import SETPOINT_COLUMNS, flight_samples, setpoints, write_setpoints
from factories import mission


@pytest.fixture(scope="module")
def paper():
    m = mission()
    d = heuristic_design(m)
    return m, d, reference_samples(m, d, 400.0)


def test_yaw_follows_the_velocity_and_its_rate_is_its_derivative(paper):
    m, d, s = paper
    f = flight_samples(s, m, d)
    v = np.stack([s["vx_m_s"], s["vy_m_s"]], axis=1)
    moving = np.hypot(v[:, 0], v[:, 1]) > 1e-3
    np.testing.assert_allclose(np.cos(f["yaw_rad"][moving]), v[moving, 0] / np.hypot(*v[moving].T), atol=1e-12)
    np.testing.assert_allclose(np.sin(f["yaw_rad"][moving]), v[moving, 1] / np.hypot(*v[moving].T), atol=1e-12)
    # where the reference moves on both sides, the rate is the central difference of the unwrapped yaw
    yaw = np.unwrap(f["yaw_rad"])
    h = 1.0 / 400.0
    both = moving[1:-1] & moving[2:] & moving[:-2]
    diff = (yaw[2:] - yaw[:-2]) / (2 * h)
    np.testing.assert_allclose(diff[both], f["yaw_rate_rad_s"][1:-1][both], atol=2e-3)
    # on the circle (U2) the yaw rate is the speed over the radius
    u2 = (s["phase"] == "U2") & moving
    np.testing.assert_allclose(np.abs(f["yaw_rate_rad_s"][u2]), np.hypot(*v[u2].T) / 2.0, rtol=1e-9)


def test_at_rest_the_heading_is_that_of_the_motion_that_follows(paper):
    m, d, s = paper
    f = flight_samples(s, m, d)
    first = d.phases[0]
    direction = np.subtract(first.end, first.start)
    assert f["yaw_rad"][0] == pytest.approx(np.arctan2(direction[1], direction[0]))
    assert f["yaw_rate_rad_s"][0] == 0.0


def test_ned_swaps_north_and_east_and_flips_down_and_yaw(paper):
    m, d, s = paper
    enu, ned = flight_samples(s, m, d), flight_samples(s, m, d, "ned")
    np.testing.assert_array_equal(ned["north_m"], s["y_m"])
    np.testing.assert_array_equal(ned["veast_m_s"], s["vx_m_s"])
    np.testing.assert_array_equal(ned["down_m"], 0.0)
    np.testing.assert_allclose(np.exp(1j * ned["yaw_rad"]), np.exp(1j * (np.pi / 2 - enu["yaw_rad"])), atol=1e-12)
    np.testing.assert_array_equal(ned["yaw_rate_rad_s"], -enu["yaw_rate_rad_s"])
    assert "x_m" not in ned and list(ned)[-5:] == ["phase", "cycle", "gps_expected", "gps_certain", "error_radius_m"]


def test_origin_adds_the_geodetic_position(paper):
    m, d, s = paper
    f = flight_samples(s, m, d, origin=(52.0, 4.36, 10.0))
    lat, lon, alt = enu_to_geodetic(np.array([[s["x_m"][7], s["y_m"][7], 0.0]]), (52.0, 4.36, 10.0))
    assert (f["lat_deg"][7], f["lon_deg"][7], f["alt_m"][7]) == pytest.approx((lat[0], lon[0], alt[0]), abs=1e-12)


def test_bad_axes_are_refused(paper):
    m, d, s = paper
    with pytest.raises(ValueError, match="axes must be one of enu, ned, got 'xyz'"):
        flight_samples(s, m, d, "xyz")


def test_setpoint_stream_is_ned_and_round_trips(paper, tmp_path):
    m, d, s = paper
    stream = setpoints(s, m, d)
    assert tuple(stream) == SETPOINT_COLUMNS
    np.testing.assert_array_equal(stream["x_m"], s["y_m"])  # x = north
    assert stream["timestamp_us"][1] == 2500
    path = write_setpoints(tmp_path / "sp.csv", stream)
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == s["t_s"].size and float(rows[5]["vy_m_s"]) == pytest.approx(s["vx_m_s"][5], rel=1e-15)
    assert not list(tmp_path.glob(".*.tmp"))
