"""Results folders: designer writes only into folders it marked as its own, replaces only files it
wrote (unchanged since), and never leaves a moment at which the folder is missing.

Only the marker file :data:`MARKER` makes a folder designer's (designer.report.ownership); it records
every regular file designer wrote there, with its size and SHA-256. A command builds the next
version of the folder beside it (``.NAME.tmp-PID-TOKEN``, marked as designer's temporary folder
when it is created): the files it writes, plus hard links to every other file of the folder, then
swaps the two folders in one ``renameat2(RENAME_EXCHANGE)`` (Linux). Whatever appeared in the old
version between the links and the exchange (a file saved there meanwhile) is moved across before
the old version is deleted. Where the exchange is not available the old folder is renamed aside
(``.NAME.old-PID``) and the new one moved in; a crash between the two is repaired by the next
command (it moves the old folder back). A temporary folder is removed by the next command only if
it holds designer's temporary marker and the process it names is gone. Writers are serialised by
an advisory lock on the parent folder.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import re
import shutil
import stat
import sys
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from designer.mission.model import MissionError
from designer.report.ownership import (
    MARKER, TEMP_MARKER, is_designers, is_results_folder, mark_temporary, marker_text, record, recorded, temp_owner,
)

#: The error log the command line writes into the output folder on an internal error.
ERROR_LOG = "designer-error.log"
#: The errors of a full disk or quota, or of a file past the largest size allowed (``ulimit -f``, the
#: file system's): bad output, not designer's fault (exit code 2).
NO_SPACE = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
#: Passes over the old version after the exchange, moving across what was saved into it meanwhile;
#: the last passes find nothing (a save that found the old folder before the exchange ends in µs).
SETTLE_PASSES, SETTLE_PAUSE = 3, 0.002

_LEFTOVER = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)(-[0-9a-f]+)?$")

#: Test hook: called with the name of each step of :func:`replace` (fault injection).
_fault: Callable[[str], None] | None = None


class OutputError(MissionError):
    """An output folder designer must not or cannot write (exit code 2)."""


@dataclass(frozen=True)
class Destination:
    """A results folder checked by :func:`prepare`: ``path`` as given, ``force`` to write into a
    folder designer did not mark (keeping every file there)."""

    path: Path
    force: bool = False


def _step(name: str) -> None:
    if _fault is not None:
        _fault(name)


def no_space(path, exc: OSError) -> OutputError:
    """The one-line refusal of a write that found the disk or the quota full, or a file's size limit."""
    what = "a file outgrew the largest size allowed" if exc.errno == errno.EFBIG else "no space left on the device"
    return OutputError(f"{path}: {what} ({errno.errorcode.get(exc.errno, exc.errno)}); "
                       "nothing was changed; free some space or give another --out")


def prepare(path: str | os.PathLike, force: bool = False, names: frozenset[str] = frozenset()) -> Destination:
    """Check, before any work, that ``path`` may and can take designer's results.

    A folder without the marker is refused unless ``force``; a file or a link always (designer
    never replaces one). ``names``: the files the command will write; one of them already in the
    folder that designer did not write (or that was changed since) is refused now rather than
    after the work. Creates the parent folders and a probe beside ``path``.

    Raises
    ------
    OutputError
        With a one-line message naming the folder and what is wrong.
    """
    path = Path(path)
    full = Path(os.path.abspath(path))
    if full.parent == full:
        raise OutputError(f"{path}: cannot write results over a filesystem root; give --out a folder below it")
    if path.is_symlink():
        raise OutputError(f"{path}: is a link, not a results folder; designer never replaces a link; give another --out")
    if path.exists() and not path.is_dir():
        raise OutputError(f"{path}: is a file, not a results folder; designer never replaces it; give another --out")
    if path.is_dir():
        entries = sorted(e.name for e in path.iterdir())
        if entries and not force and not is_results_folder(path):
            raise OutputError(f"{path}: holds files designer did not write ({_few(entries)}) and no {MARKER}; give "
                              "another --out, or --force to write into it (designer keeps files it does not write)")
        refuse_conflicts(path, full, names, recorded(full))
    try:
        full.parent.mkdir(parents=True, exist_ok=True)
        probe = _new_folder(full)
        _remove(probe)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write there ({exc.strerror or exc.__class__.__name__})") from None
    return Destination(path, force)


def refuse_conflicts(shown, full: Path, names, records) -> None:
    """Raise :class:`OutputError` if an entry of ``full`` named in ``names`` is not a file designer
    wrote, unchanged (``records``: the folder's designer.report.ownership.recorded)."""
    for name in sorted(names):
        entry = full / name
        if not os.path.lexists(entry) or is_designers(full, name, records):
            continue
        mode = os.lstat(entry).st_mode
        what = ("a folder" if stat.S_ISDIR(mode) else "a link" if stat.S_ISLNK(mode)
                else "changed since designer wrote it" if name in records else "a file designer did not write")
        raise OutputError(f"{shown}: {name} is {what}; designer replaces only its own files, unchanged; "
                          "move it away or give another --out")


def _few(names: list[str], k: int = 3) -> str:
    shown = ", ".join(n[:40] for n in names[:k])
    return shown + (f" and {len(names) - k} more" if len(names) > k else "")


def _new_folder(full: Path) -> Path:
    """A new folder beside ``full``, named after this process, with the user's umask, holding the
    temporary marker that lets the next command remove it if this process dies."""
    folder = full.with_name(f".{full.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:12]}")
    folder.mkdir(0o777)  # mkdir applies the umask (mkdtemp would give 0700)
    try:
        mark_temporary(folder)
    except BaseException:
        folder.rmdir()
        raise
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
    """Remove the temporary folders beside ``full`` that designer marked (the temporary marker naming
    the process in their name) and whose process is gone; if ``full`` is missing but an old version
    set aside by an interrupted swap is there, move it back first. Anything else is left alone."""
    try:
        entries = list(full.parent.iterdir())
    except OSError:
        return
    for entry in entries:
        match = _LEFTOVER.match(entry.name)
        if not match or match["name"] != full.name or temp_owner(entry) != int(match["pid"]) or _alive(int(match["pid"])):
            continue
        if match["kind"] == "old" and not os.path.lexists(full):
            os.rename(entry, full)  # the swap died between its two renames: the old result is the result
            (full / TEMP_MARKER).unlink(missing_ok=True)
            continue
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


def _swap(new: Path, full: Path, exchange: Callable[[Path, Path], bool], kept: dict) -> None:
    """Put the folder ``new`` at ``full``; the old ``full`` (if any) is deleted after, once what was
    saved into it since ``kept`` (see :func:`_keep`) has been moved across."""
    if not os.path.lexists(full):
        os.rename(new, full)
        _step("swapped")
        (full / TEMP_MARKER).unlink()
        return
    try:
        mark_temporary(full)  # the old version, once moved beside, is this process's temporary folder
        if exchange(new, full):
            old = new
        else:
            old = full.with_name(f".{full.name}.old-{os.getpid()}")
            os.rename(full, old)
            _step("set_aside")
            os.rename(new, full)
        _step("swapped")
    except BaseException:
        (full / TEMP_MARKER).unlink(missing_ok=True)  # the old version is still (or, set aside, again) at full
        raise
    _settle(old, full, kept)
    _remove(old)
    (full / TEMP_MARKER).unlink()


def write_files(dest: Destination, writers: dict[str, Callable[[Path], None]]) -> Path:
    """:func:`replace` with one writer per file: file name → function writing that file at a path."""
    def build(folder: Path) -> None:
        for name, write in writers.items():
            write(folder / name)
            _step(f"wrote {name}")

    return replace(dest, build, frozenset(writers))


def _identity(path) -> tuple[int, int]:
    info = os.lstat(path)
    return info.st_dev, info.st_ino


def _keep(old: Path, new: Path, skip: set[str], rel: str = "") -> dict[str, object]:
    """Hard-link (or copy) every entry of ``old`` except ``skip`` (and the markers) into ``new``,
    folders recursively; returns what was kept: relative path → the (device, inode) it was read
    as, or ``"dir"`` for a folder."""
    kept: dict[str, object] = {}
    for entry in os.scandir(old):
        if entry.name in skip or (not rel and entry.name in (MARKER, TEMP_MARKER)):
            continue
        path = f"{rel}{entry.name}"
        try:
            if entry.is_dir(follow_symlinks=False):
                (new / entry.name).mkdir()
                shutil.copystat(entry.path, new / entry.name, follow_symlinks=False)
                kept[path] = "dir"
                kept.update(_keep(Path(entry.path), new / entry.name, set(), f"{path}/"))
            else:
                kept[path] = _identity(entry.path)
                _link_or_copy(entry.path, new / entry.name)
        except FileNotFoundError:  # removed by its owner while the links were made
            kept.pop(path, None)
    return kept


def _link_or_copy(src, dst) -> None:
    if os.path.islink(src):
        os.symlink(os.readlink(src), dst)
        return
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _carry(old: Path, new: Path, kept: dict, rel: str = "") -> int:
    """Move into ``new`` every entry of ``old`` that is not as :func:`_keep` linked it (saved,
    replaced or made since); drop from ``new`` the links of files deleted from ``old`` since.
    Returns the count of entries moved or dropped."""
    changed, seen = 0, set()
    for entry in os.scandir(old):
        path = f"{rel}{entry.name}"
        if not rel and entry.name in (MARKER, TEMP_MARKER):
            continue
        seen.add(path)
        was, target = kept.get(path), new / entry.name
        try:
            if entry.is_dir(follow_symlinks=False) and (was == "dir" or os.path.isdir(target) and not os.path.islink(target)):
                changed += _carry(Path(entry.path), target, kept, f"{path}/")
            elif was != _identity(entry.path):
                changed += _move(Path(entry.path), target)
        except FileNotFoundError:  # moved or removed by its owner meanwhile
            continue
    for path, was in kept.items():
        gone = path.startswith(rel) and "/" not in path[len(rel):] and path not in seen and was != "dir"
        if gone and os.path.lexists(new / path[len(rel):]) and _identity(new / path[len(rel):]) == was:
            os.unlink(new / path[len(rel):])
            kept[path] = None
            changed += 1
    return changed


def _move(entry: Path, target: Path) -> int:
    """Move ``entry`` to ``target`` (over a file there); where one is a folder and the other not,
    beside it under a new name, so that neither is lost. Returns 1."""
    try:
        os.replace(entry, target)
    except OSError as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        os.rename(entry, target.with_name(f"{target.name}.saved-{uuid.uuid4().hex[:8]}"))
    return 1


def _settle(old: Path, new: Path, kept: dict) -> None:
    """:func:`_carry` until a few passes, a moment apart, find nothing more (a save that resolved the
    folder's name before the exchange may still land in the old version)."""
    quiet = 0
    for _ in range(1000):
        quiet = 0 if _carry(old, new, kept) else quiet + 1
        if quiet >= SETTLE_PASSES:
            return
        time.sleep(SETTLE_PAUSE)


def _stage(dest: Destination, full: Path, new: Path, owned: frozenset[str]) -> dict:
    """Complete the built folder ``new``: links to the old folder's other files, and the marker
    recording the files designer wrote. Returns what :func:`_keep` kept.

    Raises
    ------
    OutputError
        If a file the command wrote would replace an entry of the old folder designer did not write.
    """
    written = {name for name in os.listdir(new) if name != TEMP_MARKER}
    before = recorded(full)
    drop, kept = set(written), {}
    if os.path.isdir(full) and not os.path.islink(full):
        refuse_conflicts(dest.path, full, written, before)
        drop |= {name for name in owned if is_designers(full, name, before)}
        kept = _keep(full, new, drop)
        # the files replaced too, so that one saved over them meanwhile is not taken for the old version
        kept |= {name: _identity(full / name) for name in drop if os.path.lexists(full / name)}
        _step("kept")
    files = {name: rec for name in written if (rec := record(new / name)) is not None}
    files |= {name: rec for name, rec in before.items() if name not in drop and is_designers(new, name, before)}
    (new / MARKER).write_text(marker_text(files))
    return kept


def replace(dest: Destination, build: Callable[[Path], None], owned: frozenset[str] = frozenset(),
            exchange: Callable[[Path, Path], bool] = _exchange) -> Path:
    """Write the files of one command into ``dest`` as one atomic change.

    build : function writing the command's files into the (new, empty) folder it is given
    owned : the names this command owns: an old file of that name that designer wrote is dropped
        even if ``build`` did not write it again

    Every other entry already in the folder is kept. If ``build`` fails (or the process is
    interrupted, or the disk is full) the folder stays as it was.

    Raises
    ------
    OutputError
        If a file ``build`` wrote would replace one designer did not write, or the disk is full.
    """
    full = Path(os.path.abspath(dest.path))
    full.parent.mkdir(parents=True, exist_ok=True)
    with _locked(full.parent):
        clean_leftovers(full)
        new = _new_folder(full)
        try:
            build(new)
            _step("built")
            kept = _stage(dest, full, new, owned)
            _step("staged")
            _swap(new, full, exchange, kept)
        except OSError as exc:
            _remove(new)
            if exc.errno in NO_SPACE:
                raise no_space(dest.path, exc) from None
            raise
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
                replace(dest, lambda folder: (folder / ERROR_LOG).write_text(text), frozenset({ERROR_LOG}))
                return dest.path / ERROR_LOG
            except (OSError, OutputError):  # a user's file of that name, a full disk: log beside instead
                pass
    fd, name = tempfile.mkstemp(prefix="designer-error-", suffix=".log")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    return Path(name)
