"""Reading a mission file's YAML safely (designer/mission/safeyaml.py): YAML 1.2's numbers, no duplicate
keys, no object-building tags, limits on size, depth and alias expansion, one-line messages."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from designer.mission.errors import MissionError
from designer.mission.model import load_mission
from designer.mission.safeyaml import MAX_DEPTH, MAX_FILE_BYTES, MAX_VALUES, read_file, read_yaml
from factories import PAPER, paper_dict, with_overrides

PAPER_TEXT = PAPER.read_text()


@pytest.mark.parametrize("text, value", [("1e1", 10.0), ("1E-3", 1e-3), ("-2.5e+2", -250.0), (".5", 0.5), ("3.", 3.0),
                                         ("10", 10), ("1_000", 1000), ("0x1F", 31), (".inf", float("inf")), ("1e1x", "1e1x"),
                                         ("1.2.3", "1.2.3"), ("e1", "e1")])
def test_yaml_reads_numbers_as_yaml_1_2(text, value):
    assert read_yaml(f"v: {text}\n", "x.yaml") == {"v": value}


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_float_python_writes_reads_back(x):
    assert read_yaml(f"v: {x!r}\n", "x.yaml") == {"v": x}


def test_v_max_written_1e1_is_ten(tmp_path):
    text = yaml.safe_dump(with_overrides(paper_dict(), {"design.v_max": "__V__"})).replace("__V__", "1e1")
    (tmp_path / "m.yaml").write_text(text)
    assert load_mission(tmp_path / "m.yaml").design.v_max == 10.0


def test_merge_keys_are_not_duplicates():
    assert read_yaml("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  y: 3\n", "x.yaml")["d"] == {"x": 1, "y": 3}



def test_yaml_object_tag_is_not_executed(tmp_path):
    marker = tmp_path / "executed"
    path = tmp_path / "evil.yaml"
    path.write_text(PAPER_TEXT.replace("  radius: 1.0\n", f'  radius: !!python/object/apply:os.system ["touch {marker}"]\n', 1))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}: line ")
    assert not marker.exists()


def test_file_not_found(tmp_path):
    path = tmp_path / "missing.yaml"
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}: ") and "not found" in str(info.value)



def _bomb(levels: int) -> str:
    """``levels`` lists of ten aliases of the list before: 10**levels strings once expanded."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text, message", [
    ("a: &a [*a]\n", "x.yaml: line 1: an alias refers to a value containing it"),
    ("name: x\nname: y\n", "x.yaml: line 2: duplicate key 'name' (first on line 1)"),
    ("name: x\x00\n", "x.yaml: character 0 at position 7 is not allowed in YAML (not a text file?)"),
    ("? [1, 2]\n: 3\n", "x.yaml: line 1: a key must be a plain value, not a list or a mapping"),
    ("name: [unclosed\n", "x.yaml: line 2: not valid YAML (did not find expected ',' or ']')"),
    ("--- 1\n--- 2\n", "x.yaml: line 2: not valid YAML (but found another document)"),
    ("a:\n" + "".join("  " * k + f"k{k}:\n" for k in range(1, MAX_DEPTH + 10)),
     f"x.yaml: line {MAX_DEPTH + 1}: nested more than {MAX_DEPTH} levels deep"),
    (_bomb(6), f"x.yaml: line 6: expands to more than {MAX_VALUES} values once its aliases are expanded"),
])
def test_read_yaml_refuses_with_one_line_naming_the_place(text, message):
    with pytest.raises(MissionError) as info:
        read_yaml(text, "x.yaml")
    assert str(info.value) == message


def test_an_alias_bomb_just_under_the_limit_is_read():
    # a4 holds 10**4 strings in 11,111 lists, 111,111 values; a5 (one more level) would hold 1,111,111.
    data = read_yaml(_bomb(5), "x.yaml")
    assert len(data["a4"]) == 10 and data["a4"][0][0][0][0] == ["lol"] * 10


def test_aliases_nesting_deeper_than_the_text_are_refused():
    # Each line nests 10 deep in the text; the aliases stack them 10 lines × 10 = 100 deep.
    text = "x0: &x0 [[[[[[[[[[1]]]]]]]]]]\n" + "".join(f"x{k}: &x{k} [[[[[[[[[[*x{k - 1}]]]]]]]]]]\n" for k in range(1, 10))
    with pytest.raises(MissionError, match="levels deep once its aliases are expanded"):
        read_yaml(text, "x.yaml")


def test_an_empty_document_is_none():
    assert read_yaml("", "x.yaml") is None and read_yaml("# only a comment\n", "x.yaml") is None


def test_read_file_refuses_what_is_not_a_small_text_file(tmp_path):
    assert pytest.raises(MissionError, read_file, tmp_path).value.args[0] == f"{tmp_path}: not a regular file"
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"name: \xff\xfe\n")
    assert str(pytest.raises(MissionError, read_file, binary).value) == f"{binary}: cannot read the file (UnicodeDecodeError)"
    big = tmp_path / "big.yaml"
    with big.open("wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: the size alone refuses it, before reading
    assert str(pytest.raises(MissionError, read_file, big).value) == (
        f"{big}: {MAX_FILE_BYTES + 1} bytes, more than a mission file may have ({MAX_FILE_BYTES})")


def test_read_file_reads_the_paper_as_pyyaml_does():
    assert read_file(PAPER) == yaml.safe_load(PAPER_TEXT)
