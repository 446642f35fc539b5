"""The map over many disturbance draws: how its quality spreads across runs of one design.

One run's map metrics depend on its draw of the disturbance and of the sensor noise; with the few
dozen samples of a short mission, the ranking of two models on one run can be chance. A study
simulates the design under ``K`` seeds, fits the three models of :mod:`designer.mapping.fieldmap` to each
run (with the input noise the mission's ``map.input_noise`` names) and reports each metric's spread
per model, and for each pair of models the fraction of runs in which one is at least as accurate on
the band as the other.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from designer.mapping.fieldmap import MODELS, Metrics, fit_map, input_noise
from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.simulation.loop import simulate

#: The metrics of a study, the fields of :class:`designer.mapping.fieldmap.Metrics` in order.
METRICS = tuple(f.name for f in fields(Metrics))

#: The pairs of models compared run by run: (a, b) asks how often a is no worse than b on the band.
PAIRS = (("noisy_input", "estimated_positions"), ("noisy_input", "true_positions"),
         ("true_positions", "estimated_positions"))

#: Runs simulated together (memory grows with the batch: the states of every step are kept).
BATCH = 25

#: The 2σ calibration on the band counted as honest: a bar of issue 6, and near the 0.954 of a
#: Gaussian error.
CALIBRATION_RANGE = (0.9, 0.99)


@dataclass(frozen=True)
class MapStudy:
    """The map metrics of one design over many runs.

    seeds : tuple of int, shape (K,), the disturbance seed of each run
    metrics : dict of model name → ndarray, shape (K, len(METRICS)), run by run
    input_noise : str, the kind of input noise the noisy-input model was given
    """

    seeds: tuple[int, ...]
    metrics: dict[str, np.ndarray]
    input_noise: str

    def column(self, model: str, metric: str) -> np.ndarray:
        """One metric of one model over the runs, shape (K,)."""
        return self.metrics[model][:, METRICS.index(metric)]


def map_study(mission: Mission, design: Design, seeds, progress=None) -> MapStudy:
    """Simulate ``design`` once per seed and fit the map of each run.

    progress : callable(done, total), optional, called after each batch
    """
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("a map study needs at least one seed")
    kind = mission.map.input_noise
    rows: dict[str, list] = {name: [] for name in MODELS}
    for start in range(0, len(seeds), BATCH):
        batch = seeds[start : start + BATCH]
        run = simulate(mission, design, batch)
        for i in range(len(batch)):
            fmap = fit_map(mission, run.measurements[i], input_noise(mission, design, run, i)[kind])
            for name, model in fmap.models.items():
                rows[name].append([getattr(model.metrics, m) for m in METRICS])
        if progress is not None:
            progress(start + len(batch), len(seeds))
    return MapStudy(seeds, {name: np.array(r) for name, r in rows.items()}, kind)


def study_report(study: MapStudy) -> dict:
    """The study as a JSON-ready dict: per model and metric the mean, std, median, min and max over
    the runs; per model the fraction of runs with band calibration within :data:`CALIBRATION_RANGE`;
    per ordered pair of models ``a_vs_b`` the fraction of runs with ``nrmse_band(a) ≤ nrmse_band(b)``
    and the median of their ratio."""
    lo, hi = CALIBRATION_RANGE
    models = {}
    for name in study.metrics:
        stats = {}
        for metric in METRICS:
            v = study.column(name, metric)
            stats[metric] = {"mean": float(v.mean()), "std": float(v.std()), "median": float(np.median(v)),
                             "min": float(v.min()), "max": float(v.max())}
        cal = study.column(name, "calibration_band")
        stats["calibration_in_range"] = float(np.mean((cal >= lo) & (cal <= hi)))
        models[name] = stats
    pairs = {}
    for a, b in PAIRS:
        ra, rb = study.column(a, "nrmse_band"), study.column(b, "nrmse_band")
        pairs[f"{a}_vs_{b}"] = {"no_worse_on_band": float(np.mean(ra <= rb)),
                                "median_ratio_band": float(np.median(ra / rb))}
    return {"runs": len(study.seeds), "seeds": [study.seeds[0], study.seeds[-1]], "input_noise": study.input_noise,
            "calibration_range": list(CALIBRATION_RANGE), "models": models, "pairs": pairs}


def markdown(report: dict) -> str:
    """The study as a markdown table (band metrics, mean ± std over the runs) and pair lines."""
    k = report["runs"]
    lines = [f"Map over {k} runs (seeds {report['seeds'][0]}–{report['seeds'][1]}), noisy-input model given the "
             f"{report['input_noise']} input noise; mean ± std over the runs.", "",
             "| model | nRMSE band | nRMSE grid | 2σ calibration band | runs with calibration in "
             f"[{report['calibration_range'][0]}, {report['calibration_range'][1]}] | NLPD band |",
             "|---|---|---|---|---|---|"]
    for name, s in report["models"].items():
        cell = lambda m, f=".4f": f"{s[m]['mean']:{f}} ± {s[m]['std']:{f}}"  # noqa: E731
        lines.append(f"| {name} | {cell('nrmse_band')} | {cell('nrmse')} | {cell('calibration_band', '.3f')} | "
                     f"{s['calibration_in_range']:.0%} | {cell('nlpd_band', '.3f')} |")
    lines.append("")
    for pair, p in report["pairs"].items():
        a, b = pair.split("_vs_")
        lines.append(f"- {a} no worse than {b} on the band in {p['no_worse_on_band']:.0%} of runs "
                     f"(median nRMSE ratio {p['median_ratio_band']:.3f})")
    return "\n".join(lines) + "\n"
