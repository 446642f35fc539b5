"""Results folders: designer replaces only folders it wrote, only its own files, and never leaves a
moment at which the folder is missing.

Every folder designer writes holds the marker file :data:`MARKER`. A command builds the next version
of the folder beside it (``.NAME.tmp-PID-TOKEN``): the files it writes, plus hard links to every
file the other commands wrote there, then swaps the two folders in one ``renameat2(RENAME_EXCHANGE)``
(Linux) and deletes the old version. Where the exchange is not available the old folder is renamed
aside (``.NAME.old-PID``) and the new one moved in; a crash between the two is repaired by the next
command (it moves the old folder back). Leftovers of dead processes are removed by the next command
writing beside them. Writers are serialised by an advisory lock on the parent folder.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import re
import shutil
import sys
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from designer.mission.model import MissionError

#: The file that marks a folder as designer's results folder.
MARKER = ".designer-results"
#: Every file name a designer command writes into a results folder: a folder holding only these
#: (written before the marker existed) is designer's too.
KNOWN_FILES = frozenset({
    "summary.json", "phases.csv", "run.npz", "map.json", "validation.json", "compare.json", "compare.md",
    "map_seeds.json", "map_seeds.md", "designer-error.log",
    *(f"fig{i}_{name}.png" for i, name in ((1, "field"), (2, "trajectory"), (3, "gp_mean"), (4, "errors"),
                                            (5, "measurements"), (6, "rmse"), (7, "lyapunov"), (8, "gp_std"),
                                            (9, "gp_error"), (10, "timeline"))),
    "report.html", "report.md", "fig_falsification.png",
    "fig_validation_hist.png", "fig_validation_worst.png", "fig_compare.png", "fig_map_seeds.png",
})
#: The error log the command line writes into the output folder on an internal error.
ERROR_LOG = "designer-error.log"
#: Leftovers older than this without a process id in their name (older designer versions) are removed, s.
LEGACY_AGE = 600.0

_LEFTOVER = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)(-[0-9a-f]+)?$")
_LEGACY = re.compile(r"^\.(?P<name>.+)\.tmp-[A-Za-z0-9_]{8}$")  # tempfile.mkdtemp's suffix

#: Test hook: called with the name of each step of :func:`replace` (fault injection).
_fault: Callable[[str], None] | None = None


class OutputError(MissionError):
    """An output folder designer must not or cannot write (exit code 2)."""


@dataclass(frozen=True)
class Destination:
    """A results folder checked by :func:`prepare`: ``path`` as given, ``force`` to replace what
    designer did not write."""

    path: Path
    force: bool = False


def _step(name: str) -> None:
    if _fault is not None:
        _fault(name)


def is_results_folder(path: Path) -> bool:
    """Whether ``path`` is a folder designer wrote (its marker, or only designer's file names)."""
    if path.is_symlink() or not path.is_dir():
        return False
    if (path / MARKER).is_file():
        return True
    return all(entry.name in KNOWN_FILES for entry in path.iterdir())


def prepare(path: str | os.PathLike, force: bool = False) -> Destination:
    """Check, before any work, that ``path`` may and can take designer's results.

    Creates the parent folders and writes a probe beside ``path``; a folder designer did not write
    (or a file, or a link) is refused unless ``force``.

    Raises
    ------
    OutputError
        With a one-line message naming the folder and what is wrong.
    """
    path = Path(path)
    full = Path(os.path.abspath(path))
    if full.parent == full:
        raise OutputError(f"{path}: cannot write results over a filesystem root; give --out a folder below it")
    if not force:
        if path.is_symlink():
            raise OutputError(f"{path}: is a link, not a results folder designer wrote; give another --out, or --force to replace the link")
        if path.exists() and not path.is_dir():
            raise OutputError(f"{path}: is a file, not a results folder; give another --out, or --force to replace it")
        if path.is_dir() and not is_results_folder(path):
            other = sorted(e.name for e in path.iterdir() if e.name not in KNOWN_FILES)
            raise OutputError(f"{path}: holds files designer did not write ({_few(other)}); give another --out, "
                              "or --force to write into it (designer keeps files it does not write)")
    try:
        full.parent.mkdir(parents=True, exist_ok=True)
        probe = _new_folder(full)
        probe.rmdir()
    except OSError as exc:
        raise OutputError(f"{path}: cannot write there ({exc.strerror or exc.__class__.__name__})") from None
    return Destination(path, force)


def _few(names: list[str], k: int = 3) -> str:
    shown = ", ".join(n[:40] for n in names[:k])
    return shown + (f" and {len(names) - k} more" if len(names) > k else "")


def _new_folder(full: Path) -> Path:
    """A new empty folder beside ``full``, named after this process, with the user's umask."""
    folder = full.with_name(f".{full.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:12]}")
    folder.mkdir(0o777)  # mkdir applies the umask (mkdtemp would give 0700)
    return folder


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_leftovers(full: Path) -> None:
    """Remove the temporary folders of dead processes beside ``full``; if ``full`` is missing but an
    old version set aside by an interrupted swap is there, move it back first."""
    try:
        entries = list(full.parent.iterdir())
    except OSError:
        return
    for entry in entries:
        match = _LEFTOVER.match(entry.name)
        if match and match["name"] == full.name and not _alive(int(match["pid"])):
            if match["kind"] == "old" and not os.path.lexists(full):
                os.rename(entry, full)  # the swap died between its two renames: the old result is the result
                continue
            _remove(entry)
            continue
        legacy = _LEGACY.match(entry.name)
        if legacy and legacy["name"] == full.name and time.time() - entry.lstat().st_mtime > LEGACY_AGE:
            _remove(entry)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except OSError:
            pass


@contextmanager
def _locked(folder: Path):
    """An exclusive advisory lock on ``folder`` (another designer writing beside us waits)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` atomically (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    renameat2 = getattr(_libc(), "renameat2", None) if sys.platform.startswith("linux") else None
    if renameat2 is None:
        return False
    AT_FDCWD, RENAME_EXCHANGE = -100, 2
    if renameat2(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


_LIBC = []


def _libc():
    if not _LIBC:
        try:
            _LIBC.append(ctypes.CDLL(None, use_errno=True))
        except OSError:
            _LIBC.append(None)
    return _LIBC[0]


def _swap(new: Path, full: Path, exchange: Callable[[Path, Path], bool]) -> None:
    """Put the folder ``new`` at ``full``; the old ``full`` (if any) is deleted after."""
    if not os.path.lexists(full):
        os.rename(new, full)
        _step("swapped")
        return
    if exchange(new, full):
        _step("swapped")
        _remove(new)  # it now holds the old version
        return
    old = full.with_name(f".{full.name}.old-{os.getpid()}")
    os.rename(full, old)
    _step("set_aside")
    os.rename(new, full)
    _step("swapped")
    _remove(old)


def write_files(dest: Destination, writers: dict[str, Callable[[Path], None]]) -> Path:
    """:func:`replace` with one writer per file: file name → function writing that file at a path."""
    def build(folder: Path) -> None:
        for name, write in writers.items():
            write(folder / name)
            _step(f"wrote {name}")

    return replace(dest, build, frozenset(writers))


def _keep(old: Path, new: Path, names: set[str]) -> None:
    """Hard-link (or copy) every entry of ``old`` except ``names`` into ``new``."""
    for entry in old.iterdir():
        if entry.name in names or entry.name == MARKER:
            continue
        target = new / entry.name
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, target, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, target)


def _link_or_copy(src, dst) -> None:
    if os.path.islink(src):
        os.symlink(os.readlink(src), dst)
        return
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def replace(dest: Destination, build: Callable[[Path], None], owned: frozenset[str] = frozenset(),
            exchange: Callable[[Path, Path], bool] = _exchange) -> Path:
    """Write the files of one command into ``dest`` as one atomic change.

    build : function writing the command's files into the (new, empty) folder it is given
    owned : the names this command owns: an old file of that name is dropped even if ``build`` did
        not write it again

    Every other file already in the folder is kept. If ``build`` fails (or the process is
    interrupted) the folder stays as it was.
    """
    full = Path(os.path.abspath(dest.path))
    full.parent.mkdir(parents=True, exist_ok=True)
    with _locked(full.parent):
        clean_leftovers(full)
        new = _new_folder(full)
        try:
            build(new)
            _step("built")
            if os.path.isdir(full) and not os.path.islink(full):
                _keep(full, new, set(os.listdir(new)) | set(owned))
                _step("kept")
            (new / MARKER).write_text("This folder was written by designer; it replaces only folders holding this file.\n")
            _step("staged")
            _swap(new, full, exchange)
        except BaseException:
            _remove(new)
            raise
    _step("done")
    return dest.path


def write_error_log(dest: Destination | None, text: str) -> Path:
    """Write ``text`` (a traceback) into ``dest``'s error log if designer may write there, else into
    the system's temporary folder; returns the log's path."""
    import tempfile

    if dest is not None:
        full = Path(os.path.abspath(dest.path))
        writable = is_results_folder(full) or (dest.force and full.is_dir() and not full.is_symlink())
        if writable or not os.path.lexists(full):  # never replace a user's file or link just to log
            try:
                if os.path.isdir(full):
                    log = full / ERROR_LOG
                    tmp = full / f".{ERROR_LOG}.tmp-{os.getpid()}"
                    tmp.write_text(text)
                    os.replace(tmp, log)
                    return dest.path / ERROR_LOG
                replace(dest, lambda folder: (folder / ERROR_LOG).write_text(text))
                return dest.path / ERROR_LOG
            except OSError:
                pass
    fd, name = tempfile.mkstemp(prefix="designer-error-", suffix=".log")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    return Path(name)
