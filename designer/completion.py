"""Shell completion for ``designer``: ``designer completion bash|zsh`` prints a script to source.

The script is generated from the command line's own grammar (designer.arguments), so it never
falls behind it: the commands, each command's options, the values of options with choices
(``--design``, ``--template``, ``--process`` …), and file names where an argument is a path (only
``*.yaml``/``*.yml`` files and folders for a mission). zsh gets the same function through its
``bashcompinit`` layer.
"""

from __future__ import annotations

import argparse
import shlex
from dataclasses import dataclass
from pathlib import Path

#: The shells a script is written for.
SHELLS = ("bash", "zsh")


@dataclass(frozen=True)
class Grammar:
    """What completion needs of a parser.

    commands : name → the command's option strings (``--out``, ``-q`` …), in the parser's order
    choices : ``"command option"`` → the values that option takes (``"* option"`` for a global one)
    paths : ``"command option"`` of every option whose value is a path
    missions : the commands whose first positional argument is a mission file
    positional : command → the values its first positional argument takes, where it has choices
    globals : the options of ``designer`` itself
    """

    commands: dict[str, tuple[str, ...]]
    choices: dict[str, tuple[str, ...]]
    paths: frozenset[str]
    missions: frozenset[str]
    positional: dict[str, tuple[str, ...]]
    globals: tuple[str, ...]


def _options(parser: argparse.ArgumentParser, key: str, choices: dict, paths: set) -> list[str]:
    """The option strings of ``parser``, recording their choices and path values under ``key``."""
    out = []
    for action in parser._actions:  # argparse keeps its actions here; it has no public accessor
        if not action.option_strings or isinstance(action, argparse._SubParsersAction):
            continue
        out.extend(action.option_strings)
        for flag in action.option_strings:
            if action.choices:
                choices[f"{key} {flag}"] = tuple(str(c) for c in action.choices)
            elif action.type is Path:
                paths.add(f"{key} {flag}")
    return out


def grammar(parser: argparse.ArgumentParser) -> Grammar:
    """The :class:`Grammar` of ``parser`` (designer.arguments.parser())."""
    choices: dict[str, tuple[str, ...]] = {}
    paths: set[str] = set()
    globals_ = _options(parser, "*", choices, paths)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    commands, missions, positional_choices = {}, set(), {}
    for name, command in sub.choices.items():
        commands[name] = tuple(_options(command, name, choices, paths))
        positional = [a for a in command._actions if not a.option_strings]
        if positional and positional[0].dest == "mission":
            missions.add(name)
        if positional and positional[0].choices:
            positional_choices[name] = tuple(str(c) for c in positional[0].choices)
    return Grammar(commands, choices, frozenset(paths), frozenset(missions), positional_choices, tuple(globals_))


def _case(entries: dict[str, str]) -> str:
    """A bash ``case`` body: each key pattern sets ``words`` to its value."""
    return "\n".join(f"        {shlex.quote(k)}) words={shlex.quote(v)} ;;" for k, v in entries.items())


def _case_reply(entries: dict[str, str]) -> str:
    """A bash ``case`` body: each key pattern completes to the words of its value."""
    return "\n".join(f"        {shlex.quote(k)}) COMPREPLY=($(compgen -W {shlex.quote(v)} -- \"$cur\")) ;;"
                     for k, v in entries.items())


def bash(g: Grammar) -> str:
    """The bash completion script of grammar ``g``: a function ``_designer`` bound by ``complete -F``."""
    options = {name: " ".join(opts) for name, opts in g.commands.items()}
    values = {key: " ".join(v) for key, v in g.choices.items()}
    paths = " ".join(shlex.quote(p) for p in sorted(g.paths))
    return f"""# designer completion for bash: source it, e.g. `source <(designer completion bash)`
_designer() {{
    local cur prev command i words
    cur="${{COMP_WORDS[COMP_CWORD]}}"
    prev="${{COMP_WORDS[COMP_CWORD-1]}}"
    command=""
    for ((i = 1; i < COMP_CWORD; i++)); do
        case "${{COMP_WORDS[i]}}" in
            {'|'.join(g.commands)}) command="${{COMP_WORDS[i]}}"; break ;;
        esac
    done
    words=""
    case "$command $prev" in
{_case(values)}
    esac
    if [[ -z "$words" ]]; then
        case "* $prev" in
{_case({k: v for k, v in values.items() if k.startswith("* ")})}
        esac
    fi
    if [[ -n "$words" ]]; then
        COMPREPLY=($(compgen -W "$words" -- "$cur"))
        return
    fi
    for i in {paths}; do
        if [[ "$command $prev" == "$i" ]]; then
            COMPREPLY=($(compgen -f -- "$cur"))
            return
        fi
    done
    if [[ -z "$command" ]]; then
        COMPREPLY=($(compgen -W "{' '.join(g.commands)} {' '.join(g.globals)}" -- "$cur"))
        return
    fi
    if [[ "$cur" == -* ]]; then
        case "$command" in
{_case(options)}
        esac
        COMPREPLY=($(compgen -W "$words" -- "$cur"))
        return
    fi
    case "$command" in
{_case_reply({name: " ".join(v) for name, v in g.positional.items()})}
        {'|'.join(sorted(g.missions))}) COMPREPLY=($(compgen -d -- "$cur") $(compgen -f -X '!*.y?(a)ml' -- "$cur")) ;;
        *) COMPREPLY=($(compgen -f -- "$cur")) ;;
    esac
}}
shopt -s extglob 2>/dev/null
complete -F _designer designer
"""


def script(parser: argparse.ArgumentParser, shell: str) -> str:
    """The completion script of ``parser`` for ``shell`` (one of :data:`SHELLS`)."""
    text = bash(grammar(parser))
    if shell == "zsh":
        return ("#compdef designer\n# designer completion for zsh: source it, e.g. `source <(designer completion zsh)`\n"
                "(( $+functions[compdef] )) || { autoload -U +X compinit && compinit -u; }  # usually done by .zshrc\n"
                "autoload -U +X bashcompinit && bashcompinit\n" + text.split("\n", 1)[1])
    return text
