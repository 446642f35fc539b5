"""The Python API (designer/api.py, exported by ``import designer``), the README's example and examples/."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import jsonschema
import pytest

import designer
from designer.schemas import schema
from factories import PAPER, ROOT, mission


def _python(code_or_file, cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-c", code_or_file] if "\n" in code_or_file or "import" in code_or_file else [sys.executable, code_or_file]
    return subprocess.run(cmd + list(args), cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def _workdir(tmp_path):
    """A folder with problems/ where the README and examples expect it, so they write nothing into the repository."""
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    return tmp_path


def test_import_designer_is_light():
    proc = _python("import sys, designer; print('casadi' in sys.modules, 'numpy' in sys.modules, designer.__version__)", ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "False", designer.__version__]


def test_every_exported_name_resolves_and_is_documented_with_units():
    for name in designer.__all__:
        value = getattr(designer, name)
        if name == "__version__":
            continue
        assert value.__doc__ and len(value.__doc__) > 40, name
    for fn in (designer.design, designer.simulate, designer.validate, designer.fit_map, designer.run):
        assert re.search(r"\b(s|m|m/s|Hz|field units|nats|dimensionless)\b", fn.__doc__), fn.__name__
    with pytest.raises(AttributeError):
        designer.no_such_name


def test_readme_example_runs_as_written(tmp_path):
    """The issue's bar: the README's example runs as written. It draws the figures (most of its ~10 s)."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Python API", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert "designer.load_mission" in code and "result.write" in code
    proc = _python(code, _workdir(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"\d+ cycles, mission time \d+\.\d+ s", proc.stdout)
    summary = json.loads((tmp_path / "runs" / "paper-api" / "summary.json").read_text())
    jsonschema.validate(summary, schema("summary"))
    assert summary["design"]["v_max"] == 12.0


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_examples_run(tmp_path, script):
    proc = _python(str(script), _workdir(tmp_path), "--out", str(tmp_path / "figure.png"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replace_is_checked_like_the_file():
    m = designer.load_mission(PAPER)
    assert m.replace("design.v_max", 3).design.v_max == 3.0
    with pytest.raises(designer.MissionError, match=r"design\.v_max: must be > 0, got -1"):
        m.replace("design.v_max", -1)


def test_design_simulate_map_and_validate_chain():
    m = mission(design__kind="heuristic")
    d = designer.design(m)
    run = designer.simulate(m, d, seed=[4, 5])
    assert run.seeds == (4, 5) and run.V.shape[0] == 2
    fmap = designer.fit_map(m, d, run, index=1)
    assert set(fmap.models) == {"true_positions", "estimated_positions", "noisy_input"}
    assert fmap.measurements.z.size == run.measurements[1].z.size
    with pytest.raises(ValueError, match="input_noise must be one of"):
        designer.fit_map(m, d, run, input_noise="psychic")
    v = designer.validate(m, d, seeds=[7])
    report = v.summary()
    jsonschema.validate(report, schema("validation"))
    assert report["cases"]["random"]["runs"] == 1 and report["cases"]["random"]["max_V_ratio"]["worst_seed"] == 7
    assert v.passed == report["passed"]
    assert v.path_coverage == pytest.approx(d.path_coverage(m.path.length, m.path.closed)) == pytest.approx(1.0)


def test_phase_rows_match_the_phase_table():
    m = mission()
    d = designer.design(m, kind="heuristic")
    rows = d.to_rows()
    assert len(rows) == len(d.phases)
    for row, ph in zip(rows, d.phases):
        assert (row["kind"], row["cycle"]) == (ph.kind, ph.cycle)
        assert row["t_start_s"] == ph.t0 and row["t_end_s"] == ph.t1 and row["duration_s"] == ph.duration
        assert (row["start_x_m"], row["start_y_m"], row["end_x_m"], row["end_y_m"]) == ph.start + ph.end
        assert (row["V_bar_start_m2"], row["V_bar_end_m2"]) == (ph.V_start, ph.V_end)
        assert row["with_gps"] == (ph.kind == "A")
        assert (row["arc_length_m"] is None) == (ph.kind != "U2")
    assert [r["t_end_s"] for r in rows[:-1]] == [r["t_start_s"] for r in rows[1:]]


def test_phase_dataframe():
    pandas = pytest.importorskip("pandas")
    d = designer.design(mission(), kind="heuristic")
    frame = d.to_dataframe()
    assert isinstance(frame, pandas.DataFrame) and len(frame) == len(d.phases)
    assert list(frame.columns) == list(d.to_rows()[0])
    assert frame["duration_s"].sum() == pytest.approx(d.mission_time)


@pytest.mark.parametrize("name", ["validation", "compare"])
def test_committed_results_follow_the_schemas(name):
    files = sorted((ROOT / "results").glob(f"*/{name}.json"))
    assert files
    for path in files:
        jsonschema.validate(json.loads(path.read_text()), schema(name))


def _numbers(node, path=""):
    """Every (path, sub-schema) of a schema whose type admits a number."""
    if isinstance(node, dict):
        kind = node.get("type")
        if kind == "number" or (isinstance(kind, list) and "number" in kind):
            yield path, node
        for key, value in node.items():
            yield from _numbers(value, f"{path}/{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _numbers(value, f"{path}/{i}")


def test_schemas_are_valid_and_describe_every_number():
    for name in ("summary", "validation", "compare"):
        s = schema(name)
        jsonschema.Draft202012Validator.check_schema(s)
        numbers = list(_numbers(s))
        assert len(numbers) > 10
        undocumented = [path for path, node in numbers if not node.get("description")
                        and not path.endswith("/additionalProperties") and "/items" not in path]
        assert not undocumented, undocumented
    text = json.dumps(schema("summary"), ensure_ascii=False)
    assert all(unit in text for unit in ("end of the last U3, s", "m/s", "field units", "1/s"))
    with pytest.raises(ValueError, match="schema name must be one of"):
        schema("nope")


#: The public API (README, "Python API"): names may be added, never taken away.
PUBLIC = ("__version__", "load_mission", "design", "simulate", "validate", "fit_map", "run", "Validation", "Mission",
          "MissionError", "Design", "Phase", "InfeasibleDesign", "Result", "Run", "FieldMap", "necessary_bounds",
          "reference_samples")


def test_the_public_names_stay():
    assert [name for name in PUBLIC if name not in designer.__all__] == []
    for name in PUBLIC:
        assert getattr(designer, name) is not None, name


@pytest.mark.parametrize("name, parameters", [
    ("simulate", ("mission", "design", "seed", "disturbance")),
    ("validate", ("mission", "design", "seeds", "jobs", "progress")),
    ("fit_map", ("mission", "design", "run", "input_noise")),
    ("design", ("mission", "kind")),
    ("run", ("mission", "kind")),
])
def test_help_lists_every_parameter(name, parameters):
    doc = getattr(designer, name).__doc__
    section = doc.split("Parameters\n    ----------\n", 1)[1].split("\n\n", 1)[0]
    assert [p for p in parameters if not re.search(rf"^    {p}\b|; {p} :", section, re.M)] == []


def test_run_warns_when_its_result_fails_validation(caplog):
    # the paper's heuristic at 10 m/s fails stays_in_X_a in simulation (README, "Designs")
    import logging

    m = designer.load_mission(PAPER)
    with caplog.at_level(logging.WARNING, logger="designer"):
        result = designer.run(m, "heuristic")
    assert isinstance(result, designer.Result) and result.passed is False
    failed = [c.name for c in result.design_checks + result.run_checks if not c.passed]
    (record,) = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert record.name == "designer" and "fails validation" in record.getMessage()
    assert all(name in record.getMessage() for name in failed) and "result.passed is False" in record.getMessage()
    assert result.summary()["validation"]["passed"] is False  # the API's Result writes as the pipeline's would
