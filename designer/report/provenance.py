"""Where a result came from: the ``provenance`` block of ``summary.json``, and how two summaries differ.

The block holds what is needed to tell whether two results can be compared — the versions of
designer, Python, NumPy, SciPy, CasADi and IPOPT, the platform, the git commit of a checkout — and
what is needed to run it again: the resolved mission (every default filled in, so the result does
not depend on the defaults of the version that reads it), the design kind and the seeds.
``designer reproduce FOLDER`` (designer.campaign.reproduce) reruns that and compares every number
of the new summary with the stored one (:func:`differences`).
"""

from __future__ import annotations

import copy
import datetime
import hashlib
import math
import os
import platform
import re
import stat
import subprocess
import sys
from pathlib import Path
from typing import Any

from designer import __version__
from designer.geometry import RoundedPolyline
from designer.mission.model import Mission, MissionError, parse_mission
from designer.mission.safeyaml import MAX_FILE_BYTES
from designer.mission.settings import DESIGN_KINDS

#: Keys of summary.json that a rerun cannot reproduce: wall-clock times and the provenance itself.
UNREPRODUCIBLE = ("timing", "provenance")
#: Wall-clock seconds inside other sections (the optimiser's statistics), skipped wherever they are.
WALL_CLOCK = ("build_time", "solve_time")


def _plain(value: Any) -> Any:
    """Tuples as lists, numpy scalars as Python numbers (for YAML and JSON)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        return value.item()
    return value


def _resolved_region(raw: dict, region) -> dict:
    out = dict(raw)
    shape = out.get("shape")
    if shape == "disk":
        out["center"] = list(region.center)
    elif shape == "halfspace":
        out.setdefault("offset", 0.0)
    elif shape == "union":
        out["regions"] = [_resolved_region(r, m) for r, m in zip(raw["regions"], region.regions)]
    return out


def _resolved_disturbance(dist) -> dict:
    """The disturbance section as it was read: its process only when the file named one (a process
    left to its default stays unnamed, so that ``validate`` still chooses its own)."""
    out = {"kind": "uniform", "low": dist.low, "high": dist.high, "gbar": dist.gbar}
    if dist.process_named:
        p = dist.process
        out.update(process=p.kind, correlation_time=p.correlation_time, switch_rate=p.switch_rate,
                   weights={name: weight for name, weight in p.weights})
    return out


def _resolved_path(raw: dict) -> dict:
    out = dict(raw)
    shape = out.get("shape")
    if shape in ("polyline", "spline"):
        out.setdefault("closed", False)
    elif shape == "lawnmower":
        if out.get("over", {}).get("shape") == "rectangle":
            out.setdefault("direction", "x")
        else:
            out.setdefault("angle", 0.0)
    return out


def resolved_mission(mission: Mission) -> dict:
    """The mission file as the loader read it, with every default filled in.

    Returns
    -------
    dict, the sections of a mission file (units as in the README's table: metres, seconds, m/s,
    field units); :func:`designer.mission.model.parse_mission` reads it back into an equal Mission.
    """
    raw = copy.deepcopy(mission.raw) if isinstance(mission.raw, dict) else {}
    d, mp = mission.design, mission.map
    out = {
        "name": mission.name,
        "field": {"sources": mission.field.sources, "gamma": mission.field.gamma, "domain": mission.field.domain,
                  "units": mission.field.units},
        "gps": _resolved_region(raw.get("gps", {}), mission.gps),
        "path": _resolved_path(raw.get("path", {})),
        "dynamics": {"A": mission.A},
        "disturbance": _resolved_disturbance(mission.disturbance),
        "gains": {"k1": mission.k1, "k2": mission.k2},
        "bounds": {"V_u": mission.V_u, "V_l": mission.V_l},
        "initial": {"x": mission.x0, "x_hat": mission.x_hat0},
        "dwell": {"bound": mission.dwell_bound},
        "design": {"kind": d.kind, "weights": d.weights, "v_max": d.v_max, "cushion_depth": d.cushion_depth,
                   "a_max": d.a_max, "u_max": d.u_max, "exit_level": d.exit_level, "free_points": d.free_points,
                   "objective": d.objective, "energy_weight": d.energy_weight, "max_cycles": d.max_cycles,
                   "certified": d.certified, "certificate": d.certificate, "cycles": d.cycles,
                   "solver_options": dict(d.solver_options),
                   **({"junctions": d.junctions} if d.junctions != "rest" else {}),
                   **({"map_objective": _resolved_map_objective(d.map_objective)} if d.map_objective else {})},
        "sensor": {"sigma": mission.sensor.sigma, "rate": mission.sensor.rate},
        "simulation": {"dt": mission.simulation.dt, "seed": mission.simulation.seed, "settle": mission.simulation.settle,
                       "control_rate": mission.simulation.control_rate, "loop": mission.simulation.loop},
        "map": {"restarts": mp.restarts, "mean": mp.mean, "grid": mp.grid, "band": mp.band,
                "input_noise": mp.input_noise},
    }
    if isinstance(mission.path, RoundedPolyline):  # the radius the corners were rounded with (its default filled in)
        out["path"]["corner_radius"] = mission.path.radius
    if mission.export_origin is not None:
        out["export"] = {"origin": list(mission.export_origin)}
    if mission.vehicle is not None:
        out["vehicle"] = {"velocity_lag": mission.vehicle.velocity_lag, "a_max": mission.vehicle.a_max}
    if mp.hyperparameters is None:
        b = mp.bounds
        out["map"]["bounds"] = {"amplitude": b.amplitude, "length_scale": b.length_scale, "noise": b.noise}
    else:
        h = mp.hyperparameters
        out["map"]["hyperparameters"] = {"amplitude": h.amplitude, "length_scale": h.length_scale, "noise": h.noise}
    if mp.prior is not None:
        out["map"]["prior"] = {"length_scale": mp.prior.length_scale, "signal_variance": mp.prior.signal_variance,
                               "noise_variance": mp.prior.noise_variance}
    return _plain(out)


def _resolved_map_objective(mo) -> dict:
    """``design.map_objective`` with its defaults (the measure, every variable it may vary) filled in."""
    goal = {"time_budget": mo.time_budget} if mo.time_budget is not None else {"target_std": mo.target_std}
    return {"measure": mo.measure, **goal, "vary": list(mo.vary)}


def mission_yaml(mission: Mission) -> str:
    """:func:`resolved_mission` as YAML, short lists of numbers on one line (``[0.0, 0.0]``)."""
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    def as_list(dumper, items):
        flat = all(not isinstance(v, (list, dict)) for v in items)
        inner = all(isinstance(v, list) and all(not isinstance(w, (list, dict)) for w in v) for v in items)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", items, flow_style=bool(items) and (flat or inner))

    Dumper.add_representer(list, as_list)
    text = yaml.dump(resolved_mission(mission), Dumper=Dumper, sort_keys=False, allow_unicode=True, width=100)
    # V_u both ways: the level (m²) and the position error it allows, √(2·V_u) (m), as a comment
    # (one of the two keys is read back: bounds.max_position_error stands for V_u)
    comment = f"  # m²; allows ‖x − x̂‖ ≤ √(2·V_u) = {mission.max_position_error:.6g} m (max_position_error)"
    return re.sub(r"^(  V_u: \S+)$", lambda found: found.group(1) + comment, text, count=1, flags=re.M)


def git_commit(root: Path = Path(__file__).resolve().parents[2]) -> str | None:
    """The commit of the checkout at ``root`` (default: the folder holding the ``designer``
    package), ``+dirty`` with uncommitted changes; None unless ``root`` is the top of a git work tree
    (an installed designer inside some other repository is not that repository's commit).

    ``.git`` is a folder in a clone and a file in a worktree made by ``git worktree add``; git
    itself is asked, so both count.
    """
    if not (root / ".git").exists():
        return None
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel", "HEAD"],
                             capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = top.stdout.splitlines()
    if top.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != root.resolve():
        return None
    return lines[1] + ("+dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")


def _ipopt_version() -> str | None:
    """IPOPT's version, read from the name of the library CasADi ships (``libipopt.so.3.14.19``)."""
    try:
        import casadi
    except ImportError:
        return None
    folder = Path(casadi.__file__).parent
    for lib in folder.glob("*ipopt*"):
        parts = lib.name.split(".")
        if lib.name.startswith("libipopt.") and len(parts) >= 4 and all(p.isdigit() for p in parts[-3:]):
            return ".".join(parts[-3:])
    return None


def versions() -> dict:
    """Versions of designer and the libraries its numbers depend on (None when not installed)."""
    import numpy
    import scipy

    try:
        import casadi

        casadi_version = casadi.__version__
    except ImportError:
        casadi_version = None
    return {"designer": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "casadi": casadi_version, "ipopt": _ipopt_version()}


def file_sha256(path: str | os.PathLike, limit: int = MAX_FILE_BYTES) -> str | None:
    """The sha256 of a regular file's bytes (hex), or None when it is not one, is larger than
    ``limit`` bytes or cannot be read: opened without blocking (a FIFO never hangs) and checked
    on the open descriptor before a byte is read (``/dev/zero`` is not read forever)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except (OSError, ValueError, TypeError):
        return None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_size > limit:
            return None
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(limit + 1)
    except OSError:
        return None
    finally:
        os.close(fd)
    return hashlib.sha256(data).hexdigest() if len(data) <= limit else None


def provenance(mission: Mission, *, kind: str, seeds: list[int], command: list[str] | None = None) -> dict:
    """The ``provenance`` block of ``summary.json``.

    Parameters
    ----------
    kind : the design kind that was run ("heuristic" or "optimised")
    seeds : the disturbance seeds simulated
    command : the command line (default ``sys.argv``)
    """
    return {
        **versions(),
        "git_commit": git_commit(),
        "platform": platform.platform(),
        "command": list(sys.argv if command is None else command),
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "mission_file": mission.source,
        "mission_sha256": file_sha256(mission.source),
        "design_kind": kind,
        "seeds": [int(s) for s in seeds],
        "mission": resolved_mission(mission),
    }


def flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf of nested dicts and lists, keyed by its path (``design.phases[3].t0``)."""
    if isinstance(data, dict):
        out = {}
        for k, v in data.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(data, list):
        out = {}
        for i, v in enumerate(data):
            out.update(flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: data}


def differences(old: dict, new: dict, *, rtol: float = 1e-6, atol: float = 1e-9) -> tuple[list[str], int]:
    """The leaves of two summaries that differ (numbers beyond ``atol + rtol·|old|``), and how many
    leaves were compared. Timing, the solver's wall-clock times and provenance are left out."""
    def leaves(summary: dict) -> dict:
        flat = flatten({k: v for k, v in summary.items() if k not in UNREPRODUCIBLE})
        return {k: v for k, v in flat.items() if k.rsplit(".", 1)[-1] not in WALL_CLOCK}

    a, b = leaves(old), leaves(new)
    out = []
    for key in sorted(set(a) | set(b)):
        if key not in a or key not in b:
            out.append(f"{key}: {'only in the stored summary' if key in a else 'only in the rerun'}")
            continue
        x, y = a[key], b[key]
        numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, y))
        if numbers:
            if not math.isclose(x, y, rel_tol=rtol, abs_tol=atol):
                out.append(f"{key}: stored {x!r}, rerun {y!r}")
        elif x != y:
            out.append(f"{key}: stored {x!r}, rerun {y!r}")
    return out, len(set(a) | set(b))


def stored_run(block: Any, where: str, default_name: str) -> tuple[Mission, str]:
    """The mission and design kind a ``provenance`` block records, checked as a mission file is.

    Raises
    ------
    MissionError
        One line naming ``where`` (the summary) and the field of the block that is wrong.
    """
    if not isinstance(block, dict):
        raise MissionError(f"{where}: provenance: must be a mapping, got {type(block).__name__}")
    data, kind = block.get("mission"), block.get("design_kind")
    if not isinstance(data, dict):
        raise MissionError(f"{where}: provenance.mission: must be a mapping of mission sections, got {type(data).__name__}")
    if kind not in DESIGN_KINDS:
        raise MissionError(f"{where}: provenance.design_kind: must be one of {', '.join(DESIGN_KINDS)}, "
                           f"got {str(kind)[:40]!r}")
    source = block.get("mission_file")
    source = source if isinstance(source, str) and source else f"{where}: provenance.mission"
    name = data.get("name", default_name)
    try:
        return parse_mission(data, source=source[:300], name=name if isinstance(name, str) else default_name), kind
    except MissionError as exc:  # the stored mission, not the file it names, is wrong: say where it is
        raise MissionError(f"{where}: provenance.mission: {exc}") from None
