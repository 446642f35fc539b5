"""The smoother step and the switching reference (designer/planning/trajectory.py) against docs/design.md §3."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from designer.geometry import Circle, Polyline, Spline
from designer.planning.heuristic import heuristic_design
from designer.planning.trajectory import acceleration, blend, reference, smoother_step, velocity
from factories import mission

unit = st.floats(0.0, 1.0, allow_nan=False)


def S_closed(r):
    """Eq. (29), written out: 6ρ⁵ − 15ρ⁴ + 10ρ³."""
    return 6 * r**5 - 15 * r**4 + 10 * r**3


# --------------------------------------------------------------------------- smoother step


def test_smoother_step_end_conditions():
    # docs/design.md §3: S, S′, S″ are 0/0/0 at ρ=0 and 1/0/0 at ρ=1
    assert [float(smoother_step(0.0, d)) for d in (0, 1, 2)] == [0.0, 0.0, 0.0]
    assert float(smoother_step(1.0)) == 1.0
    assert float(smoother_step(1.0, 1)) == 0.0 and float(smoother_step(1.0, 2)) == 0.0


@given(rho=unit)
def test_smoother_step_closed_form_and_symmetry(rho):
    assert float(smoother_step(rho)) == pytest.approx(S_closed(rho), abs=1e-14)
    # symmetric: S(1 − ρ) = 1 − S(ρ)
    assert float(smoother_step(1.0 - rho)) == pytest.approx(1.0 - float(smoother_step(rho)), abs=1e-14)
    # within [0, 1] up to round-off (Horner evaluation gives S(1 − 2⁻⁵³) = 1 + 1.3e-15)
    assert -1e-14 <= float(smoother_step(rho)) <= 1.0 + 1e-14


@given(rho=st.floats(1e-3, 1.0 - 1e-3))
def test_smoother_step_derivatives_by_finite_differences(rho):
    h = 1e-6
    d1 = (S_closed(rho + h) - S_closed(rho - h)) / (2 * h)
    h2 = 1e-4
    d2 = (S_closed(rho + h2) - 2 * S_closed(rho) + S_closed(rho - h2)) / h2**2
    assert float(smoother_step(rho, 1)) == pytest.approx(d1, abs=1e-8)
    # the second difference's own error: truncation h²/12·|S⁗| ≤ 3e-7 plus round-off of terms up
    # to 15 in size over h² (measured up to 1.1e-6 over 20,000 points)
    assert float(smoother_step(rho, 2)) == pytest.approx(d2, abs=3e-6)
    h = 1e-5
    fd2 = (float(smoother_step(rho + h, 1)) - float(smoother_step(rho - h, 1))) / (2 * h)
    assert float(smoother_step(rho, 2)) == pytest.approx(fd2, abs=1e-7)


@given(a=unit, b=unit)
def test_smoother_step_is_monotone(a, b):
    lo, hi = min(a, b), max(a, b)
    assert float(smoother_step(lo)) <= float(smoother_step(hi)) + 1e-14  # up to round-off
    assert float(smoother_step(a, 1)) >= 0.0


def test_smoother_step_extrema():
    rho = np.linspace(0.0, 1.0, 200001)
    d1, d2 = smoother_step(rho, 1), smoother_step(rho, 2)
    # docs/design.md §3: max S′ = 15/8 at ρ = ½
    assert float(smoother_step(0.5, 1)) == pytest.approx(15 / 8, rel=1e-15)
    assert d1.max() == pytest.approx(15 / 8, rel=1e-12)
    assert rho[np.argmax(d1)] == pytest.approx(0.5, abs=1e-5)
    # max |S″| = 10/√3 at ρ = ½ ± √3/6
    for r0 in (0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6):
        assert abs(float(smoother_step(r0, 2))) == pytest.approx(10 / math.sqrt(3), rel=1e-13)
    assert np.abs(d2).max() == pytest.approx(10 / math.sqrt(3), rel=1e-9)
    assert rho[np.argmax(d2)] == pytest.approx(0.5 - math.sqrt(3) / 6, abs=1e-5)
    assert rho[np.argmin(d2)] == pytest.approx(0.5 + math.sqrt(3) / 6, abs=1e-5)


def test_smoother_step_rests_outside_the_unit_interval():
    np.testing.assert_array_equal(smoother_step(np.array([-0.5, 1.5])), [0.0, 1.0])
    np.testing.assert_array_equal(smoother_step(np.array([-0.5, 1.5]), 1), [0.0, 0.0])
    with pytest.raises(ValueError):
        smoother_step(0.5, 3)


def test_blend():
    q, r = np.array([1.0, 2.0, -3.0]), np.array([-1.0, 0.5, 4.0])
    np.testing.assert_array_equal(blend(0.0, q, r), r)  # H(0, q, r) = r
    np.testing.assert_array_equal(blend(1.0, q, r), q)  # H(1, q, r) = q
    S = np.array([0.25, 0.5])
    expected = np.array([0.25 * q + 0.75 * r, 0.5 * q + 0.5 * r])
    np.testing.assert_allclose(blend(S, q, r), expected, rtol=1e-15)


# --------------------------------------------------------------------------- the paper's reference


@pytest.fixture(scope="module")
def paper():
    m = mission()
    return m, heuristic_design(m)


def _joints(design):
    return [ph.t0 for ph in design.phases] + [design.mission_time]


def test_reference_starts_at_the_initial_estimate(paper):
    m, d = paper
    x, v = reference(d, m.path, np.array([0.0]))
    # docs/design.md §3: the reference starts at x̂(0) = [0.2, 0.3, π/6] (so e2(0) = 0)
    np.testing.assert_allclose(x[0], [0.2, 0.3, math.pi / 6], atol=1e-15)
    np.testing.assert_allclose(v[0], 0.0, atol=1e-15)
    assert x.shape == (1, 3)


def test_reference_is_continuous_and_C2_at_joints(paper):
    m, d = paper
    eps = 1e-9
    # At a joint x″ = 0 and the jerk jumps between the segments' S‴(0 or 1)·d/T³ = 60·d/T³, so the
    # second difference is (x‴₊ − x‴₋)·h/6 + O(h²): bounded by (j₋ + j₊)·h/6.
    jerk = [0.0] + [60.0 * ph.distance / ph.duration**3 for ph in d.phases] + [0.0]
    for j, tj in enumerate(_joints(d)):
        x, v = reference(d, m.path, np.array([tj - eps, tj, tj + eps]))
        np.testing.assert_allclose(x[0], x[2], atol=1e-7)  # position continuous
        np.testing.assert_allclose(x[1], x[2], atol=1e-7)
        # S′ = 0 at both ends of every segment: the velocity is 0 on both sides of a joint
        np.testing.assert_allclose(v, 0.0, atol=1e-6)
        # S″ = 0 too: the second difference of positions → 0 at the joint (O(h), unlike ~10–60 m/s² inside)
        for h in (1e-4, 1e-5):
            xs = reference(d, m.path, np.array([tj - h, tj, tj + h]))[0]
            acc = (xs[0] - 2 * xs[1] + xs[2]) / h**2
            assert np.linalg.norm(acc) < 1.05 * (jerk[j] + jerk[j + 1]) * h / 6 + 1e-5


def test_reference_velocity_matches_central_differences(paper):
    m, d = paper
    rng = np.random.default_rng(7)
    t = rng.uniform(-0.5, d.mission_time + 0.5, 2000)
    t = np.concatenate([t, np.array(_joints(d)) + 1e-7])
    h = 1e-6
    x, v = reference(d, m.path, t)
    fd = (reference(d, m.path, t + h)[0] - reference(d, m.path, t - h)[0]) / (2 * h)
    np.testing.assert_allclose(v, fd, rtol=1e-5, atol=1e-6)


def test_reference_interior_acceleration_is_not_zero(paper):
    # sanity of the joint test above: inside segments the second difference is large
    m, d = paper
    u3 = d.phases[3]
    tm = u3.t0 + (0.5 - math.sqrt(3) / 6) * u3.duration  # where |S″| peaks (docs/design.md §3)
    h = 1e-4
    xs = reference(d, m.path, np.array([tm - h, tm, tm + h]))[0][:, :2]
    acc = np.linalg.norm(xs[0] - 2 * xs[1] + xs[2]) / h**2
    dist = math.dist(u3.start, u3.end)
    assert acc == pytest.approx(10 / math.sqrt(3) * dist / u3.duration**2, rel=1e-4)


def test_reference_on_U2_lies_on_the_path(paper):
    m, d = paper
    for ph in d.phases:
        t = np.linspace(ph.t0, ph.t1, 301)
        x = reference(d, m.path, t)[0]
        r = np.hypot(x[:, 0], x[:, 1])
        if ph.kind == "U2":
            np.testing.assert_allclose(r, 2.0, rtol=1e-13)  # the paper's path: circle of radius 2
            # progress s + S(ρ) δ: angle at the middle of the segment = (s + δ/2)/R
            mid = reference(d, m.path, np.array([ph.t0 + ph.duration / 2]))[0][0]
            a = (ph.arc_start + ph.arc_length / 2) / 2.0
            np.testing.assert_allclose(mid[:2], [2 * math.cos(a), 2 * math.sin(a)], atol=1e-12)
        # the non-position state rests at θ̂(0) = π/6
        np.testing.assert_allclose(x[:, 2], math.pi / 6, rtol=1e-15)


def test_reference_straight_segment_closed_form(paper):
    m, d = paper
    ph = d.phases[1]  # U1 of cycle 0: a straight blend from the exit point to the path
    rho = np.array([0.1, 0.37, 0.5, 0.8])
    x, v = reference(d, m.path, ph.t0 + rho * ph.duration)
    a, b = np.array(ph.start), np.array(ph.end)
    S = S_closed(rho)[:, None]
    dS = (30 * rho**2 * (1 - rho) ** 2)[:, None] / ph.duration
    np.testing.assert_allclose(x[:, :2], a + S * (b - a), atol=1e-13)
    np.testing.assert_allclose(v[:, :2], dS * (b - a), atol=1e-12)


def test_reference_rests_before_and_after(paper):
    m, d = paper
    x, v = reference(d, m.path, np.array([-1.0, d.mission_time + 3.0]))
    np.testing.assert_allclose(x[0], [0.2, 0.3, math.pi / 6], atol=1e-15)
    np.testing.assert_allclose(x[1, :2], d.phases[-1].end, atol=1e-13)
    np.testing.assert_allclose(v, 0.0, atol=0.0)


# --------------------------------------------------------------------------- acceleration


def test_acceleration_matches_central_differences_of_the_velocity(paper):
    m, d = paper
    t = np.random.default_rng(11).uniform(-0.5, d.mission_time + 0.5, 2000)
    h = 1e-6
    fd = (reference(d, m.path, t + h)[1] - reference(d, m.path, t - h)[1]) / (2 * h)
    a = acceleration(d, m.path, t)
    assert a.shape == (t.size, m.n)
    np.testing.assert_allclose(a, fd, rtol=1e-5, atol=1e-4)
    assert np.abs(a).max() > 10.0  # the test is not vacuous: the paper's segments brake hard


def test_acceleration_on_U2_of_a_circle_is_centripetal_at_the_peak_speed(paper):
    m, d = paper
    u2 = next(ph for ph in d.phases if ph.kind == "U2")
    tm = u2.t0 + 0.5 * u2.duration  # S″ = 0 and S′ = 15/8: all of it centripetal, v²/R
    a = acceleration(d, m.path, np.array([tm]))[0, :2]
    x = reference(d, m.path, np.array([tm]))[0][0, :2]
    v = 15 / 8 * u2.arc_length / u2.duration
    np.testing.assert_allclose(a, -x / 2.0 * v**2 / 2.0, rtol=1e-12)


@pytest.mark.parametrize("path", [
    Circle((0.5, -1.0), 2.0),
    Polyline(((0.0, 0.0), (3.0, 0.0), (3.0, 2.0))),
    Spline(((0.0, 0.0), (2.0, 1.0), (4.0, -1.0), (6.0, 0.5))),
    Spline(((0.0, 0.0, 0.0), (2.0, 1.0, 0.5), (4.0, -1.0, 1.0), (6.0, 0.5, 0.0)), closed=True),
], ids=["circle", "polyline", "spline", "closed_spline_3d"])
def test_curvature_vector_is_the_second_arclength_derivative(path):
    s = np.linspace(0.05, path.length - 0.05, 97)
    s = s[np.all(np.abs(s[:, None] - getattr(path, "vertex_arclengths", np.array([-1.0]))[None, :]) > 1e-3, axis=1)]
    h = 1e-4
    fd = (path.point(s + h) - 2 * path.point(s) + path.point(s - h)) / h**2
    k = path.curvature_vector(s)
    np.testing.assert_allclose(k, fd, atol=2e-5)
    np.testing.assert_allclose(np.linalg.norm(k, axis=-1), path.curvature(s), rtol=1e-7, atol=1e-12)


def test_velocity_is_the_positional_part_of_the_references_derivative():
    # Sampled out of order and beyond both ends: the phase sort must not reorder the answer.
    m = mission()
    d = heuristic_design(m)
    t = np.random.default_rng(3).uniform(-0.5, d.mission_time + 0.5, 2001)
    v = velocity(d, m.path, t)
    assert v.shape == (t.size, m.p)
    assert np.array_equal(v, reference(d, m.path, t)[1][:, : m.p])
    # and a central difference of the positions, away from the phase joints
    h = 1e-6
    fd = (reference(d, m.path, t + h)[0] - reference(d, m.path, t - h)[0])[:, : m.p] / (2 * h)
    assert np.allclose(v, fd, atol=1e-4)


# --------------------------------------------------------------------------- moving junctions


def test_a_moving_reference_matches_finite_differences_and_is_C2_at_its_junctions():
    from factories import moving_cycle

    m, d = moving_cycle()
    h = 1e-5
    t = np.linspace(0.0, d.mission_time, 2001)[1:-1]
    x = [reference(d, m.path, t + k * h)[0][:, :2] for k in (-1, 0, 1)]
    v = velocity(d, m.path, t)
    np.testing.assert_allclose((x[2] - x[0]) / (2 * h), v, atol=1e-5)
    a = acceleration(d, m.path, t)[:, :2]
    dv = (velocity(d, m.path, t + h) - velocity(d, m.path, t - h)) / (2 * h)
    np.testing.assert_allclose(dv, a, atol=1e-3)
    # At each junction, the velocity and the acceleration on either side agree; U2 → U3 moves at 2.5 m/s.
    for ph in d.phases[:-1]:
        eps = 1e-9
        for f in (velocity, lambda *args: acceleration(*args)[:, :2]):
            left, right = f(d, m.path, np.array([ph.t1 - eps])), f(d, m.path, np.array([ph.t1 + eps]))
            np.testing.assert_allclose(left, right, atol=1e-5)
    u2 = d.phases[2]
    assert np.linalg.norm(velocity(d, m.path, np.array([u2.t1]))) == pytest.approx(2.5, rel=1e-9)
    np.testing.assert_allclose(velocity(d, m.path, np.array([u2.t0])), [[0.0, 3.0]], atol=1e-12)  # tangent at s = 0


def test_a_moving_u2_stays_on_the_path_and_reaches_its_arcs_end():
    from factories import moving_cycle

    m, d = moving_cycle()
    u2 = d.phases[2]
    pos = reference(d, m.path, np.linspace(u2.t0, u2.t1, 501))[0][:, :2]
    np.testing.assert_allclose(np.linalg.norm(pos, axis=1), 2.0, atol=1e-12)
    np.testing.assert_allclose(pos[-1], u2.end, atol=1e-12)


def test_only_phases_next_to_a_u2_may_move():
    import dataclasses

    from factories import moving_cycle

    m, d = moving_cycle()
    bad = dataclasses.replace(d, phases=(dataclasses.replace(d.phases[0], speed_end=1.0),) + d.phases[1:])
    with pytest.raises(ValueError, match="only U1, U2 and U3 next to a U2 may move"):
        velocity(bad, m.path, np.array([0.5]))
