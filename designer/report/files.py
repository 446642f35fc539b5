"""Results of a run as files: ``summary.json``, ``phases.csv``, ``run.npz`` and the figures.

Everything is written to a new version of the results folder and swapped into place at the end
(designer.report.outputs), so a run that fails half-way never replaces a good result.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from designer.report import outputs

from designer.report import plots

from designer.report import plots_campaign

from designer.report import plots_map

from designer.report import plots_mission

from designer.mapping.fieldmap import FieldMap
from designer.pipeline import Result
from designer.planning.dwell import rates
from designer.geometry import RoundedPolyline
from designer.planning.peaks import reference_peaks
from designer.planning.phases import Design, table_columns
from designer.prove.validation import run_summary
from designer.report import plots_run
from designer.report.html import write_report


def design_summary(design: Design, mission) -> dict:
    """The design part of ``summary.json``."""
    return {
        "kind": design.kind,
        "certified": design.certified,
        "feasible": design.feasible,
        "problems": list(design.problems),
        "cycles": design.cycles,
        "mission_time": design.mission_time,
        "path_coverage": design.path_coverage(mission.path.length, mission.path.closed),
        "peak_speed": design.peak_speed,
        "v_max": mission.design.v_max,
        "a_max": mission.design.a_max,
        "reference": reference_peaks(design, mission.path).to_dict(),
        "path_flown": mission.path.summary() if isinstance(mission.path, RoundedPolyline) else None,
        "solver": design.solver,
        "phases": [ph.to_row() for ph in design.phases],
    }


def map_summary(fmap: FieldMap, mission) -> dict:
    """The map part of ``summary.json``: which input noise the noisy-input model was given (None
    without that model), whether the hyperparameters were fixed by ``map.hyperparameters`` rather
    than fitted, and per model its metrics and hyperparameters."""
    out: dict = {"measurements": int(fmap.measurements.z.size), "band_points": len(fmap.band_points),
                 "input_noise": mission.map.input_noise if "noisy_input" in fmap.models else None,
                 "hyperparameters_fixed": mission.map.hyperparameters is not None}
    for name, model in fmap.models.items():
        hp = model.gp.hyperparameters_
        out[name] = {
            **vars(model.metrics),
            "hyperparameters": {"amplitude": hp.amplitude, "length_scale": hp.length_scale, "noise": hp.noise},
            "log_marginal_likelihood": model.gp.log_marginal_likelihood_,
            "jitter": model.gp.jitter_,
        }
    return out


def summary(result: Result, command: list[str] | None = None, timing: dict[str, float] | None = None) -> dict:
    """The machine-readable summary of a pipeline run (the contract later tools read; its schema is
    ``designer/schemas/summary.schema.json``).

    command : the command line recorded in ``provenance`` (default ``sys.argv``)
    timing : the writer's own stages (s), after the pipeline's ``result.timing``
    """
    from designer.report.provenance import provenance

    m, r = result.mission, result.rates
    checks = [{**c.to_dict(), "scope": "design"} for c in result.design_checks]
    checks += [{**c.to_dict(), "scope": "run"} for c in result.run_checks]
    run = run_summary(m, result.run, 0, result.assessment.exit_levels, result.assessment.claim)
    return {
        "mission": {"name": m.name, "source": m.source, "warnings": list(m.warnings), "n": m.n, "p": m.p},
        "dwell": {
            "bound": r.bound, "lambda_a": r.lambda_a, "lambda_u": r.lambda_u, "c": r.c, "gbar": r.gbar, "L_f": m.L_f,
            "grow": r.grow, "push": r.push,
            "V0": m.V0, "V_u": m.V_u, "V_l": m.V_l,
            "dt_a_min": r.dt_a_min(m.V_u), "dt_u_max": r.dt_u_max(m.V_l),
        },
        "design": design_summary(result.design, m),
        "validation": {
            "passed": result.passed,
            "failed": [c["name"] for c in checks if not c["passed"]],
            "max_V": run["max_V"], "V_u": m.V_u, "max_V_ratio": run["max_V_ratio"],
            "dwell_violations": run["dwell_violations"], "gps_flickers": run["gps_flickers"],
            "checks": checks, "stays": run["stays"],
        },
        "map": map_summary(result.fieldmap, m),
        "prediction": result.prediction.to_dict(),
        **({"map_objective": result.map_choice.to_dict()} if result.map_choice else {}),
        "timing": {**result.timing, **(timing or {})},
        # objective: map's run is of the chosen candidate's mission; the file's (which searches again) is the one to reproduce
        "provenance": provenance(result.map_choice.given if result.map_choice else m, kind=result.design.kind,
                                 seeds=list(result.run.seeds), command=command),
    }


def json_ready(value):
    """``value`` as JSON can hold it: NaN and inf as None (JSON has neither), numpy scalars as
    Python numbers, tuples as lists, recursively through dicts and lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        return json_ready(value.item())
    return value


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` (:func:`json_ready`) as indented UTF-8 JSON."""
    path.write_text(json.dumps(json_ready(data), indent=2, ensure_ascii=False) + "\n")


def write_phases_csv(path: Path, design: Design) -> None:
    """The phase table as CSV: the columns of :meth:`designer.planning.phases.Design.to_rows`, units in the
    headers, one coordinate per column; an empty cell where a phase has no arc."""
    columns = table_columns(len(design.phases[0].start), design.junctions)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        for row in design.to_rows():
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})


_save = plots.save


def figures(result: Result, folder: Path) -> None:
    """Draw the paper's Figs. 1–6, V(t) and the design's map predicted before flight into ``folder``."""
    m, d, run, fmap = result.mission, result.design, result.run, result.fieldmap
    _save(plots_mission.field_surface(m), folder / "fig1_field.png")
    _save(plots_mission.trajectory(m, d, run), folder / "fig2_trajectory.png")
    cert = result.assessment.certificate
    bound = (cert.t, np.sqrt(2.0 * cert.V_bar)) if d.certified and cert is not None else (run.t, np.sqrt(2.0 * d.bound(result.rates, run.t)))
    _save(plots_run.errors(run, m.p, bound=bound, certified=d.certified and cert is not None), folder / "fig4_errors.png")
    for name, draw in map_figures(m, fmap).items():
        draw(folder / name)
    _save(plots_map.predicted_std(m, result.prediction), folder / "fig11_predicted_std.png")
    if d.certified:
        _save(plots_run.worst_run(m, d, run, result.rates, cert.t, cert.V_bar, title="Lyapunov function against its bounds"),
              folder / "fig7_lyapunov.png")
    else:
        _save(plots_run.lyapunov(m, d, run, result.rates), folder / "fig7_lyapunov.png")


def map_figures(mission, fmap: FieldMap) -> dict:
    """The map's figures — GP means (Fig. 3), samples (Fig. 5), metrics (Fig. 6), std and error
    maps — as file name → function writing the figure at a path (for :func:`write_files`)."""
    return {
        "fig3_gp_mean.png": lambda p: _save(plots_map.gp_means(mission, fmap), p),
        "fig5_measurements.png": lambda p: _save(plots_map.measurements(mission, fmap), p),
        "fig6_rmse.png": lambda p: _save(plots_map.map_metrics(fmap), p),
        "fig8_gp_std.png": lambda p: _save(plots_map.gp_std(mission, fmap), p),
        "fig9_gp_error.png": lambda p: _save(plots_map.gp_error(mission, fmap), p),
    }


def save_run(path: Path, result: Result) -> None:
    """The simulated run and its measurements, for refitting the map without re-simulating.

    ``meas_input_pos_<kind>`` and ``meas_input_var_<kind>`` hold each kind of
    :func:`designer.mapping.fieldmap.input_noise`, so ``designer map`` can honour any ``map.input_noise``."""
    run, meas = result.run, result.run.measurements[0]
    np.savez_compressed(
        path, t=run.t, x=run.x[0], x_hat=run.x_hat[0], x_d=run.x_d, V=run.V[0], gps=run.gps[0],
        seed=run.seeds[0], meas_t=meas.t, meas_true=meas.true, meas_estimated=meas.estimated, meas_z=meas.z, meas_V=meas.V,
        **{f"meas_input_pos_{kind}": noise.positions for kind, noise in result.input_noises.items()},
        **{f"meas_input_var_{kind}": noise.var for kind, noise in result.input_noises.items()},
    )


def load_run(path: str | os.PathLike, mission=None):
    """The measurements and a dict of kind → :class:`designer.mapping.fieldmap.InputNoise`, saved by
    :func:`save_run`; with ``mission``, checked to fit it (its position dimension, enough finite
    samples for a map).

    Raises
    ------
    MissionError
        With a one-line message naming the file and what is wrong with it.
    """
    import zipfile

    from designer.mapping.fieldmap import MIN_MEASUREMENTS, InputNoise
    from designer.mission.model import MissionError
    from designer.simulation.loop import Measurements

    def fail(message: str):
        raise MissionError(f"{path}: {message}")

    prefix = "meas_input_var_"
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        fail(f"not a run saved by designer (cannot read it: {str(exc).splitlines()[0][:80] if str(exc) else exc.__class__.__name__})")
    if not isinstance(data, np.lib.npyio.NpzFile):
        fail("is a plain array, not a run saved by designer (an .npz archive of the run's arrays)")
    try:
        with data:
            keys = ("meas_t", "meas_true", "meas_estimated", "meas_z", "meas_V")
            missing = [k for k in keys if k not in data.files]
            if missing:
                fail(f"not a run saved by designer (no {', '.join(missing)})")
            arrays = {k: np.asarray(data[k]) for k in keys}
            kinds = [key[len(prefix):] for key in data.files if key.startswith(prefix)]
            noises = {k: (np.asarray(data[f"meas_input_pos_{k}"]), np.asarray(data[f"meas_input_var_{k}"]))
                      for k in kinds if f"meas_input_pos_{k}" in data.files}
    except MissionError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        fail(f"not a run saved by designer (damaged: {exc.__class__.__name__})")
    m = arrays["meas_z"].shape[0] if arrays["meas_z"].ndim == 1 else -1
    p = arrays["meas_true"].shape[1] if arrays["meas_true"].ndim == 2 else -1
    if m < 0 or p not in (2, 3):
        fail("not a run saved by designer (its measurement arrays have the wrong shape)")
    for k, a in list(arrays.items()) + [(f"input {k}", a) for k, pair in noises.items() for a in pair]:
        if a.shape[:1] != (m,) or (a.ndim == 2 and a.shape[1] != p) or a.ndim > 2 or not np.issubdtype(a.dtype, np.number):
            fail(f"not a run saved by designer ({k} does not match the {m} measurements)")
        if not np.all(np.isfinite(a)):
            fail(f"{k} holds NaN or infinite values")
    if mission is not None:
        if p != mission.p:
            fail(f"is a {p}-D run but {mission.source} is a {mission.p}-D mission")
        if m < MIN_MEASUREMENTS:
            fail(f"holds {m} measurements; a map needs at least {MIN_MEASUREMENTS}")
    meas = Measurements(t=arrays["meas_t"], true=arrays["meas_true"], estimated=arrays["meas_estimated"],
                        z=arrays["meas_z"], V=arrays["meas_V"])
    return meas, {k: InputNoise(pos, var) for k, (pos, var) in noises.items()}


#: The files ``designer run`` owns in a results folder (the rest belongs to the other commands).
RUN_FILES = frozenset({"summary.json", "phases.csv", "run.npz", *(f"fig{i}_{n}.png" for i, n in (
    (1, "field"), (2, "trajectory"), (3, "gp_mean"), (4, "errors"), (5, "measurements"), (6, "rmse"),
    (7, "lyapunov"), (8, "gp_std"), (9, "gp_error"), (10, "timeline"), (11, "predicted_std"))), "report.html", "report.md"})


def _destination(out) -> outputs.Destination:
    return out if isinstance(out, outputs.Destination) else outputs.Destination(Path(out))


def write_results(result: Result, out) -> tuple[Path, dict]:
    """Write everything about ``result`` into the folder ``out`` (a path or a checked
    :class:`designer.report.outputs.Destination`) as one atomic change: the files of ``designer run``
    are replaced, the other commands' files kept (see designer.report.outputs).

    Returns the folder and the summary written (its timing with the figures' drawing time).
    """
    written: dict = {}

    def build(folder: Path) -> None:
        start = time.perf_counter()
        figures(result, folder)
        written["summary"] = data = summary(result, timing={"figures": time.perf_counter() - start})
        write_phases_csv(folder / "phases.csv", result.design)
        save_run(folder / "run.npz", result)
        write_json(folder / "summary.json", data)
        write_report(result, folder, data)  # report.html, report.md and their timeline figure

    return outputs.replace(_destination(out), build, RUN_FILES), written["summary"]


def write_files(out, writers: dict) -> Path:
    """Write files into the folder ``out`` (created if needed): ``writers`` maps each file name to a
    function that writes it at a given path. All are replaced in one atomic change, the folder's
    other files kept, so a failure leaves the old files as they were."""
    return outputs.write_files(_destination(out), writers)


def write_validation(validation, out) -> Path:
    """Write ``validation.json`` and its figures (the histogram of the worst V/V_u per run, V(t) of
    the worst run against the planned and certified bounds) into ``out``; with a falsification
    also its report and ``fig_falsification.png``.

    validation : designer.pipeline.Validation, with the worst run (and the falsified one) simulated
    """
    from designer.simulation.montecarlo import RATIO_EDGES, WORST_CASES

    mission, design, result = validation.mission, validation.design, validation.campaign
    data = validation.summary()
    cert = validation.assessment.certificate
    cases = {case: result.cases[case].worst[0] for case in WORST_CASES}
    counts = result.cases["random"].histogram if "random" in result.cases else np.zeros(RATIO_EDGES.size - 1, int)
    writers = {
        "fig_validation_hist.png": lambda p: _save(plots_campaign.worst_ratio_histogram(RATIO_EDGES, counts, cases), p),
        "fig_validation_worst.png": lambda p: _save(plots_run.worst_run(mission, design, validation.worst_run, rates(mission),
                                                                    cert.t, cert.V_bar), p),
    }
    found = validation.falsification
    if found is not None:
        from designer.prove import falsify

        data["falsification"] = falsify.report(found)
        writers["fig_falsification.png"] = lambda p: _save(
            plots_campaign.falsification(mission, found, validation.falsified_run, cert)[0], p)
    writers["validation.json"] = lambda p: write_json(p, data)
    return write_files(out, writers)


def write_comparison(table: dict, out, text: str) -> Path:
    """Write ``compare.json`` (``table``), ``compare.md`` (``text``, the table in Markdown:
    designer.campaign.compare.markdown) and ``fig_compare.png`` into ``out``."""
    return write_files(out, {
        "fig_compare.png": lambda p: _save(plots_campaign.comparison(table), p),
        "compare.md": lambda p: p.write_text(text),
        "compare.json": lambda p: write_json(p, table),
    })


def write_map_study(study, out) -> Path:
    """Write ``map_seeds.json``, ``map_seeds.md`` and ``fig_map_seeds.png`` of a map study into ``out``."""
    from designer.mapping.mapstudy import markdown, study_report

    data = study_report(study)
    return write_files(out, {
        "fig_map_seeds.png": lambda p: _save(plots_map.map_study(study), p),
        "map_seeds.json": lambda p: write_json(p, data),
        "map_seeds.md": lambda p: p.write_text(markdown(data)),
    })
