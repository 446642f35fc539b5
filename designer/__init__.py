"""designer: switching trajectories that keep a GPS-denied agent's error bounded while it maps a field.

The Python API (:mod:`designer.api`)::

    import designer
    m = designer.load_mission("problems/paper.yaml")
    d = designer.design(m.replace("design.v_max", 8.0), kind="heuristic")

``import designer`` itself is instant: each name below is imported on first use (CasADi, with the
geometry of a mission, only then).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: Public name → the module that defines it.
_EXPORTS = {
    "load_mission": "designer.api",
    "design": "designer.api",
    "simulate": "designer.api",
    "validate": "designer.api",
    "fit_map": "designer.api",
    "run": "designer.api",
    "Validation": "designer.api",
    "Mission": "designer.mission.model",
    "MissionError": "designer.mission.model",
    "Design": "designer.planning.phases",
    "Phase": "designer.planning.phases",
    "InfeasibleDesign": "designer.planning.phases",
    "Result": "designer.api",
    "Run": "designer.simulation.loop",
    "FieldMap": "designer.mapping.fieldmap",
    "necessary_bounds": "designer.planning.feasibility",
    "reference_samples": "designer.report.export",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'designer' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
