"""The whole pipeline in one call: mission → design → simulation → validation → map.

Each stage is a pure function of the ones before it; :func:`run_mission` only chains them and times
them.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from designer.dwell import Rates, rates
from designer.fieldmap import FieldMap, InputNoise, fit_map, input_noise
from designer.heuristic import explain, heuristic_design
from designer.mission import Mission
from designer.phases import Design, InfeasibleDesign
from designer.settings import DESIGN_KINDS
from designer.simulation import Run, simulate
from designer.validation import Check, exit_levels, validate_design, validate_run


def make_design(mission: Mission, kind: str | None = None) -> Design:
    """Design the switching trajectory of ``kind`` (default: the mission's ``design.kind``).

    Raises
    ------
    InfeasibleDesign
        When no design of that kind meets the mission's constraints; the message says which.
    """
    kind = kind or mission.design.kind
    if kind not in DESIGN_KINDS:
        raise ValueError(f"design kind must be one of {', '.join(DESIGN_KINDS)}, got {kind!r}")
    if kind == "optimised":
        from designer.optimise import optimised_design  # CasADi is loaded only when an NLP is solved

        design = optimised_design(mission)
        return held_design(mission, design) if design.certified else design
    design = heuristic_design(mission)
    if not design.feasible:
        raise InfeasibleDesign(f"{mission.source}: the heuristic design is infeasible: {explain(mission, design)}")
    return design


def held_design(mission: Mission, design: Design) -> Design:
    """The certified design, if the full certificate (designer.certificate.certify) agrees.

    The NLP's certified accounting is that of the continuous loop. Under the digital loop the hold
    decays ‖e1‖ only down to a floor, adds a tracking error e2 and samples the GPS flag
    (designer.certificate); the NLP does not model them yet, so its design is checked here, and a
    design the certificate finds short is refused rather than reported as certified.

    Raises
    ------
    InfeasibleDesign
        Naming the certified margin and what would fix it (a faster control loop).
    """
    from designer.certificate import certify

    cert = certify(mission, design)
    if cert.certified:
        return design
    raise InfeasibleDesign(
        f"{mission.source}: the optimised design ({design.cycles} cycles, {design.mission_time:.4g} s) is certified "
        f"by the NLP's accounting of the continuous loop but not under the digital loop's hold at "
        f"{1.0 / mission.simulation.control_period:g} Hz: certified margin V_u − max V̄_c = {cert.margin:.3g}; "
        "raise simulation.control_rate (lowering simulation.dt with it) or set simulation.loop: continuous"
    )


@dataclass(frozen=True)
class Result:
    """Everything one run of the pipeline produced.

    mission : Mission; rates : designer.dwell.Rates (λ_a, growth rate in 1/s)
    design : Design, the phase table (s, m, dimensionless V̄)
    run : Run, the simulated run (t in s, states in state units, V dimensionless)
    design_checks, run_checks : list of Check, each with its margin in the unit its detail names
    fieldmap : FieldMap, the GP maps (field units on a grid in m)
    input_noises : dict of kind → InputNoise, every kind :func:`designer.fieldmap.input_noise` gives,
        so a saved run can be refitted with any
    timing : dict of stage name → wall-clock seconds
    """

    mission: Mission
    rates: Rates
    design: Design
    run: Run
    design_checks: list[Check]
    run_checks: list[Check]
    fieldmap: FieldMap
    input_noises: dict[str, InputNoise]
    timing: dict[str, float]

    @property
    def input_noise(self) -> InputNoise:
        """What the noisy-input model was given: the kind ``map.input_noise`` names."""
        return self.input_noises[self.mission.map.input_noise]

    @property
    def passed(self) -> bool:
        """Whether every design check and every check of the run passed."""
        return all(c.passed for c in self.design_checks + self.run_checks)

    def summary(self) -> dict:
        """The content of ``summary.json`` (see ``designer/schemas/summary.schema.json``)."""
        from designer.report import summary

        return summary(self)

    def write(self, folder: str | os.PathLike) -> Path:
        """Write ``summary.json``, ``phases.csv``, ``run.npz`` and the figures into ``folder``
        (replaced only once complete); returns the folder."""
        from designer.report import write_results

        return write_results(self, folder)


def run_mission(mission: Mission, kind: str | None = None) -> Result:
    """Design, simulate, validate and map ``mission``; returns every stage's output and timings."""
    timing: dict[str, float] = {}

    def timed(stage, fn, *args, **kw):
        start = time.perf_counter()
        out = fn(*args, **kw)
        timing[stage] = time.perf_counter() - start
        return out

    design = timed("design", make_design, mission, kind)
    run = timed("simulation", simulate, mission, design)
    design_checks = timed("validate_design", validate_design, mission, design)
    run_checks = timed("validate_run", validate_run, mission, run, 0, exit_levels(mission, design))
    noises = input_noise(mission, design, run)
    fmap = timed("map", fit_map, mission, run.measurements[0], noises[mission.map.input_noise])
    return Result(mission, rates(mission), design, run, design_checks, run_checks, fmap, noises, timing)

