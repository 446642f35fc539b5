"""Rounded polylines (designer.geometry.fillet), the missions that fly them, and the bar of issue 23:
a lawn-mower field under a_max passes its design checks and exports within a_max and v_max."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from designer.geometry import LawnMower, Polyline, RoundedPolyline
from designer.geometry.fillet import default_corner_radius, fresnel_xy
from designer.mission.model import MissionError, parse_mission
from designer.pipeline import assess, make_design
from designer.prove.validation import validate_design
from designer.report.export import reference_samples


def field(width: float, height: float, spacing: float, **design) -> dict:
    """A ``width`` × ``height`` m lawn-mower field beside a 3 m × 3 m GPS pad at its south-west corner."""
    return {
        "field": {"sources": [[width / 3, height / 3, 3.0], [2 * width / 3, 2 * height / 3, 2.0]], "gamma": 0.05,
                  "domain": [[-5.0, width + 3.0], [-5.0, height + 3.0]]},
        "gps": {"shape": "box", "lower": [-4.0, -4.0], "upper": [-1.0, -1.0]},
        "path": {"shape": "lawnmower", "over": {"shape": "rectangle", "lower": [0.0, 0.0], "upper": [width, height]},
                 "spacing": spacing},
        "dynamics": {"A": 0.0},
        "disturbance": {"kind": "uniform", "low": -0.005, "high": 0.005},
        "gains": {"k1": 3.0, "k2": 3.0},
        "bounds": {"V_u": 0.125, "V_l": 1.0e-5},
        "initial": {"x": [-2.5, -2.5], "x_hat": [-2.45, -2.55]},
        "design": {"kind": "optimised", "v_max": 4.0, "a_max": 3.0, **design},
        "sensor": {"sigma": 0.05, "rate": 2.0},
        "simulation": {"dt": 0.005, "seed": 0},
    }


# --------------------------------------------------------------------------- the geometry


def test_fresnel_series_matches_scipy():
    from scipy.special import fresnel

    # X(σ) = ∫cos(cτ²/2)dτ = √(π/c)·C(σ√(c/π)) in scipy's convention C(z) = ∫cos(πt²/2)dt
    c = 0.37
    sigma = np.linspace(0.0, math.sqrt(math.pi / c), 101)  # up to u = cσ²/2 = π/2
    S_ref, C_ref = fresnel(sigma * math.sqrt(c / math.pi))
    X, Y = fresnel_xy(sigma, c)
    np.testing.assert_allclose(X, math.sqrt(math.pi / c) * C_ref, atol=1e-13)
    np.testing.assert_allclose(Y, math.sqrt(math.pi / c) * S_ref, atol=1e-13)


def test_closed_rectangle_blends_meet_the_closed_forms():
    # A 4 × 3 rectangle, r = 0.5: each 90° corner is two clothoids of length θr = π/4 turning π/4
    # each, their curvature rising linearly to 1/r; the tangent points d = X + Y tan(θ/2) from it.
    r, theta = 0.5, math.pi / 2
    path = RoundedPolyline(Polyline(((0, 0), (4, 0), (4, 3), (0, 3)), closed=True), r)
    X, Y = fresnel_xy(theta * r, 1.0 / (theta * r * r))
    d = X + Y * math.tan(theta / 2)
    assert path.length == pytest.approx(14.0 - 8.0 * d + 4.0 * 2.0 * theta * r, rel=1e-12)
    assert len(path.corners) == 4 and path.max_curvature() == pytest.approx(1.0 / r)
    np.testing.assert_allclose(path.point(0.0), [d, 0.0], atol=1e-12)
    np.testing.assert_allclose(path.point(path.length), [d, 0.0], atol=1e-12)
    # the blend at (4, 0) is symmetric about its inner bisector: its midpoint lies on y = 4 − x
    mid = (4.0 - 2 * d) + theta * r
    q = path.point(mid)
    assert q[1] == pytest.approx(4.0 - q[0], abs=1e-12)
    assert path.deviation == pytest.approx(math.hypot(q[0] - 4.0, q[1]), rel=1e-12)
    assert path.curvature(mid) == pytest.approx(1.0 / r)
    np.testing.assert_allclose(path.tangent(mid), [math.sqrt(0.5), math.sqrt(0.5)], atol=1e-12)
    assert path.curvature(1.0) == 0.0



def _unit_tangent_distance(theta):
    """d/r = X + Y tan(θ/2) of a blend turning θ, its halves' ends by scipy's Fresnel integrals."""
    from scipy.special import fresnel

    c = 1.0 / theta  # a unit radius: each half is θ long with curvature σ/θ
    S_ref, C_ref = fresnel(theta * math.sqrt(c / math.pi))
    X, Y = math.sqrt(math.pi / c) * C_ref, math.sqrt(math.pi / c) * S_ref
    return X + Y * math.tan(theta / 2)


def test_a_radius_too_large_for_its_segments_is_fitted_into_them():
    # Two 90° corners 1 m apart, 5 m asked: each gets half of the shared metre, so r = 0.5/g
    # (g = d/r), and no straight is left between the blends: length 9.5 + 2πr + 9.5.
    g = _unit_tangent_distance(math.pi / 2)
    path = RoundedPolyline(Polyline(((0, 0), (10, 0), (10, 1), (20, 1))), 5.0)
    assert [c.radius for c in path.corners] == pytest.approx([0.5 / g, 0.5 / g], rel=1e-12)
    assert path.least_radius == pytest.approx(0.5 / g, rel=1e-12)
    assert path.length == pytest.approx(19.0 + 2 * math.pi * 0.5 / g, rel=1e-12)
    np.testing.assert_allclose(path.point(path.length / 2), [10.0, 0.5], atol=1e-9)  # the S-bend's centre, by symmetry
    # the first and last segments of an open polyline are the corner's alone: 1 m allows r = 1/g
    first = RoundedPolyline(Polyline(((0, 0), (1, 0), (1, 10))), 5.0)
    assert first.corners[0].radius == pytest.approx(1.0 / g, rel=1e-12)
    # a radius that fits is kept
    assert RoundedPolyline(Polyline(((0, 0), (10, 0), (10, 10))), 2.0).corners[0].radius == 2.0

def test_derivatives_match_finite_differences_and_curvature_is_continuous():
    path = RoundedPolyline(LawnMower.over_rectangle([0, 0], [30, 15], 3.0), 5.0)
    s = np.linspace(0.0, path.length, 400_001)
    h = s[1] - s[0]
    P = path.point(s)
    np.testing.assert_allclose(np.linalg.norm(path.tangent(s), axis=1), 1.0, atol=1e-12)
    # truncation errors: h²/6·|p‴| (|p‴| ≤ dκ/ds + κ² ≈ 1.1 /m²) and, where dκ/ds jumps at a blend's end, h·dκ/ds
    np.testing.assert_allclose((P[2:] - P[:-2]) / (2 * h), path.tangent(s[1:-1]), atol=h**2)
    second = (P[2:] - 2 * P[1:-1] + P[:-2]) / h**2
    np.testing.assert_allclose(second, path.curvature_vector(s[1:-1]), atol=h)
    kv = path.curvature_vector(s)
    np.testing.assert_allclose(np.linalg.norm(kv, axis=1), path.curvature(s), atol=1e-12)
    assert np.max(np.abs(np.diff(path.curvature(s)))) < 1e-3  # no jumps: at most dκ/ds · h
    # 3 m between the sweep lines leaves each 90° corner 1.5 m of tangent distance: the radius fits it
    fitted = 1.5 / (fresnel_xy(math.pi / 2, 2 / math.pi)[0] + fresnel_xy(math.pi / 2, 2 / math.pi)[1])
    assert path.least_radius == pytest.approx(fitted) and all(c.turn == pytest.approx(math.pi / 2) for c in path.corners)
    assert path.max_curvature() == pytest.approx(np.max(path.curvature(s)), rel=h)  # the grid misses the peak by ≤ h·dκ/ds


def test_casadi_forms_agree_with_numpy():
    path = RoundedPolyline(Polyline(((0, 0, 1), (5, 0, 1), (5, 4, 2), (1, 6, 2))), 1.2)
    s = np.linspace(-1.0, path.length + 1.0, 97)
    x = ca.SX.sym("s", 1, s.size)
    f = ca.Function("f", [x], [path.casadi_point(x), path.casadi_tangent(x)])
    point, tangent = f(s[None, :])
    np.testing.assert_allclose(np.array(point).T, path.point(s), atol=1e-12)
    np.testing.assert_allclose(np.array(tangent).T, path.tangent(s), atol=1e-12)


def test_closest_arclength_is_the_nearest_point():
    path = RoundedPolyline(LawnMower.over_rectangle([0, 0], [10, 6], 2.0), 3.0)
    dense = path.samples(200_001)
    for x in np.random.default_rng(0).uniform(-2.0, 12.0, (60, 2)):
        got = np.linalg.norm(path.point(path.closest_arclength(x)) - x)
        assert got <= np.min(np.linalg.norm(dense - x, axis=1)) + 1e-9


@pytest.mark.parametrize("radius", [0.0, -1.0, math.inf, math.nan, "1"])
def test_bad_radius_is_refused(radius):
    with pytest.raises(ValueError, match="corner_radius"):
        RoundedPolyline(Polyline(((0, 0), (1, 0), (1, 1))), radius)


def test_a_reversal_is_refused():
    with pytest.raises(ValueError, match="reverses at point 1"):
        RoundedPolyline(Polyline(((0, 0), (2, 0), (1, 0))), 0.5)


# --------------------------------------------------------------------------- the mission file


def test_a_max_rounds_the_lawnmower_by_default():
    m = parse_mission(field(30.0, 15.0, 3.0))
    assert isinstance(m.path, RoundedPolyline)
    assert m.path.radius == pytest.approx(default_corner_radius(4.0, 3.0)) == pytest.approx(16.0 / 3.0)
    assert 0.0 < m.path.summary()["deviation"] < 1.5 * math.sqrt(2.0)  # the vertex to the blend, < |vertex − tangent point|·√2


def test_without_a_max_the_corners_stay_sharp_unless_a_radius_is_given():
    data = field(30.0, 15.0, 3.0)
    del data["design"]["a_max"]
    assert isinstance(parse_mission(data).path, Polyline)
    data["path"]["corner_radius"] = 0.5  # fits: tangent distance 0.5 · 1.87 m < 1.5 m
    assert parse_mission(data).path.least_radius == pytest.approx(0.5)


@pytest.mark.parametrize("value, message", [
    (0.0, "corner_radius: 0 keeps the corners sharp"),
    (-1.0, "corner_radius: must be ≥ 0"),
    ("big", "corner_radius: must be a number"),
    (math.inf, "corner_radius: must be finite"),
])
def test_hostile_corner_radius(value, message):
    data = field(30.0, 15.0, 3.0)
    data["path"]["corner_radius"] = value
    with pytest.raises(MissionError, match=message):
        parse_mission(data)


def test_corner_radius_on_a_smooth_path_is_refused():
    data = field(30.0, 15.0, 3.0)
    data["path"] = {"shape": "circle", "center": [10.0, 10.0], "radius": 3.0, "corner_radius": 1.0}
    with pytest.raises(MissionError, match="path.corner_radius: applies to a path with corners"):
        parse_mission(data)


def test_a_rounded_corner_that_enters_gps_is_refused():
    # The corner at (0, 3) cut by r = 20 (fitted 2.5 m) swings 0.7 m towards the pad; one at the pad does not fit.
    data = field(30.0, 15.0, 3.0)
    data["gps"] = {"shape": "box", "lower": [-1.0, 4.0], "upper": [-0.05, 6.0]}
    data["initial"] = {"x": [-0.5, 5.0], "x_hat": [-0.5, 5.05]}
    data["path"] = {"shape": "polyline", "points": [[1.0, 0.0], [-1.5, 5.0], [1.0, 10.0]], "corner_radius": 20.0}
    with pytest.raises(MissionError, match="path: enters the GPS region"):
        parse_mission(data)


# --------------------------------------------------------------------------- the bar


@pytest.mark.parametrize("width, height, spacing", [(30.0, 15.0, 3.0), (22.0, 12.0, 2.5)])
def test_lawnmower_field_under_a_max_validates_and_exports_within_its_limits(width, height, spacing):
    m = parse_mission(field(width, height, spacing))
    design = make_design(m)
    assessment = assess(m, design)
    checks = {c.name: c for c in validate_design(m, design, assessment.certificate)}
    assert all(c.passed for c in checks.values()), [c for c in checks.values() if not c.passed]
    samples = reference_samples(m, design, 100.0, assessment.certificate)
    pos = np.stack([samples["x_m"], samples["y_m"]], axis=1)
    h = 0.01
    # evenly spaced but for the last sample, at the mission time
    np.testing.assert_allclose(np.diff(samples["t_s"])[:-1], h, rtol=1e-9)
    pos = pos[:-1]
    second = np.linalg.norm(pos[2:] - 2 * pos[1:-1] + pos[:-2], axis=1) / h**2
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) / h
    assert second.max() <= 3.0 * 1.05
    assert speed.max() <= 4.0 * (1 + 1e-9)


def test_the_resolved_mission_keeps_the_radius_and_the_origin():
    from designer.report.provenance import resolved_mission

    m = parse_mission({"name": "f", **field(30.0, 15.0, 3.0), "export": {"origin": [52.0, 4.36, 10.0]}})
    resolved = resolved_mission(m)
    assert resolved["path"]["corner_radius"] == pytest.approx(16.0 / 3.0)
    assert resolved["export"] == {"origin": [52.0, 4.36, 10.0]}
    again = parse_mission(resolved)
    assert again.path == m.path and again.export_origin == m.export_origin
