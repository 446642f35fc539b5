"""Misspelt keys (designer/mission/keys.py): a typo anywhere in a mission file is named with the key it
most likely misspells, whether that key is required (the typo, not "is required") or optional."""

from __future__ import annotations

import copy

import pytest
import yaml

from designer.mission.keys import KEYS, closest, misspelling
from designer.mission.model import MissionError, load_mission, parse_mission
from factories import ROOT, paper_dict

PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))


def _renamed(data: dict, dotted: str, new: str) -> dict:
    """``data`` with the key at ``dotted`` renamed ``new`` (its value kept)."""
    data = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = data
    for key in parents:
        node = node[key]
    node[new] = node.pop(last)
    return data


def _message(data: dict) -> str:
    with pytest.raises(MissionError) as info:
        parse_mission(data, source="m.yaml", name="m")
    return str(info.value)


# (mission, the key's dotted place, the typo, the message after "m.yaml: ")
TYPOS = [
    # required keys: the typo is named, not "is required"
    ("paper", "design.v_max", "vmax", "design: unknown key 'vmax' — did you mean 'v_max'?"),
    ("paper", "field.gamma", "gama", "field: unknown key 'gama' — did you mean 'gamma'?"),
    ("paper", "bounds.V_u", "Vu", "bounds: unknown key 'Vu' — did you mean 'V_u'?"),
    ("paper", "bounds.V_l", "v_l", "bounds: unknown key 'v_l' — did you mean 'V_l'?"),
    ("paper", "gps.radius", "raduis", "gps: unknown key 'raduis' — did you mean 'radius'?"),
    ("paper", "path.shape", "shap", "path: unknown key 'shap' — did you mean 'shape'?"),
    ("paper", "initial.x_hat", "xhat", "initial: unknown key 'xhat' — did you mean 'x_hat'?"),
    ("paper", "sensor.sigma", "sigm", "sensor: unknown key 'sigm' — did you mean 'sigma'?"),
    ("paper", "disturbance.high", "hihg", "disturbance: unknown key 'hihg' — did you mean 'high'?"),
    ("paper", "gains.k1", "K1", "gains: unknown key 'K1' — did you mean 'k1'?"),
    ("paper", "dynamics.A", "a", "dynamics: unknown key 'a' — did you mean 'A'?"),
    ("paper", "field.sources", "source", "field: unknown key 'source' — did you mean 'sources'?"),
    ("paper", "gps", "gsp", "unknown key 'gsp' — did you mean 'gps'?"),
    ("paper", "design", "desgin", "unknown key 'desgin' — did you mean 'design'?"),
    ("lawnmower_field", "path.spacing", "spaceing", "path: unknown key 'spaceing' — did you mean 'spacing'?"),
    ("lawnmower_field", "path.over", "ovr", "path: unknown key 'ovr' — did you mean 'over'?"),
    ("pipeline_inspection", "gps.regions", "region", "gps: unknown key 'region' — did you mean 'regions'?"),
    # optional keys and sections
    ("paper", "simulation", "simulaton", "unknown key 'simulaton' — did you mean 'simulation'?"),
    ("paper", "simulation.dt", "dT", "simulation: unknown key 'dT' — did you mean 'dt'?"),
    ("paper", "map", "maps", "unknown key 'maps' — did you mean 'map'?"),
    ("paper", "dwell.bound", "bonud", "dwell: unknown key 'bonud' — did you mean 'bound'?"),
    ("paper", "map.grid", "gird", "map: unknown key 'gird' — did you mean 'grid'?"),
    ("paper", "design.weights", "weigths", "design: unknown key 'weigths' — did you mean 'weights'?"),
    ("paper", "sensor.rate", "rates", "sensor: unknown key 'rates' — did you mean 'rate'?"),
    ("paper", "name", "nmae", "unknown key 'nmae' — did you mean 'name'?"),
]


@pytest.mark.parametrize("problem, dotted, typo, expected", TYPOS, ids=[f"{c[0]}:{c[2]}" for c in TYPOS])
def test_a_typo_is_named_with_the_key_it_misspells(problem, dotted, typo, expected):
    data = yaml.safe_load((ROOT / "problems" / f"{problem}.yaml").read_text())
    assert _message(_renamed(data, dotted, typo)) == f"m.yaml: {expected}"


def test_an_unknown_key_like_no_valid_one_lists_the_valid_ones():
    data = paper_dict()
    data["design"]["colour"] = "red"
    message = _message(data)
    assert message.startswith("m.yaml: design: unknown key 'colour' (valid keys: a_max, ") and "did you mean" not in message


def test_a_missing_key_next_to_a_valid_neighbour_is_required_not_misspelt():
    data = paper_dict()
    del data["bounds"]["V_u"]  # V_l is alike (difflib ratio 0.67) but a valid key
    assert _message(data) == "m.yaml: bounds.V_u: is required (or give bounds.max_position_error, m, for V_u = max_position_error²/2)"
    del data["gains"]
    assert _message(data) == "m.yaml: gains: is required"


def test_closest_ignores_case_and_suggests_nothing_unalike():
    assert closest("V_U", ["V_u", "V_l"]) == "V_u"
    assert closest("vmax", ["v_max", "a_max", "u_max"]) == "v_max"
    assert closest("colour", ["v_max", "a_max"]) is None
    assert closest("x", []) is None
    assert misspelling("v_max", {"vmax": 3, "a_max": 1}) == "vmax"
    assert misspelling("V_u", {"V_l": 1}) is None  # a valid key is never a typo
    assert misspelling("V_u", {1: 2, "colour": 1}) is None


def _keys(node, inside: str = ""):
    """Every mapping key of a parsed mission file (IPOPT's option names excluded: they are IPOPT's)."""
    if isinstance(node, dict):
        for key, value in node.items():
            if inside != "solver_options":
                yield key
            yield from _keys(value, key)
    elif isinstance(node, list):
        for item in node:
            yield from _keys(item, inside)


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.stem)
def test_every_key_of_the_problems_is_a_known_key(path):
    load_mission(path)
    assert sorted(set(_keys(yaml.safe_load(path.read_text()))) - KEYS) == []


def test_a_section_whose_keys_all_have_defaults_may_be_left_out():
    data = paper_dict()
    del data["simulation"]
    m = parse_mission(data, source="m.yaml", name="m")
    # the defaults of designer/mission/readers.py read_simulation
    assert (m.simulation.dt, m.simulation.seed, m.simulation.settle) == (1e-3, 0, 0.5)
    assert (m.simulation.control_rate, m.simulation.loop) == (1000.0, "digital")
    assert parse_mission({**data, "simulation": {}}, source="m.yaml", name="m") == m


def test_every_unit_is_the_one_the_readme_gives_its_key():
    import re

    from designer.mission.keys import UNITS, labelled

    text = (ROOT / "README.md").read_text()
    table = text[text.index("| key | unit | default | meaning |"):]
    table = table[: table.index("\n\n")]
    readme = {}
    for keys, unit in re.findall(r"^\| ((?:`[^`]+`(?:, )?)+) \| ([^|]+) \|", table, re.M):
        for key in re.findall(r"`([^`]+)`", keys):
            readme[key] = unit.strip()
    shapes = {"gps.radius", "path.radius", "path.spacing"}  # the shapes' numbers, in metres (README, "Shapes")
    assert set(UNITS) - set(readme) == shapes and all(UNITS[k] == "m" for k in shapes)
    for key in set(UNITS) & set(readme):
        assert readme[key] == UNITS[key], key
    # and every single number the table gives a unit has one here
    numbers = {k for k, u in readme.items() if u not in ("–", "—") and "," not in u and "units" not in u or k in UNITS}
    assert numbers - set(UNITS) <= {"field.domain", "initial.x", "initial.x_hat", "map.bounds.length_scale"}, numbers - set(UNITS)
    assert labelled("design.v_max") == "design.v_max (m/s)" and labelled("design.max_cycles") == "design.max_cycles"
