"""How a mission's problems are told: :class:`MissionError`, and the short form of the values its
one-line messages quote (``problems/x.yaml: gps.radius: must be > 0, got -1``)."""

from __future__ import annotations

import reprlib
from typing import Any


class MissionError(ValueError):
    """A mission file that cannot be used; the message names the file and the field."""


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 3, 6, 4, 70, 70


def show(value: Any, width: int = 80) -> str:
    """``repr(value)`` cut to about ``width`` characters (a message names a value, never a whole document)."""
    text = _REPR.repr(value)
    return text if len(text) <= width else text[: width - 1] + "…"


def kind(value: Any) -> str:
    """What ``value`` is, in words, for a message: "a mapping", "a list", "a string", "a boolean",
    or its type's name."""
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean"}.get(type(value), type(value).__name__)
