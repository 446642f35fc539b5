"""The files ``designer export --setpoints --geojson`` writes beside the reference: a PX4-style
setpoint stream (designer.report.setpoints) and the mission as GeoJSON (designer.report.geojson)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from designer.mission.model import MissionError
from designer.planning.phases import AXES
from designer.report.export import load_result, reference_samples, write_file
from designer.report.geojson import mission_geojson, write_geojson
from designer.report.setpoints import setpoints, write_setpoints


def flight_files(folder: str | os.PathLike, rate: float, *, setpoint_stream: bool, geojson: bool,
                 origin=None, force: bool = False) -> list[Path]:
    """Write ``folder/setpoints.csv`` (the reference at ``rate`` Hz as PX4 TrajectorySetpoints, NED)
    and/or ``folder/mission.geojson`` (needs a geodetic ``origin``, else the mission's
    ``export.origin``), each by the rules of results folders (designer.report.export.write_file);
    return the files written.

    Raises
    ------
    MissionError
        For GeoJSON without a geodetic origin (before anything is written).
    """
    from designer.pipeline import assess

    mission, design = load_result(folder)
    origin = mission.export_origin if origin is None else origin
    if geojson and origin is None:
        raise MissionError(f"{folder}: GeoJSON needs a geodetic origin: set export.origin: [lat, lon, alt] in the "
                           "mission or give --origin LAT,LON,ALT")
    samples = reference_samples(mission, design, rate, assess(mission, design, certify_any=True).certificate)
    written = []
    if setpoint_stream:
        stream = setpoints(samples, mission, design)
        write_file(Path(folder) / "setpoints.csv", lambda p: write_setpoints(p, stream), force)
        written.append(Path(folder) / "setpoints.csv")
    if geojson:
        reference = np.stack([samples[f"{a}_m"] for a in AXES[: mission.p]], axis=1)
        collection = mission_geojson(mission, design, reference, origin)
        write_file(Path(folder) / "mission.geojson", lambda p: write_geojson(p, collection), force)
        written.append(Path(folder) / "mission.geojson")
    return written
