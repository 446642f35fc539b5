"""Results folders (designer.report.outputs): only designer's folders replaced, only a command's own files,
never a moment without a complete result — proved by killing the writer at every step."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from designer.report import outputs
from designer.report.outputs import MARKER, Destination, OutputError, prepare


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _writer(version: str, names=("summary.json", "run.npz", "fig1_field.png")):
    def build(folder: Path) -> None:
        for name in names:
            (folder / name).write_text(f"{version} {name}")
            outputs._step(f"wrote {name}")
    return build


def _complete(folder: Path, version: str) -> bool:
    return all((folder / n).read_text() == f"{version} {n}" for n in ("summary.json", "run.npz", "fig1_field.png"))


def _dead_pid() -> int:
    pid = 2**22 - 1
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return pid
        pid -= 1


@pytest.fixture
def result(tmp_path):
    """A results folder holding version "old" of run's files and another command's validation.json."""
    out = tmp_path / "paper"
    outputs.replace(Destination(out), _writer("old"), frozenset())
    (out / "validation.json").write_text("validate's")
    return out


def test_a_command_replaces_its_own_files_and_keeps_the_others(result):
    outputs.replace(Destination(result), _writer("new", ("summary.json", "run.npz")), frozenset({"fig1_field.png"}))
    files = _tree(result)
    assert files["summary.json"] == b"new summary.json" and files["run.npz"] == b"new run.npz"
    assert "fig1_field.png" not in files  # owned by the command, not written again: dropped
    assert files["validation.json"] == b"validate's" and MARKER in files
    assert sorted(p.name for p in result.parent.iterdir()) == ["paper"]


def test_a_failure_or_interrupt_while_writing_leaves_the_folder_as_it_was(result):
    before = _tree(result)
    for error in (RuntimeError("figure failed"), KeyboardInterrupt()):
        def broken(folder, error=error):
            (folder / "summary.json").write_text("half")
            raise error
        with pytest.raises(type(error)):
            outputs.replace(Destination(result), broken)
        assert _tree(result) == before
        assert sorted(p.name for p in result.parent.iterdir()) == ["paper"]


def _steps(tmp_path, exchange) -> list[str]:
    out = tmp_path / "probe"
    outputs.replace(Destination(out), _writer("old"))
    seen: list[str] = []
    outputs._fault = seen.append
    try:
        outputs.replace(Destination(out), _writer("new"), exchange=exchange)
    finally:
        outputs._fault = None
    return seen


@pytest.mark.parametrize("exchange", ["renameat2", "rename_aside"])
def test_killed_at_every_step_a_complete_result_is_always_there(result, tmp_path, exchange):
    swap = outputs._exchange if exchange == "renameat2" else (lambda a, b: False)
    steps = _steps(tmp_path, swap)
    assert {"built", "staged", "swapped", "done"} <= set(steps)
    assert ("set_aside" in steps) == (exchange == "rename_aside")
    for step in steps:
        pid = os.fork()
        if pid == 0:  # the child writes version "new" and is killed at `step`
            def kill(name, step=step):
                if name == step:
                    os.kill(os.getpid(), signal.SIGKILL)
            outputs._fault = kill
            try:
                outputs.replace(Destination(result), _writer("new"), exchange=swap)
            finally:
                os._exit(0)
        _, status = os.waitpid(pid, 0)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, step
        if exchange == "renameat2" or step != "set_aside":
            # no repair needed: the folder is there and complete, old or new
            assert _complete(result, "old") or _complete(result, "new"), step
        outputs.clean_leftovers(result)  # what the next command does first
        assert _complete(result, "old") or _complete(result, "new"), step
        assert (result / "validation.json").read_text() == "validate's", step
        assert (result / MARKER).is_file(), step
        assert sorted(p.name for p in result.parent.iterdir() if p.name != "probe" and not p.name.startswith(".probe")) == ["paper"], step
        outputs.replace(Destination(result), _writer("old"))  # back to the old version for the next step


def test_leftovers_of_dead_processes_are_removed_and_live_ones_kept(result):
    dead, alive = _dead_pid(), os.getppid()
    for name in (f".paper.tmp-{dead}-0123456789ab", f".paper.old-{dead}", f".paper.tmp-{alive}-0123456789ab",
                 ".other.tmp-1-0123456789ab"):
        (result.parent / name).mkdir()
        (result.parent / name / "summary.json").write_text("partial")
    outputs.replace(Destination(result), _writer("new"))
    assert sorted(p.name for p in result.parent.iterdir()) == sorted([f".paper.tmp-{alive}-0123456789ab",
                                                                      ".other.tmp-1-0123456789ab", "paper"])


def test_a_swap_that_died_half_way_is_repaired(tmp_path):
    out = tmp_path / "paper"
    aside = tmp_path / f".paper.old-{_dead_pid()}"
    aside.mkdir()
    (aside / "summary.json").write_text("the result")
    prepare(out)
    outputs.clean_leftovers(Path(os.path.abspath(out)))
    assert (out / "summary.json").read_text() == "the result" and not aside.exists()


@pytest.mark.parametrize("umask, mode", [(0o022, 0o755), (0o077, 0o700), (0o002, 0o775)])
def test_new_folders_follow_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        outputs.replace(Destination(tmp_path / "paper"), _writer("new"))
    finally:
        os.umask(old)
    assert (tmp_path / "paper").stat().st_mode & 0o777 == mode
    assert (tmp_path / "paper" / "summary.json").stat().st_mode & 0o777 == mode & 0o666


def test_prepare_refuses_what_designer_did_not_write(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("mine")
    afile = tmp_path / "file.txt"
    afile.write_text("mine")
    link = tmp_path / "link"
    link.symlink_to(user)
    for path, needle in ((user, "holds files designer did not write (notes.txt)"), (afile, "is a file"),
                         (link, "is a link"), (afile / "sub", "cannot write there"), (Path("/"), "filesystem root")):
        with pytest.raises(OutputError, match=r"\(?" + needle.split("(")[0]):
            prepare(path)
    assert (user / "notes.txt").read_text() == "mine" and afile.read_text() == "mine"
    # --force writes into the user's folder and keeps the user's files
    outputs.replace(prepare(user, force=True), _writer("new"))
    assert (user / "notes.txt").read_text() == "mine" and _complete(user, "new")


def test_prepare_accepts_designer_folders_new_marked_and_unmarked(tmp_path, result):
    assert prepare(tmp_path / "new" / "deeper").path == tmp_path / "new" / "deeper"
    assert prepare(result).path == result
    legacy = tmp_path / "legacy"  # written before the marker: only designer's file names
    legacy.mkdir()
    (legacy / "summary.json").write_text("{}")
    (legacy / "fig2_trajectory.png").write_bytes(b"png")
    assert prepare(legacy).path == legacy
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_prepare_refuses_a_folder_that_cannot_be_written():
    with pytest.raises(OutputError, match="cannot write there"):
        prepare(Path("/proc/designer-results/x"))


def test_the_error_log_goes_into_designer_folders_only(tmp_path, result):
    assert outputs.write_error_log(Destination(result), "Traceback …") == result / outputs.ERROR_LOG
    assert (result / outputs.ERROR_LOG).read_text() == "Traceback …"
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("mine")
    log = outputs.write_error_log(Destination(user), "Traceback …")
    assert log.parent != user and log.read_text() == "Traceback …"
    log.unlink()
    assert sorted(p.name for p in user.iterdir()) == ["notes.txt"]


def test_the_error_log_never_replaces_a_file_even_with_force(tmp_path):
    afile = tmp_path / "file.txt"
    afile.write_text("mine")
    log = outputs.write_error_log(Destination(afile, force=True), "Traceback …")
    assert afile.read_text() == "mine" and log.parent != tmp_path
    log.unlink()


def test_a_folder_with_one_foreign_file_is_not_designers(tmp_path):
    # Issue 27: designer's file names beside a user's file do not make the folder designer's.
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "summary.json").write_text("{}")
    (mixed / "notes.txt").write_text("mine")
    assert not outputs.is_results_folder(mixed)
    with pytest.raises(OutputError, match=r"holds files designer did not write \(notes.txt\)"):
        prepare(mixed)
    assert sorted(p.name for p in mixed.iterdir()) == ["notes.txt", "summary.json"]


def test_the_error_log_never_follows_a_link(tmp_path, result):
    # Issue 27: a link to a results folder is the user's link, not designer's folder: the error log
    # goes elsewhere and the linked folder stays as it was; a dangling link is not replaced either.
    link = tmp_path / "link"
    link.symlink_to(result)
    before = _tree(result)
    assert not outputs.is_results_folder(link)
    log = outputs.write_error_log(Destination(link), "Traceback …")
    assert log.parent not in (link, result) and log.read_text() == "Traceback …"
    log.unlink()
    assert _tree(result) == before and link.is_symlink() and os.readlink(link) == str(result)
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    log = outputs.write_error_log(Destination(dangling), "Traceback …")
    assert log.parent not in (dangling, tmp_path) and log.read_text() == "Traceback …"
    log.unlink()
    assert dangling.is_symlink() and os.readlink(dangling) == str(tmp_path / "nowhere")
    assert not (tmp_path / "nowhere").exists()


def test_links_in_a_results_folder_are_kept_as_links(tmp_path, result):
    # The user's links to a file and to a folder stay links to the same targets (a folder's content
    # is not copied in); the targets are untouched.
    target, folder = tmp_path / "data.csv", tmp_path / "raw"
    target.write_text("the user's data")
    folder.mkdir()
    (folder / "log.txt").write_text("the user's log")
    (result / "data.csv").symlink_to(target)
    (result / "raw").symlink_to(folder)
    outputs.replace(Destination(result), _writer("new"))
    for name, to in (("data.csv", target), ("raw", folder)):
        assert (result / name).is_symlink() and os.readlink(result / name) == str(to)
    assert _complete(result, "new") and target.read_text() == "the user's data"
    assert sorted(p.name for p in folder.iterdir()) == ["log.txt"]


def test_legacy_leftovers_are_removed_only_when_old(tmp_path, result):
    # Temporary folders of older designer versions (mkdtemp's 8-character suffix, no process id)
    # are removed once older than LEGACY_AGE; a younger one may belong to a running designer.
    old, young = tmp_path / ".paper.tmp-abcd1234", tmp_path / ".paper.tmp-efgh5678"
    for folder in (old, young):
        folder.mkdir()
    stale = os.stat(old).st_mtime - outputs.LEGACY_AGE - 60
    os.utime(old, (stale, stale))
    outputs.replace(Destination(result), _writer("new"))
    assert not old.exists() and young.is_dir() and _complete(result, "new")
