"""`designer init` (designer/mission/templates.py): each template is a commented mission file that
loads as it is, with units beside its keys, and is never written over an existing file."""

from __future__ import annotations

import os

import pytest
import yaml

from designer.cli import main
from designer.mission.errors import MissionError
from designer.mission.model import load_mission, parse_mission
from designer.mission.templates import TEMPLATES, template_text, write_template
from designer.planning.heuristic import heuristic_design


@pytest.mark.parametrize("name", sorted(TEMPLATES))
def test_each_template_loads_as_it_is_and_its_heuristic_is_feasible(name, tmp_path):
    path = write_template(name, tmp_path / f"{name}.yaml")
    m = load_mission(path)
    assert m.name == f"{name}_mission" and m.warnings == ()
    assert heuristic_design(m).feasible  # a design exists at the template's v_max
    assert m.p == (3 if name == "3d" else 2)


@pytest.mark.parametrize("name", sorted(TEMPLATES))
def test_every_key_has_a_comment_and_the_optional_ones_are_commented_out(name):
    text = template_text(name)
    data = yaml.safe_load(text)
    # a key line without a comment is a section header (its keys follow) or a short list item
    bare = [line for line in text.splitlines() if ":" in line and "#" not in line and not line.rstrip().endswith(":")
            and not line.lstrip().startswith("- ")]
    assert bare == []
    assert "simulation" not in data and "map" not in data  # optional sections: commented out with their defaults
    assert "# simulation:" in text and "#   dt: 0.001" in text and "# max_position_error:" in text
    # uncommenting an optional section's defaults changes nothing
    full = yaml.safe_load(text.replace("# simulation:", "simulation:").replace("#   dt: 0.001", "  dt: 0.001"))
    assert parse_mission(full, source="t") == parse_mission(data, source="t")


def test_init_writes_a_lawnmower_mission_that_passes_check(tmp_path, capsys):
    out = tmp_path / "field.yaml"
    assert main(["init", "--template", "lawnmower", "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    assert main(["check", str(out)]) == 0
    assert "ok — mission 'lawnmower_mission'" in capsys.readouterr().out


def test_init_never_overwrites(tmp_path, capsys):
    out = tmp_path / "mine.yaml"
    out.write_text("my own mission\n")
    assert main(["init", "--out", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err and out.read_text() == "my own mission\n"
    link = tmp_path / "link.yaml"
    os.symlink(tmp_path / "nowhere.yaml", link)  # a dangling link is not written through
    assert main(["init", "--out", str(link)]) == 2 and not (tmp_path / "nowhere.yaml").exists()
    assert main(["init", "--out", str(tmp_path)]) == 2  # a folder
    assert main(["init", "--out", str(tmp_path / "no" / "such" / "folder.yaml")]) == 2
    assert "cannot be written" in capsys.readouterr().err


def test_init_refuses_an_unknown_template(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["init", "--template", "boat", "--out", str(tmp_path / "x.yaml")])
    assert exit_.value.code == 2 and "invalid choice: 'boat'" in capsys.readouterr().err
    with pytest.raises(MissionError, match="must be one of paper, lawnmower, pipeline, loop, 3d"):
        template_text("boat")
    assert not (tmp_path / "x.yaml").exists()
