"""`designer reproduce`: rerun a results folder from the provenance block of its ``summary.json``
and name every number that differs.

It runs the pipeline again and builds the summary the writers would write, so it sits with the
campaigns, above both (designer.report.provenance records the block and compares summaries).
"""

from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path

from designer.mission.model import MissionError
from designer.pipeline import run_mission
from designer.report.files import json_ready, summary
from designer.report.provenance import differences, file_sha256, stored_run, versions


def reproduce(folder: str | os.PathLike, *, rtol: float = 1e-6, atol: float = 1e-9) -> tuple[list[str], int]:
    """Rerun the result in ``folder`` from its provenance and compare every number of the summaries.

    rtol, atol : tolerances of a number (finite, ≥ 0)

    Returns
    -------
    (list of str, int): the differences, each ``"path: stored …, rerun …"``, and the count of numbers
    and other leaves compared.

    Raises
    ------
    MissionError
        When the folder has no readable summary.json with a valid provenance block
        (designer.report.provenance.stored_run), or a tolerance is not a finite number ≥ 0.
    """
    for name, tol in (("--rtol", rtol), ("--atol", atol)):
        if not (math.isfinite(tol) and tol >= 0):
            raise MissionError(f"{name}: must be a finite number ≥ 0, got {tol:g}")
    folder = Path(folder)
    path = folder / "summary.json"
    try:
        if file_sha256(path) is None:
            raise OSError("not a readable regular file of at most 10 MB")
        stored = json.loads(path.read_text())
        block = stored["provenance"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MissionError(f"{path}: no summary.json with a provenance block to reproduce ({exc.__class__.__name__}: {exc})") from None
    mission, kind = stored_run(block, str(path), folder.name)
    log = logging.getLogger("designer.campaign.reproduce")
    now = versions()
    for name, version in now.items():
        if block.get(name) != version:
            log.warning(f"warning: {name} {str(block.get(name))[:40]} made the result, {version} reruns it")
    mission_file = block.get("mission_file")
    sha = file_sha256(mission_file) if isinstance(mission_file, str) and mission_file else None
    if sha is not None and block.get("mission_sha256") not in (None, sha):
        log.warning(f"warning: {mission_file[:300]} changed since the run; the stored resolved mission is rerun")
    result = run_mission(mission, kind)
    fresh = json.loads(json.dumps(json_ready(summary(result))))
    return differences(stored, fresh, rtol=rtol, atol=atol)
