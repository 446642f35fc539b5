"""``designer export`` for a vehicle (designer.report.flight and the command line): a lawn-mower field
under a_max exported at 100 Hz with setpoints and GeoJSON; what is exported is kinematically
consistent at every sample, corners included, and within v_max and a_max."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from designer.cli import main
from designer.mission.model import parse_mission
from designer.pipeline import make_design
from designer.report.files import design_summary
from designer.report.flight import flight_files
from designer.mission.model import MissionError
from test_fillet import field

RATE = 100.0


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A results folder holding only the summary.json that export reads: the 30 m × 15 m field, optimised."""
    data = {"name": "field30", **field(30.0, 15.0, 3.0), "export": {"origin": [52.0, 4.36, 10.0]}}
    m = parse_mission(data)
    out = tmp_path_factory.mktemp("results") / "field30"
    out.mkdir()
    summary = {"mission": {"source": "field30.yaml"}, "design": design_summary(make_design(m), m),
               "provenance": {"mission": data, "mission_file": "field30.yaml"}}
    (out / "summary.json").write_text(json.dumps(summary))
    return out


def _columns(path, names):
    rows = list(csv.DictReader(path.open()))
    return {n: np.array([float(r[n]) for r in rows]) for n in names}


def test_setpoints_match_finite_differences_and_stay_within_the_limits(folder, capsys):
    assert main(["export", str(folder), "--rate", str(RATE), "--setpoints", "--geojson"]) == 0
    assert "samples at 100 Hz (ENU axes)" in capsys.readouterr().out
    head = next(csv.reader((folder / "reference.csv").open()))
    assert head[:3] == ["t_s", "x_m", "y_m"] and head[-8:-5] == ["lat_deg", "lon_deg", "alt_m"]  # the mission's origin
    sp = _columns(folder / "setpoints.csv", ["timestamp_us", "x_m", "y_m", "vx_m_s", "vy_m_s", "ax_m_s2", "ay_m_s2"])
    t = sp["timestamp_us"][:-1] / 1e6  # the last sample is the mission time, off the grid
    h = 1.0 / RATE
    np.testing.assert_allclose(np.diff(t), h, atol=1e-6)
    p = np.stack([sp["x_m"], sp["y_m"]], axis=1)[:-1]
    v = np.stack([sp["vx_m_s"], sp["vy_m_s"]], axis=1)[:-1]
    a = np.stack([sp["ax_m_s2"], sp["ay_m_s2"]], axis=1)[:-1]
    # Central differences are exact to h²/6·jerk (velocity) and h²/12·snap, or h/6 times the jerk's
    # jump at a segment joint (acceleration): a few mm/s and cm/s² at 100 Hz.
    dv = np.linalg.norm((p[2:] - p[:-2]) / (2 * h) - v[1:-1], axis=1)
    da = np.linalg.norm((p[2:] - 2 * p[1:-1] + p[:-2]) / h**2 - a[1:-1], axis=1)
    print(f"largest |Δv| {dv.max():.3g} m/s, |Δa| {da.max():.3g} m/s²")
    assert dv.max() < 5e-3 and da.max() < 5e-2
    assert np.linalg.norm(v, axis=1).max() <= 4.0 * (1 + 1e-9)
    assert np.linalg.norm(a, axis=1).max() <= 3.0 * 1.01  # the NLP's a_max rows are sampled in ρ (validation's 1 %)
    gj = json.loads((folder / "mission.geojson").read_text())
    assert [f["properties"]["name"] for f in gj["features"]] == ["path flown", "polyline (as given)", "GPS region 0",
                                                                   "reference"]


def test_reference_in_ned_with_the_geodetic_origin(folder):
    out = folder / "ned.csv"
    assert main(["export", str(folder), "--rate", "10", "--axes", "ned", "--origin", "10,20,30", "--out", str(out)]) == 0
    head = next(csv.reader(out.open()))
    assert head[:4] == ["t_s", "north_m", "east_m", "down_m"] and {"yaw_rad", "yaw_rate_rad_s", "lat_deg"} <= set(head)
    first = next(csv.DictReader(out.open()))
    assert float(first["lat_deg"]) == pytest.approx(10.0, abs=1e-3)  # the CLI origin wins over the mission's


@pytest.mark.parametrize("args, needle", [
    (["--origin", "95,0,0"], "--origin: latitude must lie in (−89, 89) degrees, got 95"),
    (["--origin", "1,2"], "--origin: must be [latitude °, longitude °, altitude m], got 1,2"),
    (["--origin", "a,b,c"], "--origin: must be [latitude °, longitude °, altitude m], got a,b,c"),
])
def test_hostile_origin_exits_2(folder, capsys, args, needle):
    assert main(["export", str(folder), *args]) == 2
    assert needle in capsys.readouterr().err


def test_bad_axes_exit_2(folder):
    with pytest.raises(SystemExit) as exc:
        main(["export", str(folder), "--axes", "nwu"])
    assert exc.value.code == 2


def test_geojson_without_an_origin_writes_nothing(folder, tmp_path, capsys):
    bare = tmp_path / "bare"
    bare.mkdir()
    summary = json.loads((folder / "summary.json").read_text())
    del summary["provenance"]["mission"]["export"]
    (bare / "summary.json").write_text(json.dumps(summary))
    assert main(["export", str(bare), "--setpoints", "--geojson"]) == 2
    assert "--geojson needs a geodetic origin" in capsys.readouterr().err
    assert sorted(p.name for p in bare.iterdir()) == ["summary.json"]
    with pytest.raises(MissionError, match="GeoJSON needs a geodetic origin"):
        flight_files(bare, 10.0, setpoint_stream=True, geojson=True)
    assert sorted(p.name for p in bare.iterdir()) == ["summary.json"]
