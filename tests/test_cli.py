"""The command line end to end: `designer run` and `designer check` on real files in a temporary folder."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from designer import report
from designer.cli import main
from factories import PAPER, ROOT, paper_dict, with_overrides

import yaml

SUMMARY_KEYS = {
    "dwell": {"lambda_a", "lambda_u", "c", "gbar", "V0", "dt_a_min", "dt_u_max"},
    "design": {"kind", "feasible", "cycles", "mission_time", "path_coverage", "peak_speed", "phases"},
    "validation": {"passed", "max_V", "V_u", "max_V_ratio", "dwell_violations", "checks"},
    "map": {"measurements", "true_positions", "estimated_positions"},
    "timing": set(),
}
MODEL_KEYS = {"rmse", "nrmse", "rmse_band", "nrmse_band", "hyperparameters"}
FIGURES = ["fig1_field.png", "fig2_trajectory.png", "fig3_gp_mean.png", "fig4_errors.png",
           "fig5_measurements.png", "fig6_rmse.png", "fig7_lyapunov.png"]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("results") / "paper"
    code = main(["run", str(PAPER), "--out", str(out), "--design", "heuristic"])
    return code, out


def test_run_writes_the_summary_contract(paper_run):
    code, out = paper_run
    summary = json.loads((out / "summary.json").read_text())
    for section, keys in SUMMARY_KEYS.items():
        assert keys <= set(summary[section]), section
    for model in ("true_positions", "estimated_positions"):
        assert MODEL_KEYS <= set(summary["map"][model])
    assert code == (0 if summary["validation"]["passed"] else 1)
    assert summary["design"]["kind"] == "heuristic"
    assert summary["design"]["path_coverage"] == pytest.approx(1.0)
    # DESIGN.md §2: λ_a = 5, λ_u = 2 for the paper's gains.
    assert summary["dwell"]["lambda_a"] == pytest.approx(5.0)
    assert summary["dwell"]["lambda_u"] == pytest.approx(2.0)
    assert all({"name", "passed", "margin"} <= set(c) for c in summary["validation"]["checks"])


def test_run_writes_phase_table_and_figures(paper_run):
    _, out = paper_run
    summary = json.loads((out / "summary.json").read_text())
    with (out / "phases.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 * summary["design"]["cycles"] == len(summary["design"]["phases"])
    assert [r["kind"] for r in rows[:4]] == ["A", "U1", "U2", "U3"]
    assert float(rows[-1]["t1"]) == pytest.approx(summary["design"]["mission_time"])
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def test_a_failed_run_leaves_the_good_result(paper_run, tmp_path, monkeypatch):
    _, good = paper_run
    out = tmp_path / "paper"
    out.mkdir()
    (out / "summary.json").write_text('{"kept": true}')

    def broken(result, folder):
        (folder / "fig1_field.png").write_bytes(b"half")
        raise RuntimeError("figure failed")

    monkeypatch.setattr(report, "figures", broken)
    assert main(["run", str(PAPER), "--out", str(out), "--design", "heuristic"]) == 3  # an internal error
    assert json.loads((out / "summary.json").read_text()) == {"kept": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]
    assert "RuntimeError: figure failed" in (out / "designer-error.log").read_text()


def test_check_accepts_the_paper(capsys):
    assert main(["check", str(PAPER)]) == 0
    assert "ok" in capsys.readouterr().out


@pytest.mark.parametrize(
    "overrides, needle",
    [
        ({"gps.radius": -1}, "gps.radius: must be > 0, got -1"),
        ({"design.colour": "red"}, "design.colour: unknown key"),
        ({"bounds.V_l": 1.0}, "bounds.V_l: must be < V_u"),
    ],
)
def test_bad_mission_exits_2_with_one_line(tmp_path, capsys, overrides, needle):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(with_overrides(paper_dict(), overrides)))
    for command in ("check", "run"):
        assert main([command, str(bad), "--out", str(tmp_path / "out")] if command == "run" else [command, str(bad)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err and str(bad) in err
    assert not (tmp_path / "out").exists()


def test_infeasible_heuristic_exits_2_naming_the_segment(tmp_path, capsys):
    slow = tmp_path / "slow.yaml"
    slow.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.v_max": 6.0, "design.kind": "heuristic"})))
    assert main(["run", str(slow), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "segment U3" in err and "needs v_max ≥" in err
    assert not (tmp_path / "out").exists()


def test_module_entry_point_has_no_traceback(tmp_path):
    missing = tmp_path / "nope.yaml"
    proc = subprocess.run([sys.executable, "-m", "designer", "check", str(missing)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "file not found" in proc.stderr and "Traceback" not in proc.stderr
