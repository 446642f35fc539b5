"""How a mission's problems are told (designer/mission/errors.py): values in messages are short, and said in words."""

from __future__ import annotations

from designer.mission.errors import MissionError, kind, show


def test_show_is_repr_cut_to_its_width():
    assert show("abc") == "'abc'" and show(1.5) == "1.5" and show([1, 2]) == "[1, 2]"
    long = show(["x" * 1000] * 1000)
    assert len(long) <= 80 and long.endswith("…")
    assert len(show("y" * 50, width=20)) == 20
    assert len(show(10**400)) < 80  # a 400-digit integer is cut too


def test_kind_says_what_a_value_is():
    assert [kind(v) for v in ({}, [], "s", True, 1, 1.0, None)] == [
        "a mapping", "a list", "a string", "a boolean", "int", "float", "NoneType"]


def test_mission_error_is_a_value_error():
    assert issubclass(MissionError, ValueError)
