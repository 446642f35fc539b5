"""Figures as files: the formats and resolution they are written in, and the drawing pieces the
figure modules share (designer.report.plots_mission, plots_run, plots_map, plots_campaign).

Every figure function takes ``ax=None`` (or ``axes=None``), draws on it or on a new figure, and
returns what it drew on. The Agg backend is used: figures are files, never windows.
"""

from __future__ import annotations

from contextlib import contextmanager

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from designer.mission.model import Mission  # noqa: E402

#: Formats a figure can be written in, and the resolution of its raster (PNG) copy.
FORMATS = ("png", "pdf", "svg")
DEFAULT_DPI = 170


#: The formats and dpi figures are written in (see :func:`set_output`); PNG always, since the
#: run report embeds it.
_output = {"formats": ("png",), "dpi": DEFAULT_DPI}


#: The colours of the GPS region and of the phases, and the models' names in legends.
GPS_COLOUR = "#d9f0d3"
PHASE_COLOURS = {"A": "#4daf4a", "U1": "#ff7f00", "U2": "#377eb8", "U3": "#e41a1c"}
LABELS = {"true_positions": "GP on true positions", "estimated_positions": "GP on estimated positions",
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


def plain(text) -> str:
    """``text`` (a user's string: a unit, a swept value) drawn as it is written: its dollar signs
    escaped, so Matplotlib never reads it as mathtext (``"$x^$"`` would fail when the figure is
    saved, after all the work)."""
    return str(text).replace("$", r"\$")


def field_label(units: str, what: str = "h") -> str:
    """An axis or colour-bar label for a field quantity: ``"h (µg/m³)"``, or without ``field.units``
    ``"h"`` (and ``"σ (units of h)"`` for a quantity derived from it); the units drawn as plain text
    (:func:`plain`)."""
    if units:
        return f"{what} ({plain(units)})"
    return what if what == "h" else f"{what} (units of h)"  # a quantity derived from h: its unit named


#: Steps of contour levels and colour-bar ticks: 1, 2, 2.5 or 5 times a power of ten.
ROUND = (1, 2, 2.5, 5, 10)


def round_levels(lo: float, hi: float, n: int = 20) -> np.ndarray:
    """Contour levels covering ``lo`` to ``hi`` at round steps (so the colour bar's ticks are round)."""
    return MaxNLocator(n, steps=ROUND).tick_values(lo, hi if hi > lo else lo + 1.0)


def colourbar(mappable, axes, label: str):
    """A colour bar for ``axes`` with at most 6 round ticks. Axes in one row get it attached to the
    right of the last (rightmost) one at exactly its height: an axes of equal aspect shrinks inside
    its slot, and a bar sized to the slot would stand apart from it. A grid of several rows gets one
    bar beside the whole grid."""
    axes = list(np.ravel(axes))
    last = axes[-1]
    rows = {ax.get_subplotspec().rowspan.start for ax in axes if ax.get_subplotspec() is not None}
    if len(rows) > 1:
        bar = last.figure.colorbar(mappable, ax=axes, shrink=0.9, label=label)
    else:
        bar = last.figure.colorbar(mappable, cax=last.inset_axes([1.03, 0.0, 0.035, 1.0]), label=label)
    bar.locator = MaxNLocator(6, steps=ROUND)
    bar.update_ticks()
    return bar


#: Space between the axes and a legend under it, in font sizes of the legend: room for the tick
#: labels and the x-axis label whatever the axes' height (an offset in axes fractions is too small
#: under a short, wide axes and lands on the label).
BELOW = 4.6


def legend_below(ax, ncol: int = 3, **kw):
    """A legend under the axes and its x-axis label, off the data."""
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), borderaxespad=BELOW, ncol=ncol, fontsize=8,
                     frameon=False, **kw)


def legend_outside(ax):
    """A legend to the right of the axes, off the data."""
    return ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)


def short_label(model: str) -> str:
    """A model's name for an axis tick: "true positions", "estimated positions", "noisy-input"."""
    return LABELS.get(model, model).replace("GP on ", "").replace("noisy-input GP", "noisy-input")


#: The width over height that a grid of map panels aims at (a landscape page).
PAGE_ASPECT = 1.6


def map_panels(count: int, domain) -> np.ndarray:
    """``count`` axes of a new figure for maps of ``domain`` (``[[x0, x1], [y0, y1], …]``, m): in the
    grid of full rows whose overall shape is nearest :data:`PAGE_ASPECT` (2 × 2 for four square
    maps, one column for long, flat ones), each panel sized to the domain's proportions, so that the
    text stays legible and no panel is left empty. Returns the axes, shape (count,)."""
    (x0, x1), (y0, y1) = domain[:2]
    aspect = (x1 - x0) / (y1 - y0)
    columns = min((c for c in range(1, count + 1) if count % c == 0),
                  key=lambda c: abs(np.log(c * aspect / (count // c) / PAGE_ASPECT)))
    rows = count // columns
    width = min(4.6 * columns, 11.0) / columns
    _, axes = plt.subplots(rows, columns, figsize=(width * columns + 1.0, rows * (width / aspect + 0.9)),
                           constrained_layout=True, squeeze=False)
    return axes.ravel()


def new_axes(ax, **kw):
    """``ax``, or the axes of a new figure (``figsize`` and the other keywords of its subplot)."""
    if ax is None:
        _, ax = plt.subplots(figsize=kw.pop("figsize", (6.4, 4.8)), subplot_kw=kw or None)
    return ax


def outlines(region) -> list:
    """2-D outlines of a region (one per member of a union)."""
    outline = region.patch_outline()
    return outline if isinstance(outline, list) else [outline]


def draw_gps(ax, mission: Mission, axes=(0, 1)) -> None:
    """The GPS region: its outline(s) in 2-D; for a 3-D mission its section by the plane of the
    view through the path's mean point."""
    gps = mission.gps
    label = "GPS region $X_a$"
    if gps.dim == 2:
        for k, outline in enumerate(outlines(gps)):
            ax.add_patch(plt.Polygon(outline, closed=True, color=GPS_COLOUR, zorder=0, label=label if k == 0 else None))
        return
    centre = mission.path.samples(401).mean(axis=0)
    (a0, a1), (b0, b1) = mission.field.domain[axes[0]], mission.field.domain[axes[1]]
    A, B = np.meshgrid(np.linspace(a0, a1, 200), np.linspace(b0, b1, 200))
    pts = np.broadcast_to(centre, A.shape + (3,)).copy()
    pts[..., axes[0]], pts[..., axes[1]] = A, B
    inside = gps.contains(pts)
    if np.any(inside):
        ax.contourf(A, B, inside.astype(float), levels=[0.5, 1.5], colors=[GPS_COLOUR], zorder=0)
        ax.plot([], [], color=GPS_COLOUR, lw=6, label=label + " (section)")


def draw_path(ax, mission: Mission, axes=(0, 1), **kw) -> None:
    """The path, dashed grey unless ``kw`` says otherwise, in the plane of ``axes``."""
    xy = mission.path.samples(max(400, int(40 * mission.path.length)))
    ax.plot(xy[:, axes[0]], xy[:, axes[1]], **{"color": "grey", "ls": "--", "lw": 1.2, "label": "path $x_d$", **kw})


def shade_gps(ax, t: np.ndarray, gps: np.ndarray) -> None:
    """Shade the time intervals during which the agent had GPS."""
    change = np.nonzero(np.diff(gps.astype(np.int8)))[0] + 1
    edges = np.concatenate([[0], change, [t.size - 1]])
    first = True
    for a, b in zip(edges[:-1], edges[1:]):
        if gps[a]:
            ax.axvspan(t[a], t[b], color=GPS_COLOUR, zorder=0, label="with GPS" if first else None)
            first = False
