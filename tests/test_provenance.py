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
