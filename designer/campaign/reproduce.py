"""`designer reproduce`: rerun a results folder from the provenance block of its ``summary.json``
and name every number that differs.

It runs the pipeline again and builds the summary the writers would write, so it sits with the
campaigns, above both (designer.report.provenance records the block and compares summaries).
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from designer.mission.model import MissionError, parse_mission
from designer.pipeline import run_mission
from designer.report.files import json_ready, summary
from designer.report.provenance import differences, file_sha256, versions


def reproduce(folder: str | os.PathLike, *, rtol: float = 1e-6, atol: float = 1e-9) -> tuple[list[str], int]:
    """Rerun the result in ``folder`` from its provenance and compare every number of the summaries.

    Returns
    -------
    (list of str, int): the differences, each ``"path: stored …, rerun …"``, and the count of numbers
    and other leaves compared.

    Raises
    ------
    MissionError
        When the folder has no readable summary.json with a provenance block.
    """
    folder = Path(folder)
    path = folder / "summary.json"
    try:
        stored = json.loads(path.read_text())
        block = stored["provenance"]
        data, kind = block["mission"], block["design_kind"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MissionError(f"{path}: no summary.json with a provenance block to reproduce ({exc.__class__.__name__}: {exc})") from None
    log = logging.getLogger("designer.campaign.reproduce")
    now = versions()
    for name, version in now.items():
        if block.get(name) != version:
            log.warning(f"warning: {name} {block.get(name)} made the result, {version} reruns it")
    sha = file_sha256(block.get("mission_file", ""))
    if sha is not None and block.get("mission_sha256") not in (None, sha):
        log.warning(f"warning: {block['mission_file']} changed since the run; the stored resolved mission is rerun")
    source = block.get("mission_file") or f"{path}: provenance.mission"
    mission = parse_mission(data, source=source, name=data.get("name", folder.name))
    result = run_mission(mission, kind)
    fresh = json.loads(json.dumps(json_ready(summary(result))))
    return differences(stored, fresh, rtol=rtol, atol=atol)

