"""Command line: designer run, check, validate, compare, map, sweep, reproduce, export and init.

Exit codes: 0 success; 1 the run completed but validation failed (or, for reproduce, a number
differs); 2 bad input, an infeasible mission or an output folder designer may not write (a one-line
message on stderr, never a traceback); 3 an internal error (one line naming the cause; the traceback
goes to ``designer-error.log`` in the output folder, or to stderr with ``--debug``); 130 interrupted
by Ctrl-C (nothing half-written); 141 the reader of the output closed it (``| head``), quietly.

Messages go through :mod:`logging` on the ``designer`` logger: ``--quiet`` shows only warnings and
errors, ``--verbose`` adds debug lines. Progress lines are logged at INFO, so code that prints
progress of its own (the NLP's, designer.progress) is silenced by the same flag.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import traceback
from pathlib import Path

from designer import arguments, interrupt
from designer.arguments import FIGURE_COMMANDS
from designer.completion import script

from designer.cluster import ClusterError, probe
from designer.mission.limits import campaign_work, check_work
from designer.mission.model import Mission, MissionError, load_mission
from designer.mission.templates import write_template
from designer.planning.phases import InfeasibleDesign
from designer.progress import Meter, duration, quiet, stage
from designer.report import outputs
from designer.simulation.loop import settle_steps

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: A closed stdout (``designer check x.yaml | head -1``): the shell's status of a process ended by SIGPIPE.
EXIT_CLOSED_PIPE = 141
#: Most disturbance seeds one command simulates (validate, compare, map --seeds), and most processes.
MAX_SEEDS, MAX_JOBS = 10_000_000, 256
#: Seconds to wait for a ``--scheduler`` to answer.
SCHEDULER_TIMEOUT = 5.0
#: The most constant directions ``validate --falsify --directions`` simulates (a sweep of one batch).
MAX_DIRECTIONS = 100_000
#: Longest message printed (a message should name the field, not repeat the whole input).
MAX_MESSAGE = 500


log = logging.getLogger("designer")


class ArgumentError(ValueError):
    """A command-line argument out of its range or at odds with another (exit code 2, like argparse's own)."""


def _silent() -> bool:
    """Whether the user asked for ``--quiet``: progress and INFO lines of the ``designer`` logger are off."""
    return not log.isEnabledFor(logging.INFO)


class _Stderr(logging.Handler):
    """Writes each message to whatever ``sys.stderr`` is at the time (tests and callers swap it)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            print(self.format(record), file=sys.stderr, flush=True)
        except Exception:  # noqa: BLE001 — logging must never raise (logging.Handler's own contract)
            self.handleError(record)


def configure_logging(verbose: bool = False, quiet: bool = False) -> None:
    """Send the ``designer`` logger's messages to stderr, bare: WARNING and up with ``quiet``,
    DEBUG and up with ``verbose``, INFO and up otherwise."""
    log.setLevel(logging.WARNING if quiet else logging.DEBUG if verbose else logging.INFO)
    handler = next((h for h in log.handlers if isinstance(h, _Stderr)), None)
    if handler is None:
        handler = _Stderr()
        log.addHandler(handler)
        log.propagate = False
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s" if verbose else "%(message)s"))


def _closed_pipe() -> int:
    """The reader of stdout went away (``designer check x.yaml | head -1``): end quietly, stdout
    pointed at /dev/null so that Python's own flush at exit does not fail on it again."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # a stdout without a file descriptor (a test's capture): nothing to flush
        pass
    return EXIT_CLOSED_PIPE


def _load(path: Path) -> Mission:
    mission = load_mission(path)
    for warning in mission.warnings:
        log.warning(f"warning: {warning}")
    return mission


def _seeds(mission: Mission, count: int) -> range:
    """The disturbance seeds of a campaign: ``count`` of them from the mission's own seed up (a
    range: a campaign streams them in batches, so memory does not grow with ``count``)."""
    if not 1 <= count <= MAX_SEEDS:
        raise ArgumentError(f"--seeds must be between 1 and {MAX_SEEDS}, got {count}")
    return range(mission.simulation.seed, mission.simulation.seed + count)


def _destination(args, default: Path, names: frozenset[str] = frozenset()) -> outputs.Destination:
    """The output folder (``--out`` or ``default``), checked before any work (designer.report.outputs.prepare)
    with the files ``names`` the command writes; kept on ``args`` so that an internal error can be logged there."""
    args.destination = outputs.prepare(args.out or default, args.force, names)
    return args.destination


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def cmd_check(args) -> int:
    from designer.geometry import RoundedPolyline
    from designer.pipeline import check_runnable, optimiser_line, refusal
    from designer.planning.feasibility import necessary_bounds, optimiser_bounds
    from designer.planning.peaks import describe_flown

    m = _load(args.mission)
    if args.show:
        from designer.report.provenance import mission_yaml

        print(mission_yaml(m), end="")
        return EXIT_OK
    nb, opt = necessary_bounds(m), optimiser_bounds(m)
    problems = nb.problems(m) or (opt.problems(m) if m.design.kind == "optimised" else [])
    if not problems:  # every bound run checks before its first solve (the pinned count, a_max on corners, u_max)
        problems = [why] if (why := refusal(m)) is not None else []
    if not problems:
        check_runnable(m)  # what run would refuse before any work: the map's size and field, the steps
    verdict = "infeasible" if problems else "ok"
    print(f"{args.mission}: {verdict} — mission {m.name!r}, n = {m.n}, design {m.design.kind}, v_max {m.design.v_max:g} m/s")
    if isinstance(m.path, RoundedPolyline):
        print(f"path flown: {describe_flown(m.path.summary())}; on U2 the speed is held to √(a_max·r) = "
              f"{(m.design.a_max * m.path.least_radius) ** 0.5 if m.design.a_max else float('inf'):.3g} m/s")
    print(f"necessary for any design: v_max ≥ {nb.v_max_any:.3g} m/s (≥ {nb.v_max_capped:.3g} m/s with at most "
          f"{nb.max_cycles} cycles): out {nb.d_out:.3g} m to the path and back {nb.d_back:.3g} m to a cushion "
          f"within Δt_u = {nb.dwell:.4g} s outside GPS (from V̄ = 0); v_max ≥ {nb.v_max_far:.3g} m/s to reach the "
          f"path's farthest point, {nb.d_far:.3g} m from the GPS region, and come back"
          + ("; free junctions: the trip need not stop at the path, so it counts at the mean speed v_max"
             if m.design.junctions == "free" else ""))
    if opt.level > 0:
        print(f"necessary for the optimised design (exit_level fixed: stays counted from V_l): v_max ≥ "
              f"{opt.v_max_capped:.3g} m/s with at most {opt.max_cycles} cycles (Δt_u = {opt.dwell:.4g} s)")
    if m.design.kind == "optimised" and not problems:
        print(f"the optimiser's work (checked as run checks it): {optimiser_line(m)}")
    for problem in problems:
        print(f"infeasible: {problem}")
    if problems:
        return EXIT_BAD_INPUT
    print("these bounds are necessary, not sufficient: `designer run` finds out whether a design exists")
    return EXIT_OK


def cmd_run(args) -> int:
    from designer.mapping.prediction import summary_line
    from designer.pipeline import run_mission
    from designer.planning.mapdesign import objective_line
    from designer.planning.peaks import describe_flown, describe_peaks
    from designer.report.files import RUN_FILES, write_results

    mission = _load(args.mission)
    dest = _destination(args, Path("results") / mission.name, RUN_FILES)
    out = dest.path
    result = run_mission(mission, args.design)
    with stage(f"{mission.name}: figures and files in {out}"):
        _, s = write_results(result, dest)
    d, v, mp = s["design"], s["validation"], s["map"]
    rows = [
        ("mission", f"{mission.name} ({mission.source})"),
        ("design", f"{d['kind']}, {d['cycles']} cycles, mission time {d['mission_time']:.3f} s, peak speed {d['peak_speed']:.3f} m/s"),
        ("reference", describe_peaks(d["reference"]) + (f" (a_max {d['a_max']:g} m/s²)" if d["a_max"] is not None else " (no a_max set)")),
        *([("path flown", describe_flown(d["path_flown"]))] if d["path_flown"] else []),
        ("dwell", f"{s['dwell']['bound']} bound, λ_a {s['dwell']['lambda_a']:g}, "
                  + (f"μ(A) {s['dwell']['grow']:g}" if s['dwell']['bound'] == "sharp" else f"λ_u {s['dwell']['lambda_u']:g}")
                  + f", Δt_a ≥ {s['dwell']['dt_a_min']:.4f} s, Δt_u ≤ {s['dwell']['dt_u_max']:.4f} s"),
        ("bounds", f"V_u {mission.V_u:.4g} m² (‖x − x̂‖ ≤ √(2·V_u) = {mission.max_position_error:.4g} m), V_l {mission.V_l:.4g} m²"),
        ("simulation", f"max V/V_u {v['max_V_ratio']:.3f}, {v['dwell_violations']} dwell violations, {v['gps_flickers']} GPS flickers"),
        ("map", f"{mp['measurements']} samples; nRMSE grid/band: "
                + ", ".join(f"{k} {mp[k]['nrmse']:.3f}/{mp[k]['nrmse_band']:.3f}" for k in mp if isinstance(mp[k], dict))),
        ("prediction", summary_line(s["prediction"])),  # a label no wider than "validation": the table keeps its width
        *([("objective", objective_line(s["map_objective"]))] if "map_objective" in s else []),
        ("validation", "PASSED" if v["passed"] else "FAILED: " + ", ".join(v["failed"])),
        ("time", ", ".join(f"{k} {t:.2f} s" for k, t in s["timing"].items())),
        ("results", str(out)),
    ]
    print(_table(rows))
    return EXIT_OK if v["passed"] else EXIT_FAILED


def cmd_validate(args) -> int:
    from designer.cluster import open_pool
    from designer.pipeline import assessed_design, validate
    from designer.report.files import write_validation
    from designer.simulation.batch import BATCH_MEMORY, batch_size
    from designer.simulation.loop import plant_steps
    from designer.simulation.montecarlo import WORST_CASES, bound_line, default_jobs, print_progress, validation_mission

    if args.jobs is not None and not 1 <= args.jobs <= MAX_JOBS:
        raise ArgumentError(f"--jobs must be between 1 and {MAX_JOBS}, got {args.jobs}")
    if args.budget < 1:
        raise ArgumentError(f"--budget must be ≥ 1, got {args.budget}")
    probe(args.scheduler, SCHEDULER_TIMEOUT)
    if args.directions is not None and not 1 <= args.directions <= MAX_DIRECTIONS:
        raise ArgumentError(f"--directions must be between 1 and {MAX_DIRECTIONS}, got {args.directions}")
    mission = validation_mission(_load(args.mission), args.process)
    seeds = _seeds(mission, args.seeds)
    dest = _destination(args, Path("results") / mission.name)
    out = dest.path
    runs, budget = len(seeds) + len(WORST_CASES), args.budget if args.falsify else 0
    campaign_work(mission.source, runs, settle_steps(mission), budget, kind="validate")  # before the design
    assessment = assessed_design(mission, args.design, certify_any=True)
    design = assessment.design
    steps = plant_steps(mission, design)
    seconds = campaign_work(mission.source, runs, steps, budget, kind="validate")
    log.info(f"{mission.name}: {design.kind} design, {design.cycles} cycles, {design.mission_time:.3f} s; "
             f"{args.seeds} random runs ({mission.disturbance.process.kind}) and the worst cases (about {duration(seconds)} on one core)")
    # The time left from the random runs' rate: the two worst cases, a run each by the slower per-run
    # loop, would make it read hours at the start.
    meter = Meter("validation", args.seeds, "random runs", seconds if not _silent() else 0.0)
    jobs = args.jobs or default_jobs(len(seeds), batch_size(mission, steps))
    with open_pool(jobs, args.scheduler, task_bytes=BATCH_MEMORY) as pool:
        proof = validate(assessment, seeds, pool=pool, budget=args.budget if args.falsify else None,
                         progress=None if _silent() else lambda done, total: (print_progress(done, total), meter.update(max(0, done - len(WORST_CASES)))),
                         space=args.space, directions=args.directions, confidence=args.confidence, target=args.target)
        if pool.losses().workers:
            log.warning(f"  {pool.losses()}; every batch completed")
    write_validation(proof, dest)
    data, found = proof.summary(), proof.falsification
    rows = [(case, f"{c['passed']}/{c['runs']} passed, max V/V_u {c['max_V_ratio']['max']:.3f} (seed {c['max_V_ratio']['worst_seed']}), "
                   f"X_u stays {c['stays_in_X_u']['violations']}/{c['stays_in_X_u']['count']} over bound (least margin {c['stays_in_X_u']['least_margin']:.3f} s), "
                   f"X_a stays {c['stays_in_X_a']['violations']}/{c['stays_in_X_a']['count']} short (least margin {c['stays_in_X_a']['least_margin']:.3f} s), "
                   f"{c['gps_flickers']['total']} flickers")
            for case, c in data["cases"].items()]
    rows.append(("p_fail", bound_line(data["confidence"])))  # --seeds ≥ 1: there are random runs
    rows.append(("certificate", f"{'certified' if data['certified'] else 'NOT certified'}: margin V_u − max V̄_c = {data['certified_margin']:.4g}"))
    if found is not None:
        from designer.prove import falsify

        rows.append(("falsification", falsify.line(found)))
    written = [out / "validation.json", *sorted(out.glob("fig_validation_*")), *sorted(out.glob("fig_falsification*"))]
    rows.append(("results", ", ".join(str(p) for p in written if p.exists())))
    print(_table(rows))
    failures = data["failures"]
    for f in failures[:10]:
        print(f"FAILED {f['check']}: run seed {f['seed']} ({f['disturbance']}) at t = {f['time']:.3f} s, margin {f['margin']:.4g}", file=sys.stderr)
    if data["failure_count"] > 10:
        print(f"… and {data['failure_count'] - 10} more failures (validation.json lists the first {len(failures)})", file=sys.stderr)
    return EXIT_OK if not failures and not (found is not None and found.failed) else EXIT_FAILED


def cmd_compare(args) -> int:
    from designer.campaign.compare import compare, markdown
    from designer.planning.heuristic import heuristic_design
    from designer.report.files import write_comparison
    from designer.simulation.loop import plant_steps

    if not 1 <= args.max_cycles <= 1000:
        raise ArgumentError(f"--max-cycles must be between 1 and 1000, got {args.max_cycles}")
    mission = _load(args.mission)
    seeds = _seeds(mission, args.seeds)
    dest = _destination(args, Path("results") / mission.name)
    out = dest.path
    with stage(f"{mission.name}: the comparison's work, estimated from the heuristic design"):
        guide = heuristic_design(mission)  # its steps stand for the designs' (the optimised are shorter)
    steps = plant_steps(mission, guide) if guide.feasible else settle_steps(mission)
    campaign_work(mission.source, 3 * (len(seeds) + 2), steps)  # three designs, each on every seed and the worst cases
    log.info(f"{mission.name}: comparing designs on {args.seeds} seeds (the v_max bisections take a while)")
    table = compare(mission, seeds=seeds, max_cycles=args.max_cycles)
    with stage(f"{mission.name}: the comparison's figure and files in {out}"):
        write_comparison(table, dest, markdown(table))
    print(markdown(table), end="")
    print(f"results: {out / 'compare.json'}, {out / 'compare.md'}, {out / 'fig_compare.png'}")
    # The comparison completed: a design failing validation is a finding (the table names it), not an error.
    return EXIT_OK


def cmd_sweep(args) -> int:
    from designer.campaign.sweep import check_keys, make_spec, print_progress, run_sweep
    from designer.campaign.sweep_report import best, write_sweep
    from designer.cluster import open_pool

    if args.jobs is not None and not 1 <= args.jobs <= MAX_JOBS:
        raise ArgumentError(f"--jobs must be between 1 and {MAX_JOBS}, got {args.jobs}")
    if not 0 <= args.validate <= MAX_SEEDS:
        raise ArgumentError(f"--validate must be between 0 and {MAX_SEEDS}, got {args.validate}")
    probe(args.scheduler, SCHEDULER_TIMEOUT)
    mission = _load(args.mission)
    spec = make_spec(args.vary, zip=args.zip, design=args.design, validate=args.validate, least_v_max=args.least_v_max)
    check_keys(mission, spec)
    if spec.validate:
        campaign_work(mission.source, len(spec.points()) * len(spec.designs) * (spec.validate + 3), settle_steps(mission))
    dest = _destination(args, Path("results") / mission.name / "sweep")
    out = dest.path
    with open_pool(args.jobs, args.scheduler) as pool:
        rows = len(spec.points()) * len(spec.designs)
        log.info(f"{mission.name}: {len(spec.points())} points × {len(spec.designs)} design(s) on "
                 f"{'this process' if pool.client is None else f'{pool.workers} Dask worker(s)'} (about "
                 f"{duration(check_work('--vary', 'sweep', rows, f'{rows} rows') / pool.workers)})")
        sweep = run_sweep(mission, spec, out, pool=pool, resume=args.resume, progress=None if _silent() else print_progress)
    write_sweep(mission, sweep, dest)
    rows = [("rows", f"{len(sweep.rows)} ({sweep.computed} computed now), {sum(bool(r['feasible']) for r in sweep.rows)} feasible, "
                     f"{len(sweep.failed)} not computed")]
    if sweep.losses.workers:
        rows.append(("workers", f"{sweep.losses}; the sweep completed"))
    for design in spec.designs:
        b = best(sweep, design)
        rows.append((design, "infeasible at every point" if b is None else
                     f"fastest {b['mission_time']:.3f} s at " + ", ".join(f"{k} = {b[k]}" for k in spec.keys)))
    rows.append(("results", f"{out / 'sweep.csv'}, {out / 'sweep.md'}"))
    print(_table(rows))
    for r in sweep.failed:
        print(f"NOT COMPUTED point {r['point']} {r['design']}: {r['reason']}", file=sys.stderr)
    return EXIT_OK if not sweep.failed else EXIT_FAILED


def cmd_map_study(args) -> int:
    from designer.mapping.mapstudy import map_study, markdown, study_report
    from designer.pipeline import assessed_design
    from designer.report.files import write_map_study
    from designer.simulation.loop import plant_steps
    from designer.simulation.montecarlo import print_progress

    if args.run is not None:
        raise ArgumentError("--run and --seeds exclude each other: --seeds simulates its own runs")
    mission = _load(args.mission)
    seeds = _seeds(mission, args.seeds)
    dest = _destination(args, Path("results") / mission.name)
    out = dest.path
    check_work(mission.source, "map", len(seeds), f"--seeds {len(seeds)}")
    assessment = assessed_design(mission, args.design)
    mission, design = assessment.mission, assessment.design  # design.objective: map's choice flies a mission of its own
    steps = plant_steps(mission, design)
    seconds = campaign_work(mission.source, len(seeds), steps) + check_work(mission.source, "map", len(seeds), f"--seeds {len(seeds)}")
    log.info(f"{mission.name}: {design.kind} design; mapping {args.seeds} runs (about {duration(seconds)} on one core)")
    meter = Meter("map study", len(seeds), "runs", 0.0 if _silent() else seconds)
    study = map_study(mission, design, seeds,
                      progress=None if _silent() else lambda done, total: (print_progress(done, total), meter.update(done)))
    write_map_study(study, dest)
    print(markdown(study_report(study)), end="")
    print(f"results: {out / 'map_seeds.json'}, {out / 'map_seeds.md'}, {out / 'fig_map_seeds.png'}")
    return EXIT_OK


def cmd_map(args) -> int:
    if args.seeds is not None:
        return cmd_map_study(args)
    from designer.mapping.fieldmap import fit_map
    from designer.report.files import load_run, map_figures, map_summary, write_files, write_json

    if args.design is not None:
        raise ArgumentError("--design is for --seeds: a saved run keeps the design it was made with")
    mission = _load(args.mission)
    run_file = args.run or Path("results") / mission.name / "run.npz"
    if not run_file.is_file():
        raise MissionError(f"{run_file}: no saved run (make one with `designer run {args.mission}`)")
    measurements, noises = load_run(run_file, mission)
    kind = mission.map.input_noise
    if kind not in noises:
        raise MissionError(f"{run_file}: saved without the {kind!r} input noise that map.input_noise asks for "
                           f"(it has {', '.join(sorted(noises))}); run `designer run {args.mission}` again")
    dest = _destination(args, run_file.parent)
    out = dest.path
    fmap = fit_map(mission, measurements, noises[kind])
    data = {"mission": mission.name, "run": str(run_file), **map_summary(fmap, mission)}
    write_files(dest, map_figures(mission, fmap) | {"map.json": lambda p: write_json(p, data)})
    rows = [(name, f"nRMSE grid {m['nrmse']:.4f}, band {m['nrmse_band']:.4f}, 2σ calibration {m['calibration_band']:.3f}, "
                   f"NLPD {m['nlpd_band']:.3f}") for name, m in data.items() if isinstance(m, dict)]
    rows.append(("results", str(out / "map.json")))
    print(_table(rows))
    return EXIT_OK


def _say(message: str) -> None:
    """One line on stderr, however long or multi-line the message."""
    line = " ".join(str(message).split())
    print(line if len(line) <= MAX_MESSAGE else line[: MAX_MESSAGE - 1] + "…", file=sys.stderr)


def cmd_reproduce(args) -> int:
    from designer.campaign.reproduce import reproduce

    differences, checked = reproduce(args.folder, rtol=args.rtol, atol=args.atol)
    for diff in differences:
        print(f"differs: {diff}")
    verdict = "all agree" if not differences else f"{len(differences)} differ"
    print(f"{args.folder}: {checked} numbers compared (rtol {args.rtol:g}, atol {args.atol:g}): {verdict}")
    return EXIT_OK if not differences else EXIT_FAILED


def cmd_export(args) -> int:
    from designer.geometry.geodetic import check_origin
    from designer.report.export import export_folder

    if not (args.rate > 0 and math.isfinite(args.rate)):
        raise ArgumentError(f"--rate must be a finite number > 0 Hz, got {args.rate:g}")
    origin = None
    if args.origin is not None:
        try:
            origin = check_origin(args.origin.split(","))
        except ValueError as exc:
            raise ArgumentError(f"--origin: {exc}") from None
    if args.geojson or args.setpoints:  # refuse a GeoJSON without an origin before writing anything
        from designer.report.export import load_result

        if args.geojson and origin is None and load_result(args.folder)[0].export_origin is None:
            raise ArgumentError("--geojson needs a geodetic origin: give --origin LAT,LON,ALT or set export.origin "
                                "in the mission")
    path, count = export_folder(args.folder, rate=args.rate, fmt=args.format, out=args.out, axes=args.axes, origin=origin,
                                 force=args.force)
    print(f"{path}: {count} samples at {args.rate:g} Hz ({args.axes.upper()} axes)")
    if args.geojson or args.setpoints:
        from designer.report.flight import flight_files

        for written in flight_files(args.folder, args.rate, setpoint_stream=args.setpoints, geojson=args.geojson,
                                    origin=origin, force=args.force):
            print(f"{written}")
    return EXIT_OK


def cmd_init(args) -> int:
    path = write_template(args.template, args.out)
    print(f"{path}: a {args.template} mission; check it with `designer check {path}`, run it with "
          f"`designer run {path} --out runs/{args.template}`")
    return EXIT_OK


def cmd_completion(args) -> int:
    print(script(arguments.parser(), args.shell), end="")
    return EXIT_OK


def _figure_output(args):
    """The figure formats and dpi of ``--format`` and ``--dpi``, for the command's duration."""
    from contextlib import nullcontext

    if args.command not in FIGURE_COMMANDS or (args.format is None and args.dpi is None):  # --dpi 0 is checked too
        return nullcontext()
    from designer.report import plots

    if args.dpi is not None and not 10 <= args.dpi <= 1200:
        raise ArgumentError(f"--dpi: must be between 10 and 1200, got {args.dpi}")
    try:
        return plots.output(plots.parse_formats(args.format or "png"), args.dpi or plots.DEFAULT_DPI)
    except ValueError as exc:
        raise ArgumentError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = arguments.parser()
    args = parser.parse_args(argv)
    if args.quiet and args.verbose:
        parser.error("argument -q/--quiet: not allowed with argument -v/--verbose")
    debug = args.debug
    configure_logging(verbose=args.verbose, quiet=args.quiet)
    interrupt.install()
    try:
        commands = {"run": cmd_run, "check": cmd_check, "validate": cmd_validate, "compare": cmd_compare, "map": cmd_map,
                    "sweep": cmd_sweep, "reproduce": cmd_reproduce, "export": cmd_export, "init": cmd_init,
                    "completion": cmd_completion}
        with _figure_output(args), quiet(args.quiet):
            code = commands[args.command](args)
            sys.stdout.flush()  # a closed pipe is found here, not in Python's flush at exit
            return code
    except BrokenPipeError:
        return _closed_pipe()
    except (ArgumentError, MissionError, InfeasibleDesign, ClusterError) as exc:
        _say(f"error: {exc}")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _say("interrupted: nothing was written")
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 — every other failure is designer's fault (but a full disk): say so, exit 3
        if isinstance(exc, OSError) and exc.errno in outputs.NO_SPACE:
            _say(f"error: {outputs.no_space(exc.filename or 'the output', exc)}")
            return EXIT_BAD_INPUT
        cause = f"{exc.__class__.__name__}: {exc}" if str(exc) else exc.__class__.__name__
        if isinstance(exc, MemoryError):
            cause = "out of memory; make the mission smaller (simulation.dt, sensor.rate, map.grid, --seeds)"
        if debug:
            traceback.print_exc()
            _say(f"internal error: {cause}")
        else:
            logfile = outputs.write_error_log(getattr(args, "destination", None), traceback.format_exc())
            _say(f"internal error: {cause[:200]} (traceback in {logfile})")
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
