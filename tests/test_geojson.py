"""The mission as GeoJSON (designer.report.geojson)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from designer.geometry.geodetic import enu_to_geodetic
from designer.mission.model import load_mission
from designer.planning.heuristic import heuristic_design
from designer.report.geojson import mission_geojson, write_geojson
from factories import ROOT, mission

ORIGIN = (47.37, 8.54, 400.0)


def _area(ring) -> float:
    x, y = np.array(ring)[:, 0], np.array(ring)[:, 1]
    return float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_paper_mission_features_are_rfc7946():
    m = mission()
    d = heuristic_design(m)
    ref = np.array([ph.start for ph in d.phases])
    gj = mission_geojson(m, d, ref, ORIGIN)
    names = [f["properties"]["name"] for f in gj["features"]]
    assert gj["type"] == "FeatureCollection" and names == ["path flown", "GPS region 0", "reference"]
    ring = gj["features"][1]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and _area(ring) > 0  # closed, counter-clockwise
    # positions are [lon, lat, height]: the path's start converted independently
    lat, lon, alt = enu_to_geodetic(np.array([[*m.path.point(0.0), 0.0]]), ORIGIN)
    first = gj["features"][0]["geometry"]["coordinates"][0]
    assert first[:2] == pytest.approx([lon[0], lat[0]], abs=1e-9)  # rounded to 1e-9 degrees (0.1 mm)
    assert first[2] == pytest.approx(alt[0], abs=1e-4)
    assert len(gj["features"][2]["geometry"]["coordinates"]) == len(ref)


def test_unions_rounded_polylines_and_3d_regions():
    m = load_mission(ROOT / "problems" / "pipeline_inspection.yaml").replace("design.a_max", 2.0)
    gj = mission_geojson(m, heuristic_design(m), np.zeros((2, 2)), ORIGIN)
    names = [f["properties"]["name"] for f in gj["features"]]
    assert names.count("GPS region 0") == 1 and "GPS region 1" in names and "polyline (as given)" in names
    m3 = load_mission(ROOT / "problems" / "underwater_thermal.yaml")
    gj3 = mission_geojson(m3, heuristic_design(m3), np.zeros((2, 3)), ORIGIN)
    ring = gj3["features"][-2]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and _area(ring) > 0


def test_write_is_atomic_json(tmp_path):
    path = write_geojson(tmp_path / "m.geojson", {"type": "FeatureCollection", "features": []})
    assert json.loads(path.read_text())["type"] == "FeatureCollection" and not list(tmp_path.glob(".*"))
