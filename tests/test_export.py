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
    # every row on the 50 Hz grid, the last the first at or after the mission time
    assert t[0] == 0.0 and d.mission_time <= t[-1] < d.mission_time + 0.02
    np.testing.assert_array_equal(t, np.arange(t.size) / 50.0)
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
    for rate in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="--rate: must be a positive finite number of Hz"):
            reference_samples(m, d, rate)


# --------------------------------------------------------------------------- hostile input (issue 22)


@pytest.fixture(scope="module")
def stored():
    """A summary.json as ``designer run`` writes it (its design and provenance parts), as data."""
    from designer.report.files import design_summary, json_ready
    from designer.report.provenance import provenance

    m = mission()
    d = heuristic_design(m)
    return json.loads(json.dumps(json_ready({"design": design_summary(d, m), "provenance": provenance(m, kind="heuristic", seeds=[0])})))


@pytest.fixture
def folder(tmp_path, stored):
    """A results folder holding ``stored`` as summary.json, and a user's file beside it."""
    from designer.report import outputs

    out = tmp_path / "results" / "paper"
    outputs.write_files(outputs.Destination(out), {"summary.json": lambda p: p.write_text(json.dumps(stored))})
    (tmp_path / "mine.csv").write_text("my data")
    return out


def _export(argv, capsys, expected=2):
    from designer.cli import main

    code = main(["export", *map(str, argv)])
    err = capsys.readouterr().err
    assert code == expected, err
    if expected:
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def _leftovers(root):
    return [p for p in root.rglob("*") if ".tmp-" in p.name]


def test_export_into_a_results_folder_is_recorded_and_replaces_only_its_own_file(folder, capsys):
    from designer.report.ownership import is_designers, recorded

    _export([folder, "--rate", "10"], capsys, expected=0)
    assert is_designers(folder, "reference.csv", recorded(folder))
    _export([folder, "--rate", "20"], capsys, expected=0)  # its own file, unchanged: replaced
    assert is_designers(folder, "reference.csv", recorded(folder))
    (folder / "reference.csv").write_text("edited")
    assert "reference.csv is changed since designer wrote it" in _export([folder], capsys)
    assert (folder / "reference.csv").read_text() == "edited" and not _leftovers(folder.parent.parent)


def test_export_never_overwrites_a_users_file_without_force(folder, capsys):
    mine = folder.parent.parent / "mine.csv"
    assert "mine.csv: exists and designer cannot tell it wrote it" in _export([folder, "--out", mine], capsys)
    assert mine.read_text() == "my data"
    _export([folder, "--out", mine, "--force", "--rate", "5"], capsys, expected=0)
    assert mine.read_text().startswith("t_s,x_m,y_m")
    new = folder.parent.parent / "new.csv"
    _export([folder, "--out", new], capsys, expected=0)
    assert new.stat().st_mode & 0o777 == 0o666 & ~_umask() and not _leftovers(folder.parent.parent)


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_export_never_replaces_a_link_or_a_folder_even_with_force(folder, capsys):
    root = folder.parent.parent
    (root / "link.csv").symlink_to(root / "mine.csv")
    (root / "adir").mkdir()
    for target in (root / "link.csv", root / "adir"):
        for force in ([], ["--force"]):
            assert "is a link or a folder, not a file; designer never replaces one" in _export([folder, "--out", target, *force], capsys)
    assert (root / "link.csv").is_symlink() and (root / "mine.csv").read_text() == "my data" and (root / "adir").is_dir()
    assert "its folder" in _export([folder, "--out", root / "nowhere" / "ref.csv"], capsys)
    assert "its folder" in _export([folder, "--out", root / "mine.csv" / "ref.csv"], capsys)
    assert not _leftovers(root)


def test_two_exports_at_once_never_mix_their_files(folder):
    import threading

    from designer.report.export import export_folder
    from designer.report.outputs import OutputError

    root = folder.parent.parent
    for force in (False, True):
        target = root / f"both-{force}.csv"
        outcomes = []

        def one(rate):
            try:
                outcomes.append(export_folder(folder, rate=rate, out=target, force=force)[1])
            except OutputError as exc:
                outcomes.append(str(exc))

        threads = [threading.Thread(target=one, args=(rate,)) for rate in (40.0, 41.0)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        counts = [o for o in outcomes if isinstance(o, int)]
        with target.open() as fh:
            assert len(list(csv.DictReader(fh))) in counts  # one export's whole file
        assert len(counts) == 2 if force else len(counts) >= 1
        assert all("made meanwhile" in o or "exists" in o for o in outcomes if isinstance(o, str))
    assert not _leftovers(root)


@pytest.mark.parametrize("rate, needle", [
    ("inf", "--rate must be a finite number > 0 Hz, got inf"), ("nan", "--rate must be a finite number > 0 Hz, got nan"),
    ("-1", "--rate must be a finite number > 0 Hz"),
    ("1e9", "more than the 1,000,000 an export writes; give a lower --rate"),
    ("1e-9", "--rate 1e-09 Hz samples every 1e+09 s, longer than the mission time"),  # its 2nd row was at 10⁹ s
])
def test_export_refuses_rates_it_cannot_write(folder, capsys, rate, needle):
    assert needle in _export([folder, "--rate", rate], capsys)
    assert not (folder / "reference.csv").exists()


def _tamper(stored, change):
    data = json.loads(json.dumps(stored))
    return change(data) or data


@pytest.mark.parametrize("change, needle", [
    (lambda d: [1, 2], "must be a mapping, got list"),
    (lambda d: d.update(provenance="a string"), "provenance: must be a mapping, got str"),
    (lambda d: d["provenance"].update(mission="x"), "provenance.mission: must be the resolved mission"),
    (lambda d: d["design"].update(phases=[]), "design.phases: must be a non-empty list"),
    (lambda d: d.pop("design") and None, "design.phases: must be a non-empty list"),
    (lambda d: d["design"].update(kind=3), "design.kind: must be heuristic or optimised"),
    (lambda d: d["design"]["phases"][0].update(duration=1e9), "design.phases[1].t0: must be where the phase before ends"),
    (lambda d: d["design"]["phases"][-1].update(duration=1e9), "over the mission time 1e+09 s"),
    (lambda d: d["design"]["phases"][0].update(duration=-1), "design.phases[0].duration: must be at least 0"),
    (lambda d: d["design"]["phases"][0].update(t0="0"), "design.phases[0].t0: must be a finite number"),
    (lambda d: d["design"]["phases"][2].update(kind="Z"), "design.phases[2].kind: must be one of A, U1, U2, U3"),
    (lambda d: d["design"]["phases"][2].update(cycle=True), "design.phases[2].cycle: must be a whole number"),
    (lambda d: d["design"]["phases"][2].update(start=[1]), "design.phases[2].start: must be a point of 2 coordinates"),
    (lambda d: d["design"]["phases"][2].update(end=[1, None]), "design.phases[2].end: must be a finite number"),
    (lambda d: d["design"]["phases"][2].update(arc_length="x"), "design.phases[2].arc_length: must be a finite number"),
    (lambda d: d["design"]["phases"][2].update(V_end=-1.0), "design.phases[2].V_end: must be at least 0"),
    (lambda d: d["design"]["phases"].__setitem__(1, "row"), "design.phases[1]: must be a mapping, got str"),
])
def test_export_refuses_a_tampered_summary_in_one_line(folder, capsys, stored, change, needle):
    (folder / "summary.json").write_text(json.dumps(_tamper(stored, change)))
    line = _export([folder], capsys)
    assert needle in line and "summary.json" in line
    assert not (folder / "reference.csv").exists()


@pytest.mark.parametrize("make, needle", [
    (lambda p: p.write_bytes(b"\xff\xfe garbage"), "UnicodeDecodeError"),
    (lambda p: p.mkdir(), "not a summary.json"),
    (lambda p: os_mkfifo(p), "is not a regular file"),
])
def test_export_refuses_a_summary_that_is_not_a_file_of_text(folder, capsys, make, needle):
    (folder / "summary.json").unlink()
    make(folder / "summary.json")
    assert needle in _export([folder], capsys)


def os_mkfifo(path):
    import os

    os.mkfifo(path)


def test_a_full_disk_during_an_export_exits_2_and_leaves_nothing(folder, capsys, monkeypatch):
    import errno

    from designer.report import export

    def full(path, *args):
        path.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(export, "write_samples", full)
    root = folder.parent.parent
    assert "no space left on the device (ENOSPC)" in _export([folder, "--out", root / "new.csv"], capsys)
    assert "no space left on the device (ENOSPC)" in _export([folder], capsys)
    assert not (root / "new.csv").exists() and not (folder / "reference.csv").exists() and not _leftovers(root)


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_no_negative_zero_is_written(tmp_path, fmt):
    from designer.report.export import write_samples

    samples = {"t_s": np.array([0.0, 0.02]), "vx_m_s": np.array([-0.0, -1.5]), "phase": np.array(["A", "A"])}
    path = tmp_path / f"reference.{fmt}"
    write_samples(path, samples, {"rate_hz": 50.0}, fmt)
    text = path.read_text()
    assert "-0.0" not in text and "-1.5" in text
