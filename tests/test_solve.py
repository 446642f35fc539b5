"""One IPOPT solve (designer.planning.optimise.solve): its options, from the mission file and the call, and its progress lines."""

from __future__ import annotations

import logging

import pytest

from designer.mission.model import MissionError, parse_mission
from designer.planning.optimise import optimised_design
from designer.planning.phases import InfeasibleDesign
from factories import mission, paper_dict, with_overrides


def parse(**overrides):
    return parse_mission(with_overrides(paper_dict(), overrides), source="paper.yaml")


@pytest.mark.parametrize("value, message", [
    ([1, 2], "design.solver_options: must be a mapping of IPOPT option names to values, got a list"),
    ({"max_iter": [1]}, r"design.solver_options.max_iter: must be an integer from 0 to 100000, got \[1\]"),
    ({1: 2}, "design.solver_options: option names must be strings"),
])
def test_bad_solver_options_say_why(value, message):
    with pytest.raises(MissionError, match=message):
        parse(**{"design.solver_options": value})


def test_solver_options_reach_ipopt():
    m = parse(**{"design.solver_options": {"max_iter": 2}, "design.certified": False, "dwell.bound": "paper"})
    assert dict(m.design.solver_options) == {"max_iter": 2}
    with pytest.raises(InfeasibleDesign, match="Maximum_Iterations_Exceeded"):
        optimised_design(m, cycles=2)
    with pytest.raises(ValueError, match="solver_options.output_file: not allowed"):  # a call's options are checked too
        optimised_design(m, cycles=2, solver_options={"output_file": "x.txt"})
    # the Python call overrides the mission file
    assert optimised_design(m, cycles=2, solver_options={"max_iter": 400}).mission_time == pytest.approx(6.0725, abs=1e-4)


def test_one_progress_line_per_solve_and_quiet_silences_them(capsys, caplog):
    caplog.set_level(logging.INFO, logger="designer")  # the lines follow the designer logger (designer.progress)
    m = mission(design__certified=False)
    d = optimised_design(m, quiet_progress=False)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("optimise:")]
    solves = [line for line in lines if " it " in line]
    assert len(solves) == len(d.solver["solves"]) > 0
    assert all("cycles" in line and "mission" in line for line in solves)
    assert all("failed from every start" in line for line in lines if " it " not in line)
    optimised_design(m, quiet_progress=True)
    assert capsys.readouterr().err == ""
