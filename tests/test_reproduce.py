"""`designer reproduce` (designer/campaign/reproduce.py): a results folder rerun from its provenance
agrees with itself, and every number changed since is named."""

from __future__ import annotations

import json

from designer.cli import main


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
