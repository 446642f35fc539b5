"""The paper's heuristic design (designer/planning/heuristic.py) against the closed forms of docs/design.md §2–§3."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from designer.planning.heuristic import heuristic_design
from designer.planning.trajectory import reference
from factories import mission, paper_bound

# Paper numbers (docs/design.md §2, §6): λ_a = 5, λ_u = 2, ḡ = 0.06√3, c = ḡ²/(2λ_u)
LA, LU = 5.0, 2.0
GBAR = 0.06 * math.sqrt(3)
C = GBAR**2 / (2 * LU)
V_U, V_L = 0.2025, 1e-4
V0 = 0.5 * (0.1**2 + 0.1**2 + (math.pi / 6) ** 2)  # ½‖x(0) − x̂(0)‖²
DT_U = math.log((V_U + C) / (V_L + C)) / LU  # eq. (19) from V_l
R_PATH, R_GPS = 2.0, 1.0
L = 2 * math.pi * R_PATH


@pytest.fixture(scope="module")
def paper():
    m = paper_bound()
    return m, heuristic_design(m)


def test_paper_structure(paper):
    m, d = paper
    assert d.kind == "heuristic" and d.feasible and d.problems == ()
    # δ_max = v_max·w1·Δt_u/(15/8) = 10·0.6·2.147/1.875 = 6.87 m < L = 12.57 m → N = ⌈L/δ_max⌉ = 2
    delta_max = 10.0 * 0.6 * DT_U / (15 / 8)
    assert math.ceil(L / delta_max) == 2
    assert d.cycles == 2
    assert [ph.kind for ph in d.phases] == ["A", "U1", "U2", "U3"] * 2
    assert [ph.cycle for ph in d.phases] == [0] * 4 + [1] * 4
    for ph in d.phases:
        if ph.kind == "U2":
            assert ph.arc_length == pytest.approx(L / 2, rel=1e-14)  # equal arcs L/N
        else:
            assert math.isnan(ph.arc_length) and math.isnan(ph.arc_start)
    u2 = [ph for ph in d.phases if ph.kind == "U2"]
    assert u2[1].arc_start == pytest.approx(u2[0].arc_start + L / 2, rel=1e-14)


def test_paper_durations(paper):
    _, d = paper
    A0, U10, U20, U30, A1, U11, U21, U31 = (ph.duration for ph in d.phases)
    assert A0 == pytest.approx(math.log(V0 / V_L) / LA, rel=1e-12)  # eq. (18) from V(0)
    assert A1 == pytest.approx(math.log(V_U / V_L) / LA, rel=1e-12)  # eq. (18) from V_u
    assert round(A1, 4) == 1.5227
    for w, dur in zip((0.2, 0.6, 0.2, 0.2, 0.6, 0.2), (U10, U20, U30, U11, U21, U31)):
        assert dur == pytest.approx(w * DT_U, rel=1e-12)
    # contiguous, from 0
    assert d.phases[0].t0 == 0.0
    for a, b in zip(d.phases, d.phases[1:]):
        assert b.t0 == pytest.approx(a.t1, abs=1e-14)


def test_paper_mission_time(paper):
    _, d = paper
    T = math.log(V0 / V_L) / LA + DT_U + math.log(V_U / V_L) / LA + DT_U
    assert round(T, 4) == 7.2757
    assert d.mission_time == pytest.approx(T, rel=1e-12)


def test_paper_peak_speed(paper):
    m, d = paper
    # 15/8·δ/T for U2 with δ = L/2, T = 0.6 Δt_u (docs/design.md §3): 9.1445 m/s, the largest of all segments
    peak = 15 / 8 * (L / 2) / (0.6 * DT_U)
    assert d.peak_speed == pytest.approx(peak, rel=1e-12)
    assert d.peak_speed <= 10.0
    u2 = d.phases[2]
    assert u2.peak_speed == pytest.approx(peak, rel=1e-12)
    # the reference really reaches it, at the middle of U2 (independent: sampled velocity)
    t = np.linspace(u2.t0, u2.t1, 20001)
    v = reference(d, m.path, t)[1][:, :2]
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(peak, rel=1e-8)


def test_paper_V_bar_column(paper):
    _, d = paper
    V = V0
    for ph in d.phases:
        assert ph.V_start == pytest.approx(V, rel=1e-12)
        if ph.kind == "A":
            V = V * math.exp(-LA * ph.duration)  # eq. (22)
        else:
            V = (V + C) * math.exp(LU * ph.duration) - C  # eq. (24)
        assert ph.V_end == pytest.approx(V, rel=1e-12)
    # at their bounds: A ends at V_l, the last U3 of each cycle at V_u
    for ph in d.phases:
        if ph.kind == "A":
            assert ph.V_end == pytest.approx(V_L, rel=1e-10)
        if ph.kind == "U3":
            assert ph.V_end == pytest.approx(V_U, rel=1e-10)


def test_paper_geometry(paper):
    _, d = paper
    xh = np.array([0.2, 0.3])
    ang = math.atan2(0.3, 0.2)
    # the first arc starts at the path point nearest x̂(0): angle atan2(0.3, 0.2), arc length R·angle
    u2 = d.phases[2]
    assert u2.arc_start == pytest.approx(R_PATH * ang, rel=1e-13)
    direction = xh / np.linalg.norm(xh)
    np.testing.assert_allclose(d.phases[0].start, xh, atol=1e-15)  # the reference starts at x̂(0)
    np.testing.assert_allclose(d.phases[0].end, R_GPS * direction, atol=1e-13)  # exit on ∂X_a (eq. 27)
    np.testing.assert_allclose(d.phases[1].end, R_PATH * direction, atol=1e-13)
    # U2 goes half way round; U3 ends at the cushion, 2√V_u = 0.9 m deep on the same ray
    np.testing.assert_allclose(u2.end, -R_PATH * direction, atol=1e-13)
    np.testing.assert_allclose(d.phases[3].end, -(R_GPS - 0.9) * direction, atol=1e-13)
    # cycle 1 leaves from that cushion, exits at the opposite point and comes back to the start ray
    np.testing.assert_allclose(d.phases[4].start, d.phases[3].end, atol=0)
    np.testing.assert_allclose(d.phases[4].end, -R_GPS * direction, atol=1e-13)
    np.testing.assert_allclose(d.phases[7].end, (R_GPS - 0.9) * direction, atol=1e-13)
    assert d.rest == pytest.approx((math.pi / 6,), rel=1e-15)
    assert d.path_coverage(L, True) == pytest.approx(1.0, abs=1e-12)


def _needed(problems, kind):
    found = [p for p in problems if f"segment {kind}" in p]
    assert found, problems
    return [float(re.search(r"needs v_max ≥ ([0-9.eE+-]+) m/s", p).group(1)) for p in found]


def test_infeasible_small_v_max():
    m = paper_bound(design__v_max=6.0)
    d = heuristic_design(m)
    assert not d.feasible
    # U3 runs 1.9 m (path radius 2 → cushion at radius 1 − 0.9 = 0.1) in 0.2 Δt_u:
    need_u3 = 15 / 8 * 1.9 / (0.2 * DT_U)  # = 8.296 m/s > 6
    assert need_u3 == pytest.approx(8.296, abs=1e-3)
    for v in _needed(d.problems, "U3"):
        assert v == pytest.approx(need_u3, rel=1e-3)
    # U1 runs 1 m in 0.2 Δt_u: 15/8/(0.2·2.147) = 4.37 m/s ≤ 6: not a problem
    assert not any("segment U1" in p for p in d.problems)
    assert all("6 m/s" in p for p in d.problems)
    # nothing stretched: U3 keeps w2·Δt_u
    for ph in d.phases:
        if ph.kind == "U3":
            assert ph.duration == pytest.approx(0.2 * DT_U, rel=1e-12)


def test_infeasible_weights():
    m = paper_bound(design__weights=[0.05, 0.9, 0.05])
    d = heuristic_design(m)
    assert not d.feasible
    need_u3 = 15 / 8 * 1.9 / (0.05 * DT_U)  # 33.2 m/s
    need_u1 = 15 / 8 * 1.0 / (0.05 * DT_U)  # 17.5 m/s
    for v in _needed(d.problems, "U3"):
        assert v == pytest.approx(need_u3, rel=1e-3)
    for v in _needed(d.problems, "U1"):
        assert v == pytest.approx(need_u1, rel=1e-3)
    for ph in d.phases:
        if ph.kind in ("U1", "U3"):
            assert ph.duration == pytest.approx(0.05 * DT_U, rel=1e-12)


def test_more_cycles_when_v_max_is_lower():
    # v_max = 9 is enough for U3 (8.296) but δ_max = 9·0.6·Δt_u/1.875 = 6.18 m < L/2 → N = 3
    m = paper_bound(design__v_max=9.0)
    d = heuristic_design(m)
    assert d.feasible
    assert d.cycles == math.ceil(L / (9.0 * 0.6 * DT_U / (15 / 8))) == 3
    for ph in d.phases:
        if ph.kind == "U2":
            assert ph.arc_length == pytest.approx(L / 3, rel=1e-13)
    T = math.log(V0 / V_L) / LA + 3 * DT_U + 2 * math.log(V_U / V_L) / LA
    assert d.mission_time == pytest.approx(T, rel=1e-12)


# --------------------------------------------------------------------------- property: feasible means valid

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    radius=st.floats(0.95, 25.0),
    gap=st.floats(0.1, 8.0),
    v_max=st.floats(1.0, 40.0),
    w0=st.floats(0.05, 0.45),
    w2=st.floats(0.05, 0.45),
    bound=st.sampled_from(["sharp", "paper"]),
)
def test_a_feasible_heuristic_design_passes_validate_design(radius, gap, v_max, w0, w2, bound):
    # Whatever the disk (large ones make segment A a long move, where the travel-time guard, not
    # (18), sets its duration: issue 11 §5), the path and the weights: a heuristic design that says
    # it is feasible must pass every check of validate_design, which recomputes them independently.
    from hypothesis import assume

    from designer.prove.validation import validate_design

    m = mission(gps__radius=radius, path__radius=radius + gap, design__v_max=v_max, design__kind="heuristic",
                design__weights=[w0, 1.0 - w0 - w2, w2], dwell__bound=bound)
    d = heuristic_design(m)
    assume(d.feasible and d.cycles <= 40)
    failed = [(c.name, c.margin) for c in validate_design(m, d) if not c.passed]
    assert not failed, failed


def test_infeasibility_message_is_a_summary_and_the_worst_three():
    from designer.pipeline import make_design
    from designer.planning.phases import InfeasibleDesign

    m = mission(design__v_max=3.0)
    d = heuristic_design(m)
    needs = [float(t.split("needs v_max ≥ ")[1].split(" m/s")[0]) for t in d.problems]
    assert needs == sorted(needs, reverse=True) and len(needs) == 10  # worst first
    with pytest.raises(InfeasibleDesign) as err:
        make_design(m, "heuristic")
    text = str(err.value)
    assert "\n" not in text and text.count("; cycle ") == 2 and "(and 7 more)" in text and len(text) < 500
    assert f"the fastest needs v_max ≥ {max(needs):.4g} m/s" in text and "(U1 ×5, U3 ×5)" in text
    # The weights it names sum to 1 and make the design feasible as they are.
    weights = _weights_in(text)
    assert abs(sum(weights) - 1.0) < 1e-12 and heuristic_design(m.replace("design.weights", list(weights))).feasible


# --------------------------------------------------------------------------- issue 28: the Fix of a too-slow heuristic


def _weights_in(text: str):
    found = re.search(r"give design\.weights \[([^\]]*)\]", text)
    return tuple(float(w) for w in found.group(1).split(", ")) if found else None


@pytest.mark.parametrize("v_max", [6.0, 5.0, 3.0, 2.5, 2.0, 1.2])
def test_the_fix_suggests_only_weights_that_sum_to_one_and_are_feasible(v_max):
    from designer.planning.heuristic import explain, least_weights

    m = mission(design__kind="heuristic", design__v_max=v_max)
    d = heuristic_design(m)
    assert not d.feasible
    text = explain(m, d)
    weights = _weights_in(text)
    if weights is not None:
        assert abs(sum(weights) - 1.0) < 1e-12 and all(0.0 < w < 1.0 for w in weights)
        assert heuristic_design(m.replace("design.weights", list(weights))).feasible  # designed with them: feasible
    else:
        # none: U1 and U3 alone need the whole stay outside GPS at this speed
        assert "no design.weights summing to 1 can work" in text
        assert sum(least_weights(m, d)) > 0.999
    assert not re.search(r"U[13] ≥", text)  # no bare lower bounds that may sum past 1
    # at 3 m/s weights exist (0.234/0.321/0.445); at 1.2 m/s U1 and U3 need 0.585 + 1.11
    assert (weights is not None) == (v_max >= 2.5)


def test_the_least_v_max_of_the_heuristic_is_feasible_and_just_so():
    from designer.planning.heuristic import SPEED_TOL, explain, least_v_max

    m = mission(design__kind="heuristic", design__v_max=3.0)
    least = least_v_max(m)
    # the paper's U3 runs 1.9 m (1 m out of the disk's edge plus the 0.9 m cushion) in 0.2 · 2.6716 s:
    # 15/8 · 1.9 / 0.53432 = 6.667 m/s
    assert least == pytest.approx(15 / 8 * 1.9 / (0.2 * 2.6716), rel=2 * SPEED_TOL)
    assert heuristic_design(m.replace("design.v_max", least)).feasible
    assert not heuristic_design(m.replace("design.v_max", least * (1 - 2 * SPEED_TOL))).feasible
    assert f"raise design.v_max to ≥ {least:.4g} m/s" in explain(m, heuristic_design(m))
