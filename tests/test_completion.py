"""`designer completion bash|zsh` (designer/completion.py): the script is sourced in a real bash
and asked what it completes, as the shell asks it at a TAB; the expectations come from each
command's own ``--help`` text, not from the grammar the script was made from."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from designer import arguments
from designer.cli import main
from designer.completion import script

COMMANDS = ("run", "check", "validate", "compare", "map", "sweep", "reproduce", "export", "init", "completion")


@pytest.fixture(scope="module")
def bash_script(tmp_path_factory):
    path = tmp_path_factory.mktemp("completion") / "designer.bash"
    path.write_text(script(arguments.parser(), "bash"))
    return path


def complete(script_path, words: list[str], cwd=None) -> list[str]:
    """What ``_designer`` offers for the command line ``words`` (the last word is being typed)."""
    quoted = " ".join("'" + w.replace("'", "'\\''") + "'" for w in words)
    program = f"source '{script_path}'; COMP_WORDS=({quoted}); COMP_CWORD={len(words) - 1}; _designer; " \
              'printf "%s\\n" "${COMPREPLY[@]}"'
    out = subprocess.run(["bash", "-c", program], capture_output=True, text=True, cwd=cwd, check=True)
    return sorted(line for line in out.stdout.splitlines() if line)


def help_options(command: str, capsys) -> set[str]:
    """The option strings that ``designer COMMAND --help`` prints."""
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    return set(re.findall(r"(?<![\w-])(--?[a-z][a-z-]*)", text.split("options:", 1)[1]))


def test_the_script_is_valid_bash(bash_script):
    subprocess.run(["bash", "-n", str(bash_script)], check=True)


def test_the_first_word_completes_to_the_commands(bash_script):
    assert set(COMMANDS) <= set(complete(bash_script, ["designer", ""]))
    assert complete(bash_script, ["designer", "va"]) == ["validate"]
    assert complete(bash_script, ["designer", "-q", "ex"]) == ["export"]  # a global option before the command


@pytest.mark.parametrize("command", COMMANDS)
def test_every_option_of_every_command_completes(bash_script, command, capsys):
    offered = set(complete(bash_script, ["designer", command, "-"]))
    assert help_options(command, capsys) <= offered


def test_option_values_complete_to_their_choices(bash_script):
    assert complete(bash_script, ["designer", "run", "m.yaml", "--design", ""]) == ["heuristic", "optimised"]
    assert complete(bash_script, ["designer", "init", "--template", "l"]) == ["lawnmower", "loop"]
    assert complete(bash_script, ["designer", "export", "r", "--axes", ""]) == ["enu", "ned"]
    assert complete(bash_script, ["designer", "completion", ""]) == ["bash", "zsh"]


def test_a_mission_completes_to_yaml_files_and_folders_only(bash_script, tmp_path):
    for name in ("a.yaml", "b.yml", "notes.txt"):
        (tmp_path / name).write_text("")
    (tmp_path / "missions").mkdir()
    assert complete(bash_script, ["designer", "check", ""], cwd=tmp_path) == ["a.yaml", "b.yml", "missions"]
    assert complete(bash_script, ["designer", "run", "m.yaml", "--out", ""], cwd=tmp_path) == \
        ["a.yaml", "b.yml", "missions", "notes.txt"]  # --out is any path


def test_cli_prints_the_script_and_refuses_an_unknown_shell(capsys):
    assert main(["completion", "bash"]) == 0
    assert "complete -F _designer designer" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["completion", "fish"])
    assert exc.value.code == 2 and "invalid choice: 'fish'" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("zsh") is None, reason="zsh is not installed")
def test_the_zsh_script_loads_in_zsh(tmp_path):
    path = tmp_path / "_designer"
    path.write_text(script(arguments.parser(), "zsh"))
    subprocess.run(["zsh", "-c", f"source '{path}' && whence _designer"], check=True, capture_output=True)
