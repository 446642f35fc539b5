"""`designer check` against `designer run`'s up-front refusals (issue 24, item 4): on every mission of
problems/ and on 50 seeded random mutations of them, check says "infeasible" wherever run refuses
before its first solve, and "ok" only where run gets as far as a solve.

Run's side is the real run path (designer.pipeline.run_mission) stopped at its first NLP solve
(the optimiser's designer.planning.optimise.search.solve) or, for the heuristic, at the design's
assessment: whatever it raised before that is its up-front refusal. No design is made.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from designer import pipeline
from designer.cli import main
from designer.mission.model import MissionError, parse_mission
from designer.planning.optimise import search
from designer.planning.phases import InfeasibleDesign
from factories import ROOT

PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))
MUTATIONS = 50


class _Reached(Exception):
    """Run got as far as its first solve (or, for the heuristic, past its design): no up-front refusal."""


def _stop(*args, **kwargs):
    raise _Reached


def run_refuses(mission, monkeypatch) -> bool:
    """Whether designer run refuses ``mission`` before its first solve."""
    with monkeypatch.context() as patch:
        patch.setattr(search, "solve", _stop)
        patch.setattr(pipeline, "assess", _stop)
        try:
            pipeline.run_mission(mission)
        except _Reached:
            return False
        except InfeasibleDesign:
            return True
    raise AssertionError("run_mission returned without reaching a solve")


def check_verdict(path: Path, capsys) -> tuple[str, str]:
    """designer check's verdict on the file, "ok" (exit 0) or "infeasible" (exit 2, and it says
    so), and what it printed."""
    code = main(["check", str(path)])
    out = capsys.readouterr().out
    first = out.splitlines()[0] if out else ""
    verdict = "ok" if code == 0 and ": ok —" in first else "infeasible" if code == 2 and ": infeasible —" in first else "?"
    assert verdict != "?", (code, out)
    return verdict, out


def _scale_points(node, factor: float, keys=("center", "lower", "upper", "points", "vertices")):
    """Every point of a geometry section scaled about the origin (a section of sections too)."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k in keys:
                node[k] = (np.asarray(v, float) * factor).tolist()
            elif k == "radius":
                node[k] = float(v) * factor
            elif isinstance(v, (dict, list)):
                _scale_points(v, factor, keys)
    elif isinstance(node, list):
        for v in node:
            if isinstance(v, dict):
                _scale_points(v, factor, keys)


def _grow_gps(gps: dict, factor: float) -> None:
    """The GPS region grown (factor > 1) or shrunk about its own centre, shape by shape."""
    if gps["shape"] == "disk":
        gps["radius"] *= factor
    elif gps["shape"] == "box":
        lo, hi = np.asarray(gps["lower"], float), np.asarray(gps["upper"], float)
        mid, half = (lo + hi) / 2, (hi - lo) / 2 * factor
        gps["lower"], gps["upper"] = (mid - half).tolist(), (mid + half).tolist()
    elif gps["shape"] == "halfspace":
        gps["offset"] = float(gps["offset"]) + float(np.log(factor))
    elif gps["shape"] == "union":
        for member in gps["regions"]:
            _grow_gps(member, factor)


def mutation(rng: np.random.Generator) -> tuple[str, dict]:
    """One random mission: a file of problems/ with two to four of its limits and shapes changed."""
    source = PROBLEMS[rng.integers(len(PROBLEMS))]
    data = yaml.safe_load(source.read_text())
    changes = rng.choice(6, size=rng.integers(2, 5), replace=False)
    d = data.setdefault("design", {})
    for c in changes:
        if c == 0:
            d["v_max"] = float(d.get("v_max", 1.0)) * float(np.exp(rng.uniform(np.log(0.05), np.log(2.0))))
        elif c == 1:
            data["bounds"]["V_u"] = float(data["bounds"]["V_u"]) * float(np.exp(rng.uniform(np.log(0.2), np.log(3.0))))
        elif c == 2:
            _grow_gps(data["gps"], float(rng.uniform(0.5, 1.5)))
        elif c == 3:  # the path longer or shorter: its points scaled about the origin
            _scale_points(data["path"], float(rng.uniform(0.7, 1.6)))
        elif c == 4:
            d["cycles" if rng.random() < 0.5 else "max_cycles"] = int(rng.integers(1, 8))
        else:
            d["kind"] = "heuristic" if d.get("kind") == "optimised" else "optimised"
    return source.stem, data


def _mutations() -> list[tuple[str, dict]]:
    """:data:`MUTATIONS` seeded mutations that are valid mission files."""
    rng, out = np.random.default_rng(24), []
    while len(out) < MUTATIONS:
        name, data = mutation(rng)
        try:
            parse_mission(copy.deepcopy(data), source=name, name=name)
        except (MissionError, ValueError):
            continue
        out.append((name, data))
    return out


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.stem)
def test_check_agrees_with_runs_up_front_refusal_on_every_mission(path, capsys, monkeypatch):
    from designer.mission.model import load_mission

    refuses = run_refuses(load_mission(path), monkeypatch)
    assert check_verdict(path, capsys)[0] == ("infeasible" if refuses else "ok")


def test_check_agrees_with_runs_up_front_refusal_on_random_mutations(tmp_path, capsys, monkeypatch):
    tally = {"both refuse": 0, "both pass": 0}
    for k, (name, data) in enumerate(_mutations()):
        path = tmp_path / f"{name}_{k}.yaml"
        path.write_text(yaml.safe_dump(data))
        refuses = run_refuses(parse_mission(copy.deepcopy(data), source=str(path), name=name), monkeypatch)
        verdict, _ = check_verdict(path, capsys)
        assert verdict == ("infeasible" if refuses else "ok"), (k, name, data["design"])
        tally["both refuse" if refuses else "both pass"] += 1
    # The mutations reach both sides of the edge, so the agreement is not that of one answer.
    assert tally["both refuse"] >= 10 and tally["both pass"] >= 10, tally


def test_check_refuses_a_field_whose_farthest_point_is_out_of_reach(tmp_path, capsys, monkeypatch):
    # The field: the round trip to the nearest point of the path needs 0.24 m/s, but the
    # farthest point is 32.73 m from the pad, so the dwell of 33.33 s outside GPS needs
    # 15/8 · (2 · 32.73 + 0.6) / 33.33 = 3.716 m/s; at 3 m/s run refuses it before any solve.
    data = yaml.safe_load((ROOT / "tests" / "missions" / "mower_30x15.yaml").read_text())
    data["design"]["v_max"] = 3.0
    path = tmp_path / "slow.yaml"
    path.write_text(yaml.safe_dump(data))
    mission = parse_mission(copy.deepcopy(data), source=str(path), name="slow")
    assert 15 / 8 * (2 * 32.729 + mission.design.cushion_depth) / 33.3333 == pytest.approx(3.7158, abs=1e-3)
    assert run_refuses(mission, monkeypatch)
    verdict, out = check_verdict(path, capsys)
    assert verdict == "infeasible"
    assert "cannot reach the path's farthest point (32.73 m from the GPS region)" in out and "3.716 m/s" in out


def test_check_and_run_refuse_the_same_optimiser_work_before_any_solve(tmp_path, capsys, monkeypatch):
    # design.cycles 10⁵: run's up-front refusal is the work estimate's (a MissionError, before its
    # first solve), and check prints the same line and exits 2.
    data = yaml.safe_load((ROOT / "problems" / "perimeter_loop.yaml").read_text())
    data["design"]["cycles"] = 100_000
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(data))
    mission = parse_mission(copy.deepcopy(data), source=str(path), name="loop")
    with monkeypatch.context() as patch:
        patch.setattr(search, "solve", _stop)
        with pytest.raises(MissionError) as refused:
            pipeline.run_mission(mission)
    assert "design.cycles 100000: an NLP of 100000 cycles" in str(refused.value)
    assert main(["check", str(path)]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"error: {refused.value}"
