"""The Python API: one function per step of the pipeline, re-exported by ``import designer``.

::

    import designer

    m = designer.load_mission("problems/paper.yaml")
    m = m.replace("design.v_max", 8.0)             # checked like the file: a bad value raises
    d = designer.design(m, kind="heuristic")       # a Design: its phase table is d.to_rows()
    run = designer.simulate(m, d, seed=3)          # one closed-loop run under random disturbance
    fmap = designer.fit_map(m, d, run)             # the GP maps of the field from its samples
    result = designer.run(m, kind="heuristic")     # all of it at once, validated and timed
    result.write("runs/paper")                     # summary.json, phases.csv, run.npz, figures

Every function takes and returns the frozen dataclasses of the modules it calls; nothing here
computes anything itself. The optimiser (designer.planning.optimise) is imported only when an optimised design is made.
"""

from __future__ import annotations

import dataclasses
import logging
import numbers
import os
from pathlib import Path
from typing import Callable, Sequence

from designer import pipeline
from designer.mapping.fieldmap import FieldMap
from designer.mission.model import Mission, load_mission
from designer.pipeline import assess, make_design, run_mission
from designer.pipeline import validate as validate_assessed
from designer.planning.phases import Design
from designer.simulation.loop import Run

__all__ = ["load_mission", "design", "simulate", "validate", "fit_map", "run", "Result", "Validation"]

log = logging.getLogger("designer")


@dataclasses.dataclass(frozen=True)
class Result(pipeline.Result):
    """Everything one run of the pipeline produced (designer.pipeline.Result), and its writers:
    the pipeline computes, the API writes (designer.report.files)."""

    def summary(self) -> dict:
        """The content of ``summary.json`` (see ``designer/schemas/summary.schema.json``)."""
        from designer.report.files import summary

        return summary(self)

    def write(self, folder: str | os.PathLike) -> Path:
        """Write ``summary.json``, ``phases.csv``, ``run.npz`` and the figures into ``folder``
        (replaced only once complete); returns the folder."""
        from designer.report.files import write_results

        return write_results(self, folder)[0]


@dataclasses.dataclass(frozen=True)
class Validation(pipeline.Validation):
    """The proof of a design under many disturbances (designer.pipeline.Validation), and its writer."""

    def write(self, folder: str | os.PathLike) -> Path:
        """Write ``validation.json`` and its figures (``fig_validation_*``) into ``folder``; returns the folder."""
        from designer.report.files import write_validation

        return write_validation(self, folder)


def _as(cls, value):
    """``value`` (a dataclass of the pipeline) as its API subclass ``cls``, field for field."""
    return cls(**{f.name: getattr(value, f.name) for f in dataclasses.fields(value)})


def design(mission: Mission, kind: str | None = None) -> Design:
    """Design the switching trajectory of ``mission``.

    Parameters
    ----------
    mission : Mission, from :func:`load_mission` (or :meth:`Mission.replace`)
    kind : "heuristic" (the paper's fixed weights, milliseconds) or "optimised" (the multi-phase
        NLP, seconds); default the mission's ``design.kind``

    Returns
    -------
    Design, the phase table (times in s, positions in m, the bounds V̄ in m²); see
    :meth:`Design.to_rows` and :meth:`Design.to_dataframe`.

    Raises
    ------
    InfeasibleDesign
        When no design of that kind meets the mission's constraints; the message says which
        limit is broken and what would fix it.
    """
    return make_design(mission, kind)


def _seed_list(mission: Mission, seed: int | Sequence[int] | None) -> list[int]:
    if seed is None:
        return [mission.simulation.seed]
    return [int(seed)] if isinstance(seed, numbers.Integral) else [int(s) for s in seed]


def simulate(mission: Mission, design: Design, seed: int | Sequence[int] | None = None, *,
             disturbance: str = "random") -> Run:
    """Simulate the closed loop (plant, observer, controller, GPS switching) following ``design``.

    Parameters
    ----------
    mission : Mission, from :func:`load_mission` (or :meth:`Mission.replace`)
    design : Design, the phase table to follow, from :func:`design`
    seed : int, or a sequence of int for several runs at once (default the mission's
        ``simulation.seed``); each run draws its disturbance and sensor noise from its own seed
    disturbance : "random" (the mission's uniform model), "worst_e1", "outward" or "none"

    Returns
    -------
    Run, the runs on the first axis of every array: ``t`` (s, shape (N+1,)), ``x``, ``x_hat``
    (state units, shape (K, N+1, n)), ``V`` (shape (K, N+1)), ``gps`` (bool), ``measurements``.
    """
    from designer.simulation.loop import simulate as _simulate

    return _simulate(mission, design, _seed_list(mission, seed), disturbance=disturbance)


def validate(mission: Mission, design: Design, seeds: int | Sequence[int] = 200, *, jobs: int = 1,
             progress: Callable[[int, int], None] | None = None) -> Validation:
    """Simulate ``design`` under random disturbances and the two worst cases, and check every run.

    Parameters
    ----------
    mission : Mission, from :func:`load_mission`
    design : Design, the design to prove, from :func:`design`
    seeds : int, that many seeds from the mission's ``simulation.seed`` up; or the seeds themselves
    jobs : int, worker processes of a local Dask cluster to spread the runs over (1: this process)
    progress : called as ``progress(done, total)`` after each batch of runs

    Returns
    -------
    Validation, with ``passed``, ``certified_margin``, ``summary()`` and ``write(folder)``.
    """
    from designer.cluster import open_pool

    if isinstance(seeds, numbers.Integral):
        seeds = range(mission.simulation.seed, mission.simulation.seed + seeds)
    with open_pool(jobs) as pool:
        proof = validate_assessed(assess(mission, design, certify_any=True), seeds, pool=pool, progress=progress)
    return _as(Validation, proof)


def fit_map(mission: Mission, design: Design, run: Run, *, input_noise: str | None = None, index: int = 0) -> FieldMap:
    """The GP maps of the field from the samples of run ``index``.

    Parameters
    ----------
    mission : Mission; design : Design, the design ``run`` followed
    run : Run, from :func:`simulate` (with its measurements)
    input_noise : what the noisy-input model is given: "observed", "corrected" or "design"
        (default the mission's ``map.input_noise``)

    Returns
    -------
    FieldMap, with the grid (m), the true field, and per model (``true_positions``,
    ``estimated_positions``, ``noisy_input``) the mean and standard deviation (field units) and
    its metrics (nRMSE dimensionless, NLPD in nats).
    """
    from designer.mapping.fieldmap import fit_map as _fit_map
    from designer.mapping.fieldmap import input_noise as _input_noise

    if not run.measurements:
        raise ValueError("the run was simulated with record=False: it has no measurements to map")
    kind = input_noise or mission.map.input_noise
    noises = _input_noise(mission, design, run, index)
    if kind not in noises:
        raise ValueError(f"input_noise must be one of {', '.join(noises)}, got {kind!r}")
    return _fit_map(mission, run.measurements[index], noises[kind])


def run(mission: Mission, kind: str | None = None) -> Result:
    """Design, simulate, validate and map ``mission``: what ``designer run`` does.

    Parameters
    ----------
    mission : Mission, from :func:`load_mission`
    kind : "heuristic" or "optimised" (default the mission's ``design.kind``)

    Returns
    -------
    Result, every stage's output (``design``, ``run``, ``design_checks``, ``run_checks``,
    ``fieldmap``), ``passed`` (whether every check passed; when not, a warning names the failed
    checks on the ``designer`` logger), ``timing`` (s per stage), ``summary()`` (the content of
    ``summary.json``) and ``write(folder)``.
    """
    result = _as(Result, run_mission(mission, kind))
    if not result.passed:
        failed = [c.name for c in result.design_checks + result.run_checks if not c.passed]
        log.warning(f"{mission.source}: the {result.design.kind} design fails validation ({', '.join(failed)}): "
                    "result.passed is False")
    return result

