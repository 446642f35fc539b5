"""The words a mission file may use as keys, and the "did you mean" of a misspelt one.

:data:`KEYS` lets a missing required key tell a typo apart from another valid key: with ``vmax:``
in ``design``, ``design.v_max`` is missing and ``vmax`` is a key of no section, so the message
names the typo (``design: unknown key 'vmax' — did you mean 'v_max'?``) instead of "is required";
with ``V_l:`` given and ``V_u:`` missing, ``V_l`` is a valid key and ``V_u`` is simply required.
"""

from __future__ import annotations

import difflib
from typing import Iterable

from designer.mission.settings import HYPERPARAMETERS, PRIOR_KEYS

#: Every key of every section of a mission file (the sections' own names included).
KEYS = frozenset({
    # top level
    "name", "gps", "path", "field", "initial", "dynamics", "gains", "disturbance", "bounds", "design", "sensor",
    "simulation", "map", "dwell",
    # regions and paths (designer.geometry)
    "shape", "center", "radius", "lower", "upper", "normal", "offset", "vertices", "regions", "points",
    "waypoints", "closed", "z", "spacing", "over", "direction", "angle",
    # field, initial, dynamics, gains, disturbance, bounds
    "sources", "gamma", "domain", "units", "x", "x_hat", "A", "k1", "k2", "kind", "low", "high", "gbar",
    "V_u", "V_l", "max_position_error",
    # design
    "weights", "v_max", "cushion_depth", "a_max", "u_max", "exit_level", "free_points", "objective",
    "energy_weight", "max_cycles", "certified", "certificate", "cycles", "solver_options", "junctions",
    "map_objective", "measure", "time_budget", "target_std", "vary",
    # sensor, simulation, map, dwell
    "sigma", "rate", "dt", "seed", "settle", "control_rate", "loop", "restarts", "mean", "grid", "band",
    "hyperparameters", "input_noise", "bound", *HYPERPARAMETERS, "prior", *PRIOR_KEYS,
    # vehicle (its a_max is design's word too)
    "vehicle", "velocity_lag",
})

#: The unit of every numeric key a sweep may vary or a figure may name (README, "The mission file";
#: tests/test_keys.py holds them to that table). Keys without a unit (counts, weights) are absent.
UNITS = {
    "field.gamma": "1/m²", "path.radius": "m", "path.spacing": "m", "path.corner_radius": "m", "gps.radius": "m",
    "dynamics.A": "1/s", "gains.k1": "1/s", "gains.k2": "1/s",
    "disturbance.low": "state units/s", "disturbance.high": "state units/s", "disturbance.gbar": "state units/s",
    "disturbance.correlation_time": "s", "disturbance.switch_rate": "1/s",
    "bounds.V_u": "m²", "bounds.V_l": "m²", "bounds.max_position_error": "m",
    "design.v_max": "m/s", "design.a_max": "m/s²", "design.u_max": "state units/s", "design.cushion_depth": "m",
    "design.energy_weight": "s³/m²", "design.map_objective.time_budget": "s",
    "design.map_objective.target_std": "field units", "sensor.sigma": "field units", "sensor.rate": "Hz",
    "simulation.dt": "s", "simulation.control_rate": "Hz", "simulation.settle": "s",
    "vehicle.velocity_lag": "s", "vehicle.a_max": "m/s²", "map.band": "m",
    "map.prior.length_scale": "m", "map.prior.signal_variance": "field units²", "map.prior.noise_variance": "field units²",
}


def labelled(key: str) -> str:
    """An axis label for the mission-file key ``key``: ``"design.v_max (m/s)"``, or the key alone
    when it has no unit (a count, a weight, a name)."""
    unit = UNITS.get(key)
    return f"{key} ({unit})" if unit else key


#: How alike a misspelling must be to a key to be suggested (difflib's ratio, 0–1, case ignored).
CUTOFF = 0.6


def closest(word: str, valid: Iterable[str]) -> str | None:
    """The key of ``valid`` that ``word`` most likely misspells (case ignored), or None if none is alike."""
    by_folded = {}
    for key in valid:
        by_folded.setdefault(key.lower(), key)
    match = difflib.get_close_matches(word.lower(), list(by_folded), n=1, cutoff=CUTOFF)
    return by_folded[match[0]] if match else None


def misspelling(required: str, given: Iterable) -> str | None:
    """The key of ``given`` (a section's keys) that misspells the missing key ``required``: a
    string key of no section (:data:`KEYS`) whose closest valid key is ``required``; or None."""
    unknown = [k for k in given if isinstance(k, str) and k != required and k not in KEYS]
    return next((k for k in unknown if closest(k, [required]) == required), None)
