"""The soundness matrix of issue 21 §4: every certified design must pass every check for every signal in
the set its certificate claims. Prints a table; with ``--markdown`` also writes it for the README.

    python bench/soundness.py [--missions paper,lawnmower_survey] [--rates 1000,100,50]
                              [--levels fixed,free] [--bounds sharp,paper] [--seeds 1000]
                              [--budget 2000] [--directions N] [--markdown soundness.md]

Each cell is a mission of ``problems/`` with ``simulation.control_rate``, ``design.exit_level`` and
``dwell.bound`` overridden (``simulation.dt`` lowered to the control period, or to a whole fraction of it,
when the mission's step does not divide it). Its design is made as ``designer run`` makes it; a refusal
(exit 2: a bad combination, an infeasible or uncertified design) is recorded with its reason. A
certified design goes through what ``designer validate --seeds S --falsify`` runs (the random draws, the
two worst cases, and designer.prove.falsify over the ball and the box, whose first stage is the
constants on the ḡ-sphere, 360 directions in 2-D, and the box corners). A cell FAILS when any run or
signal breaks a check; the failing check, its run or constant ``g`` are printed.

The whole matrix (9 missions × 3 rates × 2 levels × 2 bounds) takes hours; pick cells with the options.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from designer.mission.model import parse_mission
from designer.pipeline import assessed_design
from designer.prove import falsify
from designer.simulation.montecarlo import campaign, report

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
RATES, LEVELS, BOUNDS = (1000.0, 100.0, 50.0), ("fixed", "free"), ("sharp", "paper")


@dataclass(frozen=True)
class Cell:
    """One cell of the matrix and its verdict.

    status : "PASS", "FAIL" or "REFUSED"
    detail : the refusal's reason, the failures (check, run or g), or the figures of a pass
    seconds : float, wall-clock time of the cell
    """

    mission: str
    rate: float
    level: str
    bound: str
    status: str
    detail: str
    seconds: float


def cell_mission(name: str, rate: float, level: str, bound: str):
    """The mission ``problems/<name>.yaml`` with the cell's overrides (MissionError when they are refused)."""
    data = yaml.safe_load((PROBLEMS / f"{name}.yaml").read_text())
    sim, period = data.setdefault("simulation", {}), 1.0 / rate
    dt = float(sim.get("dt", 1e-3))
    sim["dt"] = period / max(1, math.ceil(period / dt - 1e-9))  # the largest step ≤ dt dividing the period
    sim["control_rate"] = rate
    data.setdefault("design", {})["exit_level"] = level
    data.setdefault("dwell", {})["bound"] = bound
    return parse_mission(data, source=f"{name}.yaml", name=name)


def failures_of(data: dict, found) -> list[str]:
    """The failed checks of a campaign's report and of a falsification, as short phrases."""
    out = [f"{f['check']} ({f['disturbance']} seed {f['seed']}, t {f['time']:.3f} s, margin {f['margin']:.4g})"
           for f in data["failures"][:3]]
    if data["failure_count"] > 3:
        out.append(f"… {data['failure_count']} failed checks in all")
    sweep = found.sweep
    if sweep.failures.any():
        k = sweep.worst
        g = ", ".join(f"{v:.5f}" for v in sweep.g[k])
        out.append(f"{int(sweep.failures.sum())}/{len(sweep.g)} constants fail; worst g = ({g}), dwell overrun "
                   f"{sweep.overrun[k]:.4g} s, V/V_u {sweep.V_ratio[k]:.3f}")
    if found.failed:
        out.append(f"falsify: dwell overrun {found.overrun:.4g} s, V/V_u {found.V_ratio:.3f}, V − V̄ {found.excess:.3g} V_u")
    return out


def run_cell(name: str, rate: float, level: str, bound: str, seeds: int, budget: int,
             directions: int | None = None) -> Cell:
    """Design, validate and falsify one cell (refusals are caught and recorded, as exit 2 would be)."""
    start = time.perf_counter()
    try:
        mission = cell_mission(name, rate, level, bound)
        assessment = assessed_design(mission, certify_any=True)
    except ValueError as exc:  # MissionError, InfeasibleDesign: what `designer run` exits 2 with
        return Cell(name, rate, level, bound, "REFUSED", str(exc).splitlines()[0], time.perf_counter() - start)
    design, cert = assessment.design, assessment.certificate
    if not cert.certified:
        return Cell(name, rate, level, bound, "REFUSED", f"not certified: margin V_u − max V̄_c = {cert.margin:.3g}",
                    time.perf_counter() - start)
    first = mission.simulation.seed
    data = report(mission, design, campaign(mission, design, range(first, first + seeds), assessment=assessment))
    found = falsify.falsify(mission, design, budget=budget, directions=directions, assessment=assessment)
    failures = failures_of(data, found)
    detail = "; ".join(failures) if failures else (
        f"{design.mission_time:.2f} s, margin {cert.margin:.3g}; {seeds} seeds max V/V_u "
        f"{max(c['max_V_ratio']['max'] for c in data['cases'].values()):.3f}; falsify {found.evaluations} signals: "
        f"overrun {found.overrun:.3g} s, V/V_u {found.V_ratio:.3f}")
    return Cell(name, rate, level, bound, "FAIL" if failures else "PASS", detail, time.perf_counter() - start)


def markdown(cells: list[Cell]) -> str:
    """The cells as a markdown table."""
    rows = ["| mission | rate (Hz) | exit level | bound | verdict | detail | s |", "|---|---|---|---|---|---|---|"]
    rows += [f"| {c.mission} | {c.rate:g} | {c.level} | {c.bound} | {c.status} | {c.detail.replace('|', '/')} | {c.seconds:.0f} |"
             for c in cells]
    return "\n".join(rows) + "\n"


def _names(text: str, valid, what: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in names if s not in valid]
    if bad or not names:
        raise SystemExit(f"error: --{what}: must be a comma-separated list of {', '.join(valid)}, got {text!r}")
    return names


def main(argv=None) -> int:
    missions = sorted(p.stem for p in PROBLEMS.glob("*.yaml"))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--missions", default=",".join(missions), help="comma-separated missions of problems/ (default all)")
    parser.add_argument("--rates", default="1000,100,50", help="control rates, Hz (default 1000,100,50)")
    parser.add_argument("--levels", default="fixed,free", help="design.exit_level values (default fixed,free)")
    parser.add_argument("--bounds", default="sharp,paper", help="dwell.bound values (default sharp,paper)")
    parser.add_argument("--seeds", type=int, default=1000, help="random disturbance draws per cell (default 1000)")
    parser.add_argument("--budget", type=int, default=falsify.BUDGET, help=f"falsify budget (default {falsify.BUDGET})")
    parser.add_argument("--directions", type=int, help="constant directions on the ḡ-sphere (default 360 in 2-D)")
    parser.add_argument("--markdown", type=Path, help="also write the table as markdown to this file")
    args = parser.parse_args(argv)
    try:
        rates = [float(r) for r in args.rates.split(",")]
    except ValueError:
        raise SystemExit(f"error: --rates: must be comma-separated numbers, got {args.rates!r}") from None
    if not rates or min(rates) <= 0 or args.seeds < 1 or args.budget < 1 or (args.directions or 1) < 1:
        raise SystemExit("error: --rates must be > 0 Hz, --seeds, --budget and --directions ≥ 1")
    grid = itertools.product(_names(args.missions, missions, "missions"), rates, _names(args.levels, LEVELS, "levels"),
                             _names(args.bounds, BOUNDS, "bounds"))
    cells = []
    for name, rate, level, bound in grid:
        cell = run_cell(name, rate, level, bound, args.seeds, args.budget, args.directions)
        print(f"{cell.mission:22s} {cell.rate:6g} Hz {cell.level:5s} {cell.bound:5s} {cell.status:7s} "
              f"{cell.seconds:5.0f} s  {cell.detail}", flush=True)
        cells.append(cell)
    if args.markdown:
        args.markdown.write_text(markdown(cells))
    failed = sum(c.status == "FAIL" for c in cells)
    print(f"{len(cells)} cells: {sum(c.status == 'PASS' for c in cells)} passed, {failed} failed, "
          f"{sum(c.status == 'REFUSED' for c in cells)} refused")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
