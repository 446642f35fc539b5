"""The command line's grammar (designer.arguments): every command parses, the global options go on
either side of it, and the commands that draw figures take --format and --dpi."""

from __future__ import annotations

import argparse

import pytest

from designer.arguments import FIGURE_COMMANDS, parser

COMMANDS = {
    "run": ["run", "m.yaml"], "check": ["check", "m.yaml"], "validate": ["validate", "m.yaml"],
    "compare": ["compare", "m.yaml"], "map": ["map", "m.yaml"], "sweep": ["sweep", "m.yaml", "--vary", "design.v_max=4,6"],
    "reproduce": ["reproduce", "results/paper"], "export": ["export", "results/paper"], "init": ["init"],
    "completion": ["completion", "bash"],
}


def _subcommands() -> set[str]:
    actions = [a for a in parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return set(actions[0].choices)


def test_every_command_is_listed_and_parses():
    assert _subcommands() == set(COMMANDS)
    for name, argv in COMMANDS.items():
        assert parser().parse_args(argv).command == name


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_global_options_before_and_after_each_command(name):
    argv = COMMANDS[name]
    before, after = parser().parse_args(["-q", *argv]), parser().parse_args([*argv, "-q"])
    assert before.quiet and after.quiet and not before.verbose and not after.verbose
    assert parser().parse_args([*argv, "--debug"]).debug and not parser().parse_args(argv).debug


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_only_the_figure_commands_take_format_and_dpi(name):
    argv = [*COMMANDS[name], "--dpi", "100"]
    if name in FIGURE_COMMANDS:
        assert parser().parse_args(argv).dpi == 100
    else:
        with pytest.raises(SystemExit):
            parser().parse_args(argv)
