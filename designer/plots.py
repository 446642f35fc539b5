"""Figures of a run: the paper's Figs. 1–6 and V(t) against its bounds (DESIGN.md §7).

Every function takes ``ax=None`` (or ``axes=None``), draws on it or on a new figure, and returns
what it drew on. The Agg backend is used: figures are files, never windows.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from designer.dwell import Rates  # noqa: E402
from designer.fieldmap import FieldMap  # noqa: E402
from designer.mission import Mission  # noqa: E402
from designer.phases import Design  # noqa: E402
from designer.simulation import Run  # noqa: E402

_GPS_COLOUR = "#d9f0d3"
_LABELS = {"true_positions": "GP on true positions", "estimated_positions": "GP on estimated positions",
           "noisy_input": "noisy-input GP"}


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


def field_surface(mission: Mission, ax=None):
    """Fig. 1: the true field as a 3-D surface over the domain (a 3-D mission: on the survey plane
    through the path's mean depth)."""
    ax = _axes(ax, projection="3d", figsize=(7, 5.5))
    (x0, x1), (y0, y1) = mission.field.domain[:2]
    X, Y = np.meshgrid(np.linspace(x0, x1, 120), np.linspace(y0, y1, 120))
    title = "True scalar field"
    if mission.field.dim == 3:
        z0 = float(mission.path.samples(2001)[:, 2].mean())
        H = mission.field.value(np.stack([X, Y, np.full_like(X, z0)], axis=-1))
        title += f" on the survey plane z = {z0:.3g} m"
    else:
        H = mission.field.value(np.stack([X, Y], axis=-1))
    ax.plot_surface(X, Y, H, cmap="viridis", linewidth=0, antialiased=True)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="h", title=title)
    return ax


def _trajectory_panel(ax, mission: Mission, design: Design, run: Run, axes=(0, 1)) -> None:
    i, j = axes
    names = "xyz"
    _draw_gps(ax, mission, axes)
    _draw_path(ax, mission, axes)
    ax.plot(run.x_d[:, i], run.x_d[:, j], color="k", lw=1.0, label=r"desired $\bar{x}_d$")
    ax.plot(run.x[0, :, i], run.x[0, :, j], color="tab:blue", lw=1.2, label="true $x$")
    ax.plot(run.x_hat[0, :, i], run.x_hat[0, :, j], color="tab:orange", lw=1.0, ls=":", label=r"estimate $\hat{x}$")
    ax.plot(mission.x0[i], mission.x0[j], "o", color="tab:blue", ms=5)
    cushions = np.array([ph.end for ph in design.phases if ph.kind == "U3"])
    ax.plot(cushions[:, i], cushions[:, j], "x", color="tab:red", label="cushion points")
    # Frame what was flown (path, reference, agent) with a margin, within the field's domain.
    seen = np.vstack([mission.path.samples(400), run.x_d[:, : mission.p], run.x[0, :, : mission.p]])
    limits = []
    for k in (i, j):
        lo, hi = float(seen[:, k].min()), float(seen[:, k].max())
        pad = 0.12 * max(hi - lo, 1.0)
        d0, d1 = mission.field.domain[k]
        limits.append((max(lo - pad, d0), min(hi + pad, d1)))
    ax.set(xlim=limits[0], ylim=limits[1], aspect="equal", xlabel=f"{names[i]} (m)", ylabel=f"{names[j]} (m)")


def trajectory(mission: Mission, design: Design, run: Run, ax=None):
    """Fig. 2: true, estimated and desired trajectories over the path and the GPS region, within
    the field's domain. A 3-D mission gets two panels: the x–y projection and the x–z one."""
    title = f"Trajectory ({design.kind}, {design.cycles} cycles, {design.mission_time:.2f} s)"
    if mission.p == 3:
        if ax is None:
            _, ax = plt.subplots(2, 1, figsize=(7.0, 9.0), constrained_layout=True)
        top, side = ax
        _trajectory_panel(top, mission, design, run, (0, 1))
        _trajectory_panel(side, mission, design, run, (0, 2))
        top.set_title(title + ": x–y projection")
        side.set_title("x–z projection (GPS region shaded)")
        top.legend(loc="upper right", fontsize=7)
        return ax
    ax = _axes(ax, figsize=(6.4, 6.4))
    _trajectory_panel(ax, mission, design, run, (0, 1))
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    return ax


def gp_means(mission: Mission, fmap: FieldMap, axes=None):
    """Fig. 3: the truth beside the GP mean of each model."""
    names = list(fmap.models)
    if axes is None:
        _, axes = plt.subplots(1, 1 + len(names), figsize=(4.6 * (1 + len(names)), 4.4), constrained_layout=True)
    levels = np.linspace(fmap.truth.min(), fmap.truth.max(), 21)
    panels = [("true field", fmap.truth)] + [(_LABELS.get(n, n), fmap.models[n].mean) for n in names]
    for ax, (title, values) in zip(axes, panels):
        cs = ax.contourf(fmap.xs, fmap.ys, values, levels=levels, cmap="viridis", extend="both")
        _draw_path(ax, mission, color="w", label=None)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=title)
    axes[-1].figure.colorbar(cs, ax=list(axes), shrink=0.85, label="h")
    return axes


def errors(run: Run, ax=None):
    """Fig. 4: the norms of the estimation error e1 and the tracking error e2, GPS phases shaded."""
    ax = _axes(ax, figsize=(8, 4))
    shade_gps(ax, run.t, run.gps[0])
    ax.plot(run.t, np.linalg.norm(run.e1[0], axis=1), label=r"$\|e_1\| = \|x - \hat{x}\|$")
    ax.plot(run.t, np.linalg.norm(run.e2[0], axis=1), label=r"$\|e_2\| = \|\hat{x} - \bar{x}_d\|$")
    ax.set(xlabel="t (s)", ylabel="error norm", title="Estimation and tracking errors", xlim=(run.t[0], run.t[-1]))
    ax.legend()
    return ax


def measurements(mission: Mission, fmap: FieldMap, ax=None):
    """Fig. 5: where the samples were taken (true) and where the agent recorded them (estimated)."""
    ax = _axes(ax, figsize=(6.4, 6.0))
    ax.contourf(fmap.xs, fmap.ys, fmap.truth, levels=21, cmap="viridis")
    m = fmap.measurements
    ax.plot(m.true[:, 0], m.true[:, 1], "k.", ms=5, label="true sample positions")
    ax.plot(m.estimated[:, 0], m.estimated[:, 1], "r+", ms=5, label="recorded (estimated) positions")
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{m.z.size} measurements over the true field")
    ax.legend(loc="upper right", fontsize=8)
    return ax


def map_metrics(fmap: FieldMap, axes=None):
    """Fig. 6, extended: per model the nRMSE on the grid and on the band, the 2σ calibration and the
    NLPD on the band."""
    names = list(fmap.models)
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    x = np.arange(len(names))
    ticks = [_short_label(n) for n in names]
    metric = lambda key: [getattr(fmap.models[n].metrics, key) for n in names]  # noqa: E731
    ax = axes[0]
    bars = ax.bar(x - 0.2, metric("nrmse"), 0.4, label="domain grid (mostly extrapolation)")
    bars_b = ax.bar(x + 0.2, metric("nrmse_band"), 0.4, label="band around the path")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.bar_label(bars_b, fmt="%.3f", fontsize=8)
    ax.set(ylabel="nRMSE", title="Normalised RMSE", ylim=(0, 1.3 * max(metric("nrmse"))))
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax = axes[1]
    bars = ax.bar(x, metric("calibration_band"), 0.5, color="tab:green")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.axhline(0.9545, color="k", ls="--", lw=1, label="ideal for a Gaussian (0.954)")
    ax.set(ylim=(0, 1.08), ylabel="fraction within ±2σ", title="2σ calibration on the band")
    ax.legend(fontsize=8, loc="lower right")
    ax = axes[2]
    bars = ax.bar(x, metric("nlpd_band"), 0.5, color="tab:purple")
    ax.bar_label(bars, fmt="%.3f", fontsize=8)
    ax.set(ylabel="nats", title="Mean negative log predictive density on the band")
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
        _, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
    ticks = [_short_label(n) for n in names]
    jitter = np.random.default_rng(0).uniform(-0.12, 0.12, len(study.seeds))
    for ax, metric, title in ((axes[0], "nrmse_band", "nRMSE on the band"),
                              (axes[1], "calibration_band", "2σ calibration on the band")):
        data = [study.column(n, metric) for n in names]
        ax.boxplot(data, widths=0.5, showfliers=False)
        for i, v in enumerate(data):
            ax.plot(i + 1 + jitter, v, ".", color="tab:blue", alpha=0.5, ms=4)
        ax.set_xticks(np.arange(1, len(names) + 1), ticks, fontsize=9)
        ax.set(title=f"{title}, {len(study.seeds)} runs")
    axes[1].axhspan(*CALIBRATION_RANGE, color="tab:green", alpha=0.15, label="0.9 – 0.99")
    axes[1].axhline(0.9545, color="k", ls="--", lw=1, label="ideal for a Gaussian (0.954)")
    axes[1].legend(fontsize=8, loc="lower right")
    ax = axes[2]
    base = study.column("estimated_positions", "nrmse_band")
    for n in names:
        if n != "estimated_positions":
            ax.plot(base, study.column(n, "nrmse_band"), "o", ms=4, alpha=0.7, label=_LABELS.get(n, n))
    values = np.concatenate([study.column(n, "nrmse_band") for n in names])
    lim = [0.95 * values.min(), 1.05 * values.max()]
    ax.plot(lim, lim, "k--", lw=1, label="equal")
    ax.set(xlim=lim, ylim=lim, xlabel="nRMSE band, GP on estimated positions", ylabel="nRMSE band",
           title="Run by run (below the line: better)")
    ax.legend(fontsize=8)
    return axes


def _model_maps(mission: Mission, fmap: FieldMap, values: dict, title: str, cmap: str, label: str, symmetric: bool, axes):
    names = list(values)
    if axes is None:
        _, axes = plt.subplots(1, len(names), figsize=(4.6 * len(names), 4.4), constrained_layout=True)
    top = max(float(np.max(np.abs(v))) for v in values.values())
    levels = np.linspace(-top, top, 21) if symmetric else np.linspace(0.0, top, 21)
    m = fmap.measurements
    for ax, name in zip(np.ravel(axes), names):
        cs = ax.contourf(fmap.xs, fmap.ys, values[name], levels=levels, cmap=cmap)
        _draw_path(ax, mission, color="k", label=None)
        ax.plot(m.estimated[:, 0], m.estimated[:, 1], "w.", ms=3)
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{title}: {_LABELS.get(name, name)}")
    np.ravel(axes)[-1].figure.colorbar(cs, ax=list(np.ravel(axes)), shrink=0.85, label=label)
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
    ax = _axes(ax, figsize=(8, 4))
    shade_gps(ax, run.t, run.gps[0])
    ax.semilogy(run.t, np.maximum(run.V[0], 1e-16), color="tab:blue", label="V(t), simulated")
    ax.semilogy(run.t, design.bound(rates, run.t), color="k", ls="--", lw=1.0, label=r"planned bound $\bar{V}(t)$")
    ax.axhline(mission.V_u, color="tab:red", label="$V_u$")
    ax.axhline(mission.V_l, color="tab:green", label="$V_l$")
    ax.set(xlabel="t (s)", ylabel="V", title="Lyapunov function against its bounds", xlim=(run.t[0], run.t[-1]),
           ylim=(max(1e-10, float(np.min(run.V[0][run.V[0] > 0])) / 2), 2 * mission.V_u))
    ax.legend(fontsize=8, loc="lower right")
    return ax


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
    """Histogram of the largest V/V_u of each random run (``counts`` per bin of ``edges``, as a
    campaign keeps them), with the worst cases marked."""
    ax = _axes(ax, figsize=(7, 4))
    wide_edges, wide = _regroup(edges, counts, 40)
    ax.stairs(wide, wide_edges, fill=True, color="tab:blue", alpha=0.8, label=f"{int(counts.sum())} random runs")
    for (name, value), colour in zip(worst_cases.items(), ("tab:red", "tab:purple", "tab:brown")):
        ax.axvline(value, color=colour, ls="--", label=f"{name}: {value:.3f}")
    ax.axvline(1.0, color="k", lw=1.5, label="$V = V_u$")
    ax.set(xlabel="largest V / V_u after the first exit", ylabel="runs", title="Worst V/V_u per run")
    ax.legend(fontsize=8, loc="upper right")
    zoom = ax.inset_axes([0.42, 0.12, 0.3, 0.45])
    fine_edges, fine = _regroup(edges, counts, 30)
    zoom.stairs(fine, fine_edges, fill=True, color="tab:blue", alpha=0.8)
    zoom.set_title("random runs, zoomed", fontsize=8)
    zoom.tick_params(labelsize=7)
    return ax


def worst_run(mission: Mission, design: Design, run: Run, rates: Rates, certified_t=None, certified_V=None, ax=None,
              title: str | None = None):
    """V(t) of one run against V_u, the planned bound and (where given) the certified bound."""
    ax = lyapunov(mission, design, run, rates, ax=ax)
    if certified_t is not None:
        ax.semilogy(certified_t, certified_V, color="tab:purple", ls="-.", lw=1.0, label=r"certified bound $\bar{V}_c(t)$")
        ax.set_ylim(top=max(2 * mission.V_u, 1.5 * float(np.max(certified_V))))
        ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title or f"Worst run: seed {run.seeds[0]}, {run.disturbance} disturbance")
    return ax


def comparison(table: dict, axes=None):
    """The compared designs side by side: mission time, least feasible v_max, worst V/V_u, map nRMSE on the band."""
    labels = [k for k in ("heuristic", "heuristic_best", "optimised", "optimised_uncertified") if k in table and "error" not in table[k]]
    names = {"heuristic": "heuristic", "heuristic_best": "heuristic\n(best weights)", "optimised": "optimised" + (" (cert.)" if table.get("optimised", {}).get("certified_accounting") else ""),
             "optimised_uncertified": "optimised (uncert.)"}
    panels = [("mission time (s)", lambda e: e["mission_time"]),
              ("least feasible v_max (m/s)", lambda e: e["min_feasible_v_max"]),
              ("worst V / V_u in simulation", lambda e: e["worst_V_ratio"]),
              ("map nRMSE on the band\n(GP on estimated positions)", lambda e: e.get("map", {}).get("estimated_positions", {}).get("nrmse_band", np.nan))]
    if axes is None:
        _, axes = plt.subplots(1, len(panels), figsize=(4.0 * len(panels), 3.8), constrained_layout=True)
    colours = {"heuristic": "tab:grey", "heuristic_best": "tab:olive", "optimised": "tab:blue", "optimised_uncertified": "tab:cyan"}
    for ax, (title, value) in zip(axes, panels):
        bars = ax.bar(range(len(labels)), [value(table[k]) for k in labels], color=[colours[k] for k in labels])
        ax.bar_label(bars, fmt="%.3g", fontsize=8)
        ax.set_xticks(range(len(labels)), [names[k] for k in labels], rotation=20, fontsize=8)
        ax.set_title(title, fontsize=10)
    return axes
