"""Ctrl-C that native code cannot swallow (designer/interrupt.py): install() records a SIGINT
delivered to the process, check() raises it again, and passes when none came."""

import os
import signal
import threading

import pytest

from designer import interrupt


@pytest.fixture
def restored_sigint():
    """Whatever SIGINT handler the test installs, the one before is put back after it."""
    before = signal.getsignal(signal.SIGINT)
    yield
    signal.signal(signal.SIGINT, before)
    interrupt._received = False


def _deliver_sigint():
    """Send SIGINT to this process; the handler raises KeyboardInterrupt in the main thread."""
    os.kill(os.getpid(), signal.SIGINT)
    for _ in range(1000):  # the handler runs at the next bytecode boundary
        pass


def test_check_passes_when_no_signal_came(restored_sigint):
    interrupt.install()
    interrupt.check()
    assert signal.getsignal(signal.SIGINT) is interrupt._handler


def test_sigint_raises_at_once_and_again_at_check(restored_sigint):
    interrupt.install()
    with pytest.raises(KeyboardInterrupt):
        _deliver_sigint()
    with pytest.raises(KeyboardInterrupt):
        interrupt.check()
    with pytest.raises(KeyboardInterrupt):  # it stays recorded until the next install()
        interrupt.check()


def test_a_ctrl_c_swallowed_by_native_code_is_raised_after_it(restored_sigint):
    interrupt.install()
    try:
        _deliver_sigint()
    except KeyboardInterrupt:
        pass  # ... as native code (IPOPT) may swallow it
    with pytest.raises(KeyboardInterrupt):
        interrupt.check()
    interrupt.install()  # a new command starts clean
    interrupt.check()


def test_install_off_the_main_thread_keeps_the_handler(restored_sigint):
    signal.signal(signal.SIGINT, signal.default_int_handler)
    errors = []

    def run():
        try:
            interrupt.install()
            interrupt.check()
        except BaseException as exc:  # noqa: BLE001 — reported to the main thread
            errors.append(exc)

    t = threading.Thread(target=run)
    t.start()
    t.join()
    assert errors == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
