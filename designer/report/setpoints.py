"""What a flight stack needs beside the reference: heading, axes, geodetic position, setpoints.

The mission's axes are taken as east, north and up (ENU; a 2-D mission flies at ``z = 0``). From
the samples of :func:`designer.report.export.reference_samples` this module derives

- the yaw along the horizontal velocity, ``ψ = atan2(v_north, v_east)`` (ENU: from east,
  counter-clockwise) or ``atan2(v_east, v_north)`` (NED: from north, clockwise), and its rate
  ``(v_e a_n − v_n a_e) / (v_e² + v_n²)`` (ENU; NED's is its negative), analytic. Where the
  reference is at rest (the joints of its segments, where each smoother step starts and stops) the
  heading is that of the motion just after (or, at the very end, just before): the yaw steps
  there, at zero speed, and its rate is reported as 0;
- the axes ENU (the mission's x, y, z) or NED (north = y, east = x, down = −z);
- with a geodetic origin, latitude, longitude and height (designer.geometry.geodetic, exact WGS-84);
- a PX4-style ``TrajectorySetpoint`` stream in NED: position, velocity, acceleration, yaw and yaw
  speed per sample, the velocity and acceleration the analytic derivatives of the position.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from designer.geometry.geodetic import enu_to_geodetic
from designer.planning.phases import AXES, Design
from designer.planning.trajectory import phase_index, velocity

#: Horizontal speed (m/s) below which the reference counts as at rest for its heading.
AT_REST = 1e-6

#: The frames ``--axes`` offers.
FRAMES = ("enu", "ned")

#: Columns of the setpoint stream (PX4 TrajectorySetpoint, local NED frame).
SETPOINT_COLUMNS = ("timestamp_us", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "ax_m_s2", "ay_m_s2",
                    "az_m_s2", "yaw_rad", "yawspeed_rad_s")


def _enu(samples: dict, prefix: str, unit: str, p: int) -> np.ndarray:
    """The ENU vectors of one quantity (position, velocity, acceleration), shape (k, 3)."""
    cols = [samples[f"{prefix}{a}_{unit}"] for a in AXES[:p]]
    while len(cols) < 3:
        cols.append(np.zeros_like(cols[0]))
    return np.stack(cols, axis=1)


def heading(design: Design, path, t: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Yaw (rad, ENU: from east, counter-clockwise, in (−π, π]) and yaw rate (rad/s) of the
    reference at times ``t`` (s, (k,)) with ENU velocities and accelerations ``vel``, ``acc`` (k, 3).

    At rest the heading is the direction of the motion a millionth of the phase later (earlier at
    a phase's end); a phase with no horizontal motion (a vertical move) keeps the heading before it.
    """
    v = vel[:, :2].copy()
    speed = np.hypot(v[:, 0], v[:, 1])
    rest = np.flatnonzero(speed < AT_REST)
    if rest.size:
        k = phase_index(design, t[rest])
        t0 = np.array([design.phases[i].t0 for i in k])
        dur = np.array([design.phases[i].duration for i in k])
        probe = np.where(t[rest] + 1e-6 * dur < t0 + dur, t[rest] + 1e-6 * dur, t[rest] - 1e-6 * dur)
        v[rest] = velocity(design, path, probe)[:, :2]
    yaw = np.arctan2(v[:, 1], v[:, 0])
    still = np.hypot(v[:, 0], v[:, 1]) < AT_REST * 1e-6
    for i in np.flatnonzero(still):  # no horizontal motion at all: hold the heading before
        yaw[i] = yaw[i - 1] if i else 0.0
    moving = speed >= AT_REST
    rate = np.zeros_like(yaw)
    rate[moving] = (vel[moving, 0] * acc[moving, 1] - vel[moving, 1] * acc[moving, 0]) / speed[moving] ** 2
    return yaw, rate


def flight_samples(samples: dict, mission, design: Design, axes: str = "enu", origin=None) -> dict:
    """``samples`` (designer.report.export.reference_samples) in ``axes`` with the yaw and yaw rate
    (module docstring) and, with a geodetic ``origin`` (lat °, lon °, height m), the latitude,
    longitude and height of every sample.

    ENU keeps the mission's columns (``x_m``, …: east, north, up); NED renames them ``north_m``,
    ``east_m``, ``down_m`` (and ``vnorth_m_s``, …, ``anorth_m_s2``, …), ``down`` = −z.
    """
    if axes not in FRAMES:
        raise ValueError(f"axes must be one of {', '.join(FRAMES)}, got {axes!r}")
    p = mission.p
    t = samples["t_s"]
    pos, vel, acc = (_enu(samples, *q, p) for q in (("", "m"), ("v", "m_s"), ("a", "m_s2")))
    yaw, rate = heading(design, mission.path, t, vel, acc)
    motion = [f"{prefix}{a}_{unit}" for prefix, unit in (("", "m"), ("v", "m_s"), ("a", "m_s2")) for a in AXES[:p]]
    out = {"t_s": t}
    if axes == "enu":
        out.update({k: samples[k] for k in motion})
    else:
        ned = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
        for prefix, unit, values in (("", "m", pos), ("v", "m_s", vel), ("a", "m_s2", acc)):
            for name, column in zip(("north", "east", "down"), (values @ ned.T).T):
                out[f"{prefix}{name}_{unit}"] = column
        yaw, rate = np.angle(np.exp(1j * (np.pi / 2.0 - yaw))), -rate
    out["yaw_rad"], out["yaw_rate_rad_s"] = yaw, rate
    if origin is not None:
        out["lat_deg"], out["lon_deg"], out["alt_m"] = enu_to_geodetic(pos, origin)
    out.update({k: v for k, v in samples.items() if k not in out and k not in motion})
    return out


def setpoints(samples: dict, mission, design: Design) -> dict:
    """The PX4 ``TrajectorySetpoint`` stream of ``samples``: columns :data:`SETPOINT_COLUMNS`, the
    local NED frame of the mission's origin, ``timestamp_us`` from the start of the mission."""
    ned = flight_samples(samples, mission, design, "ned")
    out = {"timestamp_us": np.round(ned["t_s"] * 1e6).astype(np.int64)}
    for axis, name in zip("xyz", ("north", "east", "down")):
        out[f"{axis}_m"], out[f"v{axis}_m_s"], out[f"a{axis}_m_s2"] = (
            ned[f"{name}_m"], ned[f"v{name}_m_s"], ned[f"a{name}_m_s2"])
    out["yaw_rad"], out["yawspeed_rad_s"] = ned["yaw_rad"], ned["yaw_rate_rad_s"]
    return {k: out[k] for k in SETPOINT_COLUMNS}


def write_setpoints(path: str | os.PathLike, stream: dict) -> Path:
    """Write a setpoint stream as CSV at ``path`` (a new file: designer.report.export.write_file puts it
    in place by the results-folder rules), return the path."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(SETPOINT_COLUMNS)
        for row in zip(*(stream[k] for k in SETPOINT_COLUMNS)):
            writer.writerow([v.item() for v in row])
    return path
