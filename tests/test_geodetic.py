"""WGS-84 conversions (designer.geometry.geodetic) against closed forms, and export.origin in a mission."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.geometry.geodetic import (
    WGS84_A, WGS84_E2, check_origin, ecef_to_geodetic, enu_to_geodetic, geodetic_to_ecef,
)
from designer.mission.model import MissionError, parse_mission
from factories import paper_dict, with_overrides


def test_ecef_of_the_equator_and_the_ellipsoid_constants():
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 0.0, 0.0), [WGS84_A, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 90.0, 100.0), [0.0, WGS84_A + 100.0, 0.0], atol=1e-8)
    # at latitude 45° the point lies at z = N(1 − e²) sin φ (NIMA TR8350.2 eq. 4-14)
    N = WGS84_A / math.sqrt(1 - WGS84_E2 / 2)
    assert geodetic_to_ecef(45.0, 0.0, 0.0)[2] == pytest.approx(N * (1 - WGS84_E2) * math.sqrt(0.5), abs=1e-8)
    assert WGS84_E2 == pytest.approx(0.00669437999014, rel=1e-11)  # the published first eccentricity squared


def test_round_trip_through_ecef():
    rng = np.random.default_rng(1)
    lat, lon, h = rng.uniform(-85, 85, 500), rng.uniform(-180, 180, 500), rng.uniform(-500, 2e4, 500)
    back = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h))
    np.testing.assert_allclose(back[0], lat, atol=1e-10)
    np.testing.assert_allclose(np.angle(np.exp(1j * np.radians(back[1] - lon))), 0.0, atol=1e-11)
    np.testing.assert_allclose(back[2], h, atol=1e-6)


def test_enu_up_and_east_against_closed_forms():
    lat, lon, h = enu_to_geodetic(np.array([[0.0, 0.0, 125.0]]), (48.1, 11.6, 520.0))
    assert (lat[0], lon[0], h[0]) == pytest.approx((48.1, 11.6, 645.0), abs=1e-9)
    # 1 km east of (0°, 0°, 0) is ECEF (a, 1000, 0): longitude atan(1000/a), height √(a² + 1000²) − a
    lat, lon, h = enu_to_geodetic(np.array([[1000.0, 0.0, 0.0]]), (0.0, 0.0, 0.0))
    assert lat[0] == pytest.approx(0.0, abs=1e-12)
    assert lon[0] == pytest.approx(math.degrees(math.atan2(1000.0, WGS84_A)), abs=1e-12)
    assert h[0] == pytest.approx(math.hypot(WGS84_A, 1000.0) - WGS84_A, abs=1e-7)  # 0.0784 m: the Earth curves away


@pytest.mark.parametrize("origin, message", [
    ([91.0, 0.0, 0.0], "latitude must lie in"), ([0.0, 181.0, 0.0], "longitude must lie in"),
    ([0.0, 0.0, 2e5], "altitude must lie within"), ([0.0, 0.0], "must be \\[latitude"), ("x", "must be \\[latitude"),
    ([0.0, math.nan, 0.0], "must be finite"),
])
def test_bad_origins_are_refused(origin, message):
    with pytest.raises(ValueError, match=message):
        check_origin(origin)
    with pytest.raises(MissionError, match="export.origin: " + message):
        parse_mission(with_overrides(paper_dict(), {"export.origin": origin}))


def test_export_section_is_read_and_checked():
    m = parse_mission(with_overrides(paper_dict(), {"export.origin": [52.0, 4.36, 10]}))
    assert m.export_origin == (52.0, 4.36, 10.0)
    assert parse_mission(paper_dict()).export_origin is None
    with pytest.raises(MissionError, match="export: unknown key 'frame'"):
        parse_mission(with_overrides(paper_dict(), {"export.frame": "ned"}))


@pytest.mark.parametrize("lat0, lon0", [(48.1, 11.6), (-33.9, 151.2), (0.0, -75.0), (70.0, -150.0)])
def test_a_metre_north_and_east_against_the_radii_of_curvature(lat0, lon0):
    # 1 m north moves the latitude by 1/M (M = a(1 − e²)/(1 − e² sin²φ)^{3/2}, the meridian's radius
    # of curvature) and leaves the longitude; 1 m east moves the longitude by 1/(N cos φ), N the
    # prime vertical's radius; both within (1 m/R)² of these first-order values.
    s2 = math.sin(math.radians(lat0)) ** 2
    M = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s2) ** 1.5
    N = WGS84_A / math.sqrt(1 - WGS84_E2 * s2)
    lat, lon, h = enu_to_geodetic(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), (lat0, lon0, 100.0))
    assert math.radians(lat[0] - lat0) == pytest.approx(1.0 / (M + 100.0), rel=1e-6)
    assert lon[0] == pytest.approx(lon0, abs=1e-12)
    assert math.radians(lon[1] - lon0) == pytest.approx(1.0 / ((N + 100.0) * math.cos(math.radians(lat0))), rel=1e-6)
    assert abs(lat[1] - lat0) < 1e-10 and np.all(np.abs(h - 100.0) < 1e-6)  # second order: 1e-12° and 0.08 µm


@pytest.mark.parametrize("lat", [89.0, -89.0, 89.5, 90.0, -90.0])
def test_an_origin_at_or_near_a_pole_is_refused(lat):
    with pytest.raises(ValueError, match="latitude must lie in \\(−89, 89\\) degrees"):
        check_origin([lat, 0.0, 0.0])
    assert check_origin([math.copysign(88.9, lat), 0.0, 0.0])[0] == math.copysign(88.9, lat)


@pytest.mark.parametrize("xyz", [[0.0, 0.0, 6.36e6], [600.0, -700.0, -6.36e6]])
def test_a_point_on_the_earths_axis_is_refused(xyz):
    with pytest.raises(ValueError, match="within 1 km of the Earth's axis"):
        ecef_to_geodetic(np.array([xyz]))
