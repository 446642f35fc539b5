"""The rows of free junctions (designer.planning.optimise.junctions) against the reference that
designer.planning.trajectory samples from a phase table with the same junction speeds."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from designer.geometry.circle import Circle
from designer.planning.optimise import junctions as jn
from designer.planning import quintic
from designer.planning.optimise.constraints import EPS_M, MARGIN, Cycle
from designer.planning.phases import Design, Phase
from designer.planning.trajectory import acceleration, velocity

PATH = Circle((0.0, 0.0), 2.0)
NAN = math.nan


def _table(T1, T2, T3, delta, u_in, u_out, exit_=(1.0, 0.0), cushion=(0.1, 0.05)) -> Design:
    """A cycle on the paper's circle: U1 from ``exit_`` to s = 0, U2 over ``delta``, U3 to ``cushion``."""
    q, r = tuple(PATH.point(0.0)), tuple(PATH.point(delta))
    phases = (Phase("A", 0, 0.0, 1.0, (0.0, 0.0), exit_, NAN, NAN, 0.1, 0.1),
              Phase("U1", 0, 1.0, T1, exit_, q, NAN, NAN, 0.1, 0.1, 0.0, u_in),
              Phase("U2", 0, 1.0 + T1, T2, q, r, 0.0, delta, 0.1, 0.1, u_in, u_out),
              Phase("U3", 0, 1.0 + T1 + T2, T3, r, cushion, NAN, NAN, 0.1, 0.1, u_out, 0.0))
    return Design("optimised", phases, (), True)


def _rows(T1, T2, T3, delta, u_in, u_out, exit_=(1.0, 0.0), cushion=(0.1, 0.05), v_max=1.0, a_max=1.0):
    """Every junction row at these numbers: name → values (numpy)."""
    z = ca.SX.sym("z", 6)
    zero = ca.SX(0.0)
    s = ca.SX.sym("s")
    q, r = PATH.casadi_point(s), PATH.casadi_point(s + z[3])
    t_q, t_r = PATH.casadi_tangent(s), PATH.casadi_tangent(s + z[3])
    exit_sx, cush = ca.DM(exit_), ca.DM(cushion)
    c = Cycle(zero, z[0], z[1], z[2], s, z[3], zero, zero, zero, None, None, ca.DM([0.0, 0.0]), exit_sx, q, r, cush,
              ca.SX(v_max), ca.SX(a_max), zero, zero, zero, zero, zero, z[4], z[5])
    d = jn.data(c, t_q, ca.jacobian(t_q, s), t_r, ca.jacobian(t_r, s))
    outward = exit_sx / ca.norm_2(exit_sx)
    groups = jn.speed(c, d) + jn.acceleration(c, d, PATH.max_curvature()) + jn.geometry(c, d, outward)
    f = ca.Function("rows", [z, s], [expr for _, expr, _, _, _ in groups] + [jn.energy(c, d)])
    values = f([T1, T2, T3, delta, u_in, u_out], 0.0)
    out = {name: np.array(v).ravel() for (name, *_), v in zip(groups, values)}
    out["energy"] = float(values[-1])
    return out


CASES = [(0.5, 0.8, 0.5, 1.5, 3.0, 2.5), (0.3, 1.2, 0.9, 4.0, 1.0, 4.0), (1.0, 1.0, 1.0, 2.0, 0.0, 0.0),
         (0.4, 0.6, 0.4, 3.0, 4.5, 4.5)]


def _dense(design, i, k=40001):
    ph = design.phases[i]
    t = np.linspace(ph.t0, ph.t1, k)
    return t, np.linalg.norm(velocity(design, PATH, t), axis=1), np.linalg.norm(acceleration(design, PATH, t), axis=1)


@pytest.mark.parametrize("case", CASES)
def test_the_speed_rows_bound_the_sampled_reference_and_are_tight(case):
    rows, design = _rows(*case), _table(*case)
    for i, name in ((1, "v_max_U1"), (2, "v_max_U2"), (3, "v_max_U3")):
        T = design.phases[i].duration
        bound = float(np.max(rows[name] + T)) / (1.0 + MARGIN) / T  # the speed these rows let through at v_max = 1
        _, speed, _ = _dense(design, i)
        assert bound >= speed.max() * (1 - 1e-9), name
        assert bound <= speed.max() * 1.01 + 1e-6, name  # 0.8 % over a smoother step, less elsewhere


@pytest.mark.parametrize("case", CASES)
def test_the_acceleration_rows_bound_the_sampled_reference(case):
    rows, design = _rows(*case), _table(*case)
    for i, name in ((1, "a_max_U1"), (2, "a_max_U2"), (3, "a_max_U3")):
        T = design.phases[i].duration
        bound = float(np.max(rows[name] + T)) ** 2 / (1.0 + MARGIN) / T**2  # rows are √(peak / a_max) − T
        _, _, acc = _dense(design, i)
        assert bound >= acc.max() * (1 - 1e-9), name
        # On U2 the rows take the path's largest curvature, exact on a circle: tight there too.
        assert bound <= acc.max() * 1.04 + 1e-6, name


def test_the_monotone_row_is_its_bernstein_coefficient():
    T2, delta, u_in, u_out = 0.8, 1.5, 3.0, 2.5
    rows = _rows(0.5, T2, 0.5, delta, u_in, u_out)
    assert rows["U2_monotone"][0] == pytest.approx(5 * delta - 2 * T2 * (u_in + u_out))


def test_a_progress_that_runs_backwards_breaks_the_monotone_row():
    # 5δ < 2T(u_in + u_out): the middle Bernstein coefficient of σ′ is negative, and so is σ′ somewhere.
    case = (0.5, 2.0, 0.5, 1.0, 2.0, 2.0)
    assert _rows(*case)["U2_monotone"][0] < 0
    design = _table(*case)
    ph = design.phases[2]
    t = np.linspace(ph.t0, ph.t1, 2001)
    v = velocity(design, PATH, t)
    along = np.einsum("ij,ij->i", v, PATH.tangent(ph.arc_start + 0 * t))
    assert np.any(np.einsum("ij,ij->i", v[1:], v[:-1]) < 0) or along.min() < 0



@pytest.mark.parametrize("case", CASES)
def test_u2s_acceleration_rows_are_the_lemma_for_the_tangential_and_normal_parts(case):
    # w = (σ″, κσ′²) has w″ = (σ⁗, 2κ(σ″² + σ′σ‴)): the margin is ACCEL_WEIGHT·(M4 + 2κ(M2² + M1M3)),
    # M_k the smoothed p-norm of σ^(k)'s Bernstein coefficients, written out here from the docstrings.
    T1, T2, T3, delta, u_in, u_out = case
    rows = _rows(*case)
    kappa = PATH.max_curvature()
    data = (0.0, T2 * u_in, 0.0, delta, T2 * u_out, 0.0)

    def spread(k):
        n = np.sqrt((jn.TABLES[k].T @ np.array(data)) ** 2 + EPS_M**2)
        return n.sum() * np.sum((n / n.sum()) ** jn.SMOOTH_MAX_POWER) ** (1.0 / jn.SMOOTH_MAX_POWER)

    margin = jn.ACCEL_WEIGHT * (spread(4) + 2.0 * kappa * (spread(2) ** 2 + spread(1) * spread(3)))
    first = np.array([quintic.combine(quintic.basis(r, 1), data) for r in jn.ACCEL_GRID])
    second = np.array([quintic.combine(quintic.basis(r, 2), data) for r in jn.ACCEL_GRID])
    peaks = np.sqrt(second**2 + (kappa * first**2) ** 2 + EPS_M**2)
    expect = np.sqrt((peaks + margin) * (1.0 + MARGIN) / 1.0) - T2  # a_max = 1
    np.testing.assert_allclose(rows["a_max_U2"], expect, rtol=1e-10, atol=1e-12)

@pytest.mark.parametrize("case", CASES)
def test_when_the_outward_rows_hold_u1_stays_outside_the_disk(case):
    rows, design = _rows(*case), _table(*case)
    ph = design.phases[1]
    from designer.planning.trajectory import reference

    pos = reference(design, PATH, np.linspace(ph.t0, ph.t1, 4001))[0]
    if np.all(rows["U1_beyond_exit"] >= 0):
        assert np.linalg.norm(pos, axis=1).min() >= 1.0 - 1e-12
        assert np.min(pos @ np.array([1.0, 0.0]) - 1.0) >= -1e-12  # beyond the tangent line x = 1


def test_a_u1_that_curls_back_into_the_disk_breaks_the_outward_rows():
    # A fast arrival along the tangent (0, 1) after a short U1: the curve swings back below x = 1.
    case = (2.0, 0.8, 0.5, 1.5, 5.0, 0.0)
    rows = _rows(*case, exit_=(1.0, 0.0))
    assert rows["U1_beyond_exit"].min() < 0


@pytest.mark.parametrize("case", CASES)
def test_the_energy_is_the_integral_of_the_squared_speed(case):
    rows, design = _rows(*case), _table(*case)
    total = 0.0
    for i in (1, 2, 3):
        t, speed, _ = _dense(design, i)
        total += np.trapezoid(speed**2, t)
    assert rows["energy"] == pytest.approx(total, rel=1e-6)


# --------------------------------------------------------------------------- whole designs (slow)


def _mission(name: str, junctions: str):
    from designer.mission.model import load_mission
    from factories import ROOT

    return load_mission(ROOT / "problems" / f"{name}.yaml").replace("design.junctions", junctions)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "lawnmower_field"])
def test_free_junctions_fly_the_mission_at_least_10_percent_faster_and_validate(name):
    from designer.planning.optimise import optimised_design
    from designer.prove.validation import validate_design

    rest, free = optimised_design(_mission(name, "rest")), optimised_design(_mission(name, "free"))
    assert not rest.junctions and free.junctions and free.certified
    assert free.mission_time <= 0.9 * rest.mission_time  # the bar: 10 % faster, same bound
    checks = validate_design(_mission(name, "free"), free)
    assert [c.name for c in checks if not c.passed] == []
    assert {"junction_speeds", "velocity_continuity", "certified"} <= {c.name for c in checks}
    assert max(ph.speed_end for ph in free.phases if ph.kind == "U2") > 0.5 * free.peak_speed  # the junctions do move


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "lawnmower_field"])
def test_a_rest_design_is_mains_committed_phase_table(name, tmp_path):
    import csv

    from designer.planning.optimise import optimised_design
    from designer.report.files import write_phases_csv
    from factories import ROOT

    write_phases_csv(tmp_path / "phases.csv", optimised_design(_mission(name, "rest")))
    with (tmp_path / "phases.csv").open() as fh, (ROOT / "results" / name / "phases.csv").open() as gh:
        ours, main = list(csv.reader(fh)), list(csv.reader(gh))
    assert ours[0] == main[0] and len(ours) == len(main)  # no junction columns in a rest table
    for a, b in zip(ours[1:], main[1:]):
        for x, y in zip(a, b):
            try:
                assert float(x) == pytest.approx(float(y), rel=1e-9, abs=1e-12)
            except ValueError:
                assert x == y


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "lawnmower_field"])
def test_a_free_design_passes_designer_run_and_exports_what_it_flew(name, tmp_path):
    import contextlib
    import io
    import json

    import yaml

    from designer.cli import main
    from designer.report.export import design_from_summary, reference_samples
    from factories import ROOT

    data = yaml.safe_load((ROOT / "problems" / f"{name}.yaml").read_text())
    data["design"]["junctions"] = "free"
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", str(path), "--out", str(tmp_path / "out"), "--dpi", "30", "-q"])
    assert code == 0  # validated: the design, the simulated run and its certificate
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["provenance"]["mission"]["design"]["junctions"] == "free"
    m = _mission(name, "free")
    again = design_from_summary(summary, m)
    assert again.junctions
    header = (tmp_path / "out" / "phases.csv").read_text().splitlines()[0]
    assert header.endswith("with_gps,speed_start_m_s,speed_end_m_s")
    if name != "paper":
        return  # the field's polyline has sharp corners (no a_max): its velocity turns there in both families
    s = reference_samples(m, again, 100.0)
    # The exported velocity is continuous at the junctions: each 10 ms step changes it by no more
    # than the exported acceleration allows (a jump of the junction speed would be far more).
    v = np.column_stack([s["vx_m_s"], s["vy_m_s"]])
    a = np.column_stack([s["ax_m_s2"], s["ay_m_s2"]])
    steps = np.linalg.norm(np.diff(v, axis=0), axis=1)
    assert np.all(steps <= 0.01 * np.maximum(np.linalg.norm(a[1:], axis=1), np.linalg.norm(a[:-1], axis=1)) * 1.5 + 1e-6)


@pytest.mark.parametrize("bad", ["yes", 7, ["free"], {"u": 1}, "FREE"])
def test_designer_check_refuses_a_hostile_junctions_value_in_one_line(bad, tmp_path, capsys):
    import yaml

    from designer.cli import main
    from factories import paper_dict

    data = paper_dict()
    data["design"]["junctions"] = bad
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "design.junctions: must be one of rest, free, got" in err and len(err.splitlines()) == 1, err


def test_designer_check_names_the_free_families_weaker_bound(tmp_path, capsys):
    import yaml

    from designer.cli import main
    from factories import paper_dict

    data = paper_dict()
    data["design"]["junctions"] = "free"
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    # 1 m out and 1.9 m back at the mean speed v_max within Δt_u = 2.803 s: 2.9 / 2.803 = 1.03 m/s.
    assert "v_max ≥ 1.03 m/s" in out and "free junctions: the trip need not stop at the path" in out
