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
import json
import math
import os
from pathlib import Path

import numpy as np

from designer.mission.model import Mission, MissionError, load_mission, parse_mission
from designer.planning.phases import AXES, Design, Phase
from designer.planning.trajectory import acceleration, phase_index, reference
from designer.prove.certificate import certify, error_radius
from designer.report.setpoints import flight_samples


def columns(p: int) -> tuple[str, ...]:
    """The columns of a sample for ``p``-D positions, units in the names."""
    axes = AXES[:p]
    return ("t_s", *(f"{a}_m" for a in axes), *(f"v{a}_m_s" for a in axes), *(f"a{a}_m_s2" for a in axes),
            "phase", "cycle", "gps_expected", "gps_certain", "error_radius_m")


def reference_samples(mission: Mission, design: Design, rate: float, certificate=None) -> dict[str, np.ndarray]:
    """The reference sampled every ``1/rate`` s from 0 to the mission time (which is always the last sample).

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
    if not rate > 0 or not math.isfinite(rate):
        raise ValueError(f"rate must be a positive number of Hz, got {rate!r}")
    T = design.mission_time
    t = np.arange(math.floor(T * rate + 1e-9) + 1) / rate
    if T - t[-1] > 1e-9 / rate:
        t = np.append(t, T)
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


def design_from_summary(data: dict, mission: Mission) -> Design:
    """The design stored in a ``summary.json`` (its phase table; the non-position state rests at x̂(0))."""
    nan = float("nan")
    phases = tuple(
        Phase(row["kind"], int(row["cycle"]), float(row["t0"]), float(row["duration"]), tuple(row["start"]),
              tuple(row["end"]), nan if row["arc_start"] is None else float(row["arc_start"]),
              nan if row["arc_length"] is None else float(row["arc_length"]), float(row["V_start"]), float(row["V_end"]))
        for row in data["design"]["phases"]
    )
    return Design(data["design"]["kind"], phases, tuple(mission.x_hat0[mission.p:]), bool(data["design"]["feasible"]),
                  tuple(data["design"].get("problems", ())), certified=bool(data["design"].get("certified", False)))


def load_result(folder: str | os.PathLike) -> tuple[Mission, Design]:
    """The mission (from the provenance's resolved mission, else the mission file named in the
    summary) and the design stored in ``folder/summary.json``.

    Raises
    ------
    MissionError
        When the folder has no usable summary.json.
    """
    path = Path(folder) / "summary.json"
    try:
        data = json.loads(path.read_text())
        stored = data.get("provenance", {}).get("mission")
        if stored is not None:
            mission = parse_mission(stored, source=data["provenance"].get("mission_file", str(path)), name=stored["name"])
        else:
            mission = load_mission(data["mission"]["source"])
        return mission, design_from_summary(data, mission)
    except MissionError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MissionError(f"{path}: not a summary.json written by designer run ({exc.__class__.__name__}: {exc})") from None


def write_samples(path: Path, samples: dict[str, np.ndarray], meta: dict, fmt: str) -> None:
    """Write the samples as CSV (a header of unit-suffixed columns) or JSON (``meta`` and a list of rows)."""
    keys = list(samples)
    rows = [{k: samples[k][i].item() for k in keys} for i in range(samples["t_s"].size)]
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
                  out: str | os.PathLike | None = None, axes: str = "enu", origin=None) -> tuple[Path, int]:
    """Sample the design of a results folder at ``rate`` Hz and write it (default ``folder/reference.<fmt>``),
    in ``axes`` with yaw and yaw rate, and latitude, longitude and height when a geodetic ``origin``
    (or the mission's ``export.origin``) is given (designer.report.setpoints.flight_samples).

    Returns
    -------
    (Path, int): the file written and the number of samples.
    """
    from designer.pipeline import assess

    mission, design = load_result(folder)
    samples = reference_samples(mission, design, rate, assess(mission, design, certify_any=True).certificate)
    origin = mission.export_origin if origin is None else origin
    samples = flight_samples(samples, mission, design, axes, origin)
    path = Path(out) if out is not None else Path(folder) / f"reference.{fmt}"
    meta = {"mission": mission.name, "design_kind": design.kind, "rate_hz": rate,
            "frame": f"{axes.upper()} (the mission's x, y, z are east, north, up): metres, seconds, radians",
            "origin": origin, "mission_time_s": design.mission_time}
    tmp = path.with_name(f".{path.name}.tmp")  # a failed write never leaves half a file under the real name
    try:
        write_samples(tmp, samples, meta, fmt)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path, int(samples["t_s"].size)
