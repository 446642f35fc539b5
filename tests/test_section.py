"""The section reader (designer/mission/section.py): each kind of value is read as it must be, and every
refusal is the one line ``"<file>: <dotted field>: <what is wrong>"``."""

from __future__ import annotations

import numpy as np
import pytest

from designer.mission.errors import MissionError
from designer.mission.section import Section, number


def _refusal(read) -> str:
    with pytest.raises(MissionError) as info:
        read()
    return str(info.value)


def test_names_are_dotted_from_the_top():
    top = Section({"gps": {"regions": [{"shape": "disk"}]}}, "", "x.yaml")
    gps = top.section("gps")
    item = gps.at("regions", 0, gps.raw("regions")[0])
    assert (top.name("gps"), gps.name("regions"), item.name("shape")) == ("gps", "gps.regions", "gps.regions[0].shape")
    assert isinstance(item, Section) and item.source == "x.yaml" and item.choice("shape", ("disk",)) == "disk"
    assert _refusal(lambda: top.fail("broken")) == "x.yaml: broken"
    assert _refusal(lambda: item.fail("broken", "radius")) == "x.yaml: gps.regions[0].radius: broken"
    assert _refusal(lambda: gps.at("regions", 3, [1])) == "x.yaml: gps.regions[3]: must be a mapping, got a list"


def test_a_null_is_not_given_and_a_missing_key_is_required():
    s = Section({"a": None, "b": 2}, "sec", "x.yaml")
    assert not s.has("a") and s.has("b") and s.raw("a", 7) == 7 and s.raw("b") == 2
    assert _refusal(lambda: s.raw("a")) == "x.yaml: sec.a: is required"
    assert _refusal(lambda: s.section("c")) == "x.yaml: sec.c: is required"
    assert Section(None, "sec", "x.yaml").data == {}


def test_done_refuses_the_first_key_nobody_took_listing_the_valid_ones():
    s = Section({"b": 1, "a": 2, "colour": 3}, "sec", "x.yaml")
    s.raw("b"), s.raw("a")
    assert _refusal(s.done) == "x.yaml: sec: unknown key 'colour' (valid keys: a, b)"
    t = Section({1: 2}, "", "x.yaml")
    assert _refusal(t.done) == "x.yaml: unknown key 1 (valid keys: )"


@pytest.mark.parametrize("value, message", [
    (True, "must be a number, got a boolean True"),
    ("1.0", "must be a number, got a string '1.0'"),
    ([1.0], "must be a number, got a list [1.0]"),
    (float("nan"), "must be finite, got nan"),
    (10**400, "must be finite, got an integer of more than 300 digits"),
    (2e7, "must lie within ±1e+07 (designer's limits), got 2e+07"),
    (0.0, "must be > 0, got 0"),
])
def test_number_refuses_what_is_not_a_sensible_positive_number(value, message):
    s = Section({"k": value}, "sec", "x.yaml")
    assert _refusal(lambda: s.number("k", positive=True)) == f"x.yaml: sec.k: {message}"


def test_number_with_its_own_range_names_that_range():
    # design.v_max has the range [1e-06, 1e4] of LIMITS, so 2e7 names it rather than ±1e7.
    s = Section({"v_max": 2e7}, "design", "x.yaml")
    assert _refusal(lambda: s.number("v_max")) == "x.yaml: design.v_max: must lie in [1e-06, 10000] (designer's limits), got 2e+07"
    assert Section({"k": -3}, "sec", "x.yaml").number("k") == -3.0
    assert _refusal(lambda: Section({"k": -3}, "sec", "x.yaml").number("k", at_least=0.0)) == "x.yaml: sec.k: must be ≥ 0, got -3"


def test_integer_reads_a_whole_float_and_refuses_the_rest():
    s = Section({"a": 1e3, "b": 2.5, "c": True, "d": -1, "seed": 10**400}, "simulation", "x.yaml")
    assert s.integer("a") == 1000 and type(s.integer("a")) is int
    assert _refusal(lambda: s.integer("b")) == "x.yaml: simulation.b: must be an integer, got float 2.5"
    assert _refusal(lambda: s.integer("c")) == "x.yaml: simulation.c: must be an integer, got a boolean True"
    assert _refusal(lambda: s.integer("d")) == "x.yaml: simulation.d: must be ≥ 0, got -1"
    # An integer past any float still gets its one line (its value cut), not an OverflowError.
    message = _refusal(lambda: s.integer("seed"))
    assert message.startswith("x.yaml: simulation.seed: must lie in [0, 4.29497e+09] (designer's limits), got 1000")
    assert len(message) < 150


def test_choice_boolean_and_vector():
    s = Section({"c": "maybe", "b": "yes", "v": [1, 2], "w": [1, "x"]}, "sec", "x.yaml")
    assert _refusal(lambda: s.choice("c", ("yes", "no"))) == "x.yaml: sec.c: must be one of yes, no, got 'maybe'"
    assert _refusal(lambda: s.boolean("b")) == "x.yaml: sec.b: must be true or false, got a string 'yes'"
    assert s.vector("v") == (1.0, 2.0) and s.vector("absent", 2, [0, 0]) == (0.0, 0.0)
    assert _refusal(lambda: s.vector("v", 3)) == "x.yaml: sec.v: must have 3 numbers, got 2"
    assert _refusal(lambda: s.vector("w")) == "x.yaml: sec.w: item 1: must be a number, got a string 'x'"


def test_matrix_is_a_scalar_a_diagonal_or_a_full_square():
    s = Section({"s": 0.5, "d": [1, 2, 3], "f": [[1, 2, 3], [4, 5, 6], [7, 8, 9]], "bad": [[1, 2], [3, 4]],
                 "short": [1, 2]}, "gains", "x.yaml")
    np.testing.assert_array_equal(s.matrix("s", 3), 0.5 * np.eye(3))
    np.testing.assert_array_equal(s.matrix("d", 3), np.diag([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(s.matrix("f", 3), np.arange(1.0, 10.0).reshape(3, 3))
    assert _refusal(lambda: s.matrix("bad", 3)) == "x.yaml: gains.bad: must be 3×3 to match the state, got 2 rows of [2, 2]"
    assert _refusal(lambda: s.matrix("short", 3)) == "x.yaml: gains.short: a diagonal must have 3 numbers to match the state, got 2"


def test_number_alone_takes_its_own_magnitude():
    messages = []
    assert number(5.0, messages.append, magnitude=10.0) == 5.0 and messages == []
    with pytest.raises(MissionError):
        number(50.0, lambda m: Section({}, "k", "x.yaml").fail(m), magnitude=10.0)
