"""Provenance (designer.report.provenance): the resolved mission reads back equal, summary.json records
what made it, and `designer reproduce` reruns a folder and names every number that differs."""

from __future__ import annotations

import json
import sys

import pytest
import yaml

from designer.cli import main
from factories import PAPER, ROOT


@pytest.mark.parametrize("name", ["lawnmower_field", "urban_canyon", "underwater_thermal", "pipeline_inspection"])
def test_resolved_missions_read_back_equal(name):
    from designer.mission.model import load_mission, parse_mission
    from designer.report.provenance import resolved_mission

    m = load_mission(ROOT / "problems" / f"{name}.yaml")
    data = yaml.safe_load(yaml.safe_dump(resolved_mission(m)))
    assert parse_mission(data, source=m.source, name=m.name) == m


def test_summary_validates_against_its_schema_and_has_provenance(paper_run):
    import jsonschema

    from designer.report.provenance import file_sha256
    from designer.schemas import schema

    _, out = paper_run
    summary = json.loads((out / "summary.json").read_text())
    jsonschema.validate(summary, schema("summary"))
    prov = summary["provenance"]
    assert prov["mission_sha256"] == file_sha256(PAPER) and prov["design_kind"] == "heuristic"
    assert prov["seeds"] == [0] and prov["mission"]["design"]["v_max"] == 10.0
    import numpy

    assert prov["numpy"] == numpy.__version__ and prov["python"] == ".".join(map(str, sys.version_info[:3]))


def test_differences_skip_wall_clock_times_but_not_the_mission_time():
    from designer.report.provenance import differences

    old = {"design": {"mission_time": 6.5, "solver": {"solve_time": 1.0, "candidates": [{"build_time": 0.1, "cycles": 2}]}},
           "timing": {"map": 0.3}}
    new = {"design": {"mission_time": 6.5, "solver": {"solve_time": 2.0, "candidates": [{"build_time": 0.2, "cycles": 3}]}},
           "timing": {"map": 0.1}}
    diffs, count = differences(old, new)
    assert diffs == ["design.solver.candidates[0].cycles: stored 2, rerun 3"] and count == 2
    new["design"]["mission_time"] = 6.5 * (1 + 1e-7)  # within rtol 1e-6
    assert differences(old, new, rtol=1e-6)[0] == ["design.solver.candidates[0].cycles: stored 2, rerun 3"]


def test_reproduce_agrees_then_names_a_changed_number(paper_run, tmp_path, capsys):
    import shutil

    _, out = paper_run
    copy = tmp_path / "paper"
    shutil.copytree(out, copy)
    assert main(["reproduce", str(copy)]) == 0
    assert "all agree" in capsys.readouterr().out
    path = copy / "summary.json"
    data = json.loads(path.read_text())
    data["design"]["mission_time"] *= 1.001
    data["validation"]["checks"][0]["passed"] = not data["validation"]["checks"][0]["passed"]
    path.write_text(json.dumps(data))
    assert main(["reproduce", str(copy)]) == 1
    text = capsys.readouterr().out
    assert "differs: design.mission_time: stored" in text and "differs: validation.checks[0].passed" in text
    assert "2 differ" in text


def test_reproduce_without_provenance_exits_2(tmp_path, capsys):
    (tmp_path / "summary.json").write_text('{"design": {}}')
    assert main(["reproduce", str(tmp_path)]) == 2
    assert "no summary.json with a provenance block" in capsys.readouterr().err
