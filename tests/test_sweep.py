"""Parameter sweeps (designer.campaign.sweep), serial: the --vary grammar, the rows, infeasible points with
their reasons, --resume after a kill, and `designer sweep` end to end."""

from __future__ import annotations

import csv
import math

import pytest
import yaml

from designer.campaign.sweep import COLUMNS, make_spec, parse_vary, read_rows, run_sweep
from designer.campaign.weights import simplex
from designer.cli import main
from designer.mission.model import MissionError
from designer.pipeline import make_design
from designer.planning.dwell import rates
from designer.planning.phases import PEAK_RATE
from factories import mission, paper_dict, with_overrides

# The tests' missions: the paper's, heuristic, simulated at 10 ms (fast; the design does not depend on dt).
FAST = {"design.kind": "heuristic", "simulation.dt": 0.01}


def fast_mission(**overrides):
    return mission(**{k.replace(".", "__"): v for k, v in FAST.items()}, **overrides)


def _without_wall_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def test_lists_ranges_and_yaml_items():
    assert parse_vary("design.v_max=4,6,8").values == (4, 6, 8)
    assert parse_vary("design.v_max=2:10:9").values == tuple(range(2, 11))
    assert parse_vary("simulation.dt=0.001:0.003:3").values == (0.001, 0.002, 0.003)
    assert parse_vary("dwell.bound=sharp,paper").values == ("sharp", "paper")
    assert parse_vary("design.weights=[0.2, 0.6, 0.2],[0.3,0.4,0.3]").values == ([0.2, 0.6, 0.2], [0.3, 0.4, 0.3])


@pytest.mark.parametrize("step, count", [(0.2, 6), (0.1, 36), (0.05, 171)])
def test_simplex_grid(step, count):
    # k_i ≥ 1 with k0 + k1 + k2 = 1/step: C(1/step − 1, 2) points.
    grid = simplex(step)
    assert len(grid) == count == math.comb(round(1 / step) - 1, 2)
    assert len(set(grid)) == count
    assert all(abs(sum(w) - 1) < 1e-12 and min(w) >= step - 1e-12 for w in grid)
    assert (0.2, 0.6, 0.2) in grid


@pytest.mark.parametrize("text, message", [
    ("design.v_max", "expected KEY=VALUES"),
    ("design.v_max=", "expected KEY=VALUES"),
    ("design.v_max=2:10:0", "whole N ≥ 2"),
    ("design.v_max=2:x:3", "'x' is not a number"),
    ("design.weights=simplex:0.3", "1/STEP must be a whole number"),
    ("design.v_max=4,,8", "an empty value"),
])
def test_bad_vary_is_one_line_naming_the_argument(text, message):
    with pytest.raises(MissionError, match=f"--vary {text}: .*{message}"):
        parse_vary(text)


def test_grid_and_zip():
    grid = make_spec(["design.v_max=6,8,10", "dwell.bound=sharp,paper"])
    assert len(grid.points()) == 6 and grid.points()[1] == (6, "paper")
    zipped = make_spec(["design.v_max=6,8", "dwell.bound=sharp,paper"], zip=True)
    assert zipped.points() == [(6, "sharp"), (8, "paper")]
    with pytest.raises(MissionError, match="--zip: .* design.v_max 3, dwell.bound 2"):
        make_spec(["design.v_max=6,8,10", "dwell.bound=sharp,paper"], zip=True)
    with pytest.raises(MissionError, match="given twice"):
        make_spec(["design.v_max=6", "design.v_max=8"])


def test_the_heuristic_is_infeasible_below_its_least_v_max_under_either_bound(tmp_path):
    # The heuristic gives U3 the fraction w2 = 0.2 of Δt_u for the 1.9 m back to the cushion point,
    # so it needs v_max ≥ 15/8 · 1.9 / (0.2 Δt_u): 6.667 m/s under the sharp bound, 8.296 under the paper's.
    m = fast_mission()
    spec = make_spec(["design.v_max=6,7,8,10", "dwell.bound=sharp,paper"], design="heuristic")
    sweep = run_sweep(m, spec, tmp_path)
    assert len(sweep.rows) == 8 and sweep.computed == 8
    for row in sweep.rows:
        point = m.replace("dwell.bound", row["dwell.bound"])
        least = PEAK_RATE * 1.9 / (0.2 * rates(point).dt_u_max(point.V_l))
        assert row["feasible"] is (row["design.v_max"] >= least), row
        if not row["feasible"]:
            assert f"needs v_max ≥ {least:.4g} m/s" in row["reason"]
            assert row["mission_time"] is None
        else:
            assert row["reason"] == "" and row["cycles"] >= 1 and row["mission_time"] > 0
            assert 0 < row["map_nrmse_band"] < 1 and row["worst_V_ratio"] > 0
    assert {round(PEAK_RATE * 1.9 / (0.2 * rates(m.replace("dwell.bound", b)).dt_u_max(m.V_l)), 3) for b in ("sharp", "paper")} == {6.667, 8.296}
    # The CSV on disk holds the same rows, typed back.
    assert _without_wall_time(read_rows(tmp_path / "sweep.csv", spec)) == _without_wall_time(sweep.rows)


def test_a_bad_swept_value_is_that_points_reason(tmp_path):
    m = fast_mission()
    sweep = run_sweep(m, make_spec(["design.v_max=-1,10"], design="heuristic"), tmp_path)
    with pytest.raises(MissionError) as loader:
        m.replace("design.v_max", -1)
    assert sweep.rows[0]["feasible"] is False and sweep.rows[0]["reason"] == str(loader.value)
    assert sweep.rows[1]["feasible"] is True and not sweep.failed


def test_resume_after_a_kill_computes_only_the_missing_rows(tmp_path):
    m = fast_mission()
    spec = make_spec(["design.v_max=7,8,9,10"], design="heuristic")

    def kill_after_two(done, total, infeasible, failed):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(m, spec, tmp_path, progress=kill_after_two)
    with (tmp_path / "sweep.csv").open("a") as fh:
        fh.write("2,9,heuristic,tr")  # a row the kill cut short
    assert len(read_rows(tmp_path / "sweep.csv", spec)) == 2
    resumed = run_sweep(m, spec, tmp_path, resume=True)
    assert resumed.computed == 2
    fresh = run_sweep(m, spec, tmp_path / "fresh")
    assert _without_wall_time(resumed.rows) == _without_wall_time(fresh.rows)
    with (tmp_path / "sweep.csv").open() as fh:
        assert len(list(csv.reader(fh))) == 1 + 4
    # Nothing left to do: a second resume computes nothing; another sweep in the folder is refused.
    assert run_sweep(m, spec, tmp_path, resume=True).computed == 0
    with pytest.raises(MissionError, match="holds a different sweep"):
        run_sweep(m, make_spec(["design.v_max=7,8"], design="heuristic"), tmp_path, resume=True)


def test_sweep_command_writes_rows_summary_and_figures(tmp_path, capsys):
    path = tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), FAST)))
    out = tmp_path / "out"
    code = main(["sweep", str(path), "--vary", "design.weights=simplex:0.25", "--vary", "design.v_max=8,10",
                 "--design", "heuristic", "--jobs", "1", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    with (out / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and list(rows[0]) == ["point", "design.weights", "design.v_max", *COLUMNS]
    text = (out / "sweep.md").read_text()
    assert "## Fastest feasible point per design" in text and text.count("| heuristic |") == 7
    tables = [block.splitlines() for block in text.split("\n\n") if block.startswith("|")]
    assert len(tables) == 2 and all(len({line.count("|") for line in table}) == 1 for table in tables)
    for name in ("fig_sweep_time.png", "fig_sweep_tradeoff.png", "fig_sweep_feasibility.png", "fig_sweep_simplex.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert "fastest" in capsys.readouterr().out


def test_sweep_command_refuses_a_key_no_value_can_set(tmp_path, capsys):
    path = tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), FAST)))
    assert main(["sweep", str(path), "--vary", "design.vmax=4,6", "--jobs", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --vary design.vmax=4,6: no value makes a valid mission;") and "vmax" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["sweep", str(path), "--jobs", "1"]) == 2
    assert "--vary: give at least one" in capsys.readouterr().err


@pytest.mark.parametrize("v_max", [8.0, 10.0])
def test_the_uncertified_optimiser_is_no_slower_than_the_heuristic(v_max):
    # Without the certificate the heuristic's design is one feasible point of the optimiser's problem.
    m = mission(design__v_max=v_max, design__certified=False)
    assert make_design(m, "optimised").mission_time <= make_design(m, "heuristic").mission_time + 1e-9


# --------------------------------------------------------------------------- hostile grids and files


@pytest.mark.parametrize("varies, needle", [
    (["design.v_max=8:10:100000000"], "100000000 values = 1e+08 rows (points × designs), about 5.79e+03 days"),
    (["design.v_max=1:10:1000", "sensor.rate=1:10:1000"], "1000 × 1000 points × 2 design(s) = 2e+06 rows"),
    (["design.weights=simplex:0.0001"], "C(1e+04, 2) points = 5e+07 rows"),
    (["design.weights=simplex:1e-300"], "C(1e+300, 2) points = inf rows"),
    (["design.weights=simplex:0"], "STEP must be > 0, got 0"),
    (["design.weights=simplex:-0.5"], "STEP must be > 0, got -0.5"),
])
def test_a_grid_too_large_is_refused_up_front_with_its_count_and_estimate(varies, needle):
    import time

    start = time.perf_counter()
    with pytest.raises(MissionError) as refused:
        make_spec(varies)
    message = str(refused.value)
    assert needle in message and ("designer allows 1e+05" in message or "STEP" in needle), message
    assert time.perf_counter() - start < 1.0  # refused before a value of the grid is made


def test_the_sweep_command_refuses_a_huge_grid_in_one_line(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), FAST)))
    assert main(["sweep", str(path), "--vary", "design.v_max=8:10:100000000", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "narrow the --vary ranges" in err and not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A finished two-row heuristic sweep: (mission, spec, folder)."""
    folder = tmp_path_factory.mktemp("swept")
    m, spec = fast_mission(), make_spec(["design.v_max=9,10"], design="heuristic")
    run_sweep(m, spec, folder)
    return m, spec, folder


def _copy(swept, tmp_path):
    import shutil

    m, spec, folder = swept
    shutil.copytree(folder, tmp_path / "s")
    return m, spec, tmp_path / "s"


@pytest.mark.parametrize("damage", ["random bytes", "bad utf-8", "folder"])
@pytest.mark.parametrize("name", ["sweep.csv", "sweep.json"])
def test_resume_over_a_corrupted_or_foreign_file_is_one_line(swept, tmp_path, damage, name):
    import os

    m, spec, folder = _copy(swept, tmp_path)
    path = folder / name
    path.unlink()
    if damage == "folder":
        path.mkdir()
    else:
        path.write_bytes(os.urandom(4096) if damage == "random bytes" else b"point,\xff\xfe\n1,2\n")
    with pytest.raises(MissionError) as refused:
        run_sweep(m, spec, folder, resume=True)
    assert name in str(refused.value) and "\n" not in str(refused.value)


@pytest.mark.parametrize("cell_name, value", [
    ("point", "x"), ("point", "7"), ("mission_time", "-5"), ("mission_time", "nan"), ("cycles", "0"),
    ("feasible", "yes"), ("map_nrmse_band", "inf"), ("design", "bogus"), ("worst_V_ratio", "-1"),
])
def test_resume_recomputes_a_hand_edited_row_with_an_impossible_value(swept, tmp_path, caplog, cell_name, value):
    m, spec, folder = _copy(swept, tmp_path)
    path = folder / "sweep.csv"
    with path.open(newline="") as fh:
        lines = list(csv.reader(fh))
    lines[1][lines[0].index(cell_name)] = value
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(lines)
    with caplog.at_level("WARNING", logger="designer"):
        resumed = run_sweep(m, spec, folder, resume=True)
    assert resumed.computed == 1 and "line 2: " in caplog.text and "computed again" in caplog.text
    assert _without_wall_time(resumed.rows) == _without_wall_time(run_sweep(m, spec, tmp_path / "fresh").rows)
