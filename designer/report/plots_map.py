"""Figures of the map: the GP means (paper Fig. 3), the samples (Fig. 5), the metrics (Fig. 6),
each model's standard deviation and error, the map over many runs, and the design's map predicted before flight."""

from __future__ import annotations

import numpy as np

from designer.mapping.fieldmap import FieldMap
from designer.mission.model import Mission
from designer.report.plots import (LABELS, colourbar, draw_path, field_label, legend_below, map_panels, new_axes, outlines,
                                   plt, round_levels, short_label)


def gp_means(mission: Mission, fmap: FieldMap, axes=None):
    """Fig. 3: the truth beside the GP mean of each model, on one colour scale in the field's unit."""
    names = list(fmap.models)
    if axes is None:
        axes = map_panels(1 + len(names), mission.field.domain)
    levels = round_levels(float(fmap.truth.min()), float(fmap.truth.max()))
    panels = [("true field", fmap.truth)] + [(LABELS.get(n, n), fmap.models[n].mean) for n in names]
    for ax, (title, values) in zip(axes, panels):
        cs = ax.contourf(fmap.xs, fmap.ys, values, levels=levels, cmap="viridis", extend="both")
        draw_path(ax, mission, color="w", label=None)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=title)
    colourbar(cs, axes, field_label(mission.field.units))
    return axes


def measurements(mission: Mission, fmap: FieldMap, ax=None):
    """Fig. 5: where the samples were taken (true) and where the agent recorded them (estimated)."""
    ax = new_axes(ax, figsize=(6.6, 6.6))
    cs = ax.contourf(fmap.xs, fmap.ys, fmap.truth, levels=round_levels(float(fmap.truth.min()), float(fmap.truth.max())), cmap="viridis")
    m = fmap.measurements
    ax.plot(m.true[:, 0], m.true[:, 1], "k.", ms=4, label="true sample positions")
    ax.plot(m.estimated[:, 0], m.estimated[:, 1], "r+", ms=4, label="recorded (estimated) positions")
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{m.z.size} measurements over the true field")
    legend_below(ax, ncol=2)
    colourbar(cs, [ax], field_label(mission.field.units))
    return ax


def map_metrics(fmap: FieldMap, axes=None):
    """Fig. 6, extended: per model the nRMSE on the grid and on the band, the 2σ calibration and the
    NLPD on the band."""
    names = list(fmap.models)
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
    x = np.arange(len(names))
    ticks = [short_label(n) for n in names]
    metric = lambda key: [getattr(fmap.models[n].metrics, key) for n in names]  # noqa: E731
    ax = axes[0]
    bars = ax.bar(x - 0.2, metric("nrmse"), 0.4, label="domain grid (mostly extrapolation)")
    bars_b = ax.bar(x + 0.2, metric("nrmse_band"), 0.4, label=f"band around the path ({len(fmap.band_points)} points)")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.bar_label(bars_b, fmt="%.3f", fontsize=8)
    ax.set(ylabel="nRMSE (RMSE / range of the field)", title="Normalised RMSE",
           ylim=(0, 1.15 * max(metric("nrmse") + metric("nrmse_band"))))
    legend_below(ax, ncol=1)
    ax = axes[1]
    bars = ax.bar(x, metric("calibration_band"), 0.5, color="tab:green")
    # Inside the bars: above them the labels would sit on the ideal line.
    ax.bar_label(bars, fmt="%.3f", fontsize=8, label_type="center", color="w", fontweight="bold")
    ax.axhline(0.9545, color="k", ls="--", lw=1, label="ideal for a Gaussian (0.954)")
    # Zoomed on what matters: a well-calibrated model sits near 0.954, and from 0 the differences
    # between models there would not show.
    low = min(0.85, float(np.min(metric("calibration_band"))) - 0.05)
    ax.set(ylim=(max(0.0, low), 1.0), ylabel="fraction within ±2σ", title="2σ calibration on the band")
    legend_below(ax, ncol=1)
    ax = axes[2]
    bars = ax.bar(x, metric("nlpd_band"), 0.5, color="tab:purple")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.set(ylabel="nats (lower is better)", title="Mean negative log predictive density on the band")
    ax.margins(y=0.15)
    for ax in axes:
        ax.set_xticks(x, ticks, fontsize=9)
    return axes


def map_study(study, axes=None):
    """The map over many runs (:class:`designer.mapping.mapstudy.MapStudy`): per model the spread of the band
    nRMSE and of the band's 2σ calibration, and run by run each model's band nRMSE against the
    estimated-positions model's."""
    from designer.mapping.mapstudy import CALIBRATION_RANGE

    names = list(study.metrics)
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    ticks = [short_label(n) for n in names]
    jitter = np.random.default_rng(0).uniform(-0.12, 0.12, len(study.seeds))
    for ax, metric, title, ylabel in ((axes[0], "nrmse_band", "nRMSE on the band", "nRMSE (RMSE / range of the field)"),
                                      (axes[1], "calibration_band", "2σ calibration on the band", "fraction within ±2σ")):
        data = [study.column(n, metric) for n in names]
        ax.boxplot(data, widths=0.5, showfliers=False)
        for i, v in enumerate(data):
            ax.plot(i + 1 + jitter, v, ".", color="tab:blue", alpha=0.5, ms=4)
        ax.set_xticks(np.arange(1, len(names) + 1), ticks, fontsize=9)
        ax.set(title=f"{title}, {len(study.seeds)} runs", ylabel=ylabel)
    axes[1].axhspan(*CALIBRATION_RANGE, color="tab:green", alpha=0.15, label="0.9 – 0.99")
    axes[1].axhline(0.9545, color="k", ls="--", lw=1, label="ideal for a Gaussian (0.954)")
    legend_below(axes[1], ncol=2)
    ax = axes[2]
    base = study.column("estimated_positions", "nrmse_band")
    for n in names:
        if n != "estimated_positions":
            ax.plot(base, study.column(n, "nrmse_band"), "o", ms=4, alpha=0.7, label=LABELS.get(n, n))
    values = np.concatenate([study.column(n, "nrmse_band") for n in names])
    lim = [0.95 * values.min(), 1.05 * values.max()]
    ax.plot(lim, lim, "k--", lw=1, label="equal")
    ax.set(xlim=lim, ylim=lim, xlabel="nRMSE band, GP on estimated positions", ylabel="nRMSE band, other model",
           title="Run by run (below the line: better)", aspect="equal")
    legend_below(ax, ncol=2)
    return axes


def _model_maps(mission: Mission, fmap: FieldMap, values: dict, title: str, cmap: str, label: str, symmetric: bool, axes):
    names = list(values)
    if axes is None:
        axes = map_panels(len(names), mission.field.domain)
    top = max(float(np.max(np.abs(v))) for v in values.values())
    levels = round_levels(-top, top) if symmetric else round_levels(0.0, top)
    m = fmap.measurements
    for ax, name in zip(np.ravel(axes), names):
        cs = ax.contourf(fmap.xs, fmap.ys, values[name], levels=levels, cmap=cmap)
        draw_path(ax, mission, color="k", label=None)
        ax.plot(m.estimated[:, 0], m.estimated[:, 1], "w.", ms=3)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{title}: {LABELS.get(name, name)}")
    colourbar(cs, axes, field_label(mission.field.units, label))
    return axes


def gp_std(mission: Mission, fmap: FieldMap, axes=None):
    """The posterior standard deviation of each model, with the path and the recorded samples."""
    return _model_maps(mission, fmap, {n: mod.std for n, mod in fmap.models.items()}, "σ", "magma", "posterior std", False, axes)


def gp_error(mission: Mission, fmap: FieldMap, axes=None):
    """The error map (prediction minus truth) of each model."""
    return _model_maps(mission, fmap, {n: mod.mean - fmap.truth for n, mod in fmap.models.items()},
                       "error", "RdBu_r", "mean − truth", True, axes)


def predicted_std(mission: Mission, prediction, ax=None):
    """The design's predicted posterior std before flight (designer.mapping.prediction.Prediction),
    with the path, the GPS region's outline (2-D) and the planned samples, each drawn the larger the
    more of its noise variance is position error (a sample late in a stay outside GPS is worth less)."""
    ax = new_axes(ax, figsize=(6.6, 6.6))
    std = prediction.std
    cs = ax.contourf(prediction.xs, prediction.ys, std, levels=round_levels(0.0, float(std.max())), cmap="magma")
    if mission.gps.dim == 2:  # its outline: a filled region would hide the std beneath
        for k, outline in enumerate(outlines(mission.gps)):
            ax.add_patch(plt.Polygon(outline, closed=True, fill=False, ec="tab:green", lw=1.5,
                                     label="GPS region $X_a$" if k == 0 else None))
    draw_path(ax, mission, color="0.8", label="path")
    xy, extra = prediction.positions, prediction.extra_noise_var
    share = extra / (extra + prediction.hyperparameters.noise**2)
    ax.scatter(xy[:, 0], xy[:, 1], s=6 + 60 * share, c="c", ec="k", lw=0.4, zorder=3,
               label=f"planned samples ({len(xy)}; size: share of position error in their noise)")
    source = "map.prior" if prediction.source == "prior" else "hyperparameters fitted on this run's map"
    p = prediction.to_dict()
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)",
           title=f"Predicted posterior std before flight ({source})\n"
                 f"domain mean {p['mean_std']:.3g}, max {p['max_std']:.3g}; band mean {p['mean_std_band']:.3g}, "
                 f"max {p['max_std_band']:.3g}")
    legend_below(ax, ncol=1)
    colourbar(cs, [ax], field_label(mission.field.units, "predicted posterior std"))
    return ax
