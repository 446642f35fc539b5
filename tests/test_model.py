"""Mission loading and validation (designer/mission/model.py) against docs/design.md §1–§3 and the paper's numbers."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from designer.mission.model import Mission, MissionError, load_mission, parse_mission
from factories import PAPER, addresses, mutate, paper_dict, with_overrides


# --------------------------------------------------------------------------- the paper's mission


def test_paper_loads_with_its_raw_numbers():
    m = load_mission(PAPER)
    raw = yaml.safe_load(PAPER.read_text())
    assert m.name == "paper" and m.source == str(PAPER)
    assert m.n == 3 and m.p == 2
    assert m.gps.radius == raw["gps"]["radius"] == 1.0
    assert m.path.radius == raw["path"]["radius"] == 2.0
    # Scalars in the file mean "times the identity" (A = 0.5 I3, k1 = k2 = 3 I3: docs/design.md §1, §2).
    np.testing.assert_array_equal(np.array(m.A), 0.5 * np.eye(3))
    np.testing.assert_array_equal(np.array(m.k1), 3.0 * np.eye(3))
    np.testing.assert_array_equal(np.array(m.k2), 3.0 * np.eye(3))
    assert (m.V_u, m.V_l) == (0.2025, 1e-4)
    assert m.x0 == (0.1, 0.2, 0.0)
    assert m.x_hat0 == pytest.approx((0.2, 0.3, math.pi / 6), abs=1e-15)  # docs/design.md §6
    assert m.design.weights == (0.2, 0.6, 0.2)
    # Default cushion depth 2√V_u (docs/design.md §3) = 2·0.45 = 0.9 m.
    assert m.design.cushion_depth == pytest.approx(0.9, abs=1e-15)
    assert m.warnings == ()


def test_paper_derived_values():
    m = load_mission(PAPER)
    raw = yaml.safe_load(PAPER.read_text())
    # L_f = ‖0.5 I3‖₂ = 0.5 (docs/design.md §1): the spectral norm of a scaled identity is the scale.
    assert m.L_f == pytest.approx(0.5, abs=1e-15)
    # ḡ = ‖(0.06, 0.06, 0.06)‖ = 0.06·√3 for g uniform in [0, 0.06]^3 (docs/design.md §1), NOT 0.06.
    gbar = math.sqrt(sum(raw["disturbance"]["high"] ** 2 for _ in range(3)))
    assert gbar == pytest.approx(0.06 * math.sqrt(3), rel=1e-15)
    assert m.disturbance.gbar == pytest.approx(gbar, rel=1e-14)
    assert (m.disturbance.low, m.disturbance.high) == (0.0, 0.06)
    # V0 = ½‖x(0) − x̂(0)‖² with x(0) = [0.1, 0.2, 0], x̂(0) = [0.2, 0.3, π/6] (docs/design.md §3: 0.147).
    x, xh = raw["initial"]["x"], raw["initial"]["x_hat"]
    V0 = 0.5 * sum((a - b) ** 2 for a, b in zip(x, xh))
    assert V0 == pytest.approx(0.5 * (0.01 + 0.01 + (math.pi / 6) ** 2), rel=1e-12)
    assert round(V0, 3) == 0.147
    assert m.V0 == pytest.approx(V0, rel=1e-14)
    assert m.V0 < m.V_u


# --------------------------------------------------------------------------- bad files

PAPER_TEXT = PAPER.read_text()


def _replace(old: str, new: str):
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)

    return edit


def _overrides(**kw):
    def edit(text: str) -> str:
        data = with_overrides(yaml.safe_load(text), {k.replace("__", "."): v for k, v in kw.items()})
        return yaml.safe_dump(data, allow_unicode=True)

    return edit


def _text(content: str):
    return lambda text: content


# (id, edit of the paper file's text, field the message must name (None: file-level), phrase)
BAD = [
    ("unknown-top", _replace("name: paper\n", "name: paper\ncolour: red\n"), None, "unknown key 'colour' (valid keys"),
    ("unknown-nested", _replace("  radius: 1.0\n", "  radius: 1.0\n  colour: red\n"), "gps", "unknown key 'colour' (valid keys"),
    ("string-for-number", _replace("  radius: 1.0\n", "  radius: one\n"), "gps.radius", "must be a number"),
    ("quoted-number", _replace("  radius: 1.0\n", "  radius: '1.0'\n"), "gps.radius", "must be a number"),
    ("list-for-number", _replace("v_max: 10.0", "v_max: [10.0]"), "design.v_max", "must be a number"),
    ("bool-for-number", _replace("v_max: 10.0", "v_max: true"), "design.v_max", "must be a number"),
    ("number-for-list", _replace("x: [0.1, 0.2, 0.0]", "x: 0.1"), "initial.x", "must be a list"),
    ("string-in-list", _replace("x: [0.1, 0.2, 0.0]", "x: [0.1, a, 0.0]"), "initial.x", "must be a number"),
    ("nan", _replace("  radius: 1.0\n", "  radius: .nan\n"), "gps.radius", "must be finite"),
    ("inf", _replace("v_max: 10.0", "v_max: .inf"), "design.v_max", "must be finite"),
    ("minus-inf", _replace("V_u: 0.2025", "V_u: -.inf"), "bounds.V_u", "must be finite"),
    # YAML reads a long digit string as a Python int too large for a float: still a MissionError.
    ("huge-integer", _replace("  radius: 1.0\n", "  radius: 1" + "0" * 400 + "\n"), "gps.radius", "must be"),
    ("huge-integer-in-list", _replace("x: [0.1, 0.2, 0.0]", "x: [0.1, -1" + "0" * 400 + ", 0.0]"), "initial.x", "must be"),
    ("nan-in-list", _replace("x: [0.1, 0.2, 0.0]", "x: [0.1, .nan, 0.0]"), "initial.x", "must be finite"),
    ("radius-zero", _replace("  radius: 1.0\n", "  radius: 0\n"), "gps.radius", "must be > 0"),
    ("radius-negative", _replace("  radius: 1.0\n", "  radius: -1\n"), "gps.radius", "must be > 0"),
    ("path-radius-negative", _replace("  radius: 2.0\n", "  radius: -2.0\n"), "path.radius", "must be > 0"),
    ("V_u-zero", _replace("V_u: 0.2025", "V_u: 0.0"), "bounds.V_u", "must be > 0"),
    ("V_u-negative", _replace("V_u: 0.2025", "V_u: -0.2"), "bounds.V_u", "must be > 0"),
    ("v_max-zero", _replace("v_max: 10.0", "v_max: 0"), "design.v_max", "must be > 0"),
    ("v_max-negative", _replace("v_max: 10.0", "v_max: -3"), "design.v_max", "must be > 0"),
    ("rate-zero", _replace("rate: 20.0", "rate: 0"), "sensor.rate", "must be > 0"),
    ("rate-negative", _replace("rate: 20.0", "rate: -20"), "sensor.rate", "must be > 0"),
    ("dt-zero", _replace("dt: 0.001", "dt: 0"), "simulation.dt", "must be > 0"),
    ("dt-negative", _replace("dt: 0.001", "dt: -0.001"), "simulation.dt", "must be > 0"),
    # λ_a = 2 min(λ_min(k1) − L_f, λ_min(k2)) = 2 (0.4 − 0.5) < 0 (docs/design.md §2): rejected.
    ("k1-too-small", _replace("k1: 3.0", "k1: 0.4"), "gains.k1", "must exceed L_f"),
    ("k1-equal-L_f", _replace("k1: 3.0", "k1: 0.5"), "gains.k1", "must exceed L_f"),
    ("V_l-above-V_u", _replace("V_l: 1.0e-4", "V_l: 0.3"), "bounds.V_l", "must be < V_u"),
    ("V_l-equal-V_u", _replace("V_l: 1.0e-4", "V_l: 0.2025"), "bounds.V_l", "must be < V_u"),
    ("path-inside-gps", _replace("  radius: 2.0\n", "  radius: 0.5\n"), "path", "enters the GPS region"),
    ("path-on-gps-boundary", _replace("  radius: 2.0\n", "  radius: 1.0\n"), "path", "enters the GPS region"),
    ("x-outside-gps", _replace("x: [0.1, 0.2, 0.0]", "x: [1.5, 0.2, 0.0]"), "initial.x", "outside the GPS region"),
    ("x_hat-outside-gps", _replace("x_hat: [0.2, 0.3,", "x_hat: [0.2, -1.3,"), "initial.x_hat", "outside the GPS region"),
    ("weights-sum", _replace("weights: [0.2, 0.6, 0.2]", "weights: [0.3, 0.6, 0.2]"), "design.weights", "must sum to 1"),
    ("weight-above-1", _replace("weights: [0.2, 0.6, 0.2]", "weights: [1.2, -0.1, -0.1]"), "design.weights", "(0, 1)"),
    ("weight-zero", _replace("weights: [0.2, 0.6, 0.2]", "weights: [0.0, 0.8, 0.2]"), "design.weights", "(0, 1)"),
    ("weights-length", _replace("weights: [0.2, 0.6, 0.2]", "weights: [0.5, 0.5]"), "design.weights", "must have 3 numbers"),
    ("python-tag", _replace("  radius: 1.0\n", '  radius: !!python/object/apply:os.system ["echo hi"]\n'), None, "not allowed"),
    ("not-yaml-bracket", _text("a: [1, 2\n"), None, "not valid YAML"),
    ("not-yaml-tab", _text("gps:\n\tradius: 1.0\n"), None, "not valid YAML"),
    ("list-not-mapping", _text("- 1\n- 2\n"), None, "must be a mapping"),
    ("scalar-not-mapping", _text("just a string\n"), None, "must be a mapping"),
    ("section-not-mapping", _overrides(gps=[1.0, 2.0]), "gps", "must be a mapping"),
    ("missing-section", _overrides(gains=...), "gains", "is required"),
    ("missing-field", _overrides(design__v_max=...), "design.v_max", "is required"),
    ("matrix-wrong-size", _overrides(gains__k2=[[3.0, 0.0], [0.0, 3.0]]), "gains.k2", "must be 3×3"),
    ("matrix-ragged", _overrides(gains__k2=[[3.0, 0.0, 0.0], [0.0, 3.0], [0.0, 0.0, 3.0]]), "gains.k2", "must be 3×3"),
    ("diagonal-wrong-size", _overrides(dynamics__A=[0.5, 0.5]), "dynamics.A", "must have 3 numbers"),
    ("x_hat-wrong-size", _overrides(initial__x_hat=[0.2, 0.3]), "initial.x_hat", "must have 3 numbers"),
    ("high-below-low", _replace("  low: 0.0\n  high: 0.06", "  low: 0.1\n  high: 0.05"), "disturbance.high", "must be ≥ low"),
    # cushion depth must be ≥ 2√V_u = 0.9 m (docs/design.md §3).
    ("cushion-too-shallow", _replace("# cushion_depth: 0.9", "cushion_depth: 0.5"), "design.cushion_depth", "2√V_u"),
    ("cushion-too-deep", _replace("# cushion_depth: 0.9", "cushion_depth: 1.5"), "design.cushion_depth", "does not fit"),
    ("cushion-too-deep-says-its-fix", _replace("# cushion_depth: 0.9", "cushion_depth: 1.5"), "design.cushion_depth",
     "1.5 m does not fit inside the GPS region (depth available 1 m): set it below 1 m or make the GPS region larger"),
    # the default 2√V_u = 2√2 m does not fit a 1 m disk: it fits for V_u < (1/2)² = 0.25 m², r < 1/√2 = 0.707107 m
    ("cushion-derived-too-deep", _replace("V_u: 0.2025", "V_u: 2.0"), "design.cushion_depth",
     "2.82843 m does not fit inside the GPS region (depth available 1 m); not set in the file, it is derived as "
     "2√V_u from V_u = 2 m² (max position error √(2·V_u) = 2 m): make the GPS region larger (gps) or bounds.V_u "
     "smaller (< 0.25 m², i.e. bounds.max_position_error < 0.707107 m)"),
    ("V0-above-V_u", _replace("V_u: 0.2025", "V_u: 0.1"), "initial.x_hat", "must be < bounds.V_u"),
    ("V0-above-V_u-says-its-cause", _replace("V_u: 0.2025", "V_u: 0.1"), "initial.x_hat",
     "derived from initial.x and initial.x_hat, must be < bounds.V_u = 0.1 m²: start x_hat closer to x, or raise bounds.V_u"),
    # bounds.max_position_error r stands for V_u = r²/2
    ("error-and-V_u", _overrides(bounds__max_position_error=0.5), "bounds.max_position_error",
     "give bounds.V_u or bounds.max_position_error, not both"),
    ("error-not-positive", _overrides(bounds__V_u=..., bounds__max_position_error=-0.5), "bounds.max_position_error", "must be > 0"),
    ("error-below-V_l", _overrides(bounds__V_u=..., bounds__max_position_error=0.01), "bounds.V_l",
     "must be < V_u = max_position_error²/2 = 5e-05, got 0.0001"),
    ("neither-V_u-nor-error", _overrides(bounds__V_u=...), "bounds.V_u", "is required (or give bounds.max_position_error, m"),
    ("bad-choice", _replace("kind: optimised", "kind: clever"), "design.kind", "must be one of"),
    # map: the GP's hyperparameter search (bounds), fixed hyperparameters and the noisy-input model's input noise
    ("bounds-pair-short", _overrides(map__bounds={"noise": [0.1]}), "map.bounds.noise", "must be [lo, hi] with 0 < lo < hi, got [0.1]"),
    ("bounds-pair-long", _overrides(map__bounds={"amplitude": [0.1, 1.0, 2.0]}), "map.bounds.amplitude", "must be [lo, hi]"),
    ("bounds-lo-above-hi", _overrides(map__bounds={"noise": [0.1, 0.01]}), "map.bounds.noise", "must be [lo, hi] with 0 < lo < hi, got [0.1, 0.01]"),
    ("bounds-lo-equal-hi", _overrides(map__bounds={"length_scale": [0.5, 0.5]}), "map.bounds.length_scale", "0 < lo < hi"),
    ("bounds-lo-zero", _overrides(map__bounds={"length_scale": [0.0, 1.0]}), "map.bounds.length_scale", "0 < lo < hi, got [0, 1]"),
    ("bounds-lo-negative", _overrides(map__bounds={"amplitude": [-1.0, 1.0]}), "map.bounds.amplitude", "0 < lo < hi"),
    ("bounds-not-number", _overrides(map__bounds={"noise": [0.01, "big"]}), "map.bounds.noise", "item 1: must be a number"),
    ("bounds-not-list", _overrides(map__bounds={"noise": 0.1}), "map.bounds.noise", "must be a list"),
    ("bounds-nan", _replace("  grid: 50\n", "  grid: 50\n  bounds: {noise: [.nan, 1.0]}\n"), "map.bounds.noise", "must be finite"),
    ("bounds-unknown-key", _overrides(map__bounds={"lengthscale": [0.5, 0.8]}), "map.bounds", "unknown key 'lengthscale' — did you mean 'length_scale'?"),
    ("bounds-not-mapping", _overrides(map__bounds=[0.5, 0.8]), "map.bounds", "must be a mapping"),
    ("hyperparameters-missing-key", _overrides(map__hyperparameters={"amplitude": 2.0, "length_scale": 1.0}), "map.hyperparameters.noise", "is required"),
    ("hyperparameters-zero", _overrides(map__hyperparameters={"amplitude": 2.0, "length_scale": 0.0, "noise": 0.05}), "map.hyperparameters.length_scale", "must be > 0"),
    ("hyperparameters-negative", _overrides(map__hyperparameters={"amplitude": -2.0, "length_scale": 1.0, "noise": 0.05}), "map.hyperparameters.amplitude", "must be > 0"),
    ("hyperparameters-noise-zero", _overrides(map__hyperparameters={"amplitude": 2.0, "length_scale": 1.0, "noise": 0}), "map.hyperparameters.noise", "must be > 0"),
    ("hyperparameters-unknown-key", _overrides(map__hyperparameters={"amplitude": 2.0, "length_scale": 1.0, "noise": 0.05, "mean": 1.0}), "map.hyperparameters", "unknown key 'mean' (valid keys"),
    ("hyperparameters-with-bounds", _overrides(map__hyperparameters={"amplitude": 2.0, "length_scale": 1.0, "noise": 0.05}, map__bounds={"noise": [0.01, 0.1]}),
     "map.hyperparameters", "cannot be combined with map.bounds"),
    ("input-noise-choice", _overrides(map__input_noise="estimated"), "map.input_noise", "must be one of observed, corrected, design, got 'estimated'"),
    ("units-not-string", _overrides(field__units=3), "field.units", "must be a string"),
]


@pytest.mark.parametrize("edit, field, phrase", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_mission_file(tmp_path, edit, field, phrase):
    path = tmp_path / "bad.yaml"
    path.write_text(edit(PAPER_TEXT))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    message = str(info.value)
    assert "\n" not in message, "a one-line message"
    assert message.startswith(f"{path}: "), message
    if field is None:
        assert phrase in message, message
    else:
        # "<file>: <field>: <what is wrong>" (designer/mission/model.py module docstring)
        assert message.startswith(f"{path}: {field}: "), message
        assert phrase in message[len(f"{path}: {field}: "):], message


def test_unknown_key_lists_the_valid_keys(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(PAPER_TEXT.replace("  radius: 1.0\n", "  radius: 1.0\n  colour: red\n", 1))
    message = str(pytest.raises(MissionError, load_mission, path).value)
    assert "center" in message and "radius" in message and "shape" in message
    path.write_text(PAPER_TEXT.replace("name: paper\n", "name: paper\ncolour: red\n"))
    message = str(pytest.raises(MissionError, load_mission, path).value)
    for section in ("bounds", "design", "disturbance", "dynamics", "field", "gains", "gps", "initial", "path"):
        assert section in message


# --------------------------------------------------------------------------- robustness (hypothesis)


ADDRESSES = addresses(paper_dict())

_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    # YAML reads a long digit string as an int, which may be too large for a float
    st.integers(min_value=10**300, max_value=10**400).flatmap(lambda v: st.sampled_from([v, -v])),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e308, -1e308, 1e-308, 5e-324, 10**20, 10**400, -(10**400), float("nan"), 3.0, 0.5, 1e-4]),
    st.text(max_size=8),
)
_values = st.recursive(
    _leaf,
    lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(st.text(max_size=5), children, max_size=3)
    ),
    max_leaves=10,
)


# No shrinking phase: shrinking a 400-digit integer costs tens of seconds; the failing example is printed as drawn.
@settings(
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
)
@given(data=st.data())
def test_random_mutations_raise_only_mission_error(data):
    tree = paper_dict()
    mutate(data, tree, ADDRESSES, _values)
    try:
        result = parse_mission(tree, source="fuzz.yaml")
    except MissionError as exc:
        assert str(exc).startswith("fuzz.yaml: ")
    else:
        assert isinstance(result, Mission)




# --------------------------------------------------------------------------- changing a mission


def test_replace_is_the_mission_of_the_changed_file():
    m = parse_mission(paper_dict(), source="x.yaml", name="paper")
    assert m.replace("design.v_max", 3) == parse_mission(with_overrides(paper_dict(), {"design.v_max": 3}), source="x.yaml", name="paper")
    assert m.replace("map.input_noise", "design").map.input_noise == "design"  # a section the file did not have
    with pytest.raises(MissionError) as info:
        m.replace("name.first", 1)
    assert str(info.value) == "x.yaml: name: is not a section, cannot set name.first"
    with pytest.raises(MissionError) as info:
        m.replace("design..v_max", 1)
    assert str(info.value) == "x.yaml: 'design..v_max': not a dotted mission-file key such as 'design.v_max'"


def test_replace_leaves_the_original_mission_unchanged():
    # Issue 27: replace works on a deep copy of the file; the mission it was called on keeps its
    # file, nested sections included, and a second replace starts from the original again.
    m = parse_mission(paper_dict(), source="x.yaml", name="paper")
    before = copy.deepcopy(m.raw)
    changed = m.replace("design.v_max", 3.0)
    assert changed.design.v_max == 3.0 and changed.raw["design"]["v_max"] == 3.0
    m.replace("gps.center", [0.5, 0.5])
    assert m.raw == before and m.raw["design"]["v_max"] == 10.0 and m.raw["gps"]["center"] == [0.0, 0.0]
    assert m.design.v_max == 10.0
    assert m.replace("design.a_max", 5.0).design.v_max == 10.0  # not the 3.0 set on the copy
    assert m == parse_mission(paper_dict(), source="x.yaml", name="paper")


def test_the_survey_plane_of_a_3d_mission_is_checked():
    from designer.mapping.fieldmap import ProjectedPath

    m = load_mission(PAPER.parent / "underwater_thermal.yaml")
    flat = m.on_survey_plane(-2.0, ProjectedPath(m.path))
    assert flat.field == m.field.slice(2, -2.0) and flat.path.dim == 2 and flat.gps == m.gps
    assert flat.raw is None  # not a mission file: nothing to replace in
    with pytest.raises(MissionError):
        flat.replace("design.v_max", 3.0)
    with pytest.raises(ValueError, match="takes its path projected to x–y, got a 3-D path"):
        m.on_survey_plane(-2.0, m.path)
    paper = load_mission(PAPER)
    with pytest.raises(ValueError, match="for a 2-D mission"):
        paper.on_survey_plane(0.0, paper.path)


@pytest.mark.parametrize("error", [0.636396, 0.6, 0.7, 0.55])  # V(0) = 0.147 < V_u < 0.25 (the cushion): 0.5424 < r < 0.7071 m
def test_max_position_error_stands_for_V_u_exactly(error):
    data = paper_dict()
    del data["bounds"]["V_u"]
    data["bounds"]["max_position_error"] = error
    m = parse_mission(data, source="m.yaml", name="m")
    # V = ½‖e1‖² + ½‖e2‖² ≥ ½‖e1‖² (docs/design.md §1): ‖e1‖ ≤ r exactly when V ≤ r²/2
    assert m.V_u == error * error / 2
    assert m.max_position_error == pytest.approx(error, rel=1e-15)
    data["bounds"] = {"V_u": error * error / 2, "V_l": data["bounds"]["V_l"]}
    assert parse_mission(data, source="m.yaml", name="m") == m


def test_max_position_error_of_the_paper():
    # √(2 · 0.2025) = √0.405 = 0.63639610306789... m
    assert load_mission(PAPER).max_position_error == pytest.approx(0.6363961030678927, rel=1e-15)
