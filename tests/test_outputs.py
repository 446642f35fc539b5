"""Results folders (designer.report.outputs): only designer's folders replaced, only a command's own files,
never a moment without a complete result — proved by killing the writer at every step."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from designer.report import outputs
from designer.report.outputs import MARKER, TEMP_MARKER, Destination, OutputError, prepare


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


def _leftover(parent: Path, name: str, owner: int | None) -> Path:
    """A folder ``name`` in ``parent`` holding a partial summary and, with ``owner``, designer's
    temporary marker naming that process."""
    folder = parent / name
    folder.mkdir()
    (folder / "summary.json").write_text("partial")
    if owner is not None:
        (folder / TEMP_MARKER).write_text(f"pid {owner}\n")
    return folder


def test_only_marked_leftovers_of_dead_processes_are_removed(result):
    dead, alive = _dead_pid(), os.getppid()
    gone = [_leftover(result.parent, f".paper.tmp-{dead}-0123456789ab", dead),
            _leftover(result.parent, f".paper.tmp-{dead}", dead)]
    kept = [_leftover(result.parent, f".paper.tmp-{alive}-0123456789ab", alive),  # a live process's
            _leftover(result.parent, ".other.tmp-1-0123456789ab", 1),  # another folder's
            _leftover(result.parent, ".paper.tmp-999999", None),  # a user's folder of that name
            _leftover(result.parent, f".paper.old-{dead}", None),
            _leftover(result.parent, f".paper.tmp-{dead}-0123456789ac", dead - 1),  # its marker names another process
            _leftover(result.parent, ".paper.tmp-abcd1234", None)]  # tempfile's suffix, as older designers made
    os.utime(kept[-1], (0, 0))
    outputs.replace(Destination(result), _writer("new"))
    assert not any(g.exists() for g in gone)
    assert all((k / "summary.json").read_text() == "partial" for k in kept)


def test_a_swap_that_died_half_way_is_repaired(tmp_path):
    out = tmp_path / "paper"
    dead = _dead_pid()
    aside = _leftover(tmp_path, f".paper.old-{dead}", dead)
    (aside / "summary.json").write_text("the result")
    prepare(out)
    outputs.clean_leftovers(Path(os.path.abspath(out)))
    assert (out / "summary.json").read_text() == "the result" and not aside.exists()
    assert not (out / TEMP_MARKER).exists()


def test_a_users_folder_named_like_a_set_aside_one_is_not_moved(tmp_path):
    user = _leftover(tmp_path, f".paper.old-{_dead_pid()}", None)
    outputs.replace(Destination(tmp_path / "paper"), _writer("new"))
    assert (user / "summary.json").read_text() == "partial" and _complete(tmp_path / "paper", "new")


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


def test_prepare_accepts_designer_folders_and_empty_ones_only(tmp_path, result):
    assert prepare(tmp_path / "new" / "deeper").path == tmp_path / "new" / "deeper"
    assert prepare(result).path == result
    (tmp_path / "empty").mkdir()
    assert prepare(tmp_path / "empty").path == tmp_path / "empty"
    unmarked = tmp_path / "unmarked"  # only designer's file names, but no marker: the user's
    unmarked.mkdir()
    (unmarked / "summary.json").write_text("{}")
    (unmarked / "report.md").write_text("my report")
    with pytest.raises(OutputError, match="holds files designer did not write"):
        prepare(unmarked)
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


# --------------------------------------------------------------------------- ownership (issue 22)


def test_the_marker_records_every_file_written_with_its_size_and_sha256(result):
    import hashlib

    from designer.report.ownership import recorded

    records = recorded(result)
    for name in ("summary.json", "run.npz", "fig1_field.png"):
        data = (result / name).read_bytes()
        assert (records[name].size, records[name].sha256) == (len(data), hashlib.sha256(data).hexdigest())
    assert "validation.json" not in records  # written beside designer, by hand: not designer's


def test_a_users_file_or_folder_in_the_place_of_designers_is_never_replaced(result):
    import shutil

    photos = result / "fig1_field.png"
    photos.unlink()
    photos.mkdir()
    (photos / "holiday.jpg").write_bytes(b"jpeg")
    with pytest.raises(OutputError, match="fig1_field.png is a folder; designer replaces only its own files"):
        outputs.replace(Destination(result), _writer("new"))
    assert (photos / "holiday.jpg").read_bytes() == b"jpeg" and (result / "summary.json").read_text() == "old summary.json"
    shutil.rmtree(photos)
    (result / "summary.json").write_text("edited by hand")
    with pytest.raises(OutputError, match="summary.json is changed since designer wrote it"):
        outputs.replace(Destination(result), _writer("new"))
    with pytest.raises(OutputError, match="summary.json is changed since designer wrote it"):
        prepare(result, names=frozenset({"summary.json"}))
    assert (result / "summary.json").read_text() == "edited by hand"
    (result / "summary.json").unlink()
    (result / "summary.json").symlink_to(result / "validation.json")
    with pytest.raises(OutputError, match="summary.json is a link"):
        outputs.replace(Destination(result), _writer("new"), exchange=lambda a, b: False)
    assert (result / "summary.json").is_symlink() and (result / "validation.json").read_text() == "validate's"
    assert sorted(p.name for p in result.parent.iterdir()) == ["paper"]


def test_force_writes_into_a_users_folder_but_never_over_the_users_files(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "report.md").write_text("my report")
    (user / "summary.json").write_text("my summary")
    with pytest.raises(OutputError, match="holds files designer did not write"):
        prepare(user)
    with pytest.raises(OutputError, match="report.md is a file designer did not write"):
        prepare(user, force=True, names=frozenset({"report.md", "summary.json"}))
    with pytest.raises(OutputError, match="summary.json is a file designer did not write"):
        outputs.replace(prepare(user, force=True), _writer("new"))
    assert (user / "report.md").read_text() == "my report" and (user / "summary.json").read_text() == "my summary"
    # a name the command owns but did not write again: the user's file stays
    outputs.replace(prepare(user, force=True), _writer("new", ("run.npz",)), frozenset({"report.md", "run.npz"}))
    assert (user / "report.md").read_text() == "my report" and (user / "run.npz").read_text() == "new run.npz"


def test_an_owned_file_designer_wrote_is_dropped_but_not_one_the_user_changed(result):
    (result / "fig1_field.png").write_text("retouched")
    outputs.replace(Destination(result), _writer("new", ("summary.json",)), frozenset({"fig1_field.png", "run.npz"}))
    assert (result / "fig1_field.png").read_text() == "retouched" and not (result / "run.npz").exists()


def test_files_of_an_old_marker_with_designers_names_are_replaced(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / MARKER).write_text("This folder was written by designer; it replaces only folders holding this file.\n")
    (old / "summary.json").write_text("old")
    (old / "notes.txt").write_text("mine")
    outputs.replace(prepare(old), _writer("new"))
    assert _complete(old, "new") and (old / "notes.txt").read_text() == "mine"


def _saver(folder: Path, stop, saved: list, failed: list, atomic: bool) -> None:
    """Save a new file into ``folder`` about every millisecond until ``stop`` is set (every tenth
    save rewrites notes.txt by replacing it) — a user working in the folder during the swaps."""
    import time

    i = 0
    while not stop.is_set() or i < 1000:
        try:
            (folder / f"user-{i}.txt").write_text(f"save {i}")
            saved.append(i)
            if atomic and i % 10 == 0:
                (folder / ".notes.tmp").write_text(f"notes {i}")
                os.replace(folder / ".notes.tmp", folder / "notes.txt")
        except FileNotFoundError:  # the folder was missing for a moment (renamed aside): the user saw it fail
            failed.append(i)
        i += 1
        time.sleep(0.001)


@pytest.mark.parametrize("exchange", ["renameat2", "rename_aside"])
def test_no_file_saved_into_the_folder_during_the_swaps_is_lost(result, exchange):
    import threading

    swap = outputs._exchange if exchange == "renameat2" else (lambda a, b: False)
    stop, saved, failed = threading.Event(), [], []
    saver = threading.Thread(target=_saver, args=(result, stop, saved, failed, True))
    saver.start()
    swaps = 0
    try:
        while saver.is_alive() and swaps < 400:
            outputs.replace(Destination(result), _writer(f"v{swaps % 2}"), exchange=swap)
            swaps += 1
            if len(saved) >= 1000:
                stop.set()
    finally:
        stop.set()
        saver.join()
    lost = [i for i in saved if not (result / f"user-{i}.txt").is_file() or (result / f"user-{i}.txt").read_text() != f"save {i}"]
    assert len(saved) >= 1000 and swaps >= 20 and lost == [], (len(saved), swaps, lost[:5])
    last = max(i for i in saved if i % 10 == 0)
    assert (result / "notes.txt").read_text() == f"notes {last}"
    # With renameat2 the folder never goes missing, so a plain save never fails. A user's two-step save
    # (write .notes.tmp, then rename it) can straddle an exchange: the temporary file lands in the old
    # version and is moved across by the settle loop only after the rename looked for it, so that
    # rename may fail (seen once in about 100 swaps on a machine at load 15). No saved file is lost.
    assert exchange == "rename_aside" or all(i % 10 == 0 for i in failed)
    assert sorted(p.name for p in result.parent.iterdir()) == ["paper"]


def test_a_file_the_user_deleted_during_the_swap_stays_deleted(result):
    def delete(step):
        if step == "staged":
            (result / "validation.json").unlink()

    outputs._fault = delete
    try:
        outputs.replace(Destination(result), _writer("new"))
    finally:
        outputs._fault = None
    assert not (result / "validation.json").exists() and _complete(result, "new")


def test_a_folder_saved_in_the_place_of_a_kept_file_during_the_swap_is_kept_beside_it(result):
    def replace_by_folder(step):
        if step == "staged":
            (result / "validation.json").unlink()
            (result / "validation.json").mkdir()
            (result / "validation.json" / "note.txt").write_text("mine")
            (result / "sub").mkdir()
            (result / "sub" / "deep.txt").write_text("deep")

    outputs._fault = replace_by_folder
    try:
        outputs.replace(Destination(result), _writer("new"))
    finally:
        outputs._fault = None
    saved = [p for p in result.iterdir() if p.name.startswith("validation.json.saved-")]
    assert len(saved) == 1 and (saved[0] / "note.txt").read_text() == "mine"
    assert (result / "sub" / "deep.txt").read_text() == "deep" and _complete(result, "new")


# --------------------------------------------------------------------------- a full disk (issue 22)


@pytest.mark.parametrize("code", ["ENOSPC", "EDQUOT", "EFBIG"])  # EFBIG: `ulimit -f` exited 3 (issue 22 replay)
def test_a_full_disk_is_bad_output_and_leaves_nothing_behind(result, code):
    import errno

    before = _tree(result)

    def full(folder):
        (folder / "summary.json").write_text("half")
        raise OSError(getattr(errno, code), os.strerror(getattr(errno, code)), str(folder / "run.npz"))

    what = "a file outgrew the largest size allowed" if code == "EFBIG" else "no space left on the device"
    with pytest.raises(OutputError, match=rf"paper: {what} \({code}\); nothing was changed"):
        outputs.replace(Destination(result), full)
    assert _tree(result) == before and sorted(p.name for p in result.parent.iterdir()) == ["paper"]
    with pytest.raises(OSError, match="Permission denied"):  # other errors are not disguised
        outputs.replace(Destination(result), lambda folder: (_ for _ in ()).throw(PermissionError(13, "Permission denied")))


def test_the_error_log_never_replaces_a_users_log_in_a_forced_folder(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / outputs.ERROR_LOG).write_text("my own log")
    log = outputs.write_error_log(Destination(user, force=True), "Traceback …")
    assert (user / outputs.ERROR_LOG).read_text() == "my own log" and log.parent != user and log.read_text() == "Traceback …"
    log.unlink()


def test_a_folder_with_one_foreign_file_is_not_designers(tmp_path):
    # Issue 27: designer's file names beside a user's file do not make the folder designer's.
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "summary.json").write_text("{}")
    (mixed / "notes.txt").write_text("mine")
    assert not outputs.is_results_folder(mixed)
    with pytest.raises(OutputError, match=r"holds files designer did not write \(notes.txt, summary.json\)"):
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
