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


def _git(*args, cwd):
    import subprocess

    subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@t", "HOME": str(cwd), "PATH": __import__("os").environ["PATH"]})


def test_git_commit_is_read_in_a_clone_and_in_a_worktree_and_marks_changes(tmp_path):
    import shutil
    import subprocess

    from designer.report.provenance import git_commit

    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    repo = tmp_path / "repo"
    (repo / "designer").mkdir(parents=True)
    (repo / "designer" / "x.py").write_text("a = 1\n")
    _git("init", "-q", cwd=repo)
    _git("add", ".", cwd=repo)
    _git("commit", "-q", "-m", "one", cwd=repo)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip()
    assert len(head) == 40 and (repo / ".git").is_dir()
    assert git_commit(repo) == head
    (repo / "designer" / "x.py").write_text("a = 2\n")
    assert git_commit(repo) == head + "+dirty"
    _git("worktree", "add", "-q", str(tmp_path / "wt"), "-b", "side", cwd=repo)
    assert (tmp_path / "wt" / ".git").is_file()  # a worktree's .git is a file naming the real one
    assert git_commit(tmp_path / "wt") == head
    # a folder inside a work tree (an installed package, say) is not the top of one: no commit
    assert git_commit(repo / "designer") is None
    assert git_commit(tmp_path) is None


def test_reproduce_without_provenance_exits_2(tmp_path, capsys):
    (tmp_path / "summary.json").write_text('{"design": {}}')
    assert main(["reproduce", str(tmp_path)]) == 2
    assert "no summary.json with a provenance block" in capsys.readouterr().err


# --------------------------------------------------------------------------- every key round-trips

#: Per key the loader reads from problems/paper.yaml, the overrides that give it a valid value other
#: than the paper's (or the default): a key's shape change comes with the keys the new shape needs.
NON_DEFAULT = {
    "name": {"name": "other"},
    "field.sources": {"field.sources": [[-2.0, 0.0, 5.0], [2.0, 0.0, 3.0]]},
    "field.gamma": {"field.gamma": 0.7},
    "field.domain": {"field.domain": [[-6.0, 6.0], [-5.0, 5.0]]},
    "field.units": {"field.units": "µg/m³"},
    "gps.shape": {"gps": {"shape": "box", "lower": [-1.0, -1.0], "upper": [1.0, 1.0]}},
    "gps.center": {"gps.center": [0.1, 0.0]},
    "gps.radius": {"gps.radius": 1.1},
    "path.shape": {"path": {"shape": "polyline", "points": [[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0]]}},
    "path.center": {"path.center": [0.1, 0.0]},
    "path.radius": {"path.radius": 2.5},
    "path.corner_radius": {"path": {"shape": "polyline", "points": [[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0]], "corner_radius": 0.3}},
    "export.origin": {"export.origin": [47.37, 8.54, 408.0]},
    "vehicle": {"vehicle": {"velocity_lag": 0.05, "a_max": 500.0}},
    "dynamics.A": {"dynamics.A": 0.4},
    "disturbance.kind": {"disturbance.kind": "uniform"},  # its only choice
    "disturbance.low": {"disturbance.low": -0.01},
    "disturbance.high": {"disturbance.high": 0.05},
    "disturbance.gbar": {"disturbance.gbar": 0.2},
    "disturbance.process": {"disturbance.process": "ou"},
    "disturbance.correlation_time": {"disturbance.process": "ou", "disturbance.correlation_time": 0.5},
    "disturbance.switch_rate": {"disturbance.process": "piecewise", "disturbance.switch_rate": 3.0},
    "disturbance.weights": {"disturbance.process": "mixture", "disturbance.weights": {"constant": 0.5, "ou": 0.5}},
    "bounds.max_position_error": {"bounds": {"max_position_error": 0.6, "V_l": 1e-4}},
    "gains.k1": {"gains.k1": 3.5},
    "gains.k2": {"gains.k2": 2.5},
    "bounds.V_u": {"bounds.V_u": 0.21},
    "bounds.V_l": {"bounds.V_l": 2e-4},
    "initial.x": {"initial.x": [0.1, 0.1, 0.0]},
    "initial.x_hat": {"initial.x_hat": [0.2, 0.3, 0.4]},
    "dwell.bound": {"dwell.bound": "paper"},
    "design.kind": {"design.kind": "heuristic"},
    "design.weights": {"design.weights": [0.25, 0.5, 0.25]},
    "design.v_max": {"design.v_max": 8.0},
    "design.cushion_depth": {"design.cushion_depth": 0.95},
    "design.a_max": {"design.a_max": 50.0},
    "design.u_max": {"design.u_max": 40.0},
    "design.exit_level": {"design.exit_level": "free"},
    "design.free_points": {"design.free_points": False},
    "design.objective": {"design.objective": "time_energy", "design.energy_weight": 0.1},
    "design.energy_weight": {"design.energy_weight": 0.1},
    "design.max_cycles": {"design.max_cycles": 50},
    "design.certified": {"design.certified": False},
    "design.certificate": {"design.certificate": "worst_case"},
    "design.junctions": {"design.junctions": "free"},
    "design.map_objective": {"design.objective": "map", "design.map_objective": {"time_budget": 9.0, "vary": ["speed"]},
                             "map.prior": {"length_scale": 1.2, "signal_variance": 4.0, "noise_variance": 0.0025}},
    "design.cycles": {"design.cycles": 3},
    "design.solver_options": {"design.solver_options": {"max_iter": 500}},
    "sensor.sigma": {"sensor.sigma": 0.1},
    "sensor.rate": {"sensor.rate": 10.0},
    "simulation.dt": {"simulation.dt": 0.002},
    "simulation.control_rate": {"simulation.control_rate": 500.0},
    "simulation.seed": {"simulation.seed": 7},
    "simulation.settle": {"simulation.settle": 1.0},
    "simulation.loop": {"simulation.loop": "continuous"},
    "map.restarts": {"map.restarts": 1},
    "map.mean": {"map.mean": "constant"},
    "map.grid": {"map.grid": 30},
    "map.band": {"map.band": 0.3},
    "map.bounds.amplitude": {"map.bounds": {"amplitude": [0.1, 10.0]}},
    "map.bounds.length_scale": {"map.bounds": {"length_scale": [0.1, 10.0]}},
    "map.bounds.noise": {"map.bounds": {"noise": [1e-3, 1.0]}},
    "map.hyperparameters": {"map.hyperparameters": {"amplitude": 2.0, "length_scale": 1.5, "noise": 0.05}},
    "map.input_noise": {"map.input_noise": "corrected"},
    "map.prior": {"map.prior": {"length_scale": 1.2, "signal_variance": 4.0, "noise_variance": 0.0025}},
}


def _keys_read(data: dict) -> set[str]:
    """Every dotted key the loader takes (or looks for) while reading ``data``, sections left out."""
    from designer.mission import section
    from designer.mission.model import parse_mission

    taken = set()
    original = section.Section.raw

    def raw(self, key, default=...):
        taken.add(self.name(key))
        return original(self, key, default)

    section.Section.raw = raw
    try:
        parse_mission(data)
    finally:
        section.Section.raw = original
    return {k for k in taken if not any(other.startswith(k + ".") for other in taken)}


def test_every_key_the_loader_reads_has_a_non_default_value_here():
    from factories import paper_dict

    assert _keys_read(paper_dict()) == set(NON_DEFAULT)


@pytest.mark.parametrize("key", sorted(NON_DEFAULT))
def test_every_key_round_trips_through_check_show_and_provenance(key, tmp_path, capsys):
    from designer.mission.model import load_mission, parse_mission
    from designer.report.provenance import provenance, stored_run
    from factories import paper_dict, with_overrides

    base = parse_mission(paper_dict(), source=str(tmp_path / "m.yaml"), name="paper")
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), NON_DEFAULT[key]), allow_unicode=True))
    m = load_mission(path)
    assert key == "disturbance.kind" or m != base  # the value is not the default (uniform is the only kind)
    assert main(["check", str(path), "--show"]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert parse_mission(shown, source=m.source, name=m.name) == m
    block = json.loads(json.dumps(provenance(m, kind=m.design.kind, seeds=[0], command=["designer"])))
    again, kind = stored_run(block, "summary.json", "folder")
    assert again == m and kind == m.design.kind


# --------------------------------------------------------------------------- reproduce, hostile


def test_the_mission_files_hash_never_blocks_nor_reads_without_end(tmp_path):
    import hashlib
    import os

    from designer.report.provenance import file_sha256

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # opened for reading without a writer: a plain open() would wait forever
    big = tmp_path / "big"
    big.write_bytes(b"x" * 101)
    good = tmp_path / "good"
    good.write_bytes(b"abc")
    assert file_sha256(fifo) is None and file_sha256("/dev/zero") is None and file_sha256(tmp_path) is None
    assert file_sha256(big, limit=100) is None and file_sha256(tmp_path / "missing") is None
    assert file_sha256(good) == hashlib.sha256(b"abc").hexdigest() and file_sha256(big, limit=101) is not None


def _summary(tmp_path, provenance_block) -> str:
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps({"design": {}, "provenance": provenance_block}))
    return str(folder)


def _paper_block(**changes) -> dict:
    from designer.mission.model import load_mission
    from designer.report.provenance import provenance

    block = provenance(load_mission(PAPER), kind="heuristic", seeds=[0], command=["designer"])
    block.update(changes)
    return block


@pytest.mark.parametrize("block, needle", [
    ("a string", "provenance: must be a mapping, got str"),
    ([1, 2], "provenance: must be a mapping, got list"),
    ({"mission": "x", "design_kind": "heuristic"}, "provenance.mission: must be a mapping of mission sections, got str"),
    ({"mission": [1], "design_kind": "heuristic"}, "provenance.mission: must be a mapping of mission sections, got list"),
    ("unknown kind", "provenance.design_kind: must be one of heuristic, optimised, got 'bogus'"),
    ("no kind", "provenance.design_kind: must be one of heuristic, optimised, got 'None'"),
    ("bad mission", "sensor.sigma: must be > 0"),
    # the stored mission is at fault, not the file it names: the summary's provenance.mission is named
    ("bad gps", "/summary.json: provenance.mission: /dev/zero: gps: must be a mapping, got a string"),
])
def test_reproduce_refuses_a_tampered_provenance_in_one_line(tmp_path, capsys, block, needle):
    if block == "unknown kind":
        block = _paper_block(design_kind="bogus")
    elif block == "no kind":
        block = _paper_block()
        del block["design_kind"]
    elif block == "bad mission":
        block = _paper_block(mission_file="/dev/zero")
        block["mission"]["sensor"]["sigma"] = -1
    elif block == "bad gps":
        block = _paper_block(mission_file="/dev/zero")
        block["mission"]["gps"] = "x"
    assert main(["reproduce", _summary(tmp_path, block)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err, err


@pytest.mark.parametrize("option, value", [("--atol", "nan"), ("--rtol", "-1"), ("--rtol", "inf"), ("--atol", "-1e-9")])
def test_reproduce_refuses_a_tolerance_that_is_not_finite_and_non_negative(tmp_path, capsys, option, value):
    assert main(["reproduce", _summary(tmp_path, _paper_block()), f"{option}={value}"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and f"{option}: must be a finite number ≥ 0" in err, err


def test_reproduce_reruns_when_the_mission_file_is_a_fifo(tmp_path):
    import os
    import subprocess

    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    block = _paper_block(mission_file=str(fifo))
    block["mission"]["simulation"].update(dt=0.01, control_rate=100.0)
    block["mission"]["map"].update(grid=10, restarts=0)
    folder = _summary(tmp_path, block)
    done = subprocess.run([sys.executable, "-m", "designer", "-q", "reproduce", folder], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 1 and "differ" in done.stdout, done.stderr  # the summary holds no numbers of it


def test_git_commit_of_this_checkout_is_recorded():
    from designer.mission.model import load_mission
    from designer.report.provenance import provenance

    if not (ROOT / ".git").exists():
        pytest.skip("designer does not run from a git checkout")
    commit = provenance(load_mission(PAPER), kind="heuristic", seeds=[0])["git_commit"]
    assert commit is not None and len(commit.split("+")[0]) == 40


def test_check_show_gives_V_u_both_ways_and_reads_back_equal(tmp_path, capsys):
    from designer.mission.model import load_mission

    data = yaml.safe_load(PAPER.read_text())
    del data["bounds"]["V_u"]
    data["bounds"]["max_position_error"] = 0.6
    given = tmp_path / "m.yaml"
    given.write_text(yaml.safe_dump(data))
    assert main(["check", str(given), "--show"]) == 0
    shown = capsys.readouterr().out
    # r = 0.6 m stands for V_u = 0.6²/2 = 0.18 m², shown with the r it allows
    assert "  V_u: 0.18  # m²; allows ‖x − x̂‖ ≤ √(2·V_u) = 0.6 m (max_position_error)" in shown.splitlines()
    resolved = tmp_path / "resolved.yaml"
    resolved.write_text(shown)
    assert load_mission(resolved).V_u == load_mission(given).V_u == 0.18
