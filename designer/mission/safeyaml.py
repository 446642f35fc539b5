"""Reading a mission file's YAML safely: limited in size, depth and alias expansion, with YAML
1.2's numbers, no duplicate keys and no tags that build objects; every problem one line naming
the file and, where known, the line."""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

from designer.mission.errors import MissionError, show

#: Limits of the YAML itself: file size (bytes), nesting depth, and values after expanding aliases
#: (an alias bomb expands to billions).
MAX_FILE_BYTES = 10_000_000
MAX_DEPTH = 50
MAX_VALUES = 1_000_000


def read_file(path: str | os.PathLike) -> Any:
    """The YAML document of the file at ``path`` (a regular file of at most
    :data:`MAX_FILE_BYTES` bytes of UTF-8), read by :func:`read_yaml`.

    Raises
    ------
    MissionError
        One line naming the file.
    """
    path = Path(path)
    where = str(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise MissionError(f"{where}: not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise MissionError(f"{where}: {info.st_size} bytes, more than a mission file may have ({MAX_FILE_BYTES})")
        text = path.read_bytes()[: MAX_FILE_BYTES + 1].decode("utf-8")
    except FileNotFoundError:
        raise MissionError(f"{where}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(f"{where}: cannot read the file ({exc.__class__.__name__})") from None
    return read_yaml(text, where)


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser where installed: 5× faster
    """PyYAML's safe loader with YAML 1.2's floats (``1e1`` is the number 10.0, not a string as in
    YAML 1.1), refusing duplicate keys."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(key_node, yaml.ScalarNode):
                    continue
                key = self.construct_object(key_node)
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise MissionError(f"line {line}: duplicate key {show(key)} (first on line {seen[key]})")
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."),
)


def read_yaml(text: str, where: str) -> Any:
    """The one document of ``text``, read safely: nested at most :data:`MAX_DEPTH` deep, at most
    :data:`MAX_VALUES` values once its aliases are expanded, no duplicate keys, no tags building
    objects.

    Raises
    ------
    MissionError
        One line naming ``where`` and, where known, the line.
    """
    def line_of(exc) -> str:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        return f"line {mark.line + 1}: " if mark else ""

    loader = None
    try:
        loader = _Loader(text)
        depth = 0
        for event in yaml.parse(text, Loader=_Loader):  # the parser keeps its own stack: no recursion
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise MissionError(f"{where}: line {event.start_mark.line + 1}: nested more than {MAX_DEPTH} levels deep")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node, where)
        return loader.construct_document(node)
    except MissionError as exc:
        message = str(exc)
        raise MissionError(message if message.startswith(where) else f"{where}: {message}") from None
    except yaml.reader.ReaderError as exc:
        raise MissionError(f"{where}: character {exc.character!r} at position {exc.position} is not allowed in YAML "
                           "(not a text file?)") from None
    except yaml.constructor.ConstructorError as exc:
        problem = str(exc.problem or "")
        if "unhashable" in problem:
            raise MissionError(f"{where}: {line_of(exc)}a key must be a plain value, not a list or a mapping") from None
        raise MissionError(f"{where}: {line_of(exc)}YAML tags that build objects are not allowed ({show(problem)[1:-1]})") from None
    except yaml.YAMLError as exc:
        raise MissionError(f"{where}: {line_of(exc)}not valid YAML ({show(str(getattr(exc, 'problem', None) or exc))[1:-1]})") from None
    finally:
        if loader is not None:
            loader.dispose()


def _check_expansion(root, where: str) -> None:
    """Refuse a node graph that expands to more than :data:`MAX_VALUES` values or deeper than
    :data:`MAX_DEPTH` (aliases may nest what the text does not), or that contains itself."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    open_: set[int] = set()
    stack = [(root, False)]
    while stack:  # post-order, iterative: the expanded depth may exceed Python's recursion limit
        node, children_done = stack.pop()
        if id(node) in size:
            continue
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        if not children_done:
            if id(node) in open_:
                raise MissionError(f"{where}: line {node.start_mark.line + 1}: an alias refers to a value containing it")
            open_.add(id(node))
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)
            continue
        open_.discard(id(node))
        size[id(node)] = 1 + sum(size[id(c)] for c in children)
        depth[id(node)] = 1 + max((depth[id(c)] for c in children), default=0)
        if size[id(node)] > MAX_VALUES:
            raise MissionError(f"{where}: line {node.start_mark.line + 1}: expands to more than {MAX_VALUES} values "
                               "once its aliases are expanded")
        if depth[id(node)] > MAX_DEPTH + 1:
            raise MissionError(f"{where}: line {node.start_mark.line + 1}: nested more than {MAX_DEPTH} levels deep "
                               "once its aliases are expanded")
