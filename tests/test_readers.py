"""One reader per section of a mission file (designer/mission/readers.py): what each reads, its defaults,
and its one-line refusals, checked against numbers worked out independently here."""

from __future__ import annotations

import pytest
import yaml

from designer.mission.errors import MissionError
from designer.geometry import Box, Disk, Union
from designer.mapping.gp import HyperparameterBounds, Hyperparameters
from designer.mission.model import load_mission, parse_mission
from designer.mission.readers import (
    read_design, read_disturbance, read_dwell, read_field, read_gains, read_initial, read_simulation,
)
from designer.mission.section import Section
from factories import PAPER, paper_dict, with_overrides


def _refusal(read) -> str:
    with pytest.raises(MissionError) as info:
        read()
    return str(info.value)


def _section(data: dict, key: str) -> Section:
    return Section(data, key, "x.yaml")


def test_field_reads_sources_with_a_default_domain_and_stripped_units():
    field = read_field(_section({"sources": [[1, 2, 3]], "gamma": 0.5, "units": " K "}, "field"), 2)
    assert field.sources == ((1.0, 2.0, 3.0),) and field.gamma == 0.5 and field.units == "K"
    assert field.domain == ((-5.0, 5.0), (-5.0, 5.0))
    assert _refusal(lambda: read_field(_section({"sources": [[1, 2, 3]], "gamma": 1}, "field"), 3)) == (
        "x.yaml: field.sources: item 0: must be [x, y, z, intensity] for a 3-D mission, got [1, 2, 3]")
    bad = {"sources": [[0, 0, 1]], "gamma": 1, "domain": [[0, 1], [2, 2]]}
    assert _refusal(lambda: read_field(_section(bad, "field"), 2)) == "x.yaml: field.domain: y: min must be < max, got [2, 2]"


def test_initial_state_fixes_n_and_starts_in_the_gps_region():
    disk = Disk((0.0, 0.0), 1.0)
    assert read_initial(_section({"x": [0.1, 0, 7], "x_hat": [0, 0.2, 0]}, "initial"), disk) == ((0.1, 0.0, 7.0), (0.0, 0.2, 0.0))
    assert _refusal(lambda: read_initial(_section({"x": [0, 0, 0], "x_hat": [0, 0]}, "initial"), disk)) == (
        "x.yaml: initial.x_hat: must have 3 numbers, got 2")
    assert _refusal(lambda: read_initial(_section({"x": [0, 0], "x_hat": [2, 0]}, "initial"), disk)) == (
        "x.yaml: initial.x_hat: position [2.0, 0.0] lies outside the GPS region; the agent starts in X_a")


def test_gains_need_lambda_min_of_k1_above_the_norm_of_A():
    A = ((0.0, 2.0), (0.0, 0.0))  # ‖A‖₂ = 2 (singular values 2 and 0); its eigenvalues are both 0
    assert read_gains(_section({"k1": 2.5, "k2": 1}, "gains"), A) == (((2.5, 0.0), (0.0, 2.5)), ((1.0, 0.0), (0.0, 1.0)))
    assert _refusal(lambda: read_gains(_section({"k1": 1.5, "k2": 1}, "gains"), A)) == (
        "x.yaml: gains.k1: λ_min(k1) = 1.5 must exceed L_f = ‖A‖₂ = 2 so that λ_a > 0")
    # k1's eigenvalues are 3, 3, but its symmetric part [[3, 5], [5, 3]] has λ_min = 3 − 5 = −2.
    assert _refusal(lambda: read_gains(_section({"k1": [[3, 10], [0, 3]], "k2": 1}, "gains"), A)) == (
        "x.yaml: gains.k1: λ_min(k1) = -2 must exceed L_f = ‖A‖₂ = 2 so that λ_a > 0")
    assert _refusal(lambda: read_gains(_section({"k1": 3, "k2": [1, -0.5]}, "gains"), A)) == (
        "x.yaml: gains.k2: must be positive definite, got λ_min = -0.5")


def test_disturbance_bound_is_derived_from_the_box():
    # g uniform in [−0.1, 0.05]⁴: ‖g‖ ≤ √4 · 0.1 = 0.2.
    disturbance, warnings = read_disturbance(_section({"low": -0.1, "high": 0.05}, "disturbance"), 4)
    assert (disturbance.low, disturbance.high, warnings) == (-0.1, 0.05, ())
    assert disturbance.gbar == pytest.approx(0.2, rel=1e-15)
    assert _refusal(lambda: read_disturbance(_section({"low": 1, "high": 0}, "disturbance"), 2)) == (
        "x.yaml: disturbance.high: must be ≥ low = 1, got 0")


def test_gbar_below_the_derived_bound_is_accepted_with_a_warning(tmp_path):
    p = tmp_path / "low_gbar.yaml"
    p.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"disturbance.gbar": 0.06})))
    m = load_mission(p)
    assert m.disturbance.gbar == 0.06  # the user's value is used ...
    assert len(m.warnings) == 1  # ... but flagged: 0.06 < 0.06·√3 (docs/design.md §1)
    assert m.warnings[0].startswith(f"{p}: disturbance.gbar:")
    assert "below" in m.warnings[0]


def test_gbar_above_the_derived_bound_is_used_without_warning():
    data = with_overrides(paper_dict(), {"disturbance.gbar": 0.2})
    m = parse_mission(data)
    assert m.disturbance.gbar == 0.2 and m.warnings == ()


def test_map_search_settings_land_in_map_settings(tmp_path):
    # Defaults: the bounds of designer.mapping.gp, hyperparameters fitted, the observer's input noise.
    default = load_mission(PAPER).map
    assert default.bounds == HyperparameterBounds()
    assert default.hyperparameters is None and default.input_noise == "observed"
    # Bounds given for some hyperparameters; the others keep the defaults.
    path = tmp_path / "bounded.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {
        "map.bounds": {"length_scale": [0.5, 0.8], "noise": [1e-3, 0.2]}, "map.input_noise": "design",
    })))
    m = load_mission(path).map
    assert m.bounds == HyperparameterBounds(amplitude=HyperparameterBounds().amplitude, length_scale=(0.5, 0.8), noise=(1e-3, 0.2))
    assert m.hyperparameters is None and m.input_noise == "design"
    assert (m.restarts, m.mean, m.grid, m.band) == (3, "zero", 50, 0.5)
    # Fixed hyperparameters (integers are read as numbers); restarts set beside them is fine.
    path = tmp_path / "fixed.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {
        "map.hyperparameters": {"amplitude": 2, "length_scale": 1.25, "noise": 0.05}, "map.restarts": 7,
    })))
    m = load_mission(path).map
    assert m.hyperparameters == Hyperparameters(amplitude=2.0, length_scale=1.25, noise=0.05)
    assert isinstance(m.hyperparameters.amplitude, float)
    assert m.restarts == 7 and m.bounds == HyperparameterBounds() and m.input_noise == "observed"
    # An empty or null map.bounds is the default search.
    assert parse_mission(with_overrides(paper_dict(), {"map.bounds": {}})).map.bounds == HyperparameterBounds()
    assert parse_mission(with_overrides(paper_dict(), {"map.bounds": None})).map.bounds == HyperparameterBounds()


def test_design_defaults_and_the_cushion_depth_in_every_member():
    gps = Union((Disk((0.0, 0.0), 1.0), Box((3.0, 0.0), (3.5, 3.0))))  # inradii 1 and 0.25
    d = read_design(_section({"v_max": 2.0, "cushion_depth": 0.2}, "design"), gps, 0.0025)
    assert (d.kind, d.weights, d.exit_level, d.objective, d.certificate, d.certified) == (
        "optimised", (0.2, 0.6, 0.2), "fixed", "time", "tracked", True)
    assert read_design(_section({"v_max": 2.0, "kind": "heuristic"}, "design"), gps, 0.0025).certified is False
    # The default depth is 2√V_u = 2·0.05 = 0.1 m.
    assert read_design(_section({"v_max": 2.0}, "design"), gps, 0.0025).cushion_depth == pytest.approx(0.1, rel=1e-15)
    assert _refusal(lambda: read_design(_section({"v_max": 2.0, "cushion_depth": 0.3}, "design"), gps, 0.0025)) == (
        "x.yaml: design.cushion_depth: 0.3 m does not fit inside GPS region 1 (gps.regions item 1) (depth available 0.25 m): "
        "set it below 0.25 m or make the GPS region larger (gps)")
    assert _refusal(lambda: read_design(_section({"v_max": 2.0, "weights": [0.2, 0.2, 0.2]}, "design"), gps, 0.0025)) == (
        "x.yaml: design.weights: must sum to 1, got 0.6")


def test_simulation_step_must_suit_the_closed_loop():
    A, k1, k2 = ((0.5,),), ((3.0,),), ((40.0,),)  # rates ‖A − k1‖ = 2.5, ‖k2‖ = 40, ‖A‖ = 0.5: the fastest is 40
    sim = read_simulation(_section({"dt": 0.01, "control_rate": 50}, "simulation"), A, k1, k2)
    assert (sim.dt, sim.seed, sim.settle, sim.substeps, sim.loop) == (0.01, 0, 0.5, 2, "digital")
    assert _refusal(lambda: read_simulation(_section({"dt": 0.1}, "simulation"), A, k1, k2)) == (
        "x.yaml: simulation.dt: 0.1 s is too long a step for the closed loop's fastest rate 40 1/s "
        f"(‖A − k1‖₂, ‖k2‖₂, ‖A‖₂): the simulation would diverge; use at most {2.5 / 40:.3g} s")
    assert _refusal(lambda: read_simulation(_section({"dt": 0.01, "control_rate": 30}, "simulation"), A, k1, k2)) == (
        "x.yaml: simulation.control_rate: the control period 1/control_rate = 0.0333333 s must be a whole multiple of "
        "simulation.dt = 0.01 s (got 3.33333 steps); set control_rate to 1/(k·dt)")


def test_dwell_bound_defaults_to_sharp():
    assert read_dwell(_section({}, "dwell")) == "sharp" and read_dwell(_section({"bound": "paper"}, "dwell")) == "paper"


def test_vehicle_is_optional_and_read_with_its_refusals():
    from designer.mission.settings import Vehicle

    assert parse_mission(paper_dict()).vehicle is None
    assert parse_mission(with_overrides(paper_dict(), {"vehicle": None})).vehicle is None
    lagged = {"vehicle": {"velocity_lag": 0.05, "a_max": 120}}
    assert parse_mission(with_overrides(paper_dict(), lagged)).vehicle == Vehicle(0.05, 120.0)
    refuse = lambda over: _refusal(lambda: parse_mission(with_overrides(paper_dict(), over), source="x.yaml"))  # noqa: E731
    assert refuse({"vehicle": {"velocity_lag": 0.05}}) == "x.yaml: vehicle.a_max: is required"
    assert refuse({"vehicle": {"a_max": 3}}) == "x.yaml: vehicle.velocity_lag: is required"
    assert refuse({"vehicle": {"velocity_lag": 0, "a_max": 3}}) == "x.yaml: vehicle.velocity_lag: must be > 0, got 0"
    assert refuse({"vehicle": {"velocity_lag": 0.05, "a_max": "fast"}}).startswith("x.yaml: vehicle.a_max: must be a number")
    assert refuse({"vehicle": [0.05, 3]}) == "x.yaml: vehicle: must be a mapping, got a list"
    assert refuse({"vehicle": {"velocity_lag": 0.05, "a_max": 3, "tau": 1}}).startswith(
        "x.yaml: vehicle: unknown key 'tau'")
    assert refuse({"vehicle": {"velocity_lag": 1e-4, "a_max": 3}}) == (
        "x.yaml: vehicle.velocity_lag: 0.0001 s is too short a lag for simulation.dt = 0.001 s (RK4 would diverge): "
        "use at least 0.0004 s or a shorter step")
    assert refuse({**lagged, "simulation.loop": "continuous"}) == (
        "x.yaml: vehicle: needs simulation.loop: digital (the lagged vehicle's certificate is of the sampled loop), "
        "got continuous")


def test_disturbance_process_is_white_unless_named_and_reads_its_parameters():
    base = {"low": 0.0, "high": 0.06}
    plain = read_disturbance(_section({**base, "correlation_time": 2}, "disturbance"), 3)[0]
    assert (plain.process.kind, plain.process.correlation_time, plain.process_named) == ("white", 2.0, False)
    ou = read_disturbance(_section({**base, "process": "ou", "correlation_time": 0.5}, "disturbance"), 3)[0].process
    assert (ou.kind, ou.correlation_time, ou.switch_rate) == ("ou", 0.5, 1.0)
    assert read_disturbance(_section({**base, "process": "white"}, "disturbance"), 3)[0].process_named
    mix = {**base, "process": "mixture", "weights": {"constant": 0.5, "piecewise": 0.5}, "switch_rate": 3}
    got = read_disturbance(_section(mix, "disturbance"), 3)[0].process
    assert got.weights == (("constant", 0.5), ("piecewise", 0.5)) and got.switch_rate == 3.0


@pytest.mark.parametrize("extra, message", [
    ({"process": "pink"}, "disturbance.process: must be one of"),
    ({"process": "ou", "correlation_time": 0}, "disturbance.correlation_time: must be > 0, got 0"),
    ({"process": "ou", "correlation_time": float("nan")}, "disturbance.correlation_time: must be finite, got nan"),
    ({"process": "piecewise", "switch_rate": 1e9}, "disturbance.switch_rate: "),
    ({"process": "mixture", "weights": [0.5, 0.5]}, "disturbance.weights: must be a mapping of processes"),
    ({"process": "mixture", "weights": {"pink": 1.0}}, "disturbance.weights: unknown process 'pink'; valid: white"),
    ({"process": "mixture", "weights": {"ou": True}}, "disturbance.weights: ou: must be a number"),
    ({"process": "mixture", "weights": {"ou": 0.5}}, "disturbance.weights: must be ≥ 0 and sum to 1, got [0.5]"),
])
def test_a_wrong_disturbance_process_is_refused_in_one_line(extra, message):
    refusal = _refusal(lambda: read_disturbance(_section({"low": 0.0, "high": 0.06, **extra}, "disturbance"), 3))
    assert refusal.startswith(f"x.yaml: {message}") and "\n" not in refusal


def test_design_junctions_default_to_rest_and_refuse_hostile_values():
    gps = Disk((0.0, 0.0), 1.0)
    read = lambda extra: read_design(_section({"v_max": 2.0, **extra}, "design"), gps, 0.0025)  # noqa: E731
    assert read({}).junctions == "rest"
    assert read({"junctions": "free"}).junctions == "free"
    assert read({"junctions": None}).junctions == "rest"  # null is the default, as for every key
    for bad, shown in (("Free", "'Free'"), ("stop", "'stop'"), (1, "1"), (True, "True"), ([], "[]"), ("", "''")):
        message = _refusal(lambda: read({"junctions": bad}))
        assert message.startswith("x.yaml: design.junctions: must be one of rest, free, got "), message
        assert shown in message and "\n" not in message
    assert _refusal(lambda: read({"junctions": "free", "u_max": 3.0})) == (
        "x.yaml: design.junctions: free junctions do not take u_max yet (its rows are written for rest-to-rest "
        "segments): remove design.u_max or set junctions: rest")
    assert _refusal(lambda: read({"junctoins": "free"})) == "x.yaml: design: unknown key 'junctoins' — did you mean 'junctions'?"


def test_map_prior_is_optional_and_read_with_its_refusals():
    from designer.mapping.hyperparameters import Prior

    good = {"length_scale": 1.5, "signal_variance": 4, "noise_variance": 0.0025}
    assert parse_mission(paper_dict()).map.prior is None
    assert parse_mission(with_overrides(paper_dict(), {"map.prior": None})).map.prior is None
    assert parse_mission(with_overrides(paper_dict(), {"map.prior": good})).map.prior == Prior(1.5, 4.0, 0.0025)
    refuse = lambda over: _refusal(lambda: parse_mission(with_overrides(paper_dict(), over), source="problems/x.yaml"))  # noqa: E731
    assert refuse({"map.prior": {**good, "length_scale": -1}}) == "problems/x.yaml: map.prior.length_scale: must be > 0, got -1"
    assert refuse({"map.prior": {**good, "noise_variance": 0}}) == "problems/x.yaml: map.prior.noise_variance: must be > 0, got 0"
    assert refuse({"map.prior": {"length_scale": 1.5, "signal_variance": 4}}) == (
        "problems/x.yaml: map.prior.noise_variance: is required")
    assert refuse({"map.prior": [1.5, 4, 0.01]}) == "problems/x.yaml: map.prior: must be a mapping, got a list"
    assert refuse({"map.prior": {**good, "signal_variance": "big"}}).startswith(
        "problems/x.yaml: map.prior.signal_variance: must be a number")
    assert refuse({"map.prior": {**good, "signal_variance": 1e20}}) == (
        "problems/x.yaml: map.prior.signal_variance: must lie in [1e-12, 1e+12] (designer's limits), got 1e+20")
    assert refuse({"map.prior": {**good, "length_scale": float("nan")}}) == (
        "problems/x.yaml: map.prior.length_scale: must be finite, got nan")
    typo = {k: v for k, v in good.items() if k != "noise_variance"} | {"noise_varience": 0.01}
    assert refuse({"map.prior": typo}) == "problems/x.yaml: map.prior: unknown key 'noise_varience' — did you mean 'noise_variance'?"
    assert refuse({"map.prior": {**good, "ard": True}}).startswith("problems/x.yaml: map.prior: unknown key 'ard' (valid keys:")


#: A map objective the paper's mission accepts: the objective, its budget and the prior it is judged with.
MAP_OBJECTIVE = {"design.objective": "map", "design.map_objective": {"time_budget": 10.0},
                 "map.prior": {"length_scale": 1.0, "signal_variance": 1.0, "noise_variance": 0.0025}}
LAWNMOWER = {"path": {"shape": "lawnmower", "spacing": 0.5,
                      "over": {"shape": "polygon", "vertices": [[1.5, -1.0], [3.0, -1.0], [3.0, 1.0], [1.5, 1.0]]}}}


def _map_refusal(overrides: dict) -> str:
    return _refusal(lambda: parse_mission(with_overrides(with_overrides(paper_dict(), MAP_OBJECTIVE), overrides),
                                          source="x.yaml"))


def test_map_objective_defaults_follow_the_goal_and_the_path():
    from designer.mission.settings import MapObjective

    read = lambda extra: parse_mission(with_overrides(with_overrides(paper_dict(), MAP_OBJECTIVE), extra)).design  # noqa: E731
    assert read({}).objective == "map"
    # a circle has no lines to move: the speed and the cycles only; a budget judges the mean by default
    assert read({}).map_objective == MapObjective("mean", 10.0, None, ("speed", "cycles"))
    # a target is reached everywhere: the max by default; pinned cycles cannot vary
    assert read({"design.map_objective": {"target_std": 0.3}, "design.cycles": 3}).map_objective == MapObjective(
        "max", None, 0.3, ("speed",))
    assert read({"design.map_objective.measure": "max"}).map_objective.measure == "max"
    mower = read(LAWNMOWER).map_objective
    assert mower.vary == ("spacing", "angle", "speed", "cycles")
    assert read({**LAWNMOWER, "design.map_objective.vary": ["angle"]}).map_objective.vary == ("angle",)
    # the other objectives have none, and the file's prior stays optional for them
    assert parse_mission(paper_dict()).design.map_objective is None


@pytest.mark.parametrize("overrides, message", [
    ({"design.map_objective.time_budget": -1.0}, "design.map_objective.time_budget: must be > 0, got -1"),
    ({"design.map_objective.time_budget": 0}, "design.map_objective.time_budget: must be > 0, got 0"),
    ({"design.map_objective.time_budget": float("inf")}, "design.map_objective.time_budget: must be finite, got inf"),
    ({"design.map_objective.time_budget": "ten"}, "design.map_objective.time_budget: must be a number, got a string 'ten'"),
    ({"design.map_objective": {"target_std": 0.0}}, "design.map_objective.target_std: must be > 0, got 0"),
    ({"design.map_objective": {"target_std": -0.2}}, "design.map_objective.target_std: must be > 0, got -0.2"),
    ({"design.map_objective.target_std": 0.3},
     "design.map_objective: give exactly one of time_budget (s) and target_std (field units), got both"),
    ({"design.map_objective": {"measure": "mean"}},
     "design.map_objective: give exactly one of time_budget (s) and target_std (field units), got neither"),
    ({"design.map_objective": ...}, "design.map_objective: is required by objective: map: give {time_budget: s}"),
    ({"design.map_objective": 12.0}, "design.map_objective: must be a mapping"),
    ({"map.prior": ...}, "map.prior: is required by design.objective: map, which judges designs by the map"),
    ({"design.map_objective.budget": 3.0}, "design.map_objective: unknown key 'budget'"),
    ({"design.map_objective.measure": "median"}, "design.map_objective.measure: must be one of mean, max, got 'median'"),
    ({"design.map_objective.vary": []}, "design.map_objective.vary: must be a non-empty list of distinct variables"),
    ({"design.map_objective.vary": ["speed", "speed"]}, "design.map_objective.vary: must be a non-empty list of distinct"),
    ({"design.map_objective.vary": ["sped"]}, "design.map_objective.vary: must be a non-empty list of distinct"),
    ({"design.map_objective.vary": "speed"}, "design.map_objective.vary: must be a non-empty list of distinct"),
    ({"design.map_objective.vary": ["spacing", "speed"]},
     "design.map_objective.vary: spacing moves the lines of a path.shape: lawnmower, this path is circle: vary only speed, cycles"),
    ({"design.map_objective.vary": ["cycles"], "design.cycles": 2},
     "design.map_objective.vary: cycles cannot vary: design.cycles pins them to 2"),
    ({"design.objective": "time"}, "design.map_objective: applies to objective: map, got objective: time"),
    ({"design.objective": "time_energy", "design.energy_weight": 0.1},
     "design.map_objective: applies to objective: map, got objective: time_energy"),
])
def test_a_hostile_map_objective_is_refused_in_one_line(overrides, message):
    refusal = _map_refusal(overrides)
    assert refusal.startswith(f"x.yaml: {message}"), refusal
    assert "\n" not in refusal
