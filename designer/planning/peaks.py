"""The reference's peak speed, acceleration and jerk: what a vehicle must be able to do to fly it.

Speed and acceleration are the analytic derivatives of designer.planning.trajectory, sampled on
:data:`SAMPLES` points per phase (both ends and the midpoint included, where a smoother step
peaks). The jerk is the first difference of the analytic acceleration on that grid (within 0.2 %
of the analytic peak of a smoother step, |S‴(0)| = 60). Every path designer flies has continuous
curvature (circle, spline, clothoid-rounded polyline: designer.geometry.fillet), so the
acceleration is continuous within a phase. Through a sharp corner strictly inside an arc (a
polyline that was not rounded) the velocity turns in no time: the peak acceleration and jerk are
then unbounded (None).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.planning.phases import Design
from designer.planning.trajectory import acceleration, smoother_step, velocity

#: Samples per phase (odd: ρ = ½ is one of them).
SAMPLES = 2001


@dataclass(frozen=True)
class Peaks:
    """Peaks of the reference over the whole design.

    speed : float, m/s
    acceleration : float or None, m/s² (None: unbounded, the path has sharp corners inside arcs)
    jerk : float or None, m/s³ (None: unbounded)
    sharp_corners : int, corners of the path crossed in motion without a blend
    """

    speed: float
    acceleration: float | None
    jerk: float | None
    sharp_corners: int

    def to_dict(self) -> dict:
        return {"speed": self.speed, "acceleration": self.acceleration, "jerk": self.jerk,
                "sharp_corners": self.sharp_corners}


def describe_peaks(peaks: dict) -> str:
    """One line for the run table and the report, from :meth:`Peaks.to_dict` (as summary.json holds it)."""
    if peaks["acceleration"] is None:
        return (f"peak speed {peaks['speed']:.4g} m/s; acceleration and jerk unbounded: {peaks['sharp_corners']} sharp "
                f"corners crossed in motion (set path.corner_radius or design.a_max)")
    return (f"peak speed {peaks['speed']:.4g} m/s, acceleration {peaks['acceleration']:.4g} m/s², "
            f"jerk {peaks['jerk']:.4g} m/s³")


def describe_flown(flown: dict) -> str:
    """One line on the rounded corners, from ``RoundedPolyline.summary()`` (as summary.json holds it)."""
    return (f"{flown['corners']} corners rounded, radius {flown['corner_radius']:.4g} m (least fitted "
            f"{flown['least_radius']:.4g} m); {flown['length']:.4g} m flown of the {flown['polyline_length']:.4g} m "
            f"polyline, at most {flown['deviation']:.4g} m from it")


def _repeated(points: np.ndarray, length: float, lo: float, hi: float, closed: bool) -> np.ndarray:
    """``points`` (arc lengths on the path) and, on a closed path, their copies a whole number of
    laps away that fall in ``[lo − length, hi + length]``, sorted."""
    if not closed or points.size == 0:
        return np.sort(points)
    laps = np.arange(math.floor(lo / length) - 1, math.ceil(hi / length) + 2)
    return np.sort((points[None, :] + length * laps[:, None]).ravel())


def _sharp_vertices(path) -> np.ndarray:
    """Arc lengths of the corners of a polyline that was not rounded (none for a smooth path)."""
    table = getattr(path, "segment_table", None)
    if table is None:
        return np.zeros(0)
    _, units, _, cum = table
    turning = np.einsum("ij,ij->i", units[:-1], units[1:]) < 1.0 - 1e-12
    inner = cum[1:-1][turning]
    if path.closed and float(units[-1] @ units[0]) < 1.0 - 1e-12:
        inner = np.concatenate([[0.0], inner])
    return inner


def reference_peaks(design: Design, path) -> Peaks:
    """The peaks of ``design``'s reference on ``path`` (see the module docstring).

    Parameters
    ----------
    design : Design, the phase table
    path : the path flown
    """
    sharp_at = _sharp_vertices(path)
    speed, acc, jerk, sharp = 0.0, 0.0, 0.0, 0
    for ph in design.phases:
        t = np.linspace(ph.t0, ph.t1, SAMPLES)
        v = velocity(design, path, t)
        a = acceleration(design, path, t)[:, : v.shape[1]]
        speed = max(speed, float(np.max(np.linalg.norm(v, axis=1))))
        acc = max(acc, float(np.max(np.linalg.norm(a, axis=1))))
        jerk = max(jerk, float(np.max(np.linalg.norm(np.diff(a, axis=0), axis=1))) / (t[1] - t[0]))
        if ph.kind == "U2":
            lo, hi = ph.arc_start, ph.arc_start + ph.arc_length
            corners = _repeated(sharp_at, path.length, lo, hi, path.closed)
            sharp += int(np.sum((corners > lo + 1e-9) & (corners < hi - 1e-9)))
    if sharp:
        return Peaks(speed, None, None, sharp)
    return Peaks(speed, acc, jerk, 0)


def segment_peak_acceleration(distance: float, duration: float, kappa: float = 0.0) -> float:
    """Peak acceleration of one smoother-step segment over ``distance`` m in ``duration`` s along a
    path of curvature at most ``kappa`` (1/m; 0 for a straight segment), m/s²: the largest over ρ of
    ``√((δ S″/T²)² + κ² (δ S′/T)⁴)``, tangential and normal parts together (the bound the
    optimiser's a_max rows impose; exact for a straight segment, ``10/√3 · δ/T²``)."""
    rho = np.linspace(0.0, 1.0, SAMPLES)
    tangential = distance * smoother_step(rho, 2) / duration**2
    normal = kappa * (distance * smoother_step(rho, 1) / duration) ** 2
    return float(np.max(np.hypot(tangential, normal)))
