"""The reference trajectory for a real robot: ``x̄_d`` sampled at a controller rate (``designer export``).

Each sample holds the time, the reference position, velocity and acceleration (analytic, from the
smoother-step segments: designer.planning.trajectory), the phase and cycle it falls in, whether the plan
expects GPS there (phase A), whether the certificate counts GPS as certain there, and the certified
error radius — the largest distance between agent and reference the certificate allows at that
instant (designer.prove.certificate). A controller tracks the position with the velocity and
acceleration as feed-forward; the radius tells a safety monitor how far off the robot may be.
"""

from __future__ import annotations

import csv
import errno
import json
import math
import os
import stat
import uuid
from pathlib import Path
from typing import Callable

import numpy as np

from designer.mission.model import Mission, MissionError, load_mission, parse_mission
from designer.planning.phases import AXES, KINDS, Design, Phase
from designer.planning.trajectory import acceleration, phase_index, reference
from designer.prove.certificate import certify, error_radius
from designer.report.setpoints import flight_samples
from designer.report import outputs
from designer.report.ownership import is_results_folder

#: The most samples one export writes (a CSV of 10⁶ samples is about 150 MB and takes a minute).
MAX_SAMPLES = 1_000_000
#: The largest summary.json read (designer's own are well under 1 MiB).
MAX_SUMMARY_BYTES = 64 << 20


def sample_count(mission_time: float, rate: float) -> int:
    """The samples of a reference over ``mission_time`` s at ``rate`` Hz: every ``1/rate`` s from 0 up
    to the first sample at or after the mission time (so that every row lies on the rate's grid; the
    reference rests at its last cushion after the mission time).

    Raises
    ------
    MissionError
        For a rate that is not a positive finite number, more than :data:`MAX_SAMPLES` samples, or
        one whose step is longer than the mission (its reference would be the start and a sample
        long after the end: ``--rate 1e-9`` put its second row at t = 10⁹ s).
    """
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (rate > 0 and math.isfinite(rate)):
        raise MissionError(f"--rate: must be a positive finite number of Hz, got {rate!r}")
    if 1.0 / rate > mission_time:
        raise MissionError(f"--rate {rate:g} Hz samples every {1.0 / rate:.4g} s, longer than the mission time "
                           f"{mission_time:.4g} s; give a higher --rate")
    count = mission_time * rate + 2
    if not count <= MAX_SAMPLES:
        raise MissionError(f"--rate {rate:g} Hz over the mission time {mission_time:g} s is {count:.3g} samples, more than "
                           f"the {MAX_SAMPLES:,} an export writes; give a lower --rate")
    return math.ceil(mission_time * rate - 1e-9) + 1


def columns(p: int) -> tuple[str, ...]:
    """The columns of a sample for ``p``-D positions, units in the names."""
    axes = AXES[:p]
    return ("t_s", *(f"{a}_m" for a in axes), *(f"v{a}_m_s" for a in axes), *(f"a{a}_m_s2" for a in axes),
            "phase", "cycle", "gps_expected", "gps_certain", "error_radius_m")


def reference_samples(mission: Mission, design: Design, rate: float, certificate=None) -> dict[str, np.ndarray]:
    """The reference sampled every ``1/rate`` s from 0 to the first sample at or after the mission time
    (:func:`sample_count`: a controller's timer never fires off its grid).

    Parameters
    ----------
    rate : float, Hz, > 0
    certificate : the design's designer.prove.certificate.Certificate (designer.pipeline.assess; computed
        here when not given)

    Returns
    -------
    dict of column (see :func:`columns`) → ndarray of shape (k,): ``t_s`` (s), the position (m),
    velocity (m/s) and acceleration (m/s²) of x̄_d per axis, ``phase`` (A/U1/U2/U3), ``cycle``,
    ``gps_expected`` (the plan: phase A), ``gps_certain`` (the certificate: the reference at least
    the error radius deep in X_a) and ``error_radius_m`` (the certified bound on ‖x − x̄_d‖, m).
    """
    T = design.mission_time
    t = np.arange(sample_count(T, rate)) / rate
    p = mission.p
    pos = reference(design, mission.path, t)
    acc = acceleration(design, mission.path, t)
    k = phase_index(design, t)
    cert = certify(mission, design) if certificate is None else certificate
    V_bar = np.interp(t, cert.t, cert.V_bar)
    step = np.clip(np.searchsorted(cert.t, t, side="right") - 1, 0, cert.with_gps.size - 1)
    out: dict[str, np.ndarray] = {"t_s": t}
    for name, values in (("", pos[0]), ("v", pos[1]), ("a", acc)):
        unit = {"": "m", "v": "m_s", "a": "m_s2"}[name]
        for i, axis in enumerate(AXES[:p]):
            out[f"{name}{axis}_{unit}"] = values[:, i]
    out["phase"] = np.array([design.phases[i].kind for i in k])
    out["cycle"] = np.array([design.phases[i].cycle for i in k])
    out["gps_expected"] = np.array([design.phases[i].with_gps for i in k])
    out["gps_certain"] = cert.with_gps[step]
    out["error_radius_m"] = np.array([error_radius(mission, float(v)) for v in V_bar])
    return out


def _number(value, what: str, *, at_least: float | None = None) -> float:
    """``value`` as a finite float (at least ``at_least``), or a ValueError naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{what}: must be a finite number, got {str(value)[:40]!r}")
    if at_least is not None and value < at_least:
        raise ValueError(f"{what}: must be at least {at_least:g}, got {value:g}")
    return float(value)


def _phase(row, i: int, p: int, t: float) -> Phase:
    """Row ``i`` of a stored phase table, checked: a known kind, a whole cycle, a duration ≥ 0
    starting where the previous phase ended (``t``, s), points of ``p`` coordinates."""
    at = f"design.phases[{i}]"
    if not isinstance(row, dict):
        raise ValueError(f"{at}: must be a mapping, got {type(row).__name__}")
    if row.get("kind") not in KINDS:
        raise ValueError(f"{at}.kind: must be one of {', '.join(KINDS)}, got {str(row.get('kind'))[:40]!r}")
    cycle = row.get("cycle")
    if isinstance(cycle, bool) or not isinstance(cycle, int) or cycle < 0:
        raise ValueError(f"{at}.cycle: must be a whole number ≥ 0, got {str(cycle)[:40]!r}")
    t0, duration = _number(row.get("t0"), f"{at}.t0"), _number(row.get("duration"), f"{at}.duration", at_least=0.0)
    if abs(t0 - t) > 1e-6 * max(1.0, abs(t)):
        raise ValueError(f"{at}.t0: must be where the phase before ends ({t:g} s), got {t0:g}")
    points = []
    for key in ("start", "end"):
        point = row.get(key)
        if not isinstance(point, list) or len(point) != p:
            raise ValueError(f"{at}.{key}: must be a point of {p} coordinates, got {str(point)[:40]}")
        points.append(tuple(_number(v, f"{at}.{key}") for v in point))
    arc = [math.nan if row.get(key) is None else _number(row.get(key), f"{at}.{key}") for key in ("arc_start", "arc_length")]
    V = [_number(row.get(key), f"{at}.{key}", at_least=0.0) for key in ("V_start", "V_end")]
    # A moving junction's speeds (design.junctions: free); absent, the phase rests at both ends.
    speeds = [_number(row.get(key, 0.0), f"{at}.{key}", at_least=0.0) for key in ("speed_start", "speed_end")]
    peak = _number(row["speed_peak"], f"{at}.speed_peak", at_least=0.0) if "speed_peak" in row else math.nan
    return Phase(row["kind"], cycle, t0, duration, *points, *arc, *V, *speeds, peak)


def design_from_summary(data: dict, mission: Mission) -> Design:
    """The design stored in a ``summary.json`` (its phase table; the non-position state rests at x̂(0)).

    Raises
    ------
    ValueError
        Naming the first entry of ``design`` that is not as designer writes it.
    """
    stored = data.get("design") if isinstance(data, dict) else None
    if not isinstance(stored, dict) or not isinstance(stored.get("phases"), list) or not stored["phases"]:
        raise ValueError("design.phases: must be a non-empty list of phases")
    if stored.get("kind") not in ("heuristic", "optimised"):
        raise ValueError(f"design.kind: must be heuristic or optimised, got {str(stored.get('kind'))[:40]!r}")
    phases, t = [], 0.0
    for i, row in enumerate(stored["phases"]):
        phases.append(_phase(row, i, mission.p, t))
        t = phases[-1].t1
    problems = stored.get("problems", ())
    return Design(stored["kind"], tuple(phases), tuple(mission.x_hat0[mission.p:]), stored.get("feasible") is True,
                  tuple(str(x) for x in problems) if isinstance(problems, list) else (),
                  certified=stored.get("certified") is True)


def load_result(folder: str | os.PathLike) -> tuple[Mission, Design]:
    """The mission (from the provenance's resolved mission, else the mission file named in the
    summary) and the design stored in ``folder/summary.json``.

    Raises
    ------
    MissionError
        When the folder has no usable summary.json, naming the entry that is wrong.
    """
    path = Path(folder) / "summary.json"
    try:
        data = json.loads(read_limited(path))
        if not isinstance(data, dict):
            raise ValueError(f"must be a mapping, got {type(data).__name__}")
        block = data.get("provenance", {})
        if not isinstance(block, dict):
            raise ValueError(f"provenance: must be a mapping, got {type(block).__name__}")
        stored = block.get("mission")
        if isinstance(stored, dict):
            source = block.get("mission_file") if isinstance(block.get("mission_file"), str) else str(path)
            mission = parse_mission(stored, source=source, name=stored.get("name"))
        elif stored is None and isinstance(data.get("mission"), dict) and isinstance(data["mission"].get("source"), str):
            mission = load_mission(data["mission"]["source"])
        else:
            raise ValueError("provenance.mission: must be the resolved mission (a mapping)")
        return mission, design_from_summary(data, mission)
    except MissionError:
        raise
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
        raise MissionError(f"{path}: not a summary.json written by designer run ({exc.__class__.__name__}: {str(exc)[:200]})") from None


def read_limited(path: Path, limit: int = MAX_SUMMARY_BYTES) -> str:
    """The text of the regular file ``path``, refused past ``limit`` bytes (not a FIFO, not /dev/zero)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise ValueError("is not a regular file")
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"is larger than {limit >> 20} MiB")
    return data.decode("utf-8")


def write_samples(path: Path, samples: dict[str, np.ndarray], meta: dict, fmt: str) -> None:
    """Write the samples as CSV (a header of unit-suffixed columns) or JSON (``meta`` and a list of rows)."""
    keys = list(samples)
    # + 0.0 turns the −0.0 of a float column (a velocity at rest, say) into 0.0
    clean = {k: v + 0.0 if v.dtype.kind == "f" else v for k, v in samples.items()}
    rows = [{k: clean[k][i].item() for k in keys} for i in range(samples["t_s"].size)]
    if fmt == "csv":
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=keys)
            writer.writeheader()
            writer.writerows(rows)
    elif fmt == "json":
        head = json.dumps({**meta, "columns": keys}, indent=1)[:-2]  # without the closing "\n}"
        body = ",\n  ".join(json.dumps(row) for row in rows)  # one sample per line
        path.write_text(f"{head},\n \"samples\": [\n  {body}\n ]\n}}\n")
    else:
        raise ValueError(f"format must be csv or json, got {fmt!r}")


def export_folder(folder: str | os.PathLike, *, rate: float = 50.0, fmt: str = "csv",
                  out: str | os.PathLike | None = None, axes: str = "enu", origin=None,
                  force: bool = False) -> tuple[Path, int]:
    """Sample the design of a results folder at ``rate`` Hz and write it (default ``folder/reference.<fmt>``),
    in ``axes`` with yaw and yaw rate, and latitude, longitude and height when a geodetic ``origin``
    (or the mission's ``export.origin``) is given (designer.report.setpoints.flight_samples).

    The file is written as results are (:func:`write_file`): into a results folder as one of its
    recorded files, elsewhere as a new file (an existing regular file only with ``force``).

    Returns
    -------
    (Path, int): the file written and the number of samples.

    Raises
    ------
    MissionError
        For a folder without a usable summary.json, a rate giving more than :data:`MAX_SAMPLES`
        samples, or a file designer may not or cannot write (designer.report.outputs.OutputError).
    """
    from designer.pipeline import assess

    mission, design = load_result(folder)
    try:
        sample_count(design.mission_time, rate)  # before the certificate's work
    except MissionError as exc:
        raise MissionError(f"{Path(folder) / 'summary.json'}: {exc}") from None
    samples = reference_samples(mission, design, rate, assess(mission, design, certify_any=True).certificate)
    origin = mission.export_origin if origin is None else origin
    samples = flight_samples(samples, mission, design, axes, origin)
    path = Path(out) if out is not None else Path(folder) / f"reference.{fmt}"
    meta = {"mission": mission.name, "design_kind": design.kind, "rate_hz": rate,
            "frame": f"{axes.upper()} (the mission's x, y, z are east, north, up): metres, seconds, radians",
            "origin": origin, "mission_time_s": design.mission_time}
    write_file(path, lambda p: write_samples(p, samples, meta, fmt), force)
    return path, int(samples["t_s"].size)


def write_file(path: Path, write: Callable[[Path], None], force: bool = False) -> None:
    """Write one file at ``path`` by the rules of results folders (designer.report.outputs).

    In a results folder (its parent holds the marker) the file goes in as one atomic change and
    is recorded as designer's; it replaces only a file designer wrote there, unchanged. Elsewhere
    it is written under a unique temporary name beside ``path`` and moved into place: as a new
    file, or over an existing regular file only with ``force``. A link, a folder or anything else
    at ``path`` is never replaced.

    Raises
    ------
    designer.report.outputs.OutputError
        With one line naming ``path`` and what is wrong.
    """
    parent = path.parent
    if not parent.is_dir():
        raise outputs.OutputError(f"{path}: its folder {parent} does not exist (or is not a folder); create it or give another --out")
    if is_results_folder(parent):
        outputs.write_files(outputs.prepare(parent, names=frozenset({path.name})), {path.name: write})
        return
    if os.path.islink(path) or os.path.lexists(path) and not os.path.isfile(path):
        raise outputs.OutputError(f"{path}: is a link or a folder, not a file; designer never replaces one; give another --out")
    if os.path.lexists(path) and not force:
        raise outputs.OutputError(f"{path}: exists and designer cannot tell it wrote it; give another --out, or --force to replace it")
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:12]}")
    try:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))  # the umask applies, as to any new file
        write(tmp)
        if force:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)  # never over a file made meanwhile (another export writing the same name)
    except FileExistsError:
        raise outputs.OutputError(f"{path}: was made meanwhile by someone else; give another --out, or --force to replace it") from None
    except OSError as exc:
        if exc.errno in outputs.NO_SPACE:
            raise outputs.no_space(path, exc) from None
        if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
            raise outputs.OutputError(f"{path}: cannot write there ({exc.strerror})") from None
        raise
    finally:
        tmp.unlink(missing_ok=True)
