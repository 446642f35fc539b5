"""Figures of a run: the paper's Figs. 1–6 and V(t) against its bounds (DESIGN.md §7).

Every function takes ``ax=None`` (or ``axes=None``), draws on it or on a new figure, and returns
what it drew on. The Agg backend is used: figures are files, never windows.
"""

from __future__ import annotations

from contextlib import contextmanager

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from designer.dwell import Rates  # noqa: E402
from designer.fieldmap import FieldMap  # noqa: E402
from designer.mission import Mission  # noqa: E402
from designer.phases import Design  # noqa: E402
from designer.simulation import Run  # noqa: E402

#: Formats a figure can be written in, and the resolution of its raster (PNG) copy.
FORMATS = ("png", "pdf", "svg")
DEFAULT_DPI = 170

#: The formats and dpi figures are written in (see :func:`set_output`); PNG always, since the
#: run report embeds it.
_output = {"formats": ("png",), "dpi": DEFAULT_DPI}

_GPS_COLOUR = "#d9f0d3"
_PHASE_COLOURS = {"A": "#4daf4a", "U1": "#ff7f00", "U2": "#377eb8", "U3": "#e41a1c"}
_LABELS = {"true_positions": "GP on true positions", "estimated_positions": "GP on estimated positions",
           "noisy_input": "noisy-input GP"}


def parse_formats(text: str) -> tuple[str, ...]:
    """The formats of ``--format png,pdf,svg``, PNG first and always included.

    Raises
    ------
    ValueError
        Naming the unknown format, when one is not in :data:`FORMATS`.
    """
    asked = [f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()]
    unknown = [f for f in asked if f not in FORMATS]
    if unknown:
        raise ValueError(f"--format: unknown format {unknown[0]!r}; choose from {', '.join(FORMATS)} (comma-separated)")
    return ("png",) + tuple(dict.fromkeys(f for f in asked if f != "png"))


def set_output(formats: tuple[str, ...] = ("png",), dpi: int = DEFAULT_DPI) -> None:
    """Set the formats (PNG is always written) and the PNG resolution (dots per inch) of every
    figure :func:`save` writes from now on."""
    _output["formats"] = parse_formats(",".join(formats))
    _output["dpi"] = int(dpi)


@contextmanager
def output(formats: tuple[str, ...] = ("png",), dpi: int = DEFAULT_DPI):
    """:func:`set_output` for the duration of a ``with`` block; the previous settings come back after."""
    before = dict(_output)
    set_output(formats, dpi)
    try:
        yield
    finally:
        _output.update(before)


def save(ax_or_axes, path) -> None:
    """Write the figure of ``ax_or_axes`` at ``path`` (a .png) and, beside it with the same stem, in
    every other format of :func:`set_output`; then close it."""
    from pathlib import Path

    path = Path(path)
    fig = np.ravel(ax_or_axes)[0].figure
    for fmt in _output["formats"]:
        target = path if fmt == "png" else path.with_suffix("." + fmt)
        fig.savefig(target, format=fmt, dpi=_output["dpi"], bbox_inches="tight")
    plt.close(fig)


def _field_label(units: str, what: str = "h") -> str:
    """An axis or colour-bar label for a field quantity: ``"h (µg/m³)"``, or ``"h"`` without units."""
    return f"{what} ({units})" if units else what


#: Steps of contour levels and colour-bar ticks: 1, 2, 2.5 or 5 times a power of ten.
_ROUND = (1, 2, 2.5, 5, 10)


def _levels(lo: float, hi: float, n: int = 20) -> np.ndarray:
    """Contour levels covering ``lo`` to ``hi`` at round steps (so the colour bar's ticks are round)."""
    return MaxNLocator(n, steps=_ROUND).tick_values(lo, hi if hi > lo else lo + 1.0)


def _colourbar(mappable, axes, label: str):
    """A colour bar for ``axes`` with at most 6 round ticks."""
    bar = np.ravel(axes)[-1].figure.colorbar(mappable, ax=list(np.ravel(axes)), shrink=0.85, label=label)
    bar.locator = MaxNLocator(6, steps=_ROUND)
    bar.update_ticks()
    return bar


def _legend_below(ax, ncol: int = 3, **kw):
    """A legend under the axes, off the data."""
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=ncol, fontsize=8, frameon=False, **kw)


def _short_label(model: str) -> str:
    """A model's name for an axis tick: "true positions", "estimated positions", "noisy-input"."""
    return _LABELS.get(model, model).replace("GP on ", "").replace("noisy-input GP", "noisy-input")


def _axes(ax, **kw):
    if ax is None:
        _, ax = plt.subplots(figsize=kw.pop("figsize", (6.4, 4.8)), subplot_kw=kw or None)
    return ax


def _outlines(region) -> list:
    """2-D outlines of a region (one per member of a union)."""
    outline = region.patch_outline()
    return outline if isinstance(outline, list) else [outline]


def _draw_gps(ax, mission: Mission, axes=(0, 1)) -> None:
    """The GPS region: its outline(s) in 2-D; for a 3-D mission its section by the plane of the
    view through the path's mean point."""
    gps = mission.gps
    label = "GPS region $X_a$"
    if gps.dim == 2:
        for k, outline in enumerate(_outlines(gps)):
            ax.add_patch(plt.Polygon(outline, closed=True, color=_GPS_COLOUR, zorder=0, label=label if k == 0 else None))
        return
    centre = mission.path.samples(401).mean(axis=0)
    (a0, a1), (b0, b1) = mission.field.domain[axes[0]], mission.field.domain[axes[1]]
    A, B = np.meshgrid(np.linspace(a0, a1, 200), np.linspace(b0, b1, 200))
    pts = np.broadcast_to(centre, A.shape + (3,)).copy()
    pts[..., axes[0]], pts[..., axes[1]] = A, B
    inside = gps.contains(pts)
    if np.any(inside):
        ax.contourf(A, B, inside.astype(float), levels=[0.5, 1.5], colors=[_GPS_COLOUR], zorder=0)
        ax.plot([], [], color=_GPS_COLOUR, lw=6, label=label + " (section)")


def _draw_path(ax, mission: Mission, axes=(0, 1), **kw) -> None:
    xy = mission.path.samples(max(400, int(40 * mission.path.length)))
    ax.plot(xy[:, axes[0]], xy[:, axes[1]], **{"color": "grey", "ls": "--", "lw": 1.2, "label": "path $x_d$", **kw})


def shade_gps(ax, t: np.ndarray, gps: np.ndarray) -> None:
    """Shade the time intervals during which the agent had GPS."""
    change = np.nonzero(np.diff(gps.astype(np.int8)))[0] + 1
    edges = np.concatenate([[0], change, [t.size - 1]])
    first = True
    for a, b in zip(edges[:-1], edges[1:]):
        if gps[a]:
            ax.axvspan(t[a], t[b], color=_GPS_COLOUR, zorder=0, label="with GPS" if first else None)
            first = False


def _survey_field(mission: Mission, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, str]:
    """The true field on the grid ``X, Y`` (a 3-D mission: on the survey plane through the path's
    mean depth) and a note saying which plane."""
    if mission.field.dim == 3:
        z0 = float(mission.path.samples(2001)[:, 2].mean())
        return mission.field.value(np.stack([X, Y, np.full_like(X, z0)], axis=-1)), f" on the survey plane z = {z0:.3g} m"
    return mission.field.value(np.stack([X, Y], axis=-1)), ""


def field_surface(mission: Mission, axes=None):
    """Fig. 1: the true field as a 3-D surface over the domain, drawn to the domain's proportions,
    beside its map seen from above with the path, sharing one colour bar in the field's unit."""
    if axes is None:
        fig = plt.figure(figsize=(12.5, 5.2), constrained_layout=True)
        axes = [fig.add_subplot(1, 2, 1, projection="3d"), fig.add_subplot(1, 2, 2)]
    surf_ax, map_ax = axes
    (x0, x1), (y0, y1) = mission.field.domain[:2]
    X, Y = np.meshgrid(np.linspace(x0, x1, 120), np.linspace(y0, y1, 120))
    H, plane = _survey_field(mission, X, Y)
    levels = _levels(float(H.min()), float(H.max()))
    label = _field_label(mission.field.units)
    surf_ax.plot_surface(X, Y, H, cmap="viridis", linewidth=0, antialiased=True, vmin=levels[0], vmax=levels[-1])
    span = max(x1 - x0, y1 - y0)
    surf_ax.set_box_aspect(((x1 - x0) / span, (y1 - y0) / span, 0.5))
    for axis in (surf_ax.xaxis, surf_ax.yaxis, surf_ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    surf_ax.set(xlabel="x (m)", ylabel="y (m)", zlabel=label, title="True scalar field" + plane)
    surf_ax.tick_params(labelsize=8)
    cs = map_ax.contourf(X, Y, H, levels=levels, cmap="viridis")
    _draw_path(map_ax, mission)
    map_ax.set(aspect="equal", xlim=(x0, x1), ylim=(y0, y1), xlabel="x (m)", ylabel="y (m)", title="Seen from above, with the path")
    map_ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, frameon=False)
    _colourbar(cs, [map_ax], label)
    return axes


def _frame(ax, mission: Mission, seen: np.ndarray) -> None:
    """Axis limits holding every point of ``seen`` (what was flown, the start, the cushions) and the
    GPS region near them, with a margin; equal aspect."""
    lo, hi = seen.min(axis=0), seen.max(axis=0)
    extent = float(max(np.max(hi - lo), 1e-9))
    if mission.gps.dim == 2:  # a 3-D region's section is shaded where it falls in the frame
        near = []
        for outline in _outlines(mission.gps):
            outline = np.asarray(outline, float)
            keep = np.all((outline >= lo - 0.5 * extent) & (outline <= hi + 0.5 * extent), axis=1)
            near.append(outline[keep])
        near = np.vstack(near + [seen])
        lo, hi = near.min(axis=0), near.max(axis=0)
    pad = 0.06 * float(max(np.max(hi - lo), 1e-9))
    ax.set(xlim=(lo[0] - pad, hi[0] + pad), ylim=(lo[1] - pad, hi[1] + pad), aspect="equal")


def _trajectory_panel(ax, mission: Mission, design: Design, run: Run, axes=(0, 1), labels: bool = True) -> None:
    i, j = axes
    names = "xyz"
    label = (lambda text: text) if labels else (lambda text: None)
    _draw_gps(ax, mission, axes)
    _draw_path(ax, mission, axes, label=label("path $x_d$"))
    ax.plot(run.x_d[:, i], run.x_d[:, j], color="k", lw=1.0, label=label(r"desired $\bar{x}_d$"))
    ax.plot(run.x[0, :, i], run.x[0, :, j], color="tab:blue", lw=1.2, label=label("true $x$"))
    ax.plot(run.x_hat[0, :, i], run.x_hat[0, :, j], color="tab:orange", lw=1.0, ls=":", label=label(r"estimate $\hat{x}$"))
    ax.plot(mission.x0[i], mission.x0[j], "o", color="tab:blue", ms=6, mec="k", label=label("start $x_0$"), zorder=5)
    cushions = np.array([ph.end for ph in design.phases if ph.kind == "U3"])
    size = 7 if len(cushions) <= 30 else 4  # a hundred cycles' marks would hide the path
    ax.plot(cushions[:, i], cushions[:, j], "x", color="tab:red", ms=size, mew=1.5 * size / 7, label=label("cushion points"), zorder=5)
    seen = np.vstack([mission.path.samples(400)[:, [i, j]], run.x_d[:, [i, j]], run.x[0][:, [i, j]],
                      np.asarray(mission.x0)[None, [i, j]], cushions[:, [i, j]]])
    _frame(ax, mission, seen)
    ax.set(xlabel=f"{names[i]} (m)", ylabel=f"{names[j]} (m)")


#: Above this ratio of the flown extent to the zoom window (± 6 × the largest position error) the
#: trajectory gets a zoomed inset at that error: at that scale x, x̂ and x̄_d are one line.
ZOOM_RATIO = 10.0


def _zoom_inset(ax, mission: Mission, design: Design, run: Run) -> None:
    """An inset beside the plot magnifying the moment of the largest estimation error ‖x − x̂‖ away
    from GPS, when the mission is too large for the errors to show; its window is boxed on the plot."""
    p = mission.p
    err = np.linalg.norm(run.x[0, :, :p] - run.x_hat[0, :, :p], axis=1)
    blind = ~run.gps[0]
    if not np.any(blind):
        return
    k = int(np.flatnonzero(blind)[np.argmax(err[blind])])
    seen = np.vstack([run.x[0, :, :2], mission.path.samples(400)[:, :2]])
    extent = float(np.max(seen.max(axis=0) - seen.min(axis=0)))
    half = max(6.0 * float(err[k]), extent / 400.0)
    if extent < ZOOM_RATIO * half:
        return
    zoom = ax.inset_axes([1.06, 0.45, 0.55, 0.55])  # beside the axes, off the data
    _trajectory_panel(zoom, mission, design, run, (0, 1), labels=False)
    c = run.x[0, k, :2]
    zoom.set(xlim=(c[0] - half, c[0] + half), ylim=(c[1] - half, c[1] + half), xlabel="", ylabel="")
    zoom.set_title(f"zoom (boxed): the largest ‖x − x̂‖ without GPS,\n{err[k]:.3g} m at t = {run.t[k]:.2f} s", fontsize=8)
    zoom.tick_params(labelsize=7)
    ax.add_patch(plt.Rectangle((c[0] - half, c[1] - half), 2 * half, 2 * half, fill=False, ec="0.2", lw=1.0, zorder=6))
    ax.annotate("zoom", (c[0] + half, c[1] + half), fontsize=7, color="0.2", xytext=(2, 2), textcoords="offset points")


def trajectory(mission: Mission, design: Design, run: Run, ax=None):
    """Fig. 2: true, estimated and desired trajectories over the path and the GPS region, framed to
    hold the path, the flight, the start, the cushion points and the GPS region near them (the
    legend under the plot). A long mission gets a zoomed inset at its largest estimation error.
    A 3-D mission gets two panels: the x–y projection and the x–z one."""
    title = f"Trajectory ({design.kind}, {design.cycles} cycle{'s' if design.cycles != 1 else ''}, {design.mission_time:.2f} s)"
    if mission.p == 3:
        if ax is None:
            _, ax = plt.subplots(2, 1, figsize=(7.0, 10.0), constrained_layout=True)
        top, side = ax
        _trajectory_panel(top, mission, design, run, (0, 1))
        _trajectory_panel(side, mission, design, run, (0, 2), labels=False)
        top.set_title(title + ": x–y projection")
        side.set_title("x–z projection (GPS region shaded)")
        handles, labels = top.get_legend_handles_labels()
        extra = [(h, lab) for h, lab in zip(*side.get_legend_handles_labels()) if lab not in labels]
        _legend_below(side, ncol=4, handles=handles + [h for h, _ in extra], labels=labels + [lab for _, lab in extra])
        return ax
    ax = _axes(ax, figsize=(7.0, 7.4))
    _trajectory_panel(ax, mission, design, run, (0, 1))
    _zoom_inset(ax, mission, design, run)
    ax.set_title(title)
    _legend_below(ax, ncol=4)
    return ax


def gp_means(mission: Mission, fmap: FieldMap, axes=None):
    """Fig. 3: the truth beside the GP mean of each model, on one colour scale in the field's unit."""
    names = list(fmap.models)
    if axes is None:
        _, axes = plt.subplots(1, 1 + len(names), figsize=(4.6 * (1 + len(names)), 4.4), constrained_layout=True)
    levels = _levels(float(fmap.truth.min()), float(fmap.truth.max()))
    panels = [("true field", fmap.truth)] + [(_LABELS.get(n, n), fmap.models[n].mean) for n in names]
    for ax, (title, values) in zip(axes, panels):
        cs = ax.contourf(fmap.xs, fmap.ys, values, levels=levels, cmap="viridis", extend="both")
        _draw_path(ax, mission, color="w", label=None)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=title)
    _colourbar(cs, axes, _field_label(mission.field.units))
    return axes


#: e2 counts as identically zero when it stays below this fraction of the largest ‖e1‖ (what is left
#: is the integrator's rounding).
E2_ZERO = 1e-6


def errors(run: Run, p: int | None = None, axes=None):
    """Fig. 4: the estimation error e1 = x − x̂ (position, metres; the other state components apart,
    in their own units) and the tracking error e2 = x̂ − x̄_d, GPS phases shaded.

    p : number of position components of the state (default: all of it). e2 is drawn only when it
    is not identically zero: the controller makes ė2 = −k2 e2, so e2 ≡ 0 whenever x̂ starts on x̄_d.
    """
    n = run.e1.shape[-1]
    p = n if p is None else p
    rest = n > p
    if axes is None:
        _, axes = plt.subplots(2 if rest else 1, 1, figsize=(8, 6.2 if rest else 4), sharex=True,
                               constrained_layout=True, squeeze=False)
        axes = axes[:, 0]
    axes = np.atleast_1d(axes)
    ax = axes[0]
    shade_gps(ax, run.t, run.gps[0])
    ax.plot(run.t, np.linalg.norm(run.e1[0][:, :p], axis=1), label=r"position error $\|x - \hat{x}\|$")
    e2 = float(np.max(np.linalg.norm(run.e2[0], axis=1)))
    note = ""
    if e2 > E2_ZERO * max(float(np.max(np.linalg.norm(run.e1[0], axis=1))), 1e-300):
        ax.plot(run.t, np.linalg.norm(run.e2[0][:, :p], axis=1), label=r"tracking error $\|\hat{x} - \bar{x}_d\|$")
    else:
        note = ("\n" + r"tracking error $e_2 = \hat{x} - \bar{x}_d \equiv 0$ ($\hat{x}$ starts on $\bar{x}_d$ and $\dot{e}_2 = -k_2 e_2$;"
                + f" at most {e2:.1e} here, from the integrator): not drawn")
    ax.set(ylabel="position error (m)", title="Estimation and tracking errors" + note, xlim=(run.t[0], run.t[-1]))
    ax.title.set_fontsize(10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if rest:
        ax = axes[1]
        shade_gps(ax, run.t, run.gps[0])
        for k in range(p, n):
            ax.plot(run.t, np.abs(run.e1[0][:, k]), label=f"$|e_{{1,{k + 1}}}|$ (state component {k + 1})")
        ax.set(ylabel="non-position error (its state unit)", xlim=(run.t[0], run.t[-1]))
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[-1].set_xlabel("t (s)")
    return axes


def measurements(mission: Mission, fmap: FieldMap, ax=None):
    """Fig. 5: where the samples were taken (true) and where the agent recorded them (estimated)."""
    ax = _axes(ax, figsize=(6.6, 6.6))
    cs = ax.contourf(fmap.xs, fmap.ys, fmap.truth, levels=_levels(float(fmap.truth.min()), float(fmap.truth.max())), cmap="viridis")
    m = fmap.measurements
    ax.plot(m.true[:, 0], m.true[:, 1], "k.", ms=4, label="true sample positions")
    ax.plot(m.estimated[:, 0], m.estimated[:, 1], "r+", ms=4, label="recorded (estimated) positions")
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{m.z.size} measurements over the true field")
    _legend_below(ax, ncol=2)
    ax.figure.colorbar(cs, ax=ax, shrink=0.8, label=_field_label(mission.field.units), ticks=MaxNLocator(6, steps=_ROUND))
    return ax


def map_metrics(fmap: FieldMap, axes=None):
    """Fig. 6, extended: per model the nRMSE on the grid and on the band, the 2σ calibration and the
    NLPD on the band."""
    names = list(fmap.models)
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
    x = np.arange(len(names))
    ticks = [_short_label(n) for n in names]
    metric = lambda key: [getattr(fmap.models[n].metrics, key) for n in names]  # noqa: E731
    ax = axes[0]
    bars = ax.bar(x - 0.2, metric("nrmse"), 0.4, label="domain grid (mostly extrapolation)")
    bars_b = ax.bar(x + 0.2, metric("nrmse_band"), 0.4, label=f"band around the path ({len(fmap.band_points)} points)")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.bar_label(bars_b, fmt="%.3f", fontsize=8)
    ax.set(ylabel="nRMSE (RMSE / range of the field)", title="Normalised RMSE",
           ylim=(0, 1.15 * max(metric("nrmse") + metric("nrmse_band"))))
    _legend_below(ax, ncol=1)
    ax = axes[1]
    bars = ax.bar(x, metric("calibration_band"), 0.5, color="tab:green")
    # Inside the bars: above them the labels would sit on the ideal line.
    ax.bar_label(bars, fmt="%.3f", fontsize=8, label_type="center", color="w", fontweight="bold")
    ax.axhline(0.9545, color="k", ls="--", lw=1, label="ideal for a Gaussian (0.954)")
    ax.set(ylim=(0, 1.05), ylabel="fraction within ±2σ", title="2σ calibration on the band")
    _legend_below(ax, ncol=1)
    ax = axes[2]
    bars = ax.bar(x, metric("nlpd_band"), 0.5, color="tab:purple")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.set(ylabel="nats (lower is better)", title="Mean negative log predictive density on the band")
    ax.margins(y=0.15)
    for ax in axes:
        ax.set_xticks(x, ticks, fontsize=9)
    return axes


def map_study(study, axes=None):
    """The map over many runs (:class:`designer.mapstudy.MapStudy`): per model the spread of the band
    nRMSE and of the band's 2σ calibration, and run by run each model's band nRMSE against the
    estimated-positions model's."""
    from designer.mapstudy import CALIBRATION_RANGE

    names = list(study.metrics)
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    ticks = [_short_label(n) for n in names]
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
    _legend_below(axes[1], ncol=2)
    ax = axes[2]
    base = study.column("estimated_positions", "nrmse_band")
    for n in names:
        if n != "estimated_positions":
            ax.plot(base, study.column(n, "nrmse_band"), "o", ms=4, alpha=0.7, label=_LABELS.get(n, n))
    values = np.concatenate([study.column(n, "nrmse_band") for n in names])
    lim = [0.95 * values.min(), 1.05 * values.max()]
    ax.plot(lim, lim, "k--", lw=1, label="equal")
    ax.set(xlim=lim, ylim=lim, xlabel="nRMSE band, GP on estimated positions", ylabel="nRMSE band, other model",
           title="Run by run (below the line: better)", aspect="equal")
    _legend_below(ax, ncol=2)
    return axes


def _model_maps(mission: Mission, fmap: FieldMap, values: dict, title: str, cmap: str, label: str, symmetric: bool, axes):
    names = list(values)
    if axes is None:
        _, axes = plt.subplots(1, len(names), figsize=(4.6 * len(names), 4.4), constrained_layout=True)
    top = max(float(np.max(np.abs(v))) for v in values.values())
    levels = _levels(-top, top) if symmetric else _levels(0.0, top)
    m = fmap.measurements
    for ax, name in zip(np.ravel(axes), names):
        cs = ax.contourf(fmap.xs, fmap.ys, values[name], levels=levels, cmap=cmap)
        _draw_path(ax, mission, color="k", label=None)
        ax.plot(m.estimated[:, 0], m.estimated[:, 1], "w.", ms=3)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{title}: {_LABELS.get(name, name)}")
    _colourbar(cs, axes, _field_label(mission.field.units, label))
    return axes


def gp_std(mission: Mission, fmap: FieldMap, axes=None):
    """The posterior standard deviation of each model, with the path and the recorded samples."""
    return _model_maps(mission, fmap, {n: mod.std for n, mod in fmap.models.items()}, "σ", "magma", "posterior std", False, axes)


def gp_error(mission: Mission, fmap: FieldMap, axes=None):
    """The error map (prediction minus truth) of each model."""
    return _model_maps(mission, fmap, {n: mod.mean - fmap.truth for n, mod in fmap.models.items()},
                       "error", "RdBu_r", "mean − truth", True, axes)


def lyapunov(mission: Mission, design: Design, run: Run, rates: Rates, ax=None):
    """V(t) of the run against V_u, V_l and the design's planned bound V̄(t), GPS phases shaded."""
    ax = _axes(ax, figsize=(8, 4.4))
    shade_gps(ax, run.t, run.gps[0])
    ax.semilogy(run.t, np.maximum(run.V[0], 1e-16), color="tab:blue", label="V(t), simulated")
    ax.semilogy(run.t, design.bound(rates, run.t), color="k", ls="--", lw=1.0, label=r"planned bound $\bar{V}(t)$")
    ax.axhline(mission.V_u, color="tab:red", label="$V_u$")
    ax.axhline(mission.V_l, color="tab:green", label="$V_l$")
    ax.set(xlabel="t (s)", ylabel="V (m²)", title="Lyapunov function against its bounds", xlim=(run.t[0], run.t[-1]),
           ylim=(max(1e-10, float(np.min(run.V[0][run.V[0] > 0])) / 2), 2 * mission.V_u))
    _legend_outside(ax)
    return ax


def _legend_outside(ax):
    """A legend to the right of the axes, off the data."""
    return ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)


def _regroup(edges: np.ndarray, counts: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Fine histogram ``counts`` over ``edges``, cut to its occupied bins and summed into about ``bins`` bins."""
    occupied = np.nonzero(counts)[0]
    if occupied.size == 0:
        return edges[:2], counts[:1]
    counts = counts[occupied[0] : occupied[-1] + 1]
    edges = edges[occupied[0] : occupied[-1] + 2]
    group = max(1, -(-counts.size // bins))
    summed = np.concatenate([counts, np.zeros(-counts.size % group, counts.dtype)]).reshape(-1, group).sum(axis=1)
    return np.append(edges[: summed.size * group : group], edges[-1]), summed


def worst_ratio_histogram(edges: np.ndarray, counts: np.ndarray, worst_cases: dict[str, float], ax=None):
    """Histogram of the largest V/V_u of each random run (``counts`` per bin of the geometric
    ``edges``, as a campaign keeps them) on a logarithmic axis, so the random runs, the worst cases
    and the limit V = V_u are all readable on one panel."""
    ax = _axes(ax, figsize=(8, 4.2))
    wide_edges, wide = _regroup(np.asarray(edges, float), np.asarray(counts), 60)
    marks = [v for v in worst_cases.values() if v > 0] + [1.0]
    lo = min([float(wide_edges[0])] + marks) / 1.3 if counts.sum() else min(marks) / 1.3
    hi = max([float(wide_edges[-1])] + marks) * 1.3
    ax.stairs(wide, wide_edges, fill=True, color="tab:blue", alpha=0.8, label=f"{int(np.sum(counts))} random runs")
    for (name, value), colour in zip(worst_cases.items(), ("tab:red", "tab:purple", "tab:brown")):
        ax.axvline(value, color=colour, ls="--", label=f"{name}: {value:.3f}")
    ax.axvline(1.0, color="k", lw=1.5, label="$V = V_u$ (the limit)")
    ax.set_xscale("log")
    ax.set(xlim=(lo, hi), xlabel="largest V / V_u after the first exit (log scale)", ylabel="random runs",
           title="Worst V/V_u per run: random draws and the worst cases")
    _legend_outside(ax)
    return ax


def worst_run(mission: Mission, design: Design, run: Run, rates: Rates, certified_t=None, certified_V=None, ax=None,
              title: str | None = None):
    """V(t) of one run against V_u, the planned bound and (where given) the certified bound."""
    ax = lyapunov(mission, design, run, rates, ax=ax)
    if certified_t is not None:
        ax.semilogy(certified_t, certified_V, color="tab:purple", ls="-.", lw=1.0, label=r"certified bound $\bar{V}_c(t)$")
        ax.set_ylim(top=max(2 * mission.V_u, 1.5 * float(np.max(certified_V))))
        _legend_outside(ax)
    ax.set_title(title or f"Worst run: seed {run.seeds[0]}, {run.disturbance} disturbance")
    return ax


#: Past this many cycles the timeline's V(t) and GPS panels show a window of three cycles around
#: the critical one (where V comes closest to V_u); the strip above still shows the whole mission.
TIMELINE_CYCLES = 8


def _cycle_spans(design: Design) -> list[tuple[float, float]]:
    """Start and end time (s) of each cycle."""
    return [(min(ph.t0 for ph in design.phases if ph.cycle == c), max(ph.t1 for ph in design.phases if ph.cycle == c))
            for c in range(design.cycles)]


def timeline_window(design: Design, run: Run) -> tuple[float, float, int]:
    """The time window (s) the timeline's V(t) and GPS panels show, and the critical cycle (0-based):
    the whole run for a short mission; past :data:`TIMELINE_CYCLES` cycles, three median cycle
    lengths from one before the excursion of the cycle in which the run's V peaks highest away
    from GPS."""
    spans = _cycle_spans(design)
    # The peak of V away from GPS: from each cycle's U1 to its end (V0 at t = 0 is not a peak).
    away = [min(ph.t0 for ph in design.phases if ph.cycle == c and ph.kind != "A") for c in range(design.cycles)]
    peaks = [float(np.max(run.V[0][(run.t >= a) & (run.t < b)], initial=0.0)) for a, (_, b) in zip(away, spans)]
    worst = int(np.argmax(peaks))
    if design.cycles <= TIMELINE_CYCLES:
        return float(run.t[0]), float(run.t[-1]), worst
    # Three cycles of the median length, the critical excursion in the middle one (a cycle's A
    # phase can be far longer than the rest: the first often flies out from deep inside X_a).
    typical = float(np.median([b - a for a, b in spans]))
    start = max(float(run.t[0]), away[worst] - typical)
    return start, min(float(run.t[-1]), start + 3 * typical), worst


def phase_timeline(mission: Mission, design: Design, run: Run, rates: Rates, certified_t=None, certified_V=None, axes=None):
    """The phase timeline: the phases A/U1/U2/U3 over the mission (top), V̄(t) and the simulated
    V(t) against V_u and V_l (middle), and the GPS flag of the run beside the design's A phases
    (bottom); at the right, cycle by cycle, each phase over the time since the cycle began. A
    mission of more than :data:`TIMELINE_CYCLES` cycles shows V(t) and the GPS flag over three
    cycles' time around the critical one (:func:`timeline_window`), boxed on the strip above."""
    if axes is None:
        fig = plt.figure(figsize=(13, 7.2), constrained_layout=True)
        grid = fig.add_gridspec(3, 2, width_ratios=(2.4, 1), height_ratios=(0.7, 2.2, 0.8))
        strip = fig.add_subplot(grid[0, 0])
        v_ax = fig.add_subplot(grid[1, 0])
        axes = [strip, v_ax, fig.add_subplot(grid[2, 0], sharex=v_ax), fig.add_subplot(grid[:, 1])]
    strip, v_ax, gps_ax, cyc_ax = axes
    t0, t1, worst = timeline_window(design, run)
    long = design.cycles > TIMELINE_CYCLES
    for ph in design.phases:
        strip.broken_barh([(ph.t0, ph.duration)], (0, 1), color=_PHASE_COLOURS[ph.kind], lw=0)
    if not long:
        for c, (start, _) in enumerate(_cycle_spans(design)):
            strip.text(start, 1.08, f"cycle {c + 1}", fontsize=7, va="bottom")
    else:
        strip.add_patch(plt.Rectangle((t0, -0.04), t1 - t0, 1.08, fill=False, ec="k", lw=1.2, clip_on=False))
        strip.text(t1, 1.08, f" boxed, below: around cycle {worst + 1}, where V peaks highest without GPS",
                   fontsize=7, va="bottom", ha="right" if t1 > 0.6 * run.t[-1] else "left")
    strip.set(ylim=(0, 1.45), yticks=[], xlim=(run.t[0], run.t[-1]), xlabel="t (s)" if long else None,
              title=f"Phase timeline: {design.kind} design, {design.cycles} cycle{'s' if design.cycles != 1 else ''}, "
                    f"{design.mission_time:.2f} s")
    handles = [plt.Rectangle((0, 0), 1, 1, color=_PHASE_COLOURS[k]) for k in _PHASE_COLOURS]
    names = ["A (in GPS)", "U1 (out to the path)", "U2 (along the path)", "U3 (back to the cushion)"]
    strip.legend(handles, names, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    if not long:
        plt.setp(strip.get_xticklabels(), visible=False)
    shade_gps(v_ax, run.t, run.gps[0])
    v_ax.semilogy(run.t, np.maximum(run.V[0], 1e-16), color="tab:blue", lw=1.0, label="V(t), simulated")
    v_ax.semilogy(run.t, design.bound(rates, run.t), color="k", ls="--", lw=1.0, label=r"planned $\bar{V}(t)$")
    if certified_t is not None:
        v_ax.semilogy(certified_t, certified_V, color="tab:purple", ls="-.", lw=1.0, label=r"certified $\bar{V}_c(t)$")
    v_ax.axhline(mission.V_u, color="tab:red", lw=1.0, label="$V_u$")
    v_ax.axhline(mission.V_l, color="tab:green", lw=1.0, label="$V_l$")
    positive = run.V[0][run.V[0] > 0]
    # Below V_l / 1000 lies only the sliding mode's rounding noise.
    v_ax.set(ylabel="V (m²)", ylim=(max(mission.V_l * 1e-3, float(positive.min()) / 2 if positive.size else 0.0), 3 * mission.V_u))
    _legend_outside(v_ax)
    plt.setp(v_ax.get_xticklabels(), visible=False)
    planned = np.zeros(run.t.size, bool)
    for ph in design.phases:
        if ph.with_gps:
            planned |= (run.t >= ph.t0) & (run.t < ph.t1)
    planned |= run.t >= design.mission_time
    gps_ax.fill_between(run.t, 0, planned.astype(float), step="post", color=_PHASE_COLOURS["A"], alpha=0.3, lw=0,
                        label="planned (A phases)")
    gps_ax.step(run.t, run.gps[0].astype(float), where="post", color="k", lw=1.0, label="simulated GPS flag")
    gps_ax.set(ylim=(-0.1, 1.25), yticks=[0, 1], yticklabels=["no", "yes"], ylabel="GPS", xlabel="t (s)", xlim=(t0, t1))
    _legend_outside(gps_ax)
    spans = _cycle_spans(design)
    for ph in design.phases:
        cyc_ax.broken_barh([(ph.t0 - spans[ph.cycle][0], ph.duration)], (ph.cycle + 0.6, 0.8), color=_PHASE_COLOURS[ph.kind], lw=0)
    cyc_ax.set(ylim=(design.cycles + 0.5, 0.5), xlabel="time since the cycle began (s)", ylabel="cycle",
               title="Phases cycle by cycle")
    cyc_ax.yaxis.set_major_locator(MaxNLocator(integer=True, nbins=12))
    lengths = np.array([b - a for a, b in spans])
    typical = float(np.sort(lengths)[-2]) if lengths.size > 2 else float(lengths.max())
    if lengths.max() > 1.5 * typical:
        # One cycle (often the first, flying out from deep inside the GPS region) far longer than
        # the rest would squash them all: cut it at the axis and say how long it is.
        cyc_ax.set_xlim(0, 1.15 * typical)
        for c in np.flatnonzero(lengths > 1.15 * typical):
            cyc_ax.text(1.13 * typical, c + 1, f"{lengths[c]:.1f} s →", fontsize=7, ha="right", va="center",
                        bbox=dict(fc="w", ec="none", pad=0.5))
    else:
        cyc_ax.set_xlim(left=0)
    return axes


def comparison(table: dict, axes=None):
    """The compared designs side by side — mission time, least feasible v_max, worst V/V_u, map
    nRMSE on the band — each marked passed or failed, on the seeds the comparison used. When no
    design can fly the mission, one panel: the least feasible v_max of each against the mission's."""
    order = [k for k in ("heuristic", "heuristic_best", "optimised", "optimised_uncertified", "optimised_paper_bound",
                         "optimised_sharp_bound") if k in table]
    names = {"heuristic": "heuristic", "heuristic_best": "heuristic\n(best weights)", "optimised": "optimised" + ("\n(certified)" if table.get("optimised", {}).get("certified_accounting") else ""),
             "optimised_uncertified": "optimised\n(uncertified)", "optimised_paper_bound": "optimised\n(paper's bound)",
             "optimised_sharp_bound": "optimised\n(sharp bound)"}
    seeds = len(table.get("seeds", []))
    colours = {"heuristic": "tab:grey", "heuristic_best": "tab:olive", "optimised": "tab:blue", "optimised_uncertified": "tab:cyan",
               "optimised_paper_bound": "tab:purple", "optimised_sharp_bound": "tab:purple"}
    flown = [k for k in order if "error" not in table[k]]
    mark = lambda k: ("✓ passed" if table[k].get("passed") else ("✗ cannot fly it" if "error" in table[k] else "✗ failed"))  # noqa: E731
    title = f"Designs compared on {seeds} disturbance seed{'s' if seeds != 1 else ''} (✓ passed validation, ✗ failed)"
    if not flown:
        ax = _axes(axes if axes is None else np.ravel(axes)[0], figsize=(6.4, 4.2))
        values = [table[k].get("min_feasible_v_max", np.nan) for k in order]
        bars = ax.bar(range(len(order)), values, color=[colours[k] for k in order])
        ax.bar_label(bars, labels=[f"{v:.3g}" if np.isfinite(v) else "" for v in values], fontsize=8)
        for i, v in enumerate(values):
            if not np.isfinite(v):
                ax.text(i, 0, "none found:\nthe limit is\nnot v_max", ha="center", va="bottom", fontsize=8)
        v_max = table.get("v_max")
        if v_max is not None:
            ax.axhline(v_max, color="tab:red", ls="--", lw=1, label=f"the mission's v_max ({v_max:g} m/s)")
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax.set_xticks(range(len(order)), [f"{names[k]}\n{mark(k)}" for k in order], fontsize=8)
        ax.set(ylabel="least feasible v_max (m/s)",
               title=f"No design can fly the mission: the v_max each would need\n(≤ {table.get('max_cycles', 100)} cycles)")
        ax.title.set_fontsize(10)
        ax.margins(y=0.15)
        return ax
    panels = [("mission time (s)", lambda e: e["mission_time"]),
              ("least feasible v_max (m/s)", lambda e: e["min_feasible_v_max"]),
              ("worst V / V_u in simulation", lambda e: e["worst_V_ratio"]),
              ("map nRMSE on the band\n(GP on estimated positions)", lambda e: e.get("map", {}).get("estimated_positions", {}).get("nrmse_band", np.nan))]
    if axes is None:
        _, axes = plt.subplots(1, len(panels), figsize=(4.0 * len(panels), 4.2), constrained_layout=True)
    for ax, (panel, value) in zip(axes, panels):
        bars = ax.bar(range(len(flown)), [value(table[k]) for k in flown], color=[colours[k] for k in flown])
        ax.bar_label(bars, fmt="%.3g", fontsize=8)
        ax.set_xticks(range(len(flown)), [f"{names[k]}\n{mark(k)}" for k in flown], fontsize=7 if len(flown) > 4 else 8)
        ax.set_title(panel, fontsize=10)
        ax.margins(y=0.15)
    grounded = [f"{names[k]} (needs v_max ≥ {table[k]['min_feasible_v_max']:.3g} m/s)" for k in order if k not in flown]
    if grounded:
        title += "\ncannot fly the mission at its v_max: " + ", ".join(grounded)
    axes[0].figure.suptitle(title, fontsize=11)
    return axes
