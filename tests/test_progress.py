"""Progress lines (designer/progress.py): on stderr at INFO, silenced by quiet() or by the
``designer`` logger above INFO; quiet() nests and restores."""

import logging

import pytest

from designer.progress import quiet, say


@pytest.fixture
def info_level():
    """The ``designer`` logger at INFO for the test, its own level restored after."""
    log = logging.getLogger("designer")
    before = log.level
    log.setLevel(logging.INFO)
    yield log
    log.setLevel(before)


def test_say_writes_one_line_on_stderr_only(info_level, capsys):
    say("cycles 3: solved in 12 iterations")
    out, err = capsys.readouterr()
    assert out == "" and err == "cycles 3: solved in 12 iterations\n"


def test_quiet_silences_say(info_level, capsys):
    with quiet():
        say("hidden")
    assert capsys.readouterr().err == ""
    say("shown")  # the switch ends with the block
    assert capsys.readouterr().err == "shown\n"


def test_logger_above_info_silences_say(info_level, capsys):
    info_level.setLevel(logging.WARNING)
    say("hidden")
    assert capsys.readouterr().err == ""
    info_level.setLevel(logging.DEBUG)  # below INFO: still on
    say("shown")
    assert capsys.readouterr().err == "shown\n"


def test_quiet_nests_and_restores_the_outer_setting(info_level, capsys):
    with quiet():
        with quiet(False):
            say("inner on")
        say("outer off again")
        with quiet():
            say("nested off")
        say("still off")
    say("after")
    assert capsys.readouterr().err == "inner on\nafter\n"


def test_quiet_restores_after_an_exception(info_level, capsys):
    with pytest.raises(RuntimeError):
        with quiet():
            raise RuntimeError("boom")
    say("back on")
    assert capsys.readouterr().err == "back on\n"
