"""Which files of a folder designer wrote: the marker file of a results folder and what it records.

Only the marker :data:`MARKER` makes a folder designer's results folder, whatever its files are
called. The marker records every regular file designer wrote into the folder with its size and
SHA-256; a file is designer's only while it is still a regular file of that size and hash. A file
the user wrote, edited or replaced, a link and a folder are never designer's, whatever their name.

A temporary folder designer builds beside a results folder holds :data:`TEMP_MARKER`, written when
the folder is created and naming the process: only such a folder, of a process that is gone, is
a leftover the next command may remove.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from dataclasses import dataclass
from pathlib import Path

#: The file that marks a folder as designer's results folder.
MARKER = ".designer-results"
#: The file that marks a temporary folder as designer's (its content: the process id).
TEMP_MARKER = ".designer-temporary"
#: The most bytes of a marker read (a marker listing every file designer writes is ~10 kB).
MAX_MARKER_BYTES = 1 << 20
#: The first line of a marker; markers before the file records held only this line.
NOTE = "This folder was written by designer; it replaces only the files this marker records, unchanged."
_LEGACY_NOTE = "This folder was written by designer"
#: The names of the files designer writes into a results folder. In a folder holding a marker of the
#: time before the marker recorded files, a regular file of one of these names counts as designer's.
FILE_NAMES = frozenset({
    "summary.json", "phases.csv", "run.npz", "map.json", "validation.json", "compare.json", "compare.md",
    "map_seeds.json", "map_seeds.md", "designer-error.log", "report.html", "report.md", "fig_falsification.png",
    "fig_validation_hist.png", "fig_validation_worst.png", "fig_compare.png", "fig_map_seeds.png",
    "sweep.json", "sweep.md", "sweep.parquet", "fig_sweep_time.png", "fig_sweep_tradeoff.png",
    "fig_sweep_feasibility.png", "fig_sweep_simplex.png", "sweep.csv", "reference.csv", "reference.json",
    "setpoints.csv", "mission.geojson",
    *(f"fig{i}_{name}.png" for i, name in ((1, "field"), (2, "trajectory"), (3, "gp_mean"), (4, "errors"),
                                            (5, "measurements"), (6, "rmse"), (7, "lyapunov"), (8, "gp_std"),
                                            (9, "gp_error"), (10, "timeline"))),
})


@dataclass(frozen=True)
class Record:
    """A regular file as designer wrote it: ``size`` in bytes and the hex SHA-256 of its content."""

    size: int
    sha256: str


def record(path: str | os.PathLike) -> Record | None:
    """The record of the regular file at ``path`` (a link is not followed); None for anything else."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        return None
    with os.fdopen(fd, "rb") as fh:
        digest = hashlib.sha256()
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
        return Record(info.st_size, digest.hexdigest())


def is_results_folder(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a folder (not a link to one) holding the marker as a regular file."""
    path = Path(path)
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode) and stat.S_ISREG(os.lstat(path / MARKER).st_mode)
    except OSError:
        return False


def recorded(folder: str | os.PathLike) -> dict[str, Record]:
    """The files the marker of ``folder`` records, name → :class:`Record` (empty without a marker,
    or with one designer cannot read). A marker of the time before records names, as records of
    their current content, the regular files of ``folder`` with a name in :data:`FILE_NAMES`."""
    folder = Path(folder)
    if not is_results_folder(folder):
        return {}
    try:
        with open(folder / MARKER, "rb") as fh:
            text = fh.read(MAX_MARKER_BYTES).decode("utf-8")
    except (OSError, UnicodeDecodeError):
        return {}
    if text.startswith(_LEGACY_NOTE) and "\n{" not in text:
        found = {name: record(folder / name) for name in FILE_NAMES}
        return {name: rec for name, rec in found.items() if rec is not None}
    try:
        files = json.loads(text[text.index("\n") + 1:])["files"]
        return {name: Record(int(entry["size"]), str(entry["sha256"])) for name, entry in files.items()
                if isinstance(name, str) and "/" not in name and isinstance(entry, dict)}
    except (ValueError, KeyError, TypeError, AttributeError):
        return {}


def is_designers(folder: str | os.PathLike, name: str, records: dict[str, Record]) -> bool:
    """Whether ``folder/name`` is a regular file designer wrote and nobody changed since (its record
    in ``records``, the folder's :func:`recorded`)."""
    want = records.get(name)
    return want is not None and record(Path(folder) / name) == want


def marker_text(records: dict[str, Record]) -> str:
    """The marker's content: :data:`NOTE`, then the records as JSON (sorted by name)."""
    files = {name: {"size": rec.size, "sha256": rec.sha256} for name, rec in sorted(records.items())}
    return NOTE + "\n" + json.dumps({"format": 1, "files": files}, indent=1) + "\n"


def temp_owner(folder: str | os.PathLike) -> int | None:
    """The process id a temporary folder's :data:`TEMP_MARKER` names; None when ``folder`` is not a
    folder (or a link) holding a readable one."""
    path = Path(folder) / TEMP_MARKER
    try:
        if not stat.S_ISDIR(os.lstat(folder).st_mode) or not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        text = path.read_text()[:40]
        return int(text.split()[1]) if text.startswith("pid ") else None
    except (OSError, ValueError, IndexError, UnicodeDecodeError):
        return None


def mark_temporary(folder: str | os.PathLike) -> None:
    """Write :data:`TEMP_MARKER` naming this process into the new temporary ``folder``."""
    (Path(folder) / TEMP_MARKER).write_text(f"pid {os.getpid()}\n")
