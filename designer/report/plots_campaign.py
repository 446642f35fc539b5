"""Figures of many runs and of designs side by side: the worst V/V_u of a validation campaign,
the falsification's worst signal, and the comparison of designs."""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from designer.mission.model import Mission
from designer.report.plots import legend_outside, new_axes, plt, shade_gps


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
    ax = new_axes(ax, figsize=(8, 4.2))
    wide_edges, wide = _regroup(np.asarray(edges, float), np.asarray(counts), 60)
    marks = [v for v in worst_cases.values() if v > 0] + [1.0]
    lo = min([float(wide_edges[0])] + marks) / 1.3 if counts.sum() else min(marks) / 1.3
    hi = max([float(wide_edges[-1])] + marks) * 1.3
    ax.stairs(wide, wide_edges, fill=True, color="tab:blue", alpha=0.8, label=f"{int(np.sum(counts))} random runs")
    for (name, value), colour in zip(worst_cases.items(), ("tab:red", "tab:purple", "tab:brown")):
        ax.axvline(value, color=colour, ls="--", label=f"{name}: {value:.3f}")
    ax.axvline(1.0, color="k", lw=1.5, label="$V = V_u$ (the limit)")
    ax.set_xscale("log")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # a count of runs
    ax.set(xlim=(lo, hi), xlabel="largest V / V_u after the first exit (log scale)", ylabel="random runs",
           title="Worst V/V_u per run: random draws and the worst cases")
    legend_outside(ax)
    return ax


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
        ax = new_axes(axes if axes is None else np.ravel(axes)[0], figsize=(6.4, 4.2))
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
    if axes is None:  # past three designs, four panels in a row leave their names no room: 2 × 2
        grid = (1, len(panels)) if len(flown) <= 3 else (2, 2)
        _, axes = plt.subplots(*grid, figsize=(4.0 * len(panels), 4.2) if len(flown) <= 3 else (12.0, 8.4),
                               constrained_layout=True)
        axes = np.ravel(axes)
    for ax, (panel, value) in zip(axes, panels):
        bars = ax.bar(range(len(flown)), [value(table[k]) for k in flown], color=[colours[k] for k in flown])
        ax.bar_label(bars, fmt="%.3g", fontsize=8)
        ax.set_xticks(range(len(flown)), [f"{names[k]}\n{mark(k)}" for k in flown], fontsize=8)
        ax.set_title(panel, fontsize=10)
        ax.margins(y=0.15)
    grounded = [f"{names[k]} (needs v_max ≥ {table[k]['min_feasible_v_max']:.3g} m/s)" for k in order if k not in flown]
    if grounded:
        title += "\ncannot fly the mission at its v_max: " + ", ".join(grounded)
    axes[0].figure.suptitle(title, fontsize=11)
    return axes


def falsification(mission: Mission, result, run, cert, axes=None):
    """The worst signal for V/V_u of a falsification (designer.prove.falsify.Falsification; its components
    against time) and V/V_u of its run (designer.prove.falsify.worst_signal_run) against the certified
    bound ``cert`` (designer.prove.certificate.Certificate). Returns the two axes."""
    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True, constrained_layout=True)
    top, bottom = axes
    heading = mission.p == 2 and mission.n == 3  # the paper's [px, py, θ]
    # Components often coincide (on 0, or on ±ḡ/√n): each its own style, the later ones thinner
    # and on top, so that none hides another.
    styles = ("-", "--", ":", "-.")
    for k in range(mission.n):
        unit = "rad/s" if heading and k == 2 else "m/s" if k < mission.p else "its unit/s"
        top.stairs(result.V_signal[:, k], result.t, label=f"$g_{k + 1}$ ({unit})", ls=styles[k % len(styles)],
                   lw=2.2 - 0.5 * min(k, 3), zorder=2 + k)
    top.set_ylabel("disturbance g (m/s" + (", rad/s for θ)" if heading else ")"))
    top.set_title(f"Falsification: the worst of {result.evaluations} signals ({len(result.V_signal)} pieces, {result.space})")
    legend_outside(top)
    shade_gps(bottom, run.t, run.gps[0])
    bottom.plot(run.t, run.V[0] / mission.V_u, color="tab:blue", label=f"V/V_u (worst {result.V_ratio:.3f})")
    bottom.plot(cert.t, cert.V_bar / mission.V_u, color="tab:purple", ls="-.", lw=1.0, label=r"certified bound $\bar{V}_c/V_u$")
    bottom.axhline(1.0, color="tab:red", lw=1.0, label="$V = V_u$ (the limit)")
    bottom.set(xlabel="t (s)", ylabel="V / V_u", xlim=(run.t[0], run.t[-1]))
    legend_outside(bottom)
    return axes
