"""Figures of the mission and its flight: the true field (paper Fig. 1) and the trajectories
over the path and the GPS region (paper Fig. 2)."""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.report.plots import colourbar, draw_gps, draw_path, field_label, legend_below, new_axes, outlines, plt, round_levels
from designer.simulation.loop import Run


def _survey_field(mission: Mission, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, str]:
    """The true field on the grid ``X, Y`` (a 3-D mission: on the survey plane through the path's
    mean depth) and a note saying which plane."""
    if mission.field.dim == 3:
        z0 = float(mission.path.samples(2001)[:, 2].mean())
        return mission.field.value(np.stack([X, Y, np.full_like(X, z0)], axis=-1)), f" on the survey plane z = {z0:.3g} m"
    return mission.field.value(np.stack([X, Y], axis=-1)), ""


#: Above this ratio of width to height the domain's two views of Fig. 1 are stacked, not side by side.
WIDE = 1.6


def field_surface(mission: Mission, axes=None):
    """Fig. 1: the true field as a 3-D surface over the domain, drawn to the domain's proportions,
    beside its map seen from above with the path (or above it, for a wide domain), sharing one
    colour bar in the field's unit (the surface's height is that quantity: no z label of its own,
    which would collide with the map's y label)."""
    (x0, x1), (y0, y1) = mission.field.domain[:2]
    if axes is None:
        wide = (x1 - x0) / (y1 - y0) > WIDE
        fig = plt.figure(figsize=(8.0, 7.4) if wide else (11.5, 5.0), constrained_layout=True)
        grid = fig.add_gridspec(2, 1, height_ratios=(0.8, 1.0)) if wide else fig.add_gridspec(1, 2, width_ratios=(1.0, 1.0))
        axes = [fig.add_subplot(grid[0], projection="3d"), fig.add_subplot(grid[1])]
    surf_ax, map_ax = axes
    X, Y = np.meshgrid(np.linspace(x0, x1, 120), np.linspace(y0, y1, 120))
    H, plane = _survey_field(mission, X, Y)
    levels = round_levels(float(H.min()), float(H.max()))
    label = field_label(mission.field.units)
    surf_ax.plot_surface(X, Y, H, cmap="viridis", linewidth=0, antialiased=True, vmin=levels[0], vmax=levels[-1])
    span = max(x1 - x0, y1 - y0)
    surf_ax.set_box_aspect(((x1 - x0) / span, (y1 - y0) / span, 0.5))
    for axis in (surf_ax.xaxis, surf_ax.yaxis, surf_ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    surf_ax.set(xlabel="x (m)", ylabel="y (m)", title=f"True scalar field {label}{plane}")
    surf_ax.tick_params(labelsize=8)
    cs = map_ax.contourf(X, Y, H, levels=levels, cmap="viridis")
    draw_path(map_ax, mission)
    map_ax.set(aspect="equal", xlim=(x0, x1), ylim=(y0, y1), xlabel="x (m)", ylabel="y (m)",
               title="Seen from above, with the path $x_d$ (dashed)")
    colourbar(cs, [map_ax], label)
    return axes


def _frame(ax, mission: Mission, seen: np.ndarray) -> None:
    """Axis limits holding every point of ``seen`` (what was flown, the start, the cushions) and the
    GPS region near them, with a margin; equal aspect."""
    lo, hi = seen.min(axis=0), seen.max(axis=0)
    extent = float(max(np.max(hi - lo), 1e-9))
    if mission.gps.dim == 2:  # a 3-D region's section is shaded where it falls in the frame
        near = []
        for outline in outlines(mission.gps):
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
    draw_gps(ax, mission, axes)
    draw_path(ax, mission, axes, label=label("path $x_d$"))
    ax.plot(run.x_d[:, i], run.x_d[:, j], color="k", lw=1.0, label=label(r"desired $\bar{x}_d$"))
    ax.plot(run.x[0, :, i], run.x[0, :, j], color="tab:blue", lw=1.2, label=label("true $x$"))
    ax.plot(run.x_hat[0, :, i], run.x_hat[0, :, j], color="tab:orange", lw=1.0, ls=":", label=label(r"estimate $\hat{x}$"))
    ax.plot(mission.x0[i], mission.x0[j], "o", color="tab:blue", ms=6, mec="k", label=label("start $x_0$"), zorder=5)
    cushions = np.array([ph.end for ph in design.phases if ph.kind == "U3"])
    size = 7 if len(cushions) <= 30 else 4  # a hundred cycles' marks would hide the path
    ax.plot(cushions[:, i], cushions[:, j], "x", color="tab:red", ms=size, mew=1.5 * size / 7, label=label("cushion points"), zorder=5)
    if labels:
        _directions(ax, design, run, (i, j))
    seen = np.vstack([mission.path.samples(400)[:, [i, j]], run.x_d[:, [i, j]], run.x[0][:, [i, j]],
                      np.asarray(mission.x0)[None, [i, j]], cushions[:, [i, j]]])
    _frame(ax, mission, seen)
    ax.set(xlabel=f"{names[i]} (m)", ylabel=f"{names[j]} (m)")


#: Most cycles whose U2 segments get a number (from 0, as in phases.csv) and a direction arrow on
#: Fig. 2; beyond it every k-th cycle does, so that the marks never hide the path.
MARKED_CYCLES = 12


def _directions(ax, design: Design, run: Run, axes=(0, 1)) -> None:
    """Arrows along the reference at the middle of each U1, U2 and U3 of the marked cycles, and the
    cycle's number beside its U2's middle."""
    i, j = axes
    step = max(1, int(np.ceil(design.cycles / MARKED_CYCLES)))
    for ph in design.phases:
        if ph.kind == "A" or ph.cycle % step:
            continue
        k = int(np.clip(np.searchsorted(run.t, 0.5 * (ph.t0 + ph.t1)), 1, run.t.size - 2))
        a, b = run.x_d[k - 1, [i, j]], run.x_d[k + 1, [i, j]]
        if not np.any(b != a):
            continue
        ax.annotate("", xy=b, xytext=a, zorder=6,
                    arrowprops=dict(arrowstyle="-|>,head_length=0.6,head_width=0.3", color="k", lw=0.8, shrinkA=0, shrinkB=0,
                                    mutation_scale=9))
        if ph.kind == "U2":
            normal = np.array([a[1] - b[1], b[0] - a[0]]) / np.linalg.norm(b - a)
            ax.annotate(str(ph.cycle), run.x_d[k, [i, j]], xytext=8 * normal, textcoords="offset points", fontsize=8,
                        ha="center", va="center", color="0.15", zorder=6)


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
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    flat = (x1 - x0) / (y1 - y0)  # the plot's width over its height (equal aspect)
    # beside the axes, off the data; as tall as a flat plot, so its ticks do not run together
    zoom = ax.inset_axes([1.04, 0.0, 1.0 / flat, 1.0] if flat > 2.0 else [1.06, 0.45, 0.55, 0.55])
    _trajectory_panel(zoom, mission, design, run, (0, 1), labels=False)
    c = run.x[0, k, :2]
    zoom.set(xlim=(c[0] - half, c[0] + half), ylim=(c[1] - half, c[1] + half), xlabel="", ylabel="")
    zoom.set_title(f"zoom (boxed): the largest ‖x − x̂‖ without GPS,\n{err[k]:.3g} m at t = {run.t[k]:.2f} s", fontsize=8)
    zoom.tick_params(labelsize=7)
    for axis in (zoom.xaxis, zoom.yaxis):
        axis.set_major_locator(MaxNLocator(3))
    ax.add_patch(plt.Rectangle((c[0] - half, c[1] - half), 2 * half, 2 * half, fill=False, ec="0.2", lw=1.0, zorder=6))
    ax.annotate("zoom", (c[0] + half, c[1] + half), fontsize=7, color="0.2", xytext=(2, 2), textcoords="offset points")


def trajectory(mission: Mission, design: Design, run: Run, ax=None):
    """Fig. 2: true, estimated and desired trajectories over the path and the GPS region, framed to
    hold the path, the flight, the start, the cushion points and the GPS region near them (the
    legend under the plot), with arrows along the reference and each U2 numbered by its cycle. A long mission gets a zoomed inset at its largest estimation error.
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
        legend_below(side, ncol=4, handles=handles + [h for h, _ in extra], labels=labels + [lab for _, lab in extra])
        return ax
    ax = new_axes(ax, figsize=(7.0, 7.4))
    _trajectory_panel(ax, mission, design, run, (0, 1))
    _zoom_inset(ax, mission, design, run)
    ax.set_title(title)
    legend_below(ax, ncol=4)
    return ax
