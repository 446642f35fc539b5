"""The command line end to end: `designer run` and `designer check` on real files in a temporary folder."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import pytest

from designer.cli import main
from designer.report import files as report
from designer.report import outputs
from factories import PAPER, ROOT, Stamped, paper_dict, with_overrides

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
    # docs/design.md §2: λ_a = 5, λ_u = 2 for the paper's gains.
    assert summary["dwell"]["lambda_a"] == pytest.approx(5.0)
    assert summary["dwell"]["lambda_u"] == pytest.approx(2.0)
    assert all({"name", "passed", "margin"} <= set(c) for c in summary["validation"]["checks"])


def test_run_table_shows_V_u_both_ways(paper_run):
    _, out = paper_run
    table = (out.parent / "stdout.txt").read_text(encoding="utf-8")
    # V_u = 0.2025 m² allows ‖x − x̂‖ ≤ √(2 · 0.2025) = √0.405 = 0.6364 m
    assert "  bounds      V_u 0.2025 m² (‖x − x̂‖ ≤ √(2·V_u) = 0.6364 m), V_l 0.0001 m²" in table.splitlines()


def test_run_writes_phase_table_and_figures(paper_run):
    _, out = paper_run
    summary = json.loads((out / "summary.json").read_text())
    with (out / "phases.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 * summary["design"]["cycles"] == len(summary["design"]["phases"])
    assert [r["kind"] for r in rows[:4]] == ["A", "U1", "U2", "U3"]
    assert float(rows[-1]["t_end_s"]) == pytest.approx(summary["design"]["mission_time"])
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def test_a_failed_run_leaves_the_good_result(paper_run, tmp_path, monkeypatch):
    _, good = paper_run
    out = tmp_path / "paper"
    outputs.write_files(outputs.Destination(out), {"summary.json": lambda p: p.write_text('{"kept": true}')})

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
        ({"design.colour": "red"}, "design: unknown key 'colour' (valid keys: "),
        ({"design.vmax": 3.0, "design.v_max": ...}, "design: unknown key 'vmax' — did you mean 'v_max'?"),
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
    assert "cycle 0 U3, 1.9 m in" in err and "needs v_max ≥" in err
    assert not (tmp_path / "out").exists()


def test_module_entry_point_has_no_traceback(tmp_path):
    missing = tmp_path / "nope.yaml"
    proc = subprocess.run([sys.executable, "-m", "designer", "check", str(missing)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "file not found" in proc.stderr and "Traceback" not in proc.stderr


# --------------------------------------------------------------------------- issue 14: the command line


def test_version(capsys):
    from designer import __version__

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"designer {__version__}"


def test_help_has_no_restructured_text():
    proc = subprocess.run([sys.executable, "-m", "designer", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0 and "``" not in proc.stdout
    assert all(c in proc.stdout for c in ("run", "check", "reproduce", "export", "--quiet", "exit codes"))
    import argparse

    from designer.arguments import parser as _parser

    parser = _parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name, sub in commands.items():
        text = sub.format_help()
        assert not any(mark in text for mark in ("``", ":func:", ":class:", ":meth:")), name


def test_quiet_silences_progress_and_warnings_still_show(tmp_path, capsys):
    low = tmp_path / "low.yaml"
    low.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"disturbance.gbar": 0.01, "design.kind": "heuristic"})))
    assert main(["check", str(low)]) == 0
    assert "disturbance.gbar" in capsys.readouterr().err  # a warning is shown at every level
    assert main(["-q", "check", str(low)]) == 0
    assert "disturbance.gbar" in capsys.readouterr().err
    from designer import cli

    assert cli._silent()
    main(["check", str(low)])
    assert not cli._silent()
    # after the command too
    assert main(["check", str(low), "--quiet"]) == 0 and cli._silent()
    main(["check", str(low)])


@pytest.mark.parametrize("argv, quiet, verbose", [
    (["-q", "check", "M"], True, False), (["check", "M", "-q"], True, False), (["check", "-q", "M"], True, False),
    (["--quiet", "check", "M"], True, False), (["check", "M", "--quiet"], True, False),
    (["-v", "check", "M"], False, True), (["check", "M", "-v"], False, True), (["check", "M", "--verbose"], False, True),
    (["check", "M"], False, False),
])
def test_global_options_go_on_either_side_of_the_command(argv, quiet, verbose):
    from designer.arguments import parser as _parser

    args = _parser().parse_args(argv)
    assert (args.quiet, args.verbose, args.debug) == (quiet, verbose, False)
    for where in (0, len(argv)):
        assert _parser().parse_args([*argv[:where], "--debug", *argv[where:]]).debug


@pytest.mark.parametrize("argv", [["-q", "check", "M", "-v"], ["-v", "run", "M", "--quiet"], ["check", "M", "-q", "-v"]])
def test_quiet_and_verbose_together_are_refused_on_either_side(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2 and "not allowed with" in capsys.readouterr().err


def test_debug_is_in_the_help():
    from designer.arguments import parser as _parser

    import argparse

    parser = _parser()
    assert "--debug" in parser.format_help()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name, sub in commands.items():
        assert all(flag in sub.format_help() for flag in ("--debug", "--quiet", "--verbose")), name


def test_a_closed_pipe_ends_quietly_and_leaves_no_log(tmp_path):
    import os

    read, write = os.pipe()
    os.close(read)  # the reader is gone before designer writes (`designer check x.yaml | head -0`)
    try:
        proc = subprocess.run([sys.executable, "-m", "designer", "check", str(PAPER)], stdout=write,
                              stderr=subprocess.PIPE, text=True, cwd=ROOT, env={**os.environ, "TMPDIR": str(tmp_path)},
                              timeout=300)
    finally:
        os.close(write)
    assert proc.returncode in (0, 141) and proc.stderr == ""
    assert list(tmp_path.iterdir()) == []  # no designer-error-*.log


def test_check_show_prints_a_mission_that_reads_back_equal(capsys):
    from designer.mission.model import load_mission, parse_mission

    assert main(["check", str(PAPER), "--show"]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert shown["design"]["cushion_depth"] == pytest.approx(0.9) and shown["simulation"]["settle"] == 0.5
    assert shown["map"]["bounds"]["noise"] == [1e-4, 10.0]  # defaults filled in
    assert parse_mission(shown, source=str(PAPER), name="paper") == load_mission(PAPER)


def test_check_estimates_the_least_v_max(tmp_path, capsys):
    assert main(["check", str(PAPER)]) == 0
    out = capsys.readouterr().out
    assert "necessary for any design: v_max ≥ 1.94 m/s" in out and "optimised design" in out and "v_max ≥ 2.12 m/s" in out
    slow = tmp_path / "slow.yaml"
    slow.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.v_max": 1.0})))
    assert main(["check", str(slow)]) == 2
    out = capsys.readouterr().out
    assert "infeasible: design.v_max 1 m/s is too slow" in out and "raise design.v_max" in out
    # Between the two bounds: no optimised design (exits fixed at V_l); the bounds do not exclude a
    # heuristic one, but its design, which run makes before anything else, is infeasible (it needs
    # 6.67 m/s): check says so as run would.
    between = tmp_path / "between.yaml"
    between.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.v_max": 2.05})))
    assert main(["check", str(between)]) == 2
    assert "too slow for at most 100 cycles" in capsys.readouterr().out
    between.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.v_max": 2.05, "design.kind": "heuristic"})))
    assert main(["check", str(between)]) == 2
    out = capsys.readouterr().out
    assert ": infeasible — " in out and "the heuristic design is infeasible" in out and "6.667 m/s" in out
    between.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.v_max": 7.0, "design.kind": "heuristic"})))
    assert main(["check", str(between)]) == 0


def test_compare_exits_0_when_a_design_fails_validation(tmp_path, capsys, monkeypatch):
    import designer.campaign.compare

    table = {"seeds": [0], "max_cycles": 5,
             "heuristic": {"kind": "heuristic", "error": "x: the heuristic design is infeasible: too slow", "passed": False,
                           "min_feasible_v_max": 8.3},
             "optimised": {"kind": "optimised", "certified_accounting": True, "mission_time": 6.0, "cycles": 2,
                           "peak_speed": 10.0, "min_feasible_v_max": 2.6, "worst_V_ratio": 0.1, "dwell_a_margin": 0.1,
                           "dwell_u_margin": 0.1, "certified_margin": 0.05, "feasible": True, "passed": False,
                           "failed_checks": ["stays_in_X_a[seed 0]"]}}
    monkeypatch.setattr(designer.campaign.compare, "compare", lambda mission, **kw: table)
    out = tmp_path / "cmp"
    assert main(["compare", str(PAPER), "--out", str(out)]) == 0
    assert "no: stays_in_X_a" in capsys.readouterr().out
    import jsonschema

    from designer.schemas import schema

    jsonschema.validate(json.loads((out / "compare.json").read_text()), schema("compare"))


def test_phases_csv_has_unit_columns_and_numbers(paper_run):
    _, out = paper_run
    with (out / "phases.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    summary = json.loads((out / "summary.json").read_text())
    assert list(rows[0]) == ["cycle", "kind", "t_start_s", "t_end_s", "duration_s", "start_x_m", "start_y_m", "end_x_m",
                             "end_y_m", "arc_start_m", "arc_length_m", "V_bar_start_m2", "V_bar_end_m2", "peak_speed_m_s", "with_gps"]
    for row, phase in zip(rows, summary["design"]["phases"]):
        assert [float(row["start_x_m"]), float(row["start_y_m"])] == phase["start"]
        assert float(row["V_bar_end_m2"]) == phase["V_end"] and float(row["duration_s"]) == phase["duration"]
        assert (row["arc_length_m"] == "") == (phase["kind"] != "U2")


def test_export_writes_samples_that_match_the_run(paper_run, tmp_path, capsys):
    _, out = paper_run
    summary = json.loads((out / "summary.json").read_text())
    target = tmp_path / "ref.json"
    assert main(["export", str(out), "--rate", "20", "--format", "json", "--out", str(target)]) == 0
    data = json.loads(target.read_text())
    T = summary["design"]["mission_time"]
    # 0, 1/20, … up to the first sample at or after T, where the reference rests at the last cushion
    assert data["rate_hz"] == 20 and len(data["samples"]) == math.ceil(T * 20) + 1
    last = data["samples"][-1]
    assert T <= last["t_s"] < T + 1 / 20 and [last["x_m"], last["y_m"]] == pytest.approx(summary["design"]["phases"][-1]["end"])
    assert main(["export", str(out), "--rate", "0"]) == 2


@pytest.mark.parametrize("command, args, needle", [
    ("cmd_validate", {"jobs": 0, "budget": 1}, "--jobs must be between 1 and 256, got 0"),
    ("cmd_validate", {"jobs": 1, "budget": 0}, "--budget must be ≥ 1, got 0"),
    ("cmd_compare", {"max_cycles": 0}, "--max-cycles must be between 1 and 1000, got 0"),
    ("cmd_sweep", {"jobs": None, "validate": -1}, "--validate must be between 0 and 10000000, got -1"),
    ("cmd_map", {"seeds": 2, "run": "run.npz"}, "--run and --seeds exclude each other"),
    ("cmd_map", {"seeds": None, "design": "heuristic"}, "--design is for --seeds"),
    ("cmd_export", {"rate": 0.0}, "--rate must be a finite number > 0 Hz, got 0"),
    ("cmd_export", {"rate": math.inf}, "--rate must be a finite number > 0 Hz, got inf"),
])
def test_command_line_argument_errors_are_argument_errors_not_mission_errors(command, args, needle):
    # Checked before any file is read: an argument error, exit 2 like argparse's own.
    from argparse import Namespace

    from designer import cli
    from designer.mission.model import MissionError

    assert not issubclass(cli.ArgumentError, MissionError)
    with pytest.raises(cli.ArgumentError, match=needle):
        getattr(cli, command)(Namespace(**args))


def test_an_argument_error_exits_2_with_its_one_line(capsys):
    assert main(["validate", str(PAPER), "--budget", "0"]) == 2
    assert capsys.readouterr().err == "error: --budget must be ≥ 1, got 0\n"


def test_run_says_every_stage_on_stderr_and_quiet_silences_them(tmp_path, monkeypatch, capsys):
    # Issue 24: never silent for more than 5 s. Each stage of `designer run` says when it starts,
    # in the order they run, and beats while it is silent (designer.progress.stage); what the
    # stamps show is that structure, not how long a stage took on this machine.
    from designer.progress import HEARTBEAT

    err = Stamped()
    monkeypatch.setattr("sys.stderr", err)
    # The figures stage still runs and says so; what it draws is tested elsewhere (most of a run's time).
    monkeypatch.setattr("designer.report.files.figures", lambda result, folder: None)
    assert main(["run", str(PAPER), "--out", str(tmp_path / "run"), "--design", "heuristic", "--dpi", "30"]) in (0, 1)
    texts = [t for _, t in err.lines]
    starts = [t for t in texts if t.endswith(" …")]
    stages = ["heuristic design", "simulation of", "validation of", "map from", "figures and files"]
    assert [next(k for k, s in enumerate(stages) if s in t) for t in starts] == list(range(len(stages))), starts
    beats = [(s, t) for s, t in err.lines if "still at work" in t]
    for stamp, text in beats:  # a beat comes only after HEARTBEAT s without a line
        before = max(s for s, t in err.lines if s < stamp)
        assert stamp - before >= HEARTBEAT, text
    err.lines.clear()
    assert main(["run", str(PAPER), "--out", str(tmp_path / "quiet"), "--design", "heuristic", "--dpi", "30", "--quiet"]) in (0, 1)
    assert err.lines == []
