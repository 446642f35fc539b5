"""The soundness matrix's script (bench/soundness.py, issue 21 §4) on a slow subset of its cells: a certified
design that must pass every check under the random draws, the worst cases and the falsifier's set, and a
mission designer must refuse with its reason. (About 20 s of CPU; the full matrix is the script's.)"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "soundness.py"
_spec = importlib.util.spec_from_file_location("bench_soundness", SCRIPT)
soundness = sys.modules["bench_soundness"] = importlib.util.module_from_spec(_spec)  # its dataclass looks itself up there
_spec.loader.exec_module(soundness)


def test_the_cell_mission_overrides_rate_level_and_bound():
    m = soundness.cell_mission("lawnmower_survey", 1000.0, "free", "paper")
    assert m.simulation.dt == pytest.approx(0.001)  # the mission's 5 ms step cannot hold a 1 ms period
    assert m.design.exit_level == "free" and m.dwell_bound == "paper"
    assert soundness.cell_mission("lawnmower_survey", 50.0, "fixed", "sharp").simulation.dt == pytest.approx(0.005)
    assert soundness.cell_mission("paper", 300.0, "fixed", "sharp").simulation.dt == pytest.approx(1 / 1200)  # 4 steps a period


def test_a_slow_subset_of_the_matrix(tmp_path, capsys):
    table = tmp_path / "soundness.md"
    code = soundness.main(["--missions", "paper,too_slow", "--rates", "1000", "--levels", "fixed", "--bounds", "sharp",
                           "--seeds", "10", "--budget", "32", "--directions", "60", "--markdown", str(table)])
    out = capsys.readouterr().out
    assert code == 0, out  # no certified cell fails a check
    assert "2 cells: 1 passed, 0 failed, 1 refused" in out
    rows = table.read_text().splitlines()
    assert rows[0].startswith("| mission | rate (Hz) |") and len(rows) == 4
    assert rows[2].startswith("| paper | 1000 | fixed | sharp | PASS |")
    assert rows[3].startswith("| too_slow | 1000 | fixed | sharp | REFUSED | v_max 0.2 m/s cannot carry")


def test_a_failing_cell_names_its_check_and_disturbance():
    # A cell's failures are phrased from the campaign's report and the falsifier's sweep (here the
    # sweep of issue 21's lawn-mower design, made by hand: 2 constants, one failing).
    import numpy as np

    from designer.prove.falsify import Falsification, Sweep

    sweep = Sweep(np.array([[0.01, 0.0], [-0.01237, 0.00686]]), np.array([0.2, 0.3]), np.array([-0.5, 1.427]),
                  np.array([-1e-3, -1e-3]))
    found = Falsification(np.array([0.0, 1.0]), np.zeros((1, 2)), np.zeros((1, 2)), 0.3, 1.427, 0.33, -1e-3, 2, "ball", sweep)
    data = {"failures": [{"check": "stays_in_X_a", "disturbance": "random", "seed": 7, "time": 71.5, "margin": -0.2}],
            "failure_count": 1}
    phrases = soundness.failures_of(data, found)
    assert phrases[0] == "stays_in_X_a (random seed 7, t 71.500 s, margin -0.2)"
    assert phrases[1] == "1/2 constants fail; worst g = (-0.01237, 0.00686), dwell overrun 1.427 s, V/V_u 0.300"
    assert phrases[2].startswith("falsify: dwell overrun 1.427 s")


@pytest.mark.parametrize("args, needle", [
    (["--missions", "nowhere"], "--missions: must be a comma-separated list of"),
    (["--levels", "low"], "--levels: must be a comma-separated list of fixed, free"),
    (["--bounds", ""], "--bounds: must be a comma-separated list of sharp, paper"),
    (["--rates", "fast"], "--rates: must be comma-separated numbers, got 'fast'"),
    (["--rates", "-50"], "--rates must be > 0 Hz"),
    (["--seeds", "0"], "--seeds, --budget and --directions ≥ 1"),
])
def test_hostile_arguments_are_refused_before_any_cell(args, needle):
    with pytest.raises(SystemExit, match=needle):
        soundness.main(args)
