"""Hostile input and faults, through the command line: every bad file or command line ends with
exit code 2 and one line on stderr (never a traceback, never 1 for a crash), no file outside the
output folder changes, and a good result already in the output folder survives."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from designer import pipeline

from designer.cli import main
from designer.mission.model import MissionError
from designer.mission.safeyaml import MAX_DEPTH, MAX_VALUES
from designer.report import outputs
from factories import ROOT, paper_dict, paper_field, with_overrides

#: A quick mission: the heuristic design, a coarse step, a small map.
QUICK = {"design.kind": "heuristic", "simulation.dt": 0.01, "map.grid": 10, "map.restarts": 0}


def _snapshot(root: Path, skip: Path) -> dict[str, tuple]:
    """Every file and folder under ``root`` except ``skip``: name → (kind, bytes or mode)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if here == skip or skip in here.parents:
            dirnames[:] = []
            continue
        for name in dirnames:
            out[str(here / name)] = ("dir",)
        for name in filenames:
            out[str(here / name)] = ("file", (here / name).read_bytes())
    return out


@pytest.fixture
def world(tmp_path, monkeypatch):
    """A working folder with a victim's files, another mission's results and a good result at
    ``results/quick`` (the output folder); the command line runs inside it."""
    monkeypatch.chdir(tmp_path)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "thesis.tex").write_text("years of work")
    other = tmp_path / "results" / "other"
    outputs.write_files(outputs.Destination(other), {"summary.json": lambda p: p.write_text('{"other": 1}')})
    out = tmp_path / "results" / "quick"
    outputs.write_files(outputs.Destination(out), {"summary.json": lambda p: p.write_text('{"good": true}')})
    return tmp_path, out


def _mission(folder: Path, overrides: dict, name="quick.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"name": "quick", **QUICK, **overrides})))
    return path


def _refused(world, argv, capsys, needle: str, expected: int = 2):
    """Run ``argv``; assert the exit code, one line naming ``needle``, nothing else touched, the
    good result intact."""
    root, out = world
    before = _snapshot(root, out)
    good = (out / "summary.json").read_bytes()
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code == expected, err
    # progress lines of the stages begun before the refusal may precede it (designer.progress.stage);
    # the refusal itself is one line, the last
    lines = [line for line in err.splitlines() if line.startswith(("error:", "internal error", "interrupted:"))]
    assert len(lines) == 1 and err.splitlines()[-1] == lines[0], err
    assert "Traceback" not in err and len(lines[0]) <= 500, err
    assert needle in lines[0], lines[0]
    assert _snapshot(root, out) == before
    assert (out / "summary.json").read_bytes() == good
    assert not [p for p in out.parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    return lines[0]


# --------------------------------------------------------------------------- mission names


@pytest.mark.parametrize("name, needle", [
    (".", "must not start with '.'"), ("..", "must not start with '.'"), ("/abs/victim", "must not hold /"),
    ("../../victim", "must not start with '.'"), ("../x", "must not start with '.'"), ("a/b", "must not hold /"),
    ("a\\b", "must not hold /"), ("a\x00b", "control characters"), ("x" * 300, "at most 100 characters"),
    ("", "non-empty"), ("  ", "non-empty"), (" x", "start or end with a space"), ("victim\n", "start or end"),
    (7, "non-empty string"),
])
def test_a_mission_name_that_is_not_a_folder_name_is_refused(world, capsys, name, needle):
    root, _ = world
    bad = _mission(root, {"name": name})
    for command in ("check", "run"):
        assert ": name: " in _refused(world, [command, bad], capsys, needle)


# --------------------------------------------------------------------------- check accepts => run runs


@pytest.mark.parametrize("overrides, needle", [
    ({"sensor.sigma": 1e308}, "sensor.sigma: must lie in [1e-09, 1e+06]"),
    ({"bounds.V_l": 1e-320}, "bounds.V_l: must lie in [1e-12"),
    ({"map.grid": 10**6}, "map.grid: must lie in [2, 1000]"),
    ({"simulation.settle": 1e300}, "simulation.settle: must lie in [0, 10000]"),
    ({"sensor.rate": 1e9}, "sensor.rate: must lie in"),
    ({"sensor.rate": 1e3}, "sensor.rate: must be ≤ 1/simulation.dt = 100 Hz"),
    ({"simulation.dt": 1e-320}, "simulation.dt: must lie in [1e-05, 1]"),
    ({"design.v_max": 1e9}, "design.v_max: must lie in"),
    ({"map.hyperparameters": {"amplitude": 1.0, "length_scale": 1e-300, "noise": 0.1}}, "length_scale: must lie in"),
    ({"field.domain": [[-1e308, 1e308], [-1e308, 1e308]]}, "field.domain: must lie within ±1e+07"),
    ({"map.restarts": 10**6}, "map.restarts: must lie in [0, 100]"),
    ({"disturbance.high": 1.5e308}, "disturbance.high: must lie in [-1e+06, 1e+06]"),
    ({"map.band": 1e-9}, "map.band: must lie in"),
    ({"path.radius": 1e-300}, "path.radius: must lie in"),
    ({"map.bounds": {"length_scale": [1e-300, 1.0]}}, "map.bounds.length_scale: must lie in [1e-06, 1e+06]"),
    ({"map.prior": {"length_scale": 1.0, "signal_variance": 1e300, "noise_variance": 0.01}},
     "map.prior.signal_variance: must lie in [1e-12, 1e+12]"),
    ({"map.prior": {"length_scale": -1, "signal_variance": 1.0, "noise_variance": 0.01}}, "map.prior.length_scale: must be > 0, got -1"),
    ({"gains.k1": 1000.0, "gains.k2": 1000.0}, "simulation.dt: 0.01 s is too long a step"),
    ({"initial.x": [0.1] * 10_000, "initial.x_hat": [0.1] * 10_000}, "initial.x: 10000 state components"),
    ({"field.sources": [[0.0, 0.0, 1.0]] * 5000}, "field.sources: 5000 sources"),
    ({"gps": {"shape": "union", "regions": [{"shape": "disk", "center": [0.0, 3.0 * k], "radius": 1.0} for k in range(500)]}},
     "gps.regions: 500 regions"),
    ({"design.max_cycles": 10**9}, "design.max_cycles: must lie in [1, 1000]"),
    ({"map.grid": 2.5}, "map.grid: must be an integer, got float 2.5"),
    ({"gps.radius": 10**400}, "gps.radius: must be finite"),
    ({"simulation.seed": 2**70}, "simulation.seed: must lie in"),
    ({"path": {"shape": "polyline", "points": [[-4e6, 0.5], [4e6, 0.5]]}}, "path: enters the GPS region (its segment 0"),
    ({"path": {"shape": "polyline", "points": [[2.0, 2.0], [2.0 + 1e-9, 2.0]]}}, "path: must be at least 0.001 m long"),
    ({"gps": {"shape": "polygon", "vertices": [[float(np.cos(t)), float(np.sin(t))] for t in np.linspace(0, 6.28, 10_001, endpoint=False)]}},
     "gps.vertices: polygon: 10001 vertices, more than designer allows (10000)"),
    ({"path": {"shape": "lawnmower", "spacing": 1e-6, "over": {"shape": "rectangle", "lower": [1.5, 1.5], "upper": [3.0, 3.0]}}},
     "sweep lines"),
])
def test_check_refuses_what_run_could_not_run(world, capsys, overrides, needle):
    root, _ = world
    bad = _mission(root, {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in overrides.items()})
    for command in ("check", "run"):
        _refused(world, [command, bad], capsys, needle)


@pytest.mark.parametrize("overrides, needle", [
    ({"sensor.rate": 0.1}, "sensor.rate: the run took 0 measurements"),
    ({"field.sources": [[-2.0, 0.0, 0.0], [2.0, 0.0, 0.0]]}, "field: the field is flat"),
    ({"simulation.dt": 1e-5, "simulation.settle": 1e4}, "more than designer allows (5000000; about 46.3 h on one core)"),
    ({"map.grid": 1000, "sensor.rate": 100.0}, "the map (321 samples, a 1000×1000 grid"),
])
def test_check_and_run_refuse_before_writing_what_run_cannot_map_or_simulate(world, capsys, overrides, needle):
    # Known from the heuristic design alone (designer.pipeline.preflight): check says what run says.
    root, _ = world
    bad = _mission(root, overrides)
    for command in ("check", "run"):
        _refused(world, [command, bad], capsys, needle)
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("overrides, needle", [
    ({"field.sources": [[-2.0, 0.0, 0.0], [2.0, 0.0, 0.0]]}, "field: the field is flat"),
    ({"field.domain": [[4.0, 5.0], [4.0, 5.0]]}, "map.band: no test point"),
])
def test_check_refuses_for_the_optimised_design_what_needs_no_design(world, capsys, overrides, needle):
    root, _ = world
    bad = _mission(root, {**overrides, "design.kind": "optimised"})
    _refused(world, ["check", bad], capsys, needle)


def test_the_map_check_is_the_one_run_makes(world, capsys, monkeypatch):
    # One definition: check reaches the map's refusal through designer.mapping.fieldmap.check_map.
    from designer.mapping import fieldmap

    calls = []
    monkeypatch.setattr(pipeline, "check_map", lambda m, samples: calls.append(samples))
    root, _ = world
    assert main(["check", str(_mission(root, {}))]) == 0
    assert calls and calls[0] >= fieldmap.MIN_MEASUREMENTS


def test_a_hopeless_disturbance_is_refused_by_check_and_run(world, capsys):
    # ḡ ≈ 1.7e6: the dwell bound outside GPS is well under a microsecond. `check` says so from the
    # necessary bounds (exit 2), and `run` refuses it before writing anything.
    root, _ = world
    bad = _mission(root, {"disturbance.high": 1e6})
    assert main(["check", str(bad)]) == 2
    assert "is too slow" in capsys.readouterr().out
    _refused(world, ["run", bad], capsys, "the heuristic design needs")


@pytest.mark.parametrize("overrides, needle", [
    ({"design.cycles": 100_000}, "design.cycles 100000: an NLP of 100000 cycles × 13 variables needs 48.8 GiB"),
    ({"design.cycles": 10**12}, "design.cycles 1000000000000: an NLP of"),
    ({"design.cycles": 10_000}, "needs 4.9 GiB (designer allows 4 GiB): lower design.cycles"),
    # the settling alone is more than a run may simulate: known before the design (check said ok)
    ({"simulation.settle": 9000.0, "simulation.dt": 1e-4},
     "simulation.dt: 90000001 steps to simulate simulation.settle 9000 s alone, more than designer allows (5000000; "
     "about 4.2 h on one core): raise simulation.dt or lower simulation.settle"),
    # a sensor too slow for two samples in the longest run designer may simulate (check said ok,
    # run refused after the design): at most ⌊50000 s · 1e-6 Hz⌋ + 1 = 1 sample, whatever the design
    ({"sensor.rate": 1e-6},
     "sensor.rate: at most 1 measurement at 1e-06 Hz in any run designer may simulate (at most 50000 s: 5000000 steps "
     "of simulation.dt 0.01 s); a map needs at least 2: raise sensor.rate"),
])
def test_the_optimisers_work_is_refused_by_check_and_run_before_any_nlp(world, capsys, monkeypatch, overrides, needle):
    # Issue 22, "work without end": a pinned count of 10⁵ cycles used to be built and solved; it is
    # now estimated (designer.mission.limits.design_work) and refused by both, before any NLP.
    from designer.planning.optimise import search

    monkeypatch.setattr(search, "solve", lambda *a, **k: pytest.fail("an NLP was solved"))
    root, _ = world
    bad = _mission(root, {**overrides, "design.kind": "optimised"})
    for command in ("check", "run"):
        _refused(world, [command, bad], capsys, needle)


def test_a_1000_cycle_search_of_a_perimeter_loop_is_admitted_by_check(world, capsys):
    # The 942 m perimeter loop with its search up to the most cycles designer allows: check says ok
    # (its design work, at most 72 solves of 1000 cycles, is within the work table).
    root, _ = world
    data = yaml.safe_load((ROOT / "problems" / "perimeter_loop.yaml").read_text())
    data["design"]["max_cycles"] = 1000
    path = root / "loop.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["check", str(path)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert ": ok —" in out
    assert ("the optimiser's work (checked as run checks it): up to design.max_cycles = 1000 cycles × 13 variables, "
            "at most 72 solves, at most about 5.0 h on one core, 500 MiB") in out


def test_the_design_estimate_is_said_when_over_ten_seconds(monkeypatch):
    from types import SimpleNamespace

    from designer.mission.limits import PROGRESS_AFTER
    from designer.planning import optimise
    from factories import mission

    said, made = [], SimpleNamespace(certified=False)
    monkeypatch.setattr(pipeline, "say", said.append)
    monkeypatch.setattr(optimise, "optimised_design", lambda m: made)
    monkeypatch.setattr(pipeline, "assess", lambda m, d, certify_any=False: SimpleNamespace(design=d, mission=m))
    m = mission(design__kind="optimised", design__max_cycles=1000)
    assert pipeline.optimiser_work(m) > PROGRESS_AFTER
    assert pipeline.make_design(m) is made
    assert said == ["  optimised design: up to 1000 cycles, at most about 5.0 h on one core (estimated)"]
    said.clear()
    pipeline.make_design(mission(design__kind="optimised", design__cycles=2))
    assert said == []  # 8 solves of 2 cycles: a few seconds, nothing said


def test_a_long_settle_is_admitted_with_its_meter_and_an_absurd_one_refused(world, capsys):
    # Issue 22: simulation.settle 4000 at the paper's 1 ms step is 4.0e6 plant steps (within the
    # 5e6 of the work table): check admits it, and the run's meter shows the time left, as its
    # estimate (about 11 min on one core) is over PROGRESS_AFTER. 1e9 is refused by check and run.
    from designer.mission.limits import PROGRESS_AFTER, WORK
    from designer.planning.heuristic import heuristic_design
    from designer.progress import Meter
    from designer.simulation.loop import checked_steps
    from factories import mission

    m = mission(simulation__settle=4000.0)
    steps = checked_steps(m, heuristic_design(m))
    assert steps == int(np.ceil((heuristic_design(m).mission_time + 4000.0) / 1e-3))
    assert Meter("simulation", steps, "steps", steps / WORK["run"].per_second).on
    assert steps / WORK["run"].per_second > PROGRESS_AFTER
    root, _ = world
    capsys.readouterr()
    assert main(["check", str(_mission(root, {"simulation.settle": 4000.0, "simulation.dt": 0.001}))]) == 0
    for command in ("check", "run"):
        _refused(world, [command, _mission(root, {"simulation.settle": 1e9})], capsys, "simulation.settle: must lie in [0, 10000]")


def test_a_tiny_band_still_has_test_points_on_the_path():
    # Issue 12: map.band 1e-9 gave NaN metrics on a grid with no point that near the path; the band's
    # test points are now laid along the path itself (designer.mapping.fieldmap.band_points).
    from designer.mapping.fieldmap import band_points
    from factories import mission

    m = mission(map__band=1e-6)  # the least band designer accepts
    pts = band_points(m)
    assert len(pts) > 100
    assert np.all(np.abs(np.hypot(pts[:, 0], pts[:, 1]) - 2.0) <= 1e-6 * (1 + 1e-9))  # within the band


def test_memory_is_estimated_before_allocating():
    from designer.simulation.loop import memory_needed

    # the paper's state (n = 3) at 1e6 steps, one recorded run: about 0.2 GiB, and K runs more
    assert 0.1 * 2**30 < memory_needed(10**6, 1, 3) < 0.3 * 2**30
    assert memory_needed(10**6, 100, 3, record=False) > 10 * memory_needed(10**6, 1, 3, record=False)
    with pytest.raises(MissionError, match=r"the simulation \(2 runs of 7 steps\) needs 7\.0 GiB"):
        from designer.mission.limits import check_memory
        check_memory("x.yaml", "the simulation (2 runs of 7 steps)", 7.0 * 2**30, "raise simulation.dt")


# --------------------------------------------------------------------------- YAML


def _bomb(levels: int) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text, needle", [
    (_bomb(9), f"expands to more than {MAX_VALUES} values"),
    (_bomb(6) + "name: x\n", "expands to more than"),
    ("a:\n" + "".join("  " * k + f"k{k}:\n" for k in range(1, 500)), f"nested more than {MAX_DEPTH} levels deep"),
    ("[" * 10_000 + "]" * 10_000, "nest"),  # libyaml, where installed, stops at its own depth first
    ("x0: &x0 [[[[[[[[[[1]]]]]]]]]]\n" + "".join(f"x{k}: &x{k} [[[[[[[[[[*x{k - 1}]]]]]]]]]]\n" for k in range(1, 10)),
     "levels deep once its aliases are expanded"),
    ("a: &a [*a]\n", "an alias refers to a value containing it"),
    ("gps:\n  shape: disk\nname: x\ngps:\n  shape: box\n", "line 4: duplicate key 'gps' (first on line 1)"),
    ("name: x\nname: y\n", "line 2: duplicate key 'name' (first on line 1)"),
    ("name: x\x00\n", "is not allowed in YAML"),
    ("? [1, 2]\n: 3\n", "a key must be a plain value"),
    ("!!python/object:os.system {}\n", "YAML tags that build objects are not allowed"),
    ("name: [unclosed\n", "not valid YAML"),
    ("- 1\n- 2\n", "must be a mapping of sections, got a list"),
    ("just text", "must be a mapping of sections, got a string"),
])
def test_hostile_yaml_gets_one_line(world, capsys, text, needle):
    root, _ = world
    bad = root / "bad.yaml"
    bad.write_text(text)
    _refused(world, ["check", bad], capsys, needle)
    _refused(world, ["run", bad], capsys, needle)


def test_values_in_messages_are_cut(world, capsys):
    root, _ = world
    bad = _mission(root, {"design.kind": ["x" * 1000] * 1000})
    line = _refused(world, ["check", bad], capsys, "design.kind: must be one of heuristic, optimised, got")
    assert len(line) < 250


def test_a_huge_file_and_a_non_file_are_refused(world, capsys):
    root, _ = world
    big = root / "big.yaml"
    big.write_text("# " + "x" * 10_000_001 + "\n")
    _refused(world, ["check", big], capsys, "more than a mission file may have")
    _refused(world, ["check", root / "victim"], capsys, "not a regular file")
    if Path("/dev/zero").exists():
        _refused(world, ["check", "/dev/zero"], capsys, "not a regular file")


# --------------------------------------------------------------------------- the output folder


def test_out_at_a_users_folder_or_file_is_refused(world, capsys):
    root, _ = world
    good = _mission(root, {})
    _refused(world, ["run", good, "--out", root / "victim"], capsys, "holds files designer did not write (thesis.tex)")
    _refused(world, ["run", good, "--out", root / "victim" / "thesis.tex"], capsys, "is a file")
    _refused(world, ["run", good, "--out", root / "results"], capsys, "holds files designer did not write")
    _refused(world, ["validate", good, "--out", root / "victim"], capsys, "holds files designer did not write")
    _refused(world, ["compare", good, "--out", root / "victim"], capsys, "holds files designer did not write")
    _refused(world, ["map", good, "--seeds", "2", "--out", root / "victim"], capsys, "holds files designer did not write")
    _refused(world, ["run", good, "--out", root / "victim" / "thesis.tex" / "x"], capsys, "cannot write there")
    if Path("/proc/self").is_dir():
        _refused(world, ["run", good, "--out", "/proc/x/y"], capsys, "cannot write there")


@pytest.mark.parametrize("argv, needle", [
    (["validate", "{m}", "--seeds", "1000000000"], "--seeds must be between 1 and 10000000"),
    (["validate", "{m}", "--seeds", "0"], "--seeds must be between 1"),
    (["validate", "{m}", "--jobs", "100000"], "--jobs must be between 1 and 256"),
    (["compare", "{m}", "--seeds", "-1"], "--seeds must be between 1"),
    (["compare", "{m}", "--max-cycles", "1000000000"], "--max-cycles must be between 1 and 1000"),
    (["map", "{m}", "--seeds", "10000000000"], "--seeds must be between 1"),
    (["map", "{m}", "--run", "{root}/nope.npz"], "no saved run"),
    (["map", "{m}", "--design", "heuristic"], "--design is for --seeds"),
])
def test_bad_command_lines_get_one_line(world, capsys, argv, needle):
    root, _ = world
    m = _mission(root, {})
    _refused(world, [a.format(m=m, root=root) for a in argv], capsys, needle)


# --------------------------------------------------------------------------- map --run


def _saved_run(path: Path, m: int = 30, p: int = 2, **changes) -> Path:
    """A run file as designer.report.files.save_run writes it: ``m`` samples on the paper's circle."""
    theta = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    true = np.column_stack([2 * np.cos(theta), 2 * np.sin(theta)] + [np.zeros(m)] * (p - 2))
    arrays = {"meas_t": theta, "meas_true": true, "meas_estimated": true + 0.01, "meas_V": np.full(m, 1e-3),
              "meas_z": paper_field(true[:, :2]) if m else np.empty(0)}
    for kind in ("observed", "corrected", "design"):
        arrays[f"meas_input_pos_{kind}"] = true + 0.01
        arrays[f"meas_input_var_{kind}"] = np.full((m, p), 1e-4)
    arrays.update(changes)
    np.savez_compressed(path, **arrays)
    return path


def test_map_refuses_damaged_runs(world, capsys, tmp_path):
    root, out = world
    m = _mission(root, {})
    good = _saved_run(out / "run.npz")  # inside the output folder: written by designer
    data = good.read_bytes()
    cases = {
        "truncated.npz": (lambda p: p.write_bytes(data[: len(data) // 2]), "not a run saved by designer"),
        "empty.npz": (lambda p: p.write_bytes(b""), "not a run saved by designer"),
        "plain.npy": (lambda p: np.save(p, np.arange(5.0)), "is a plain array"),
        "text.npz": (lambda p: p.write_text("hello"), "not a run saved by designer"),
        "zero.npz": (lambda p: _saved_run(p, m=0), "holds 0 measurements; a map needs at least 2"),
        "nan.npz": (lambda p: _saved_run(p, meas_z=np.full(30, np.nan)), "meas_z holds NaN"),
        "3d.npz": (lambda p: _saved_run(p, p=3), "is a 3-D run but"),
        "short.npz": (lambda p: _saved_run(p, meas_V=np.ones(3)), "meas_V does not match the 30 measurements"),
        "pickle.npz": (lambda p: np.savez(p, meas_t=np.array([{}], dtype=object)), "not a run saved by designer"),
        "keys.npz": (lambda p: np.savez(p, x=np.ones(3)), "no meas_t"),
    }
    for name, (make, needle) in cases.items():
        bad = root / "victim" / name
        make(bad)
        if bad.suffix == ".npy" and not bad.exists():
            bad = bad.with_suffix(".npy")
        _refused(world, ["map", m, "--run", bad, "--out", out], capsys, needle)


def test_map_with_force_writes_into_a_users_folder_and_keeps_its_files(world, capsys):
    root, _ = world
    m = _mission(root, {})
    run = _saved_run(root / "victim" / "run.npz")
    assert main(["map", str(m), "--run", str(run)]) == 2  # the run's folder is the user's
    assert "holds files designer did not write" in capsys.readouterr().err
    assert main(["map", str(m), "--run", str(run), "--force"]) == 0
    assert (root / "victim" / "thesis.tex").read_text() == "years of work"
    assert json.loads((root / "victim" / "map.json").read_text())["mission"] == "quick"


# --------------------------------------------------------------------------- faults


def test_an_internal_error_exits_3_with_one_line_and_a_log(world, capsys, monkeypatch):
    root, out = world
    m = _mission(root, {})

    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(pipeline, "run_mission", broken)
    line = _refused(world, ["run", m], capsys, "internal error: ZeroDivisionError: float division by zero", expected=3)
    assert str(Path("results") / "quick" / outputs.ERROR_LOG) in line
    assert "Traceback" in (out / outputs.ERROR_LOG).read_text()
    assert main(["run", str(m), "--debug"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("internal error: ZeroDivisionError")


def test_ctrl_c_exits_130_with_one_line_and_nothing_written(world, capsys, monkeypatch):
    root, _ = world
    m = _mission(root, {})

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "run_mission", interrupted)
    try:
        _refused(world, ["run", m], capsys, "interrupted", expected=130)
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def test_the_module_entry_point_exits_3_without_a_traceback(tmp_path):
    script = ("import sys, designer.pipeline as p\n"
              "def broken(*a, **k): raise RuntimeError('boom')\n"
              "p.run_mission = broken\n"
              "from designer.cli import main\n"
              f"sys.exit(main(['run', {str(_mission(tmp_path, {}))!r}, '--out', {str(tmp_path / 'out')!r}]))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 3 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "internal error: RuntimeError: boom" in proc.stderr
    assert "RuntimeError: boom" in (tmp_path / "out" / outputs.ERROR_LOG).read_text()




# --------------------------------------------------------------------------- round two (issue 22)


def test_mathtext_in_the_units_is_drawn_as_plain_text(world, capsys):
    root, out = world
    m = _mission(root, {"field.units": "$x^$ \\frac{"})
    assert main(["check", str(m)]) == 0
    assert main(["run", str(m), "--out", str(root / "units")]) in (0, 1), capsys.readouterr().err
    assert (root / "units" / "fig3_gp_mean.png").stat().st_size > 0


def test_a_user_string_that_is_broken_mathtext_saves_once_made_plain(tmp_path):
    import matplotlib.pyplot as plt

    from designer.report.plots import plain

    fig, ax = plt.subplots()
    ax.set_xlabel("$x^$")
    with pytest.raises(ValueError):  # what run met after all its work
        fig.savefig(tmp_path / "raw.png")
    ax.set_xlabel(plain("$x^$"))
    fig.savefig(tmp_path / "plain.png")
    assert plain("a $b$ c") == r"a \$b\$ c" and plain("µg/m³") == "µg/m³"


def test_long_units_are_refused_by_check(world, capsys):
    root, _ = world
    m = _mission(root, {"field.units": "u" * 200_000})
    for command in ("check", "run"):
        _refused(world, [command, m], capsys, "field.units: must be at most 40 characters")


@pytest.mark.parametrize("address, needle", [
    ("bogus://x:1", "the scheme must be one of tcp, tls, ws, wss, got 'bogus'"),
    ("tcp://[::1", "not an address tcp://HOST:PORT"),
    ("", "not an address tcp://HOST:PORT"),
    ("tcp://localhost", "a host and a port"),
    ("tcp://localhost:99999", "not an address tcp://HOST:PORT"),
    ("ssh", "what answers is not a Dask scheduler"),
    ("silent", "no Dask handshake within 0.5 s"),
])
@pytest.mark.parametrize("command", ["validate", "sweep"])
def test_a_bad_scheduler_is_refused_before_any_design_work(world, capsys, monkeypatch, address, needle, command):
    import socket
    import threading

    from designer import cli

    def never(*args, **kwargs):
        raise AssertionError("design work began before the scheduler was checked")

    monkeypatch.setattr(pipeline, "assessed_design", never)
    monkeypatch.setattr(cli, "SCHEDULER_TIMEOUT", 0.5)
    server = None
    if address in ("ssh", "silent"):  # a TCP service that is not Dask: an SSH banner, or one that never speaks
        server = socket.create_server(("127.0.0.1", 0))
        banner = b"SSH-2.0-OpenSSH_9.6\r\n" if address == "ssh" else b""

        def serve():
            conn, _ = server.accept()
            conn.sendall(banner)
            threading.Event().wait(1.0)
            conn.close()

        threading.Thread(target=serve, daemon=True).start()
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    root, _ = world
    m = _mission(root, {})
    extra = ["--vary", "design.v_max=9,10"] if command == "sweep" else ["--seeds", "2"]
    try:
        line = _refused(world, [command, m, *extra, "--scheduler", address], capsys, needle)
    finally:
        if server is not None:
            server.close()
    assert line.startswith("error: --scheduler")


def test_jobs_are_capped_at_what_the_machine_holds(monkeypatch, caplog):
    from designer import cluster

    monkeypatch.setattr(cluster.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(cluster, "available_memory", lambda: 3 * cluster.WORKER_BASE)
    assert cluster.capped_jobs(64) == (2, "warning: --jobs 64: this machine holds 2 worker process(es) (2 cores, "
                                          "0.8 GiB available at about 0.25 GiB a worker); running 2")
    assert cluster.capped_jobs(64, task_bytes=cluster.WORKER_BASE)[0] == 1  # 0.5 GiB a worker: one fits
    assert cluster.capped_jobs(2) == (2, None)
    monkeypatch.setattr(cluster.os, "cpu_count", lambda: 1)
    with caplog.at_level("WARNING", logger="designer"), cluster.open_pool(64) as pool:
        assert pool.client is None  # one worker: this process, no cluster of 64 started
    assert "--jobs 64: this machine holds 1 worker process(es)" in caplog.text


@pytest.mark.parametrize("argv, needle", [
    (["validate", "{m}", "--seeds", "10000000"], "10000002 runs × 883 plant steps = 8.83e+09 run-steps"),
    (["validate", "{m}", "--seeds", "2", "--falsify", "--budget", "1000000000000"], "--budget 1000000000000 runs × 51 plant steps"),
    (["map", "{m}", "--seeds", "10000000"], "--seeds 10000000 = 1e+07 mapped runs"),
    (["compare", "{m}", "--seeds", "10000000"], "30000006 runs × 883 plant steps"),
    (["sweep", "{m}", "--vary", "design.v_max=9,10", "--validate", "10000000"], "40000012 runs × 51 plant steps"),
])
def test_work_without_end_is_refused_with_its_estimate_and_the_key(world, capsys, argv, needle):
    import time

    root, _ = world
    m = _mission(root, {})
    start = time.perf_counter()
    line = _refused(world, [a.format(m=m) for a in argv], capsys, needle)
    assert "designer allows" in line and ("lower --seeds" in line or "lower --budget" in line) and "on one core" in line
    assert time.perf_counter() - start < 30


def test_a_long_simulation_says_its_estimate_before_it_starts(world, capsys, monkeypatch):
    from designer.mission.limits import WORK, Work
    from designer.planning.heuristic import heuristic_design
    from designer.simulation.loop import simulate
    from factories import mission

    monkeypatch.setitem(WORK, "run", Work("plant steps", 5e6, 10.0, "raise simulation.dt"))  # a slow machine
    m = mission(design__kind="heuristic", simulation__dt=0.01, simulation__control_rate=100.0)
    simulate(m, heuristic_design(m), meter=True)
    assert "simulation: 883 steps, about 88 s (estimated)" in capsys.readouterr().err


# --------------------------------------------------------------------------- IPOPT's options (issue 22)


@pytest.mark.parametrize("options, needle", [
    ({"output_file": "victim/thesis.tex"}, "design.solver_options.output_file: not allowed (writes a file); allowed: "),
    ({"option_file_name": "victim/thesis.tex"}, "design.solver_options.option_file_name: not allowed (reads a file)"),
    ({"hsllib": "/tmp/libevil.so"}, "design.solver_options.hsllib: not allowed (loads a library from a file)"),
    ({"no_such_option": 1}, "design.solver_options.no_such_option: not an IPOPT option designer allows"),
    ({"max_iter": "many"}, "design.solver_options.max_iter: must be an integer"),
    ({"tol": -1}, "design.solver_options.tol: must be a finite number in (0, inf)"),
    ({"linear_solver": "ma57"}, "design.solver_options.linear_solver: must be one of mumps"),
])
def test_solver_options_that_touch_files_or_are_unknown_are_refused_by_check_and_run(world, capsys, options, needle):
    root, _ = world
    m = _mission(root, {"design.kind": "optimised", "design.solver_options": options})
    _refused(world, ["check", m], capsys, needle)
    _refused(world, ["run", m], capsys, needle)
    assert (root / "victim" / "thesis.tex").read_text() == "years of work"


def test_reproduce_refuses_a_tampered_summary_that_sets_a_file_option(world, capsys):
    root, out = world
    mission = with_overrides(paper_dict(), {"name": "quick", **QUICK, "design.solver_options": {"output_file": "../../victim/thesis.tex"}})
    folder = root / "results" / "tampered"
    outputs.write_files(outputs.Destination(folder), {"summary.json": lambda p: p.write_text(json.dumps(
        {"provenance": {"mission": mission, "design_kind": "optimised"}}))})
    _refused(world, ["reproduce", folder], capsys, "design.solver_options.output_file: not allowed (writes a file)")
    assert (root / "victim" / "thesis.tex").read_text() == "years of work"


@pytest.mark.parametrize("dpi", ["0", "-5", "100000"])
def test_a_dpi_out_of_range_is_refused_never_ignored(world, capsys, dpi):
    root, _ = world
    _refused(world, ["run", _mission(root, {}), "--dpi", dpi], capsys, f"--dpi: must be between 10 and 1200, got {dpi}")


def test_a_dpi_that_is_not_a_whole_number_is_refused(world, capsys):
    root, _ = world
    with pytest.raises(SystemExit) as exit_:
        main(["run", str(_mission(root, {})), "--dpi", "nan"])
    assert exit_.value.code == 2 and "invalid int value: 'nan'" in capsys.readouterr().err


# --------------------------------------------------------------------------- results folders (issue 22)


def test_a_users_folder_of_designers_file_names_is_never_overwritten(world, capsys):
    root, _ = world
    m = _mission(root, {})
    mine = root / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("my report")
    (mine / "summary.json").write_text('{"mine": true}')
    _refused(world, ["run", m, "--out", mine], capsys, "holds files designer did not write (report.md, summary.json)")
    _refused(world, ["run", m, "--out", mine, "--force"], capsys, "report.md is a file designer did not write")
    assert (mine / "report.md").read_text() == "my report" and (mine / "summary.json").read_text() == '{"mine": true}'


def test_a_folder_in_the_place_of_a_file_is_never_deleted(world, capsys):
    root, out = world
    photos = out / "report.html"
    photos.mkdir()
    (photos / "holiday.jpg").write_bytes(b"jpeg")
    _refused(world, ["run", _mission(root, {}), "--out", out], capsys, "report.html is a folder; designer replaces only its own files")
    assert (photos / "holiday.jpg").read_bytes() == b"jpeg"


def test_a_users_folder_named_like_a_leftover_is_kept(world, capsys):
    root, out = world
    lookalike = out.parent / ".quick.tmp-999999"
    lookalike.mkdir()
    (lookalike / "thesis.tex").write_text("years of work")
    assert main(["run", str(_mission(root, {})), "--out", str(out)]) in (0, 1)  # 1: the quick mission fails a check
    assert (lookalike / "thesis.tex").read_text() == "years of work"


@pytest.mark.parametrize("where", ["designer.report.files.write_json", "designer.pipeline.run_mission"])
def test_a_full_disk_exits_2_in_one_line_and_leaves_nothing_behind(world, capsys, monkeypatch, where):
    import errno

    root, out = world
    m = _mission(root, {})

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(out / "summary.json"))

    monkeypatch.setattr(where, full)
    _refused(world, ["run", m], capsys, "no space left on the device (ENOSPC)")
    assert sorted(p.name for p in out.iterdir()) == [outputs.MARKER, "summary.json"]
