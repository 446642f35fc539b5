"""Validation (designer/prove/validation.py): the design checks against hand-tampered phase tables, stays()
against a hand-made GPS signal, and validate_run against a simulated run of the paper's design."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from designer.planning.heuristic import heuristic_design
from designer.planning.phases import Design, Phase
from designer.prove.validation import FLICKER, Stay, exit_levels, stay_margins, stays, validate_design, validate_run
from designer.simulation.loop import simulate
from factories import mission, paper_bound

LA, LU = 5.0, 2.0  # docs/design.md §2
GBAR = 0.06 * math.sqrt(3)
C = GBAR**2 / (2 * LU)
V0 = 0.5 * (0.1**2 + 0.1**2 + (math.pi / 6) ** 2)
V_U, V_L = 0.2025, 1e-4


@pytest.fixture(scope="module")
def paper():
    m = paper_bound()
    return m, heuristic_design(m)


def by_name(checks):
    out = {c.name: c for c in checks}
    assert len(out) == len(checks)
    return out


def failing(checks):
    return sorted(c.name for c in checks if not c.passed)


def retimed(design, phases):
    """The table made consistent again by hand: contiguous times from 0, V̄ carried by eqs. (22), (24)."""
    out, t, V = [], 0.0, V0
    for ph in phases:
        V_end = V * math.exp(-LA * ph.duration) if ph.kind == "A" else (V + C) * math.exp(LU * ph.duration) - C
        out.append(dataclasses.replace(ph, t0=t, V_start=V, V_end=V_end))
        t, V = t + ph.duration, V_end
    return dataclasses.replace(design, phases=tuple(out))


def test_paper_design_passes(paper):
    m, d = paper
    checks = validate_design(m, d)
    assert failing(checks) == []
    names = set(by_name(checks))
    assert {"continuity", "dwell_a", "dwell_u", "V_bar_table", "v_max", "cushion_depth", "path_coverage"} <= names
    c = by_name(checks)
    # the heuristic sits at its dwell bounds (margins ≈ 0) and the cushion exactly 2√V_u deep
    assert abs(c["dwell_a"].margin) < 1e-9 and abs(c["dwell_u"].margin) < 1e-9
    assert abs(c["cushion_depth"].margin) < 1e-9
    # v_max − peak: 10 − 15/8·(L/2)/(0.6 Δt_u) (docs/design.md §3), by finite differences ≈ the closed form
    dt_u = math.log((V_U + C) / (V_L + C)) / LU
    assert c["v_max"].margin == pytest.approx(10.0 - 15 / 8 * 2 * math.pi / (0.6 * dt_u), abs=1e-4)


def test_retimed_paper_design_is_unchanged(paper):
    # sanity of the helper: retiming the untampered table changes nothing the checks see
    m, d = paper
    assert failing(validate_design(m, retimed(d, list(d.phases)))) == []


def test_too_short_A(paper):
    m, d = paper
    ph = list(d.phases)
    ph[4] = dataclasses.replace(ph[4], duration=ph[4].duration - 0.05)  # cycle 1's A, 0.05 s short
    # keep the following stay in X_u within its own bound (19) from the higher V̄ = V_l·e^{0.25}
    V_exit = V_L * math.exp(LA * 0.05)
    allowed = math.log((V_U + C) / (V_exit + C)) / LU
    total = sum(p.duration for p in ph[5:8])
    for i in (5, 6, 7):
        ph[i] = dataclasses.replace(ph[i], duration=ph[i].duration * allowed / total * (1 - 1e-9))
    checks = validate_design(m, retimed(d, ph))
    assert failing(checks) == ["dwell_a"]
    assert by_name(checks)["dwell_a"].margin == pytest.approx(-0.05, abs=1e-9)


def test_dwell_u_runs_from_the_carried_bound(paper):
    # A 0.05 s short leaves X_a at V̄ = V_l·e^{0.25}: from there (19) allows less than from V_l, so the
    # stay in X_u the table keeps (sized from V_l) is too long by the difference.
    m, d = paper
    ph = list(d.phases)
    ph[4] = dataclasses.replace(ph[4], duration=ph[4].duration - 0.05)
    checks = by_name(validate_design(m.replace("design.exit_level", "free"), retimed(d, ph)))
    V_exit = V_L * math.exp(LA * 0.05)
    shortfall = math.log((V_U + C) / (V_exit + C)) / LU - math.log((V_U + C) / (V_L + C)) / LU
    assert not checks["dwell_u"].passed and checks["dwell_u"].margin == pytest.approx(shortfall, rel=1e-6)
    # with the exit level free, (18) asks only to stay under V_u: every A passes by its whole length
    assert checks["dwell_a"].passed
    assert checks["dwell_a"].margin == pytest.approx(min(p.duration for p in ph if p.kind == "A"), rel=1e-12)


def test_too_long_U(paper):
    m, d = paper
    ph = list(d.phases)
    ph[6] = dataclasses.replace(ph[6], duration=ph[6].duration + 0.05)  # last cycle's U2, 0.05 s long
    checks = validate_design(m, retimed(d, ph))
    assert failing(checks) == ["dwell_u"]
    assert by_name(checks)["dwell_u"].margin == pytest.approx(-0.05, abs=1e-9)


def test_cushion_not_deep_enough(paper):
    m, d = paper
    ph = list(d.phases)
    end = np.array(ph[7].end)
    shallow = tuple(end / np.linalg.norm(end) * 0.5)  # 0.5 m deep in the unit disk, not 0.9
    ph[7] = dataclasses.replace(ph[7], end=shallow)
    checks = validate_design(m, retimed(d, ph))
    assert failing(checks) == ["cushion_depth"]
    assert by_name(checks)["cushion_depth"].margin == pytest.approx(0.5 - 0.9, abs=1e-12)


def test_gap_in_time(paper):
    m, d = paper
    ph = [dataclasses.replace(p, t0=p.t0 + 0.1) if i >= 4 else p for i, p in enumerate(d.phases)]
    checks = validate_design(m, dataclasses.replace(d, phases=tuple(ph)))
    assert failing(checks) == ["continuity"]
    assert by_name(checks)["continuity"].margin == pytest.approx(-0.1, abs=1e-12)


def test_gap_in_position(paper):
    m, d = paper
    ph = list(d.phases)
    ph[5] = dataclasses.replace(ph[5], start=tuple(np.array(ph[5].start) * 1.2))  # U1 starts 0.2 m off
    checks = validate_design(m, retimed(d, ph))
    assert "continuity" in failing(checks)
    assert by_name(checks)["continuity"].margin == pytest.approx(-0.2, abs=1e-12)


def test_speed_above_v_max(paper):
    m, d = paper
    ph = list(d.phases)
    ph[2] = dataclasses.replace(ph[2], duration=1.1)  # U2 of cycle 0: 2π m in 1.1 s
    checks = validate_design(m, retimed(d, ph))
    assert failing(checks) == ["v_max"]
    # 15/8 · 2π / 1.1 = 10.71 m/s against 10 m/s (docs/design.md §3)
    assert by_name(checks)["v_max"].margin == pytest.approx(10.0 - 15 / 8 * 2 * math.pi / 1.1, abs=1e-3)


def test_a_hair_over_v_max_fails(paper):
    # The checks tolerate 1e-7 (rounding), not more: v_max 0.1 mm/s under the real peak fails.
    m, d = paper
    peak = 10.0 - by_name(validate_design(m, d))["v_max"].margin
    check = by_name(validate_design(paper_bound(design__v_max=peak - 1e-4), d))["v_max"]
    assert not check.passed and check.margin == pytest.approx(-1e-4, rel=1e-6)


def test_path_covered_within_the_error_radius(paper):
    # A trajectory 1 m outside the whole circle misses every path point by 1 m > 2√V_u = 0.9 m.
    from designer.simulation.loop import Run

    m, _ = paper
    t = np.linspace(0.0, 2 * math.pi, 2001)
    x = np.column_stack([3 * np.cos(t), 3 * np.sin(t), np.zeros_like(t)])[None]
    run = Run(t, x, x, x[0], np.zeros((1, t.size)), np.zeros((1, t.size), bool), (0,), "none", ())
    check = by_name(validate_run(m, run))["path_covered"]
    assert not check.passed and check.margin == pytest.approx(0.9 - 1.0, abs=1e-4)  # 2001 points on the circle


def test_arc_missing(paper):
    m, d = paper
    checks = validate_design(m, dataclasses.replace(d, phases=d.phases[:4]))  # only the first half circle
    assert failing(checks) == ["path_coverage"]
    assert by_name(checks)["path_coverage"].margin == pytest.approx(-0.5, abs=1e-12)


def test_U1_inside_X_a_fails(paper):
    # U1 of cycle 0 started halfway between the exit point and the centre: the straight move runs
    # inside the unit disk; its least distance outside is |segment's closest point to 0| − 1.
    m, d = paper
    ph = list(d.phases)
    a = np.array(ph[1].start) * 0.5
    b = np.array(ph[1].end)
    ph[1] = dataclasses.replace(ph[1], start=tuple(a))
    s = np.clip(-a @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    expected = float(np.linalg.norm(a + s * (b - a))) - 1.0
    check = by_name(validate_design(m, retimed(d, ph)))["U1_U2_in_X_u"]
    assert expected < -0.4 and not check.passed
    assert check.margin == pytest.approx(expected, abs=1e-6)


# --------------------------------------------------------------------------- exit_levels()


def test_exit_levels_of_the_paper_accounting(paper):
    # Fixed level: V_l for every cycle. Free level, uncertified design: the table's V̄ at the end of
    # each A, V̄ at its start decayed by eq. (22) over its duration.
    m, d = paper
    assert exit_levels(m, d) == [V_L] * d.cycles
    free = m.replace("design.exit_level", "free")
    expected = [ph.V_start * math.exp(-LA * ph.duration) for ph in d.phases if ph.kind == "A"]
    assert len(expected) == d.cycles
    np.testing.assert_allclose(exit_levels(free, d), expected, rtol=1e-12)


@pytest.fixture(scope="module")
def free_certified():
    """The NLP's certified design of the paper's mission with a free exit level (500 Hz digital
    loop), and its certificate."""
    from designer.planning.optimise import optimised_design
    from designer.prove.certificate import certify

    m = mission(design__exit_level="free")
    d = optimised_design(m)
    return m, d, certify(m, d)


def test_free_exit_level_is_the_bound_at_the_end_of_the_last_certain_step(free_certified):
    # Issue 27: each A's level, recomputed here by walking the certificate's steps: the bound V̄ at
    # the end of the last step of that A on which GPS is certain (a step belongs to the A its
    # midpoint lies in). It is at most V̄ at either end of every certain step of that A.
    m, d, cert = free_certified
    assert d.certified and cert.certified and m.simulation.loop == "digital"
    levels = exit_levels(m, d, cert)
    a_phases = [ph for ph in d.phases if ph.kind == "A"]
    assert len(levels) == len(a_phases) == d.cycles
    for ph, level in zip(a_phases, levels):
        certain = [k for k in range(cert.with_gps.size)
                   if cert.with_gps[k] and ph.t0 < 0.5 * (cert.t[k] + cert.t[k + 1]) < ph.t1]
        assert len(certain) > 10  # the A is mostly certain: the level is not the fallback V_end
        assert level == cert.V_bar[certain[-1] + 1]
        for k in certain:
            assert level <= cert.V_bar[k] and level <= cert.V_bar[k + 1]
        assert level < cert.V_bar[certain[-1]]  # V̄ falls on a certain step: the step's end, not its start
        assert level >= ph.V_end * (1 - 1e-9)  # the certified bound is never below the table's


# --------------------------------------------------------------------------- stays()


def test_stays_merges_a_flicker():
    t = np.round(np.arange(1001) * 1e-3, 12)  # 0 … 1 s at 1 ms
    gps = np.ones(t.size, bool)
    gps[300:600] = False  # out of X_a from 0.3 s to 0.6 s ...
    gps[450:455] = True  # ... but for a 5 ms flicker of GPS at 0.45 s
    V = np.linspace(0.1, 0.2, t.size)
    result, flickers = stays(t, gps, V)
    assert 0.005 < FLICKER
    assert flickers == 1
    assert [(s.with_gps, s.t0, s.t1) for s in result] == [(True, 0.0, 0.3), (False, 0.3, 0.6), (True, 0.6, 1.0)]
    assert [s.V_start for s in result] == [V[0], V[300], V[600]]
    assert result[1].duration == pytest.approx(0.3, abs=1e-12)


def test_stays_loss_flicker_inside_X_a():
    t = np.round(np.arange(1001) * 1e-3, 12)
    gps = np.ones(t.size, bool)
    gps[200:205] = False  # 5 ms without GPS while well inside X_a
    gps[700:] = False
    result, flickers = stays(t, gps, np.zeros(t.size))
    assert flickers == 1
    assert [(s.with_gps, s.t0, s.t1) for s in result] == [(True, 0.0, 0.7), (False, 0.7, 1.0)]


def test_stays_long_excursions_are_not_flickers():
    t = np.round(np.arange(1001) * 1e-3, 12)
    gps = np.ones(t.size, bool)
    gps[300:350] = False  # 50 ms > FLICKER: a real stay
    result, flickers = stays(t, gps, np.zeros(t.size))
    assert flickers == 0
    assert [(s.with_gps, s.t0, s.t1) for s in result] == [(True, 0.0, 0.3), (False, 0.3, 0.35), (True, 0.35, 1.0)]


def test_stays_keep_a_short_last_stay():
    # A short stay at the very end is the run's end, not a flicker between two stays.
    t = np.round(np.arange(1001) * 1e-3, 12)
    gps = np.ones(t.size, bool)
    gps[300:995] = False
    result, flickers = stays(t, gps, np.zeros(t.size))
    assert flickers == 0
    assert [(s.with_gps, s.t0, s.t1) for s in result] == [(True, 0.0, 0.3), (False, 0.3, 0.995), (True, 0.995, 1.0)]


def test_stay_margins_from_the_real_V_at_the_start(paper):
    # A stay in X_u from V = 0.01 may last (1/λ_u) ln((V_u + c)/(0.01 + c)) (eq. 19, paper bound); one
    # in X_a from V = 0.05 must last (1/λ_a) ln(0.05/V_l) (eq. 18). The last, open stay is not judged.
    m, _ = paper
    rows = stay_margins(m, [Stay(True, 0.0, 2.0, 0.05), Stay(False, 2.0, 3.0, 0.01), Stay(True, 3.0, 3.1, 0.2)])
    assert [r["region"] for r in rows] == ["X_a", "X_u"]
    assert rows[0]["bound"] == pytest.approx(math.log(0.05 / V_L) / LA, rel=1e-12)
    assert rows[0]["margin"] == pytest.approx(2.0 - math.log(0.05 / V_L) / LA, rel=1e-12)
    assert rows[1]["bound"] == pytest.approx(math.log((V_U + C) / (0.01 + C)) / LU, rel=1e-12)
    assert rows[1]["margin"] == pytest.approx(rows[1]["bound"] - 1.0, rel=1e-12)


def test_stay_margins_take_each_cycles_own_exit_level(paper):
    # The k-th stay in X_a that ends is judged against levels[k] (eq. 18 to that level); a stay
    # beyond the list takes the last level. Stays in X_u ignore the levels.
    m, _ = paper
    periods = [Stay(True, 0.0, 1.0, 0.05), Stay(False, 1.0, 2.0, 0.01), Stay(True, 2.0, 3.0, 0.04),
               Stay(False, 3.0, 4.0, 0.02), Stay(True, 4.0, 5.0, 0.03), Stay(False, 5.0, 6.0, 0.02), Stay(True, 6.0, 6.5, 0.1)]
    rows = stay_margins(m, periods, [0.01, 0.001])
    in_a = [r for r in rows if r["region"] == "X_a"]
    assert [r["t0"] for r in in_a] == [0.0, 2.0, 4.0]  # the open last stay is not judged
    for row, level in zip(in_a, (0.01, 0.001, 0.001)):
        assert row["bound"] == pytest.approx(math.log(row["V_start"] / level) / LA, rel=1e-12)
    assert [r["bound"] for r in rows if r["region"] == "X_u"] == pytest.approx(
        [math.log((V_U + C) / (V + C)) / LU for V in (0.01, 0.02, 0.02)], rel=1e-12)


# --------------------------------------------------------------------------- validate_run


@pytest.fixture(scope="module")
def paper_run(paper):
    m, d = paper
    return simulate(m, d)


def test_validate_run_of_the_paper_heuristic(paper, paper_run):
    m, d = paper
    run = paper_run
    c = by_name(validate_run(m, run))
    assert c["V_below_V_u"].passed and c["V_below_V_u"].margin == pytest.approx(V_U - run.V[0][run.t >= 1.4].max(), abs=1e-12)
    assert c["stays_in_X_u"].passed and c["stays_in_X_u"].margin > 0
    assert c["path_covered"].passed
    # Expected failure (docs/design.md §5, "a known weakness of the paper's accounting"): in segment A the
    # reference runs from the cushion to the boundary, and the real agent, off by up to 2√V̄, crosses ∂X_a
    # a few tens of ms before the planned exit, so its real stay in X_a is shorter than bound (18).
    assert not c["stays_in_X_a"].passed
    assert -0.1 < c["stays_in_X_a"].margin < 0.0
    # Independent evidence: the first real loss of GPS comes before the planned end of the first A.
    t_exit = run.t[np.argmax(~run.gps[0])]
    assert d.phases[0].t1 - 0.1 < t_exit < d.phases[0].t1


# --------------------------------------------------------------------------- a_max and u_max from the sampled reference


def _peaks(m, d):
    """Peak acceleration (10/√3·d/T² on straight moves, docs/design.md §3; on the circle of radius 2 the
    tangential δS″/T² and centripetal (δS′/T)²/2 parts) and peak nominal control ‖ẋ̄_d − A x̄_d‖ with
    the analytic ẋ̄_d of designer.planning.trajectory, on a dense grid."""
    from designer.planning.trajectory import reference

    rho = np.linspace(0.0, 1.0, 20001)
    S1, S2 = 30 * rho**2 * (1 - rho) ** 2, 60 * rho * (1 - rho) * (1 - 2 * rho)
    accel, control = 0.0, 0.0
    for ph in d.phases:
        T = ph.duration
        if ph.kind == "U2":
            a = np.hypot(ph.arc_length * S2 / T**2, (ph.arc_length * S1 / T) ** 2 / 2.0)
            accel = max(accel, float(a.max()))
        else:
            accel = max(accel, 10 / math.sqrt(3) * ph.distance / T**2)
        x, v = reference(d, m.path, ph.t0 + rho * T)
        control = max(control, float(np.max(np.linalg.norm(v - 0.5 * x, axis=1))))
    return accel, control


def test_nominal_control_on_a_radial_move():
    # A fast move straight out from x̂(0) (ẋ̄_d ∥ x̄_d, so ‖ẋ̄_d − A x̄_d‖ and ‖ẋ̄_d + A x̄_d‖ differ; on
    # the circle they are equal), then a slow cycle. The peak by the analytic ẋ̄_d on a dense grid.
    from designer.planning.trajectory import reference

    m = paper_bound(design__u_max=10.0)
    nan = float("nan")
    a, b = (0.2, 0.3), (0.6, 0.9)
    p0, p1 = tuple(m.path.point(0.0)), tuple(m.path.point(0.1))
    phases = (Phase("A", 0, 0.0, 0.4, a, b, nan, nan, 0.1, 0.1), Phase("U1", 0, 0.4, 5.0, b, p0, nan, nan, 0.1, 0.1),
              Phase("U2", 0, 5.4, 5.0, p0, p1, 0.0, 0.1, 0.1, 0.1), Phase("U3", 0, 10.4, 5.0, p1, (0.5, 0.0), nan, nan, 0.1, 0.1))
    d = Design("heuristic", phases, (math.pi / 6,), True)
    rho = np.linspace(0, 1, 20001)
    peak = {}
    for sign in (-1, 1):
        peak[sign] = max(float(np.max(np.linalg.norm((lambda x, v: v + sign * 0.5 * x)(*reference(d, m.path, ph.t0 + rho * ph.duration)), axis=1)))
                         for ph in phases)
    assert abs(peak[1] - peak[-1]) > 0.05 * peak[-1]  # the sign of A x̄_d shows
    check = by_name(validate_design(m, d))["u_max"]
    assert check.margin == pytest.approx(10.0 - peak[-1], rel=1e-5)


@pytest.mark.parametrize("name", ["a_max", "u_max"])
def test_acceleration_and_control_recomputed_from_the_reference(paper, name):
    m, d = paper
    peaks = dict(zip(("a_max", "u_max"), _peaks(m, d)))
    assert "a_max" not in by_name(validate_design(m, d))  # checked only when the mission sets it
    loose = by_name(validate_design(paper_bound(**{f"design__{name}": 1.01 * peaks[name]}), d))[name]
    assert loose.passed and loose.margin == pytest.approx(0.01 * peaks[name], rel=0.02)
    # 5 % under the design's real peak (issue 11 §5: an NLP scaling a_max by 0.95 went unnoticed)
    tight = by_name(validate_design(paper_bound(**{f"design__{name}": 0.95 * peaks[name]}), d))[name]
    assert not tight.passed and tight.margin == pytest.approx(-0.05 * peaks[name], rel=0.02)


# --------------------------------------------------------------------------- a certified design's runs, judged by its certificate


def test_a_short_stay_in_X_a_is_judged_by_the_stay_after_it(paper):
    # Under the certified accounting a stay in X_a shorter than (18) (here 30 ms from V = 0.1) passes
    # when the stay in X_u after it keeps (19) from its real V, and fails with it: its margin is that
    # stay's, (1/λ_u) ln((V_u + c)/(V + c)) − duration, eq. (19) of the paper's bound.
    from designer.prove.validation import Stay, stay_margins

    m, _ = paper
    short = Stay(True, 2.0, 2.03, 0.1)
    for out, fits in ((0.2, True), (1.0, False)):  # 0.2 s or 1 s in X_u from V = 0.1
        periods = [Stay(True, 0.0, 1.5, V0), Stay(False, 1.5, 2.0, 1e-4), short, Stay(False, 2.03, 2.03 + out, 0.1), Stay(True, 3.5, 4.0, 0.1)]
        plain, covered = stay_margins(m, periods), stay_margins(m, periods, covered=True)
        assert not plain[2]["passed"] and plain[2]["margin"] == pytest.approx(0.03 - math.log(0.1 / V_L) / LA, rel=1e-12)
        allowed = math.log((V_U + C) / (0.1 + C)) / LU  # 0.15 s
        assert covered[2]["early"] and covered[2]["margin"] == pytest.approx(allowed - out, rel=1e-12)
        assert covered[2]["passed"] is fits and covered[3]["passed"] is fits
        assert [r["margin"] for i, r in enumerate(covered) if i != 2] == [r["margin"] for i, r in enumerate(plain) if i != 2]
    # A stay in X_a that keeps (18) is judged by (18) alone, covered or not.
    long_ = [Stay(True, 0.0, 1.5, V0), Stay(False, 1.5, 2.0, 1e-4)]
    assert stay_margins(m, long_, covered=True) == stay_margins(m, long_)


def _flat_certificate(t, V_bar, with_gps):
    from designer.prove.certificate import Certificate

    return Certificate(t, V_bar, with_gps, float(V_U - V_bar.max()))


def test_run_checked_against_its_certificate(paper):
    # V(t) against V̄_c(t) (taken at the larger end of the step holding each sample), and the real
    # position inside the unit disk on every step the certificate calls certain; written by hand.
    from designer.prove.validation import certificate_checks
    from designer.simulation.loop import Run

    m, _ = paper
    t = np.linspace(0.0, 1.0, 101)
    ct = np.linspace(0.0, 1.0, 11)
    V_bar = np.linspace(0.1, 0.05, 11)  # decaying: the envelope of step k is V̄[k]
    radius = np.where(t <= 0.5 + 1e-12, 0.5, 1.5)  # inside the disk up to t = 0.5, outside after
    x = np.column_stack([radius, np.zeros_like(t), np.zeros_like(t)])[None]
    V = (0.1 - 0.05 * np.floor(t * 10 + 1e-9) / 10)[None] * 0.999  # just under the step's start value
    certain = ct[:-1] < 0.45  # certain on the steps of [0, 0.5)
    good = Run(t, x, x, x[0], V, (radius < 1.0)[None], (0,), "none", ())
    c = by_name(certificate_checks(m, good, 0, _flat_certificate(ct, V_bar, certain)))
    assert c["V_below_certified"].passed and c["gps_where_certain"].passed
    assert c["gps_where_certain"].margin == pytest.approx(0.5, abs=1e-12)  # depth 1 − 0.5 of the disk
    over = Run(t, x, x, x[0], V * 1.002, good.gps, (0,), "none", ())  # above V̄[k] on some step
    assert not by_name(certificate_checks(m, over, 0, _flat_certificate(ct, V_bar, certain)))["V_below_certified"].passed
    claims_more = ct[:-1] < 0.65  # certain on [0.5, 0.7) too, where the agent is 0.5 m outside
    c = by_name(certificate_checks(m, good, 0, _flat_certificate(ct, V_bar, claims_more)))
    assert not c["gps_where_certain"].passed and c["gps_where_certain"].margin == pytest.approx(-0.5, abs=1e-12)


def test_the_re_entry_at_the_pad_of_lawnmower_survey_at_50_hz():
    # Issue 21: the certified survey at 50 Hz under a constant g on the ḡ-sphere (here at 155°; 27 of
    # 360 directions do it) re-enters the pad ahead of its reference and is pulled out again while
    # the reference is still outside. The paper's (18) fails that stay; the certificate covers it,
    # and the run passes every check.
    from designer.mission.model import load_mission
    from designer.pipeline import assessed_design

    m = load_mission("problems/lawnmower_survey.yaml").replace("simulation.control_rate", 50)
    a = assessed_design(m)
    angle = 2 * math.pi * 155 / 360
    g = m.disturbance.gbar * np.array([math.cos(angle), math.sin(angle)])
    run = simulate(m, a.design, [0], disturbance="signal", signal=g[None, None, :])
    plain = by_name(validate_run(m, run, 0, list(a.exit_levels)))
    assert not plain["stays_in_X_a"].passed and plain["stays_in_X_a"].margin < -1.0
    judged = validate_run(m, run, 0, list(a.exit_levels), a.claim)
    assert failing(judged) == []
    assert "1 shorter than eq. 18" in by_name(judged)["stays_in_X_a"].detail


def test_a_moving_table_is_checked_at_its_junctions():
    from factories import moving_cycle

    m, d = moving_cycle()
    checks = by_name(validate_design(m, d))
    assert checks["junction_speeds"].passed and checks["velocity_continuity"].passed
    assert checks["velocity_continuity"].margin > -1e-3
    # U2 told to start at 2 m/s while U1 ends at 3 m/s: the table disagrees and the velocity jumps by 1 m/s.
    phases = list(d.phases)
    phases[2] = dataclasses.replace(phases[2], speed_start=2.0)
    broken = by_name(validate_design(m, dataclasses.replace(d, phases=tuple(phases))))
    assert not broken["junction_speeds"].passed and broken["junction_speeds"].margin == pytest.approx(-1.0)
    assert not broken["velocity_continuity"].passed and broken["velocity_continuity"].margin == pytest.approx(-1.0, rel=1e-3)
    # A U1 that leaves its exit moving is refused too (U1 starts at rest).
    phases = list(d.phases)
    phases[1] = dataclasses.replace(phases[1], speed_start=0.5)
    assert not by_name(validate_design(m, dataclasses.replace(d, phases=tuple(phases))))["junction_speeds"].passed


def test_a_rest_table_has_no_junction_checks(paper):
    m, d = paper
    names = set(by_name(validate_design(m, d)))
    assert not names & {"junction_speeds", "velocity_continuity"}
