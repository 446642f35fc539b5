"""Parameter sweeps: one mission, some of its entries varied, every point designed, checked and mapped.

``--vary KEY=VALUES`` names a mission-file entry (dotted, as :meth:`Mission.replace` takes it) and
its values: a list (``0.1,0.2,0.4``; each item read as YAML, so ``sharp`` or ``[0.2, 0.6, 0.2]``
work too), a range ``LO:HI:N`` (N values from LO to HI inclusive) or, for the heuristic's weights,
``simplex:STEP`` (every ``(w0, w1, w2)`` on the grid of spacing STEP with each ≥ STEP and sum 1).
Several keys give the full grid of their values, or with ``zip`` walk them together.

Each point and design is one task (:func:`evaluate`) of a :class:`designer.cluster.Pool`; its row
is appended to ``sweep.csv`` as soon as it finishes, so a sweep that is killed loses only the tasks
in flight, and ``resume`` recomputes only the rows that are missing (or that failed to compute).
A point's seeds are those of its own mission (``simulation.seed`` up), not of the worker or the
order: the result of a point does not depend on where or when it ran, and points that do not vary
the seed see the same disturbances, which makes their differences the parameters' and not chance's.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import logging
import math
import os
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import yaml

from designer.campaign.weights import simplex, tidy
from designer.cluster import Losses, Pool
from designer.mission.limits import check_work
from designer.mission.model import Mission, MissionError
from designer.mission.settings import DESIGN_KINDS
from designer.planning.phases import InfeasibleDesign
from designer.report import outputs

DESIGN_CHOICES = {**{kind: (kind,) for kind in DESIGN_KINDS}, "both": DESIGN_KINDS}

#: The columns of a row after the varied parameters.
COLUMNS = ("design", "feasible", "reason", "cycles", "mission_time", "peak_speed", "min_feasible_v_max",
           "seeds", "validation_passed", "failed_checks", "worst_V_ratio", "certified_margin", "map_nrmse_band",
           "seed", "wall_time")
_FLOATS = {"mission_time", "peak_speed", "min_feasible_v_max", "worst_V_ratio", "certified_margin", "map_nrmse_band", "wall_time"}
_INTS = {"point", "cycles", "seeds", "seed"}
_BOOLS = {"feasible", "validation_passed"}


@dataclass(frozen=True)
class Vary:
    """One varied mission-file entry: its dotted key and its values, in sweep order."""

    key: str
    values: tuple
    text: str


@dataclass(frozen=True)
class Spec:
    """What a sweep does (written to ``sweep.json``; ``resume`` requires the same spec).

    varies : the varied entries; zip : walk them together instead of over their full grid
    designs : design kinds evaluated at every point
    validate : random seeds simulated per point and design, besides the worst cases (0: only the
        mission's own seed, for the map and the run's checks)
    least_v_max : also bisect each point's least feasible v_max (slow for optimised designs)
    """

    varies: tuple[Vary, ...]
    zip: bool = False
    designs: tuple[str, ...] = DESIGN_KINDS
    validate: int = 0
    least_v_max: bool = False

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(v.key for v in self.varies)

    def points(self) -> list[tuple]:
        """Every point: a tuple of values, one per varied key."""
        if self.zip:
            return list(zip(*(v.values for v in self.varies)))
        return list(itertools.product(*(v.values for v in self.varies)))

    def manifest(self, mission: Mission) -> dict:
        mission_hash = hashlib.sha256(json.dumps(mission.raw, sort_keys=True, default=str).encode()).hexdigest()[:16]
        return {"mission": mission.source, "mission_sha256": mission_hash, "vary": [v.text for v in self.varies],
                "zip": self.zip, "designs": list(self.designs), "validate": self.validate, "least_v_max": self.least_v_max}


def _error(text: str, why: str) -> MissionError:
    return MissionError(f"--vary {text}: {why}")


def _number(text: str, whole: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _error(whole, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise _error(whole, f"{text!r} is not finite")
    return value


def _split(values: str) -> list[str]:
    """Split a list at commas outside brackets, so ``[0.2, 0.6, 0.2],[0.3, 0.4, 0.3]`` is two items."""
    items, depth, start = [], 0, 0
    for i, ch in enumerate(values):
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            items.append(values[start:i])
            start = i + 1
    items.append(values[start:])
    return [item.strip() for item in items]


def parse_vary(text: str) -> Vary:
    """Read one ``--vary KEY=VALUES``.

    Raises
    ------
    MissionError
        With a one-line message naming the argument and what is wrong with it.
    """
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise _error(text, "expected KEY=VALUES, e.g. design.v_max=4,6,8 or design.v_max=2:10:9")
    values = values.strip()
    if values.startswith("simplex:"):
        try:
            grid = simplex(_number(values.removeprefix("simplex:"), text))
        except ValueError as exc:
            raise _error(text, str(exc)) from None
        return Vary(key, tuple(list(w) for w in grid), text)
    parts = values.split(":")
    if len(parts) == 3 and "[" not in values:
        lo, hi, n = (_number(p, text) for p in parts)
        if n != int(n) or n < 1 or (n == 1 and lo != hi):
            raise _error(text, f"the range LO:HI:N needs a whole N ≥ 2 (or N = 1 with LO = HI), got N = {parts[2]}")
        n = int(n)
        check_work(f"--vary {text}", "sweep", n, f"{n} values")
        grid = [tidy(lo + (hi - lo) * k / (n - 1)) if n > 1 else lo for k in range(n)]
        if all(p.strip().lstrip("+-").isdigit() for p in parts[:2]) and all(g == int(g) for g in grid):
            grid = [int(g) for g in grid]
        return Vary(key, tuple(grid), text)
    items = []
    for item in _split(values):
        if not item:
            raise _error(text, "an empty value in the list")
        try:
            items.append(yaml.safe_load(item))
        except yaml.YAMLError:
            raise _error(text, f"{item!r} is not a value") from None
    return Vary(key, tuple(items), text)


def make_spec(varies: Sequence[str], *, zip: bool = False, design: str = "both", validate: int = 0,
              least_v_max: bool = False) -> Spec:
    """A :class:`Spec` from the command line's strings; bad arguments raise :class:`MissionError`."""
    if not varies:
        raise MissionError("--vary: give at least one KEY=VALUES")
    parsed = tuple(parse_vary(v) for v in varies)
    keys = [v.key for v in parsed]
    if len(set(keys)) != len(keys):
        raise MissionError(f"--vary: a key is given twice ({', '.join(sorted({k for k in keys if keys.count(k) > 1}))})")
    if zip and len({len(v.values) for v in parsed}) > 1:
        raise MissionError("--zip: the varied keys must have as many values each, got "
                           + ", ".join(f"{v.key} {len(v.values)}" for v in parsed))
    if design not in DESIGN_CHOICES:
        raise MissionError(f"--design: must be one of {', '.join(DESIGN_CHOICES)}, got {design!r}")
    points = len(parsed[0].values) if zip else math.prod(len(v.values) for v in parsed)
    sizes = " × ".join(str(len(v.values)) for v in parsed[: 1 if zip else None])
    check_work("--vary", "sweep", points * len(DESIGN_CHOICES[design]), f"{sizes} points × {len(DESIGN_CHOICES[design])} design(s)")
    if validate < 0:
        raise MissionError(f"--validate: must be ≥ 0, got {validate}")
    return Spec(parsed, zip, DESIGN_CHOICES[design], validate, least_v_max)


def check_keys(mission: Mission, spec: Spec) -> None:
    """Refuse a varied key that no value of makes a valid mission (a typo, an unknown section):
    that is a mistake in the sweep, not a result. A key with only some bad values is swept, and
    those points are reported infeasible with the loader's reason."""
    for vary in spec.varies:
        errors = []
        for value in vary.values:
            try:
                mission.replace(vary.key, value)
                break
            except MissionError as exc:
                errors.append(str(exc))
        else:
            raise MissionError(f"--vary {vary.text}: no value makes a valid mission; {errors[0]}")


def point_mission(mission: Mission, keys: Sequence[str], values: Sequence) -> Mission:
    """``mission`` with each ``keys[i]`` set to ``values[i]``, checked by the loader."""
    for key, value in zip(keys, values):
        mission = mission.replace(key, value)
    return mission


def evaluate(mission: Mission, keys: tuple[str, ...], values: tuple, kind: str, validate: int, least_v_max: bool) -> dict:
    """The row of one point and design (runs on a worker; a pure function of its arguments).

    The design is made and checked from its phase table; the mission's own seed is simulated and
    checked and its run mapped (band nRMSE of the GP on estimated positions); with ``validate`` K
    the K random seeds from the mission's seed up and the worst cases are simulated and checked
    too. An infeasible point (a swept value the loader rejects, or no design) has its one-line
    reason; an unexpected exception becomes ``reason = "error: …"`` so one point cannot stop a sweep.
    """
    start = time.perf_counter()
    row: dict[str, Any] = {"design": kind, "seeds": validate}
    try:
        m = point_mission(mission, keys, values)
        row["seed"] = m.simulation.seed
        row.update(_assess(m, kind, validate, least_v_max))
    except (MissionError, InfeasibleDesign) as exc:
        row.update(feasible=False, reason=str(exc))
    except Exception as exc:  # noqa: BLE001 — reported in the row, with where it happened
        where = traceback.extract_tb(exc.__traceback__)[-1]
        row.update(reason=f"error: {exc.__class__.__name__}: {exc} ({Path(where.filename).name}:{where.lineno})")
    row["wall_time"] = time.perf_counter() - start
    return row


def _assess(m: Mission, kind: str, validate: int, least_v_max: bool) -> dict:
    from designer.mapping.fieldmap import fit_map
    from designer.pipeline import assessed_design, checked_run
    from designer.prove.validation import run_summary, validate_design
    from designer.simulation.montecarlo import campaign

    assessment = assessed_design(m, kind, certify_any=True)
    m, design = assessment.mission, assessment.design  # design.objective: map's choice flies a mission of its own
    failed = {c.name for c in validate_design(m, design, assessment.certificate) if not c.passed}
    run, (run_checks,) = checked_run(assessment)
    failed |= {c.name for c in run_checks if not c.passed}
    worst = run_summary(m, run, 0, assessment.exit_levels, assessment.claim)["max_V_ratio"]
    if validate:
        result = campaign(m, design, range(m.simulation.seed, m.simulation.seed + validate), assessment=assessment)
        failed |= {f["check"] for t in result.cases.values() for f in t.failures}
        worst = max(worst, result.worst[2])
    fmap = fit_map(m, run.measurements[0])
    row = {"feasible": True, "reason": "", "cycles": design.cycles, "mission_time": design.mission_time,
           "peak_speed": design.peak_speed, "validation_passed": not failed, "failed_checks": " ".join(sorted(failed)),
           "worst_V_ratio": worst, "certified_margin": assessment.certified_margin,
           "map_nrmse_band": fmap.models["estimated_positions"].metrics.nrmse_band}
    if least_v_max:
        from designer.campaign.compare import min_feasible_v_max

        try:
            row["min_feasible_v_max"] = min_feasible_v_max(m, kind, max_cycles=m.design.max_cycles)
        except InfeasibleDesign:
            row["min_feasible_v_max"] = math.nan
    return row


# --------------------------------------------------------------------------- rows on disk


def cell(value: Any) -> str:
    """A value as a CSV cell: strings as they are, None as empty, the rest as JSON (floats in full)."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, float) and not math.isfinite(value):
        return "nan"
    return json.dumps(value)


def read_cell(column: str, text: str) -> Any:
    """The value of a cell of ``column`` written by :func:`cell` (parameters as JSON where they parse).

    Raises
    ------
    ValueError
        For a typed column's cell that :func:`cell` cannot have written.
    """
    if column in COLUMNS and column not in _FLOATS | _INTS | _BOOLS:
        return text
    if text == "":
        return None
    if column in _FLOATS:
        return float(text)
    if column in _INTS:
        return int(text)
    if column in _BOOLS:
        if text not in ("true", "false"):
            raise ValueError(f"{column}: {text[:20]!r} is not true or false")
        return text == "true"
    try:
        return json.loads(text)
    except ValueError:
        return text


def header(spec: Spec) -> list[str]:
    return ["point", *spec.keys, *COLUMNS]


def row_problem(row: dict, spec: Spec, points: int) -> str | None:
    """What makes a row read back impossible for this sweep (a hand edit, another tool), or None."""
    def finite(key, least=-math.inf):
        value = row.get(key)
        return isinstance(value, float) and math.isfinite(value) and value >= least

    if not (isinstance(row["point"], int) and 0 <= row["point"] < points):
        return f"point {row['point']!r} is not one of the sweep's 0…{points - 1}"
    if row["design"] not in spec.designs:
        return f"design {row['design'][:20]!r} is not one of {', '.join(spec.designs)}"
    if row["seeds"] != spec.validate or not (row["seed"] is None or row["seed"] >= 0):
        return f"seeds {row['seeds']!r} or seed {row['seed']!r} are not this sweep's"
    if row["feasible"] is None:
        return None  # a row that failed to compute: computed again anyway
    if row["feasible"] is False:
        return None if row["reason"] else "an infeasible row without its reason"
    if not (isinstance(row["cycles"], int) and row["cycles"] >= 1):
        return f"cycles {row['cycles']!r} is not a whole number ≥ 1"
    for key, least in (("mission_time", 1e-300), ("peak_speed", 0.0), ("worst_V_ratio", 0.0), ("map_nrmse_band", 0.0),
                       ("certified_margin", -math.inf), ("wall_time", 0.0)):
        if not finite(key, least):
            return f"{key} {row.get(key)!r} is not a finite number ≥ {least:g}"
    least_v = row.get("min_feasible_v_max")
    if spec.least_v_max and not (isinstance(least_v, float) and (math.isnan(least_v) or least_v > 0)):
        return f"min_feasible_v_max {least_v!r} is not a speed > 0"
    if row["validation_passed"] is None:
        return "validation_passed is empty"
    return None


def read_rows(path: Path, spec: Spec, points: int | None = None) -> list[dict]:
    """The whole rows of a ``sweep.csv`` (a line cut short by a kill is dropped), typed again;
    with ``points``, a row whose cells do not parse or hold impossible values
    (:func:`row_problem`) is dropped with a warning, to be computed again.

    Raises
    ------
    MissionError
        When the file is not a readable ``sweep.csv`` of this sweep (another file's bytes, not
        UTF-8, a folder).
    """
    columns = header(spec)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            if next(reader, None) != columns:
                raise MissionError(f"{path}: its columns are not this sweep's; use another --out or drop --resume")
            lines = [line for line in reader if len(line) == len(columns)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise MissionError(f"{path}: not a sweep.csv designer can read ({exc.__class__.__name__}); "
                           "use another --out or drop --resume") from None
    rows = []
    for number, line in enumerate(lines, start=2):
        try:
            row = {c: read_cell(c, v) for c, v in zip(columns, line)}
            problem = None if points is None else row_problem(row, spec, points)
        except ValueError as exc:
            problem = str(exc)
        if problem is None:
            rows.append(row)
        else:
            logging.getLogger("designer.campaign.sweep").warning(
                f"warning: {path}: line {number}: {problem[:200]}; the row is computed again")
    return rows


def write_rows(path: Path, spec: Spec, rows: Iterable[dict]) -> None:
    """Write ``sweep.csv`` whole (beside, then moved into place)."""
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header(spec))
        for row in rows:
            writer.writerow([cell(row.get(c)) for c in header(spec)])
    os.replace(tmp, path)


@dataclass(frozen=True)
class Sweep:
    """A finished sweep: its rows in point order, how many were computed now (the rest were read
    back by ``resume``), and the workers lost on the way."""

    spec: Spec
    rows: tuple[dict, ...]
    computed: int
    losses: Losses

    @property
    def failed(self) -> list[dict]:
        """Rows that could not be computed (an unexpected error, or a task the cluster gave up on)."""
        return [r for r in self.rows if r["feasible"] is None]


def run_sweep(
    mission: Mission,
    spec: Spec,
    out: Path,
    *,
    pool: Pool | None = None,
    resume: bool = False,
    progress: Callable[[int, int, int, int], None] | None = None,
) -> Sweep:
    """Evaluate every point and design of ``spec`` on ``pool``, appending each row to
    ``out/sweep.csv`` as it finishes (the file is rewritten in point order at the end).

    resume : keep the rows of an earlier run of the same sweep in ``out`` (``sweep.json`` must
        match) and compute only the missing ones and those that failed to compute
    progress : called as ``progress(done, total, infeasible, failed)`` after each row
    """
    pool = pool or Pool()
    out = Path(out)
    csv_path, manifest_path = out / "sweep.csv", out / "sweep.json"
    manifest = spec.manifest(mission)
    points = spec.points()
    tasks = [(p, values, kind) for p, values in enumerate(points) for kind in spec.designs]
    done: dict[tuple[int, str], dict] = {}
    if resume and (csv_path.exists() or csv_path.is_symlink()):
        if _read_manifest(manifest_path, out) != manifest:
            raise MissionError(f"{manifest_path}: {out} holds a different sweep (or none); use another --out or drop --resume")
        wanted = {(p, kind): [cell(v) for v in values] for p, values, kind in tasks}
        for row in read_rows(csv_path, spec, len(points)):
            key = (row["point"], row["design"])
            if wanted.get(key) == [cell(row[k]) for k in spec.keys] and row["feasible"] is not None:
                done[key] = row
    for path in (csv_path, manifest_path):
        if path.is_symlink() or (path.exists() and not path.is_file()):
            raise MissionError(f"{path}: not a regular file; designer writes only its own files there, use another --out")
    # The manifest goes in through designer.report.outputs, which marks the folder as designer's: a sweep
    # killed before its summary is written can still be resumed there.
    outputs.write_files(outputs.Destination(out), {"sweep.json": lambda p: p.write_text(json.dumps(manifest, indent=2) + "\n")})
    write_rows(csv_path, spec, sorted(done.values(), key=lambda r: (r["point"], spec.designs.index(r["design"]))))
    todo = [t for t in tasks if (t[0], t[2]) not in done]
    rows = dict(done)
    infeasible = sum(r["feasible"] is False for r in rows.values())
    failed = 0
    with csv_path.open("a", newline="") as fh:
        writer = csv.writer(fh)
        args = [(mission, spec.keys, values, kind, spec.validate, spec.least_v_max) for _, values, kind in todo]
        for i, row, error in pool.imap(evaluate, args):
            p, values, kind = todo[i]
            if error is not None:
                row = {"design": kind, "seeds": spec.validate, "reason": f"error: {error}"}
            row = {"point": p, **dict(zip(spec.keys, values)), **row}
            row = {c: read_cell(c, cell(row.get(c))) for c in header(spec)}  # as it reads back from the file
            rows[(p, kind)] = row
            writer.writerow([cell(row[c]) for c in header(spec)])
            fh.flush()
            infeasible += row.get("feasible") is False
            failed += row.get("feasible") is None
            if progress:
                progress(len(rows), len(tasks), infeasible, failed)
    ordered = tuple(rows[(p, kind)] for p, _, kind in tasks)
    write_rows(csv_path, spec, ordered)  # streamed in the order the rows finished; kept in point order
    return Sweep(spec, ordered, len(todo), pool.losses())


def _read_manifest(path: Path, out: Path) -> Any:
    """The ``sweep.json`` of an earlier sweep in ``out``, or None when there is none readable."""
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > 1_000_000:
            return None
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def print_progress(done: int, total: int, infeasible: int, failed: int) -> None:
    """One progress line per row on stderr."""
    print(f"  sweep: {done}/{total} rows ({infeasible} infeasible, {failed} failed)", file=sys.stderr, flush=True)
