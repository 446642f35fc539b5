"""Test settings: matplotlib without a screen; hypothesis without wall-clock deadlines (CI machines
vary); BLAS on one thread (the test matrices are small: more threads only add overhead, and on a
shared machine their spinning slows the run down many times over)."""

from pathlib import Path

import matplotlib
import pytest
from threadpoolctl import threadpool_limits

matplotlib.use("Agg")

from hypothesis import settings  # noqa: E402

settings.register_profile("designer", deadline=None, print_blob=True)
settings.load_profile("designer")


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas():
    with threadpool_limits(limits=1, user_api="blas"):
        yield


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """`designer run` of the paper's mission, heuristic design: (exit code, results folder); shared by
    the command-line and provenance tests. The table it printed is kept beside the folder, in
    ``stdout.txt``."""
    import contextlib
    import io

    from designer.cli import main
    from factories import PAPER

    out = tmp_path_factory.mktemp("results") / "paper"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["run", str(PAPER), "--out", str(out), "--design", "heuristic"])
    (out.parent / "stdout.txt").write_text(printed.getvalue(), encoding="utf-8")
    return code, out


@pytest.fixture(autouse=True)
def _close_figures():
    """Every figure a test drew is closed after it (matplotlib keeps them otherwise)."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="session")
def heuristic_paper():
    """The paper's mission, its heuristic design and the run of the mission's seed: (m, d, run)."""
    from designer.planning.heuristic import heuristic_design
    from designer.simulation.loop import simulate
    from factories import mission

    m = mission()
    d = heuristic_design(m)
    return m, d, simulate(m, d)


#: Fixtures that run a whole mission (a `designer run`, its report, the optimiser): a test using
#: one is slow (marked here, once, rather than in every file).
SLOW_FIXTURES = {"paper_run", "folder", "paper_result", "result", "heuristic_paper"}
#: Test files whose every test designs with the optimiser, simulates campaigns or runs commands
#: end to end (README, "How it is checked": `pytest -m "not slow"` is the quick run).
SLOW_FILES = {
    "test_optimise.py", "test_search.py", "test_solve.py", "test_compare.py", "test_sweep.py", "test_falsify.py",
    "test_missions.py", "test_pipeline.py", "test_cluster.py", "test_hostile.py", "test_reproduce.py",
    "test_stall.py", "test_bounds.py", "test_guesses.py", "test_hold.py", "test_mapstudy.py",
}


def pytest_collection_modifyitems(items):
    for item in items:
        if Path(str(item.fspath)).name in SLOW_FILES or SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
