"""A finished sweep as files: ``sweep.md``, the figures, and ``sweep.parquet`` when pyarrow is installed.

``sweep.csv`` itself is written row by row while the sweep runs (designer.campaign.sweep).

Figures: ``fig_sweep_time.png``, mission time against each varied parameter per design (infeasible
points as crosses along the bottom); ``fig_sweep_feasibility.png`` for a 2-D grid, each design's
mission time over the grid with infeasible cells blank; ``fig_sweep_tradeoff.png``, mission time
against the map's band nRMSE; ``fig_sweep_simplex.png`` when ``design.weights`` is varied, the
heuristic's mission time over the weight simplex with the paper's point, the best point and the
infeasible weights marked.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from designer.campaign.sweep import Sweep, cell  # noqa: E402
from designer.campaign.weights import speed_key  # noqa: E402
from designer.escape import md, md_code  # noqa: E402
from designer.mission.keys import labelled  # noqa: E402
from designer.mission.model import Mission  # noqa: E402
from designer.report.files import write_files  # noqa: E402
from designer.report.plots import plain, save as _save  # noqa: E402

PAPER_WEIGHTS = (0.2, 0.6, 0.2)
_COLOURS = {"heuristic": "tab:grey", "optimised": "tab:blue"}
_WEIGHTS = "design.weights"


def best(sweep: Sweep, design: str) -> dict | None:
    """The feasible row of ``design`` with the least mission time (None if there is none)."""
    rows = [r for r in sweep.rows if r["design"] == design and r["feasible"]]
    return min(rows, key=lambda r: (*speed_key(r["mission_time"], r["peak_speed"]), r["point"])) if rows else None


def _fmt(value, spec: str = "{:.4g}") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return spec.format(value)
    if isinstance(value, list):
        return "/".join(f"{v:g}" if isinstance(v, (int, float)) else str(v) for v in value)
    return str(value)


def _first(reason: str) -> str:
    """The first of a reason's "; "-separated problems (a heuristic repeats one per cycle), and how many more."""
    parts = reason.split("; ")
    return parts[0] + (f"; and {len(parts) - 1} more alike (all in sweep.csv)" if len(parts) > 1 else "")


def markdown(mission: Mission, sweep: Sweep) -> str:
    """The sweep's summary: what was varied, the counts, the fastest point per design, every row."""
    spec, keys = sweep.spec, list(sweep.spec.keys)
    feasible = sum(bool(r["feasible"]) for r in sweep.rows)
    lines = [f"# Sweep of {md(mission.name)} ({md(mission.source)})", ""]
    for v in spec.varies:
        lines.append(f"- {md_code(v.key)}: {len(v.values)} values ({md(v.text.partition('=')[2])})")
    lines += [f"- {'zipped' if spec.zip else 'full grid'}: {len(spec.points())} points × {len(spec.designs)} design(s) "
              f"({', '.join(spec.designs)}); per point the mission's own seed"
              + (f" and {spec.validate} random seeds with the worst cases" if spec.validate else "") + " simulated",
              f"- rows: {len(sweep.rows)}: {feasible} feasible, {len(sweep.rows) - feasible - len(sweep.failed)} infeasible, "
              f"{len(sweep.failed)} not computed; {sweep.computed} computed in this run"
              + (f"; {sweep.losses}" if sweep.losses.workers else ""), ""]
    lines += ["## Fastest feasible point per design", "", "| design | " + " | ".join(md_code(k) for k in keys)
              + " | mission time (s) | cycles | passes validation |", "|---|" + "---|" * (len(keys) + 3)]
    for design in spec.designs:
        b = best(sweep, design)
        if b is None:
            lines.append(f"| {design} | " + " | ".join("—" for _ in keys) + " | infeasible everywhere | — | — |")
        else:
            lines.append(f"| {design} | " + " | ".join(md(_fmt(b[k])) for k in keys)
                         + f" | {b['mission_time']:.3f} | {b['cycles']} | {_fmt(b['validation_passed'])} |")
    lines += ["", "## Rows", "", "| point | " + " | ".join(md_code(k) for k in keys)
              + " | design | feasible | cycles | mission time (s) | least v_max (m/s) | worst V/V_u | certified margin "
                "| map nRMSE (band) | passes validation | wall (s) |", "|---|" + "---|" * (len(keys) + 10)]
    for r in sweep.rows:
        lines.append(f"| {r['point']} | " + " | ".join(md(_fmt(r[k])) for k in keys) + f" | {r['design']} | {_fmt(r['feasible'])} | "
                     f"{_fmt(r.get('cycles'))} | {_fmt(r.get('mission_time'), '{:.3f}')} | {_fmt(r.get('min_feasible_v_max'), '{:.3f}')} | "
                     f"{_fmt(r.get('worst_V_ratio'), '{:.3f}')} | {_fmt(r.get('certified_margin'), '{:.3g}')} | "
                     f"{_fmt(r.get('map_nrmse_band'), '{:.3f}')} | "
                     + (_fmt(r.get("validation_passed")) + (f" ({md(r['failed_checks'])})" if r.get("failed_checks") else ""))
                     + f" | {_fmt(r.get('wall_time'), '{:.2f}')} |")
    reasons = [r for r in sweep.rows if not r["feasible"]]
    if reasons:
        lines += ["", "## Infeasible or not computed", ""]
        lines += [f"- point {r['point']} ({', '.join(f'{md(k)} = {md(_fmt(r[k]))}' for k in keys)}), {r['design']}: {md(_first(r['reason']))}"
                  for r in reasons]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- figures


def _positions(values: list) -> tuple[list[float], list[str] | None]:
    """x positions of a parameter's values: the numbers themselves, or 0, 1, … with tick labels."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return [float(v) for v in values], None
    labels = list(dict.fromkeys(plain(_fmt(v)) for v in values))
    return [float(labels.index(plain(_fmt(v)))) for v in values], labels


def time_figure(sweep: Sweep, axes=None):
    """Mission time against each varied parameter (except the weights), per design."""
    keys = [k for k in sweep.spec.keys if k != _WEIGHTS] or list(sweep.spec.keys)
    if axes is None:
        _, axes = plt.subplots(1, len(keys), figsize=(5.0 * len(keys), 3.8), constrained_layout=True, squeeze=False)
    one_d = len(sweep.spec.keys) == 1 or sweep.spec.zip
    for ax, key in zip(np.ravel(axes), keys):
        for design in sweep.spec.designs:
            rows = [r for r in sweep.rows if r["design"] == design]
            x, labels = _positions([r[key] for r in rows])
            ok = [i for i, r in enumerate(rows) if r["feasible"]]
            ax.plot([x[i] for i in ok], [rows[i]["mission_time"] for i in ok], "o-" if one_d else "o",
                    color=_COLOURS.get(design), label=design if ok else None, ms=5)  # no entry for a design never feasible
            bad = [x[i] for i, r in enumerate(rows) if not r["feasible"]]
            ax.plot(bad, [0.03] * len(bad), "x", color=_COLOURS.get(design), transform=ax.get_xaxis_transform(), ms=8,
                    label=f"{design} infeasible" if bad else None)
            if labels:
                ax.set_xticks(range(len(labels)), labels)
        ax.set(xlabel=labelled(key), ylabel="mission time (s)", title=f"mission time against {key}")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    return axes


def feasibility_figure(sweep: Sweep, axes=None):
    """For a 2-D grid: each design's mission time over the grid; infeasible cells are blank."""
    (k1, k2), designs = sweep.spec.keys, sweep.spec.designs
    v1, v2 = (list(dict.fromkeys(cell(v) for v in vary.values)) for vary in sweep.spec.varies)
    if axes is None:
        _, axes = plt.subplots(1, len(designs), figsize=(5.2 * len(designs), 4.2), constrained_layout=True, squeeze=False)
    times = [r["mission_time"] for r in sweep.rows if r["feasible"]]
    vmin, vmax = (min(times), max(times)) if times else (0.0, 1.0)
    for ax, design in zip(np.ravel(axes), designs):
        grid = np.full((len(v2), len(v1)), np.nan)
        for r in sweep.rows:
            if r["design"] == design and r["feasible"]:
                grid[v2.index(cell(r[k2])), v1.index(cell(r[k1]))] = r["mission_time"]
        mesh = ax.pcolormesh(np.ma.masked_invalid(grid), cmap="viridis", vmin=vmin, vmax=vmax)
        for (j, i), t in np.ndenumerate(grid):
            ax.text(i + 0.5, j + 0.5, "infeasible" if np.isnan(t) else f"{t:.2f}", ha="center", va="center", fontsize=7,
                    color="k" if np.isnan(t) else "w")
        ax.set_xticks(np.arange(len(v1)) + 0.5, [plain(v) for v in v1], fontsize=8)
        ax.set_yticks(np.arange(len(v2)) + 0.5, [plain(v) for v in v2], fontsize=8)
        ax.set(xlabel=labelled(k1), ylabel=labelled(k2), title=f"{design}: mission time (s)")
        ax.figure.colorbar(mesh, ax=ax)
    return axes


def tradeoff_figure(sweep: Sweep, ax=None):
    """Mission time against the map's band nRMSE (GP on estimated positions), per design."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 4.4))
    for design in sweep.spec.designs:
        rows = [r for r in sweep.rows if r["design"] == design and r["feasible"]]
        ax.plot([r["map_nrmse_band"] for r in rows], [r["mission_time"] for r in rows], "o", color=_COLOURS.get(design),
                label=design if rows else None, alpha=0.8)
    ax.set(xlabel="map nRMSE on the band (GP on estimated positions)", ylabel="mission time (s)",
           title="mission time against map error")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    return ax


def ternary(w: np.ndarray) -> np.ndarray:
    """Barycentric weights (k, 3) to points (k, 2) of the triangle with w0 = 1 at (0, 0),
    w1 = 1 at (1, 0) and w2 = 1 at (½, √3/2)."""
    w = np.atleast_2d(np.asarray(w, dtype=float))
    return np.column_stack([w[:, 1] + 0.5 * w[:, 2], w[:, 2] * math.sqrt(3) / 2])


def simplex_figure(rows: list[dict], ax=None, title: str = "heuristic mission time over the weight simplex"):
    """The heuristic's mission time over its weights (rows with a ``design.weights`` entry): a
    triangular heat map, with the paper's 0.2/0.6/0.2, the fastest feasible weights and the
    infeasible weights marked."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 5.6))
    corners = ternary(np.eye(3))
    ax.add_patch(plt.Polygon(corners, closed=True, fill=False, color="k", lw=1))
    ok = [r for r in rows if r["feasible"]]
    bad = [r for r in rows if not r["feasible"]]
    if len(ok) >= 3:
        xy = ternary([r[_WEIGHTS] for r in ok])
        art = ax.tricontourf(xy[:, 0], xy[:, 1], [r["mission_time"] for r in ok], levels=14, cmap="viridis_r")
        ax.figure.colorbar(art, ax=ax, label="mission time (s)", shrink=0.8)
    if ok:
        xy = ternary([r[_WEIGHTS] for r in ok])
        ax.scatter(xy[:, 0], xy[:, 1], s=6, c="k", alpha=0.4, label="feasible weights")
    if bad:
        xy = ternary([r[_WEIGHTS] for r in bad])
        ax.scatter(xy[:, 0], xy[:, 1], marker="x", s=18, c="tab:red", lw=0.8, label="infeasible weights")
    paper = ternary(PAPER_WEIGHTS)[0]
    ax.plot(*paper, marker="*", ms=16, mfc="none", mec="tab:orange", mew=2, ls="", label="paper 0.2/0.6/0.2")
    if ok:
        b = min(ok, key=lambda r: (*speed_key(r["mission_time"], r["peak_speed"]), r["point"]))
        ax.plot(*ternary(b[_WEIGHTS])[0], marker="o", ms=14, mfc="none", mec="magenta", mew=2, ls="",
                label=f"best {_fmt(b[_WEIGHTS])}: {b['mission_time']:.3f} s")
    for corner, name in zip(corners, ("w0 = 1 (U1)", "w1 = 1 (U2)", "w2 = 1 (U3)")):
        ax.annotate(name, corner, textcoords="offset points", xytext=(0, -14 if corner[1] == 0 else 6), ha="center", fontsize=8)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.68, 1.0))
    return ax


def simplex_figures(sweep: Sweep, axes=None):
    """One simplex panel per combination of the other varied parameters (heuristic rows)."""
    others = [k for k in sweep.spec.keys if k != _WEIGHTS]
    rows = [r for r in sweep.rows if r["design"] == "heuristic"]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(cell(r[k]) for k in others), []).append(r)
    if axes is None:
        _, axes = plt.subplots(1, len(groups), figsize=(6.6 * len(groups), 5.6), constrained_layout=True, squeeze=False)
    for ax, (values, group) in zip(np.ravel(axes), groups.items()):
        label = ", ".join(f"{k} = {plain(v)}" for k, v in zip(others, values))
        simplex_figure(group, ax=ax, title="heuristic mission time over the weight simplex" + (f"\n{label}" if label else ""))
    return axes


def write_sweep(mission: Mission, sweep: Sweep, out: Path) -> Path:
    """Write ``sweep.md``, the figures and (with pyarrow) ``sweep.parquet`` beside ``sweep.csv``."""
    spec = sweep.spec
    writers = {"sweep.md": lambda p: p.write_text(markdown(mission, sweep)),
               "fig_sweep_time.png": lambda p: _save(time_figure(sweep), p),
               "fig_sweep_tradeoff.png": lambda p: _save(tradeoff_figure(sweep), p)}
    if len(spec.keys) == 2 and not spec.zip:
        writers["fig_sweep_feasibility.png"] = lambda p: _save(feasibility_figure(sweep), p)
    if _WEIGHTS in spec.keys and "heuristic" in spec.designs and len(spec.points()) >= 3:
        writers["fig_sweep_simplex.png"] = lambda p: _save(simplex_figures(sweep), p)
    try:
        import pyarrow.csv
        import pyarrow.parquet
    except ImportError:
        pass
    else:
        writers["sweep.parquet"] = lambda p: pyarrow.parquet.write_table(pyarrow.csv.read_csv(out / "sweep.csv"), p)
    return write_files(out, writers)
