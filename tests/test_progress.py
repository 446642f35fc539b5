"""Progress lines (designer/progress.py): on stderr at INFO, silenced by quiet() or by the
``designer`` logger above INFO; quiet() nests and restores."""

import logging

import pytest

from designer.progress import quiet, say
from factories import Stamped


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


class _Clock:
    """A clock the test moves by hand, s."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_a_meter_says_its_estimate_then_the_time_left_from_the_rate_so_far(info_level, capsys):
    from designer.progress import Meter

    clock = _Clock()
    meter = Meter("simulation", 1000, "steps", 50.0, clock=clock)
    assert capsys.readouterr().err == "  simulation: 1000 steps, about 50 s (estimated)\n"
    clock.now = 1.0
    meter.update(100)  # less than `every` (2 s) since the last line: nothing
    clock.now = 4.0
    meter.update(250)  # 250 steps in 4 s: 750 more take 12 s
    assert capsys.readouterr().err == "  simulation: 25% (250/1000 steps), about 12 s left\n"


def test_short_work_shows_no_meter(info_level, capsys):
    from designer.progress import Meter

    clock = _Clock()
    meter = Meter("map", 10, "runs", 3.0, clock=clock)  # under HEARTBEAT (4 s): no meter
    clock.now = 100.0
    meter.update(5)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("seconds, text", [(40, "40 s"), (600, "10 min"), (3 * 3600, "3.0 h"), (41 * 86400, "41 days"),
                                           (float("inf"), "without end")])
def test_durations_read_in_the_unit_that_fits(seconds, text):
    from designer.progress import duration

    assert duration(seconds) == text


def test_a_stage_says_it_starts_and_then_beats_while_silent(info_level, monkeypatch):
    import time

    from designer.progress import stage

    err = Stamped()
    monkeypatch.setattr("sys.stderr", err)
    with stage("map", every=0.05):
        time.sleep(0.4)  # silent work: the heartbeat speaks for it
    after = len(err.lines)
    time.sleep(0.15)  # the block is over: its thread is gone
    assert len(err.lines) == after
    texts = [t for _, t in err.lines]
    assert texts[0] == "map …" and len(texts) >= 2
    assert all(t.startswith("  map: still at work, ") and t.endswith(" so far") for t in texts[1:])
    # Each beat comes only after `every` s without a line (what the stage promises, at most every·5/4).
    stamps = [s for s, _ in err.lines]
    assert all(b - a >= 0.05 for a, b in zip(stamps, stamps[1:]))


def test_a_stage_beats_only_when_nothing_else_was_said(info_level, monkeypatch):
    import time

    from designer.progress import stage

    err = Stamped()
    monkeypatch.setattr("sys.stderr", err)
    with stage("search", every=1.0):
        for k in range(8):
            say(f"solve {k}")  # a line every 0.05 s: never 1 s of silence
            time.sleep(0.05)
    assert [t for _, t in err.lines] == ["search …"] + [f"solve {k}" for k in range(8)]


def test_quiet_silences_a_stage_and_its_heartbeat(info_level, monkeypatch):
    import time

    from designer.progress import stage

    err = Stamped()
    monkeypatch.setattr("sys.stderr", err)
    with quiet():
        with stage("figures", every=0.02):
            time.sleep(0.15)
    assert err.lines == []
