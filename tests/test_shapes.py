"""The shapes' registry and readers (designer/geometry/shapes.py), through mission files: GPS
regions disk, box, polygon, half-space and unions of them; paths circle, polyline, lawn mower and
spline; 3-D missions; every key's one-line message; a hypothesis property (random and mutated
mission files of the shapes give a Mission or a MissionError, nothing else); the registry
round-tripping every YAML name and reading a shape registered here; and the exact
segment-against-region test against dense sampling."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from designer.geometry import PATHS, REGIONS, Box, Circle, Disk, HalfSpace, LawnMower, Polygon, Polyline, Spline, Union, segments_meet_region
from designer.geometry.shapes import SectionReader
from designer.mission.model import PATH_SHAPES, REGION_SHAPES, Mission, MissionError, load_mission, parse_mission
from factories import addresses, mutate, paper_dict, with_overrides

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FILES = sorted(PROBLEMS.glob("*.yaml"))


def _data(name: str) -> dict:
    return yaml.safe_load((PROBLEMS / f"{name}.yaml").read_text())


def _parse(data: dict) -> Mission:
    return parse_mission(data, source="m.yaml")


def _error(data: dict) -> str:
    with pytest.raises(MissionError) as info:
        _parse(data)
    message = str(info.value)
    assert message.startswith("m.yaml: ") and "\n" not in message
    return message


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_problem_file_loads(path):
    m = load_mission(path)
    assert m.p == m.gps.dim == m.path.dim == m.field.dim
    assert m.n >= m.p


def test_shapes_are_built_from_their_keys():
    assert isinstance(load_mission(PROBLEMS / "lawnmower_field.yaml").gps, Box)
    lm = load_mission(PROBLEMS / "lawnmower_field.yaml").path
    assert isinstance(lm, Polyline) and not lm.closed
    u = load_mission(PROBLEMS / "urban_canyon.yaml")
    assert isinstance(u.gps, Union) and len(u.gps.regions) == 4 and u.path.closed
    w = load_mission(PROBLEMS / "underwater_thermal.yaml")
    assert isinstance(w.gps, HalfSpace) and w.gps.offset == -0.3
    assert w.path.dim == 3 and np.allclose(w.path.samples(50)[:, 2], -2.0)
    assert w.field.sources[0] == (1.0, 1.0, -2.5, 3.0) and len(w.field.domain) == 3


def test_polygon_and_spline_shapes():
    data = _data("lawnmower_field")
    data["gps"] = {"shape": "polygon", "vertices": [[-2.6, -2.6], [-0.2, -2.6], [-0.2, -0.2], [-2.6, -0.2]]}
    data["path"] = {"shape": "spline", "waypoints": [[0.5, 0.5], [3.0, 1.0], [2.0, 3.0]], "closed": True}
    m = _parse(data)
    assert isinstance(m.gps, Polygon) and isinstance(m.path, Spline) and m.path.closed
    data["path"] = {"shape": "lawnmower", "over": {"shape": "rectangle", "lower": [0.5, 0.5], "upper": [3.0, 2.0]},
                    "spacing": 0.5, "direction": "y"}
    assert isinstance(_parse(data).path, Polyline)


def test_3d_field_value_and_2d_unchanged():
    paper = _parse(paper_dict())
    x, y = 0.3, -1.2
    expected = sum(I * math.exp(-0.5 * ((x - a) ** 2 + (y - b) ** 2)) for a, b, I in paper.field.sources)
    assert paper.field.value(np.array([x, y, 0.7])) == pytest.approx(expected, rel=1e-15)  # extra columns ignored
    w = load_mission(PROBLEMS / "underwater_thermal.yaml")
    p = np.array([1.0, 2.0, -1.0])
    expected = sum(s[3] * math.exp(-w.field.gamma * float(np.sum((p - np.array(s[:3])) ** 2))) for s in w.field.sources)
    assert w.field.value(p) == pytest.approx(expected, rel=1e-14)


# --------------------------------------------------------------------------- messages

BOX = {"shape": "box", "lower": [-2.6, -2.6], "upper": [-0.2, -0.2]}


@pytest.mark.parametrize(
    "name, overrides, field, phrase",
    [
        ("lawnmower_field", {"gps.shape": "blob"}, "gps.shape", "must be one of"),
        ("lawnmower_field", {"gps.upper": [-2.8, -0.2]}, "gps.upper", "must be <"),
        ("lawnmower_field", {"gps.upper": [-0.2, -0.2, 1.0]}, "gps.upper", "as many numbers as lower"),
        ("lawnmower_field", {"gps": {"shape": "polygon", "vertices": [[0, 0], [1, 0]]}}, "gps.vertices", "fewer than 3"),
        ("lawnmower_field", {"gps": {"shape": "polygon", "vertices": [[-3, -3], [-1, -1], [-1, -3], [-3, -1]]}},
         "gps.vertices", "intersect"),
        ("lawnmower_field", {"gps": {"shape": "polygon", "vertices": [[0, 0], [1, "a"], [1, 1]]}}, "gps.vertices", "must be a number"),
        ("lawnmower_field", {"path.spacing": 9.0}, "path.spacing", "larger than the site"),
        ("lawnmower_field", {"path.spacing": -1.0}, "path.spacing", "must be > 0"),
        ("lawnmower_field", {"path.over.vertices": [[0.3, 0.3], [3.5, 3.0], [3.5, 0.3], [0.3, 3.0]]}, "path.over.vertices", "intersect"),
        ("lawnmower_field", {"path.direction": "x"}, "path.direction", "rectangle"),
        ("lawnmower_field", {"path.over.shape": "circle"}, "path.over.shape", "must be one of"),
        ("lawnmower_field", {"path.colour": "red"}, "path", "unknown key 'colour' (valid keys"),
        ("lawnmower_field", {"path.over.vertices": [[-1.0, -1.0], [3.5, 0.3], [4.0, 2.6]]}, "path", "enters the GPS region"),
        ("lawnmower_field", {"design.cushion_depth": 1.5}, "design.cushion_depth", "does not fit"),
        ("lawnmower_field", {"field.sources": [[1.0, 2.0, 3.0, 4.0]]}, "field.sources", "[x, y, intensity]"),
        ("lawnmower_field", {"field.domain": [[0, 1], [0, 1], [0, 1]]}, "field.domain", "must be"),
        ("pipeline_inspection", {"gps.regions": [{"shape": "disk", "center": [-1.5, 0.0], "radius": 1.0},
                                                 {"shape": "disk", "center": [-1.0, 0.0], "radius": 1.0}]},
         "gps.regions", "overlap"),
        ("pipeline_inspection", {"gps.regions": [{"shape": "disk", "center": [-1.5, 0.0]}]}, "gps.regions[0].radius", "is required"),
        ("pipeline_inspection", {"gps.regions": []}, "gps.regions", "non-empty"),
        ("pipeline_inspection", {"path.points": [[0.0, 0.0]]}, "path.points", "fewer than 2"),
        ("pipeline_inspection", {"path.points": [[0.0, 0.0], [0.0, 0.0], [3.0, 0.0]]}, "path.points", "coincide"),
        ("pipeline_inspection", {"path.points": [[0.0, 0.0], [-5.0, 0.0]]}, "path", "enters the GPS region"),
        ("underwater_thermal", {"path": {"shape": "polyline", "points": [[0.0, 0.0], [3.0, 0.0]]}}, "path",
         "is 2-D but the GPS region is 3-D"),
        ("underwater_thermal", {"path.z": 0.0}, "path", "enters the GPS region"),
        ("underwater_thermal", {"gps.normal": [0.0, 0.0, 0.0]}, "gps.normal", "non-zero"),
        ("underwater_thermal", {"field.sources": [[1.0, 1.0, 3.0]]}, "field.sources", "[x, y, z, intensity]"),
        ("underwater_thermal", {"initial.x": [0.0, 0.0]}, "initial.x", "at least the 3 position components"),
        ("underwater_thermal", {"initial.x": [0.0, 0.0, -1.0]}, "initial.x", "outside the GPS region"),
        ("urban_canyon", {"path.closed": "yes"}, "path.closed", "true or false"),
        ("urban_canyon", {"design.cushion_depth": 1.6}, "design.cushion_depth", "does not fit"),
    ],
)
def test_bad_shapes_name_the_field(name, overrides, field, phrase):
    data = _data(name)
    for key, value in overrides.items():
        data = with_overrides(data, {key: value})
    message = _error(data)
    assert message.startswith(f"m.yaml: {field}: "), message
    assert phrase in message, message


def test_spline_geometry_error_is_a_mission_error():
    data = _data("pipeline_inspection")
    data["path"] = {"shape": "spline", "waypoints": [[0.0, 0.0], [5.0, 0.0], [5.0, 0.0], [10.0, 0.0]]}
    message = _error(data)
    assert message.startswith("m.yaml: path.waypoints: ") and "coincide" in message


# --------------------------------------------------------------------------- property: random files

_num = st.one_of(
    st.floats(-20, 20, allow_nan=False),
    st.sampled_from([0.0, -1.0, 1.0, 1e308, float("nan"), float("inf"), 10**400]),
    st.integers(-5, 5),
)
_pt2 = st.lists(_num, min_size=2, max_size=2)
_pt = st.lists(_num, min_size=1, max_size=4)
_junk = st.one_of(st.none(), st.booleans(), st.text(max_size=4), _num, st.lists(_num, max_size=3), st.dictionaries(st.text(max_size=3), _num, max_size=2))


def _region(depth: int = 0):
    base = st.one_of(
        st.fixed_dictionaries({"shape": st.just("disk"), "center": st.one_of(_pt2, _pt), "radius": _num}),
        st.fixed_dictionaries({"shape": st.just("box"), "lower": st.one_of(_pt2, _pt), "upper": st.one_of(_pt2, _pt)}),
        st.fixed_dictionaries({"shape": st.just("polygon"), "vertices": st.lists(st.one_of(_pt2, _pt, _junk), max_size=6)}),
        st.fixed_dictionaries({"shape": st.just("halfspace"), "normal": st.one_of(_pt2, _pt), "offset": _num}),
        st.fixed_dictionaries({"shape": st.sampled_from(["blob", 3, None])}),
    )
    if depth >= 1:
        return base
    return st.one_of(base, st.fixed_dictionaries({"shape": st.just("union"), "regions": st.lists(st.one_of(_region(depth + 1), _junk), max_size=3)}))


_path = st.one_of(
    st.fixed_dictionaries({"shape": st.just("circle"), "center": _pt2, "radius": _num}),
    st.fixed_dictionaries({"shape": st.just("polyline"), "points": st.lists(st.one_of(_pt2, _pt), max_size=5),
                           "closed": st.one_of(st.booleans(), _junk)}),
    st.fixed_dictionaries({"shape": st.just("spline"), "waypoints": st.lists(st.one_of(_pt2, _pt), max_size=5),
                           "closed": st.booleans()}),
    st.fixed_dictionaries({
        "shape": st.just("lawnmower"),
        "over": st.one_of(
            st.fixed_dictionaries({"shape": st.just("rectangle"), "lower": _pt2, "upper": _pt2}),
            st.fixed_dictionaries({"shape": st.just("polygon"), "vertices": st.lists(_pt2, max_size=5)}),
            _junk,
        ),
        "spacing": _num,
    }),
)




BASES = {p.stem: yaml.safe_load(p.read_text()) for p in FILES}


def _only_mission_or_error(tree) -> None:
    try:
        result = parse_mission(tree, source="fuzz.yaml")
    except MissionError as exc:
        assert str(exc).startswith("fuzz.yaml: ") and "\n" not in str(exc)
    else:
        assert isinstance(result, Mission)


_SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], phases=[Phase.explicit, Phase.reuse, Phase.generate])


@settings(max_examples=150, **_SETTINGS)
@given(base=st.sampled_from(sorted(BASES)), gps=_region(), path=st.one_of(st.none(), _path))
def test_random_shapes_give_a_mission_or_a_mission_error(base, gps, path):
    tree = copy.deepcopy(BASES[base])
    tree["gps"] = gps
    if path is not None:
        tree["path"] = path
    _only_mission_or_error(tree)


@settings(max_examples=200, **_SETTINGS)
@given(data=st.data())
def test_mutated_shape_files_give_a_mission_or_a_mission_error(data):
    base = data.draw(st.sampled_from(sorted(BASES)), label="base")
    tree = copy.deepcopy(BASES[base])
    mutate(data, tree, addresses(tree), st.one_of(_junk, _num, _pt2, _region(1)))
    _only_mission_or_error(tree)


@pytest.mark.parametrize(
    "overrides",
    [
        {"path.radius": 1e308},
        {"path": {"shape": "polyline", "points": [[0, 2], [1e308, 2]]}},
        {"gps": {"shape": "box", "lower": [-1e308, -1e308], "upper": [1e308, 1e308]}},
        {"gps": {"shape": "polygon", "vertices": [[-1e308, -1e308], [1e308, -1e308], [0, 1e308]]}},
    ],
)
def test_huge_shapes_are_mission_errors(overrides):
    with pytest.raises(MissionError):
        parse_mission(with_overrides(paper_dict(), overrides), source="m.yaml")


# --------------------------------------------------------------------------- the registry

#: One mapping per YAML name that fits the lawn-mower mission (GPS in the lower left, path in the
#: upper right), and the class it reads as (a lawn mower is a polyline).
REGION_EXAMPLES = {
    "disk": ({"shape": "disk", "center": [-1.4, -1.4], "radius": 1.0}, Disk),
    "box": ({"shape": "box", "lower": [-2.6, -2.6], "upper": [-0.2, -0.2]}, Box),
    "polygon": ({"shape": "polygon", "vertices": [[-2.6, -2.6], [-0.2, -2.6], [-1.0, -0.2]]}, Polygon),
    "halfspace": ({"shape": "halfspace", "normal": [-1.0, -1.0], "offset": 0.5}, HalfSpace),
    "union": ({"shape": "union", "regions": [{"shape": "disk", "center": [-3.6, -0.5], "radius": 1.0},
                                              {"shape": "box", "lower": [-1.8, -1.8], "upper": [-0.2, -0.2]}]}, Union),
}
PATH_EXAMPLES = {
    "circle": ({"shape": "circle", "center": [2.0, 1.5], "radius": 1.0}, Circle),
    "polyline": ({"shape": "polyline", "points": [[0.5, 0.5], [3.0, 0.5], [3.0, 2.5]]}, Polyline),
    "lawnmower": ({"shape": "lawnmower", "over": {"shape": "rectangle", "lower": [0.5, 0.5], "upper": [3.0, 2.0]},
                   "spacing": 0.5}, Polyline),
    "spline": ({"shape": "spline", "waypoints": [[0.5, 0.5], [3.0, 1.0], [2.0, 3.0]]}, Spline),
}


def test_the_registry_round_trips_every_yaml_name():
    assert tuple(REGIONS) == REGION_SHAPES == ("disk", "box", "polygon", "halfspace", "union")
    assert tuple(PATHS) == PATH_SHAPES == ("circle", "polyline", "lawnmower", "spline")
    assert set(REGION_EXAMPLES) == set(REGIONS) and set(PATH_EXAMPLES) == set(PATHS)
    assert PATHS["lawnmower"] is LawnMower
    for key, examples in (("gps", REGION_EXAMPLES), ("path", PATH_EXAMPLES)):
        for name, (mapping, cls) in examples.items():
            data = _data("lawnmower_field")
            data[key] = mapping
            assert type(getattr(_parse(data), key)) is cls, name
    data = _data("lawnmower_field")
    data["gps"] = {"shape": "blob"}
    assert _error(data) == "m.yaml: gps.shape: must be one of disk, box, polygon, halfspace, union, got 'blob'"
    data = _data("lawnmower_field")
    data["path"]["shape"] = "blob"
    assert _error(data) == "m.yaml: path.shape: must be one of circle, polyline, lawnmower, spline, got 'blob'"


class Square(Box):
    """A shape that designer does not ship: a square given by its centre and side."""

    readers = []  # the section readers it was given

    @classmethod
    def from_yaml(cls, section):
        cls.readers.append(section)
        (x, y), half = section.vector("center", 2), section.number("side", positive=True) / 2.0
        return cls((x - half, y - half), (x + half, y + half))


def test_a_shape_registered_here_is_read_from_yaml_without_touching_mission(monkeypatch):
    monkeypatch.setitem(REGIONS, "square", Square)
    data = _data("lawnmower_field")
    data["gps"] = {"shape": "square", "center": [-1.5, -1.5], "side": 2.0}
    m = _parse(data)
    assert type(m.gps) is Square and m.gps == Square((-2.5, -2.5), (-0.5, -0.5))
    wanted = [n for n in vars(SectionReader) if not n.startswith("_")] + ["source"]
    assert wanted and all(hasattr(Square.readers[-1], n) for n in wanted)  # the mission's reader is a SectionReader
    data["gps"]["side"] = -1.0  # its own one-line errors, named by the mission's reader
    assert _error(data) == "m.yaml: gps.side: must be > 0, got -1"
    data["gps"] = {"shape": "union", "regions": [{"shape": "square", "center": [-1.5, -1.5], "side": 2.0}]}
    assert type(_parse(data).gps.regions[0]) is Square
    data["gps"] = {"shape": "blob"}
    assert _error(data).endswith("must be one of disk, box, polygon, halfspace, union, square, got 'blob'")


# --------------------------------------------------------------------------- paths against regions, exactly

SEGMENT_REGIONS = [
    Disk((0.0, 0.0), 1.0),
    Box((-1.0, -0.5), (1.0, 0.5)),
    HalfSpace((1.0, 1.0), 1.0),
    Polygon(((-1.0, -1.0), (1.0, -1.0), (0.0, 0.0), (1.0, 1.0), (-1.0, 1.0))),  # non-convex (a notch)
    Union((Disk((-2.0, 0.0), 0.5), Box((1.0, 1.0), (2.0, 2.0)))),
    Disk((0.0, 0.0, 0.0), 1.0),
    Box((-1.0, -1.0, -1.0), (1.0, 1.0, 0.0)),
    HalfSpace((0.0, 0.0, 1.0), 0.5),
]


@settings(max_examples=150)
@given(st.sampled_from(range(len(SEGMENT_REGIONS))), st.data())
def test_segment_against_region_agrees_with_dense_sampling(k, data):
    region = SEGMENT_REGIONS[k]
    p = region.dim
    a = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=p, max_size=p)))
    b = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=p, max_size=p)))
    meets = bool(segments_meet_region(region, a[None], b[None])[0])
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    sd = region.signed_distance(a + t * (b - a))
    step = np.linalg.norm(b - a) / 20000 + 1e-9  # and rounding at the boundary
    if np.min(sd) < -step:  # sampling sees the segment inside: it meets
        assert meets
    if np.min(sd) > step:  # sampling sees it clear by more than a step: it does not
        assert not meets


def test_a_long_segment_through_the_region_is_caught_where_sampling_missed_it():
    disk = Disk((0.0, 0.0), 1.0)
    a, b = np.array([[-4e7, 0.5]]), np.array([[4e7, 0.5]])
    assert segments_meet_region(disk, a, b)[0]
    samples = a + np.linspace(0, 1, 400_000)[:, None] * (b - a)  # the former check: 400,000 samples
    assert np.min(disk.signed_distance(samples)) > 0.0
    # touching counts as meeting (the path must lie in the open X_u)
    assert segments_meet_region(disk, np.array([[-2.0, 1.0]]), np.array([[2.0, 1.0]]))[0]
    assert segments_meet_region(Box((0, 0), (1, 1)), np.array([[1.0, 2.0]]), np.array([[1.0, 1.0]]))[0]


def test_the_cushion_must_fit_in_every_member_of_nested_unions():
    data = _data("lawnmower_field")
    small = {"shape": "disk", "center": [-3.6, -0.5], "radius": 0.5}  # shallower than the 0.6 m cushion
    data["gps"] = {"shape": "union", "regions": [{"shape": "disk", "center": [-1.4, -1.4], "radius": 1.0}, small]}
    # the default depth 2√V_u = 0.6 m fits a member of depth 0.5 m for V_u < 0.25² = 0.0625 m², r < 0.5/√2 m
    fix = ("; not set in the file, it is derived as 2√V_u from V_u = 0.09 m² (max position error √(2·V_u) = 0.424264 m): "
           "make the GPS region larger (gps) or bounds.V_u smaller (< 0.0625 m², i.e. bounds.max_position_error < 0.353553 m)")
    assert _error(data).endswith("design.cushion_depth: 0.6 m does not fit inside GPS region 1 (gps.regions item 1) "
                                 "(depth available 0.5 m)" + fix)
    data["gps"]["regions"] = [{"shape": "union", "regions": data["gps"]["regions"]}]  # the same leaves, nested
    assert _error(data).endswith("design.cushion_depth: 0.6 m does not fit inside GPS region 1 (counting the members "
                                 "of nested unions in order) (depth available 0.5 m)" + fix)
