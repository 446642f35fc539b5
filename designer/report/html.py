"""The run report: ``report.html`` (one self-contained page) and ``report.md`` of a run's folder.

The page holds the mission in words and numbers, the design and its phase table, the phase
timeline (:func:`designer.report.plots_run.phase_timeline`), the validation and the map, with every figure of
the folder embedded as a base64 ``data:`` URI: it needs no other file and loads nothing from the
network, so it can be mailed or archived as it is. ``report.md`` says the same in Markdown and
links the figures beside it.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import numpy as np

from designer.report import plots

from designer.escape import md
from designer.mission.model import Mission
from designer.planning.peaks import describe_flown, describe_peaks
from designer.prove.validation import SAMPLED_TOL
from designer.report import plots_run

#: The timeline figure, drawn by :func:`write_report` into the run's folder.
TIMELINE = "fig10_timeline.png"

#: The page's sections, in order (the test checks every one is there).
SECTIONS = ("Mission", "Design", "Phase timeline", "Validation", "Map", "Timing")

#: Figures per section: file name → caption.
FIGURES = {
    "Mission": {"fig1_field.png": "The true field (paper Fig. 1).",
                "fig2_trajectory.png": "True, estimated and desired trajectories (paper Fig. 2)."},
    "Phase timeline": {TIMELINE: "Phases over time and cycle by cycle, with V̄(t), the simulated V(t) and the GPS flag."},
    "Validation": {"fig7_lyapunov.png": "V(t) of the run against V_u, V_l and the bounds.",
                   "fig4_errors.png": "Estimation and tracking errors (paper Fig. 4)."},
    "Map": {"fig3_gp_mean.png": "The truth and each model's mean (paper Fig. 3).",
            "fig5_measurements.png": "Where the samples were taken and recorded (paper Fig. 5).",
            "fig6_rmse.png": "The map's metrics (paper Fig. 6, extended).",
            "fig8_gp_std.png": "Each model's posterior standard deviation.",
            "fig9_gp_error.png": "Each model's error, mean − truth.",
            "fig11_predicted_std.png": "The design's map uncertainty predicted before flight, from the planned samples "
                                       "and their certified position error."},
}

#: Past this many phases the table is folded (it stays in the page, and whole in phases.csv).
FOLD_PHASES = 40
#: How far below 0 a check's margin may fall and the check still pass, in the margin's unit: the
#: rounding of the solver and of the arithmetic (designer.prove.validation's; tests/test_html.py
#: holds the two equal). The report states it beside the margins.
TOLERANCE = 1e-7

# Sets data-images="decoded/total" on <body> once the page has loaded: a headless browser's
# --dump-dom shows whether every embedded figure decoded.
_IMAGE_CHECK = ("window.addEventListener('load',function(){var i=Array.prototype.slice.call(document.images);"
                "document.body.setAttribute('data-images',i.filter(function(m){return m.complete&&m.naturalWidth>0}).length"
                "+'/'+i.length);});")

_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}td,th{border:1px solid #ccc;padding:0.2em 0.6em;text-align:left}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1em 0}img{max-width:100%;max-height:760px;width:auto;height:auto;border:1px solid #eee}figcaption{font-size:0.9em;color:#555}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}"""


def _region(region) -> str:
    """A GPS region in words."""
    name = type(region).__name__
    if name == "Disk":
        return f"a disk of radius {region.radius:g} m centred at {_point(region.center)}"
    if name == "Box":
        return f"a box from {_point(region.lower)} to {_point(region.upper)}"
    if name == "Polygon":
        return f"a polygon of {len(region.vertices)} vertices"
    if name == "HalfSpace":
        return f"the half-space n·x ≤ {region.offset:g} with n = {_point(region.normal)}"
    if name == "Union":
        return "the union of " + ", ".join(_region(r) for r in region.regions)
    return name


def _path(path) -> str:
    """A path in words."""
    name = type(path).__name__
    shape = {"Circle": f"a circle of radius {getattr(path, 'radius', 0):g} m",
             "Polyline": f"a {'closed ' if path.closed else ''}polyline of {len(getattr(path, 'points', ()))} points",
             "Spline": f"a {'closed ' if path.closed else ''}spline through {len(getattr(path, 'waypoints', ()))} waypoints",
             "LawnMower": "a lawn-mower sweep"}.get(name, name)
    return f"{shape}, {path.length:.4g} m long"


def _point(values) -> str:
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


def _num(value, fmt: str = "{:.4g}") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return fmt.format(float(value) + 0.0)  # + 0.0: −0 prints as 0
    return str(value)


def mission_words(mission: Mission, design) -> str:
    """The mission in one paragraph of plain words."""
    f = mission.field
    units = f" in {f.units}" if f.units else ""
    parts = "all of them position" if mission.n == mission.p else f"{mission.p} of them position"
    return (f"An agent with a {mission.n}-component state ({parts}, in metres) starts at "
            f"{_point(mission.x0[:mission.p])} inside the GPS region, {_region(mission.gps)}. It must survey "
            f"the path, {_path(mission.path)}, which lies outside GPS, and map a scalar field{units} of "
            f"{len(f.sources)} Gaussian source{'s' if len(f.sources) != 1 else ''} while its Lyapunov function V "
            f"stays below V_u = {mission.V_u:g} m². It flies at most {mission.design.v_max:g} m/s. The "
            f"{design.kind} design does it in {design.cycles} cycle{'s' if design.cycles != 1 else ''} of "
            f"A → U1 → U2 → U3 (regain GPS, go out to the path, follow it, come back to a cushion point), "
            f"{design.mission_time:.3f} s in all.")


def _headline(design) -> str:
    return (f"{design.kind} design, {design.cycles} cycle{'s' if design.cycles != 1 else ''}, "
            f"mission time {design.mission_time:.3f} s")


def _rows(summary: dict, mission: Mission) -> dict[str, list[tuple[str, str]]]:
    """The report's tables of numbers, by section: (name, value with unit)."""
    d, v, w = summary["design"], summary["validation"], summary["dwell"]
    f = mission.field
    return {
        "Mission": [
            ("name", mission.name), ("file", mission.source),
            ("state / position components", f"{mission.n} / {mission.p}"),
            ("GPS region", _region(mission.gps)), ("path", _path(mission.path)),
            ("field", f"{len(f.sources)} sources, γ = {f.gamma:g} 1/m², domain "
                      + " × ".join(f"[{lo:g}, {hi:g}]" for lo, hi in f.domain) + " m"
                      + (f", units {f.units}" if f.units else "")),
            ("v_max", f"{mission.design.v_max:g} m/s"),
            ("V0 / V_u / V_l", f"{w['V0']:.4g} / {w['V_u']:.4g} / {w['V_l']:.4g} m²"),
            ("max position error", f"√(2·V_u) = {mission.max_position_error:.4g} m (bound on ‖x − x̂‖ while V ≤ V_u)"),
            ("dwell bound", f"{w['bound']}: λ_a {w['lambda_a']:g} 1/s, λ_u {w['lambda_u']:g} 1/s, ḡ {w['gbar']:.4g} m/s"),
            ("dwell limits", f"Δt_a ≥ {w['dt_a_min']:.4f} s with GPS, Δt_u ≤ {w['dt_u_max']:.4f} s without"),
            ("sensor", f"{mission.sensor.rate:g} Hz, σ = {mission.sensor.sigma:g}" + (f" {f.units}" if f.units else "")),
            ("simulation", f"dt {mission.simulation.dt:g} s, seed {mission.simulation.seed}"),
        ] + [("warning", text) for text in summary["mission"]["warnings"]],
        "Design": [
            ("kind", d["kind"] + (" (certified accounting)" if d["certified"] else "")),
            ("feasible", _num(d["feasible"])), ("cycles", str(d["cycles"])),
            ("mission time", f"{d['mission_time']:.4f} s"),
            ("path coverage", f"{100 * d['path_coverage']:.1f} %"),
            ("peak speed", f"{d['peak_speed']:.4g} m/s (v_max {d['v_max']:g} m/s)"),
        ] + ([("reference", describe_peaks(d["reference"]) + (f" (a_max {d['a_max']:g} m/s²)" if d.get("a_max") is not None
                                                             else " (no a_max set)"))] if d.get("reference") else [])
          + ([("path flown", describe_flown(d["path_flown"]))] if d.get("path_flown") else []) + [("problem", text) for text in d["problems"]],
        "Validation": [
            ("verdict", "PASSED" if v["passed"] else "FAILED: " + ", ".join(v["failed"])),
            ("max V / V_u", f"{v['max_V_ratio']:.4g} (max V {v['max_V']:.4g} m², V_u {v['V_u']:.4g} m²)"),
            ("dwell violations", str(v["dwell_violations"])),
            ("GPS flickers", f"{v['gps_flickers']} (GPS lost and regained within one stay)"),
        ],
    }


def _phase_table(design) -> tuple[list[str], list[list[str]]]:
    head = ["cycle (from 0)", "kind", "t0 (s)", "t1 (s)", "duration (s)", "start (m)", "end (m)", "arc start (m)",
            "arc length (m)", "V̄ start (m²)", "V̄ end (m²)", "peak speed (m/s)"]
    rows = [[str(ph.cycle), ph.kind, f"{ph.t0:.4f}", f"{ph.t1:.4f}", f"{ph.duration:.4f}", _point(np.round(ph.start, 4)),
             _point(np.round(ph.end, 4)), _num(None if math.isnan(ph.arc_start) else ph.arc_start),
             _num(None if math.isnan(ph.arc_length) else ph.arc_length), f"{ph.V_start:.4g}", f"{ph.V_end:.4g}",
             f"{ph.peak_speed:.4g}"] for ph in design.phases]
    return head, rows


def _check_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    # a margin below 0 by no more than the checks' tolerance passes: say so beside it
    within = lambda c: " (within the tolerance)" if c["passed"] and c["margin"] < 0 else ""  # noqa: E731
    rows = [[c["scope"], c["name"], "pass" if c["passed"] else "FAIL", _num(c["margin"]) + within(c), c["detail"]]
            for c in summary["validation"]["checks"]]
    margin = f"margin (passes when ≥ −{TOLERANCE:g}; sampled a_max, u_max: ≥ −{SAMPLED_TOL:.0%} of the limit)"
    return ["scope", "check", "result", margin, "what was compared (margin's unit)"], rows


def _map_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    m = summary["map"]
    rows = [[name, _num(v["rmse"]), _num(v["nrmse"]), _num(v["rmse_band"]), _num(v["nrmse_band"]),
             _num(v["calibration_band"], "{:.3f}"), _num(v["nlpd_band"], "{:.3f}")]
            for name, v in m.items() if isinstance(v, dict) and "rmse" in v]
    return ["model", "RMSE grid", "nRMSE grid", "RMSE band", "nRMSE band", "2σ calibration band", "NLPD band (nats)"], rows


def _map_note(summary: dict, units: str) -> str:
    m = summary["map"]
    return (f"{m['measurements']} measurements; the grid covers the field's domain, the band is "
            f"{m['band_points']} test points laid along the path (every band/2 of arc, five across). "
            f"RMSE in {units or 'field units'}; nRMSE = RMSE / range of the field over the grid.")


# --------------------------------------------------------------------------- HTML


def _html_table(head: list[str] | None, rows: list[list[str]], numeric_from: int = 1) -> str:
    out = ["<table>" + ("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>" if head else "")]
    for row in rows:
        cells = []
        for k, cell in enumerate(row):
            cls = ""
            if cell in ("pass", "FAIL"):
                cls = ' class="pass"' if cell == "pass" else ' class="fail"'
            elif k >= numeric_from and _looks_numeric(cell):
                cls = ' class="num"'
            cells.append(f"<td{cls}>{html.escape(cell)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _html_pairs(rows: list[tuple[str, str]]) -> str:
    return _html_table(None, [[k, v] for k, v in rows], numeric_from=99)


def _html_figure(folder: Path, name: str, caption: str) -> str:
    path = folder / name
    if not path.is_file():
        return ""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(name)}: {html.escape(caption)}</figcaption></figure>")


def _html(result, summary: dict, folder: Path) -> str:
    m, d = result.mission, result.design
    rows = _rows(summary, m)
    passed = summary["validation"]["passed"]
    verdict = '<span class="pass">PASSED</span>' if passed else '<span class="fail">FAILED</span>'
    figs = lambda section: "\n".join(_html_figure(folder, n, c) for n, c in FIGURES.get(section, {}).items())  # noqa: E731
    head, phase_rows = _phase_table(d)
    phases = _html_table(head, phase_rows)
    if len(phase_rows) > FOLD_PHASES:
        phases = f"<details><summary>{len(phase_rows)} phases (click to show)</summary>{phases}</details>"
    check_head, check_rows = _check_table(summary)
    map_head, map_rows = _map_table(summary)
    timing = [(k, f"{t:.2f} s") for k, t in summary["timing"].items()]
    body = [
        f"<h1>Run report: {html.escape(m.name)}</h1>",
        f"<p>{html.escape(_headline(d))}; validation {verdict}.</p>",
        "<h2>Mission</h2>", f"<p>{html.escape(mission_words(m, d))}</p>", _html_pairs(rows["Mission"]), figs("Mission"),
        "<h2>Design</h2>", _html_pairs(rows["Design"]), "<h3>Phase table</h3>", phases,
        "<h2>Phase timeline</h2>", figs("Phase timeline"),
        "<h2>Validation</h2>", _html_pairs(rows["Validation"]), _html_table(check_head, check_rows, numeric_from=3),
        figs("Validation"),
        "<h2>Map</h2>", f"<p>{html.escape(_map_note(summary, m.field.units))}</p>", _html_table(map_head, map_rows), figs("Map"),
        "<h2>Timing</h2>", _html_pairs(timing),
    ]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>designer: {html.escape(m.name)}</title><style>{_STYLE}</style></head>\n<body>\n"
            + "\n".join(body) + f"\n<script>{_IMAGE_CHECK}</script>\n</body></html>\n")


# --------------------------------------------------------------------------- Markdown


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(md(h) for h in head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(md(c) for c in row) + " |" for row in rows])


def _markdown(result, summary: dict, folder: Path) -> str:
    m, d = result.mission, result.design
    rows = _rows(summary, m)
    figs = lambda section: "\n\n".join(f"![{c}]({n})" for n, c in FIGURES.get(section, {}).items()  # noqa: E731
                                       if (folder / n).is_file())
    pairs = lambda r: _md_table(["", ""], [[k, v] for k, v in r])  # noqa: E731
    verdict = "PASSED" if summary["validation"]["passed"] else "FAILED"
    parts = [
        f"# Run report: {md(m.name)}",
        f"{md(_headline(d), line_start=True)}; validation {verdict}.",
        "## Mission", md(mission_words(m, d), line_start=True), pairs(rows["Mission"]), figs("Mission"),
        "## Design", pairs(rows["Design"]), "### Phase table", _md_table(*_phase_table(d)),
        "## Phase timeline", figs("Phase timeline"),
        "## Validation", pairs(rows["Validation"]), _md_table(*_check_table(summary)), figs("Validation"),
        "## Map", md(_map_note(summary, m.field.units), line_start=True), _md_table(*_map_table(summary)), figs("Map"),
        "## Timing", pairs([(k, f"{t:.2f} s") for k, t in summary["timing"].items()]),
    ]
    return "\n\n".join(p for p in parts if p) + "\n"


def write_report(result, folder, summary: dict) -> None:
    """Draw the phase timeline into ``folder`` and write ``report.html`` and ``report.md`` there,
    from the figures already in it (those that are missing are left out).

    result : designer.pipeline.Result of the run
    folder : the run's folder (str or Path), holding the figures of designer.report.files.figures
    summary : the run's summary.json content (designer.report.files.summary), which the pages show
    """
    folder = Path(folder)
    m, d = result.mission, result.design
    cert = result.assessment.certificate if d.certified else None
    plots.save(plots_run.phase_timeline(m, d, result.run, result.rates, *((cert.t, cert.V_bar) if cert else ())),
               folder / TIMELINE)
    (folder / "report.html").write_text(_html(result, summary, folder), encoding="utf-8")
    (folder / "report.md").write_text(_markdown(result, summary, folder), encoding="utf-8")
