"""The command line's grammar: every command of ``designer``, its arguments and their help
(designer.cli runs them).

``-q``, ``-v`` and ``--debug`` are accepted before and after the command (:func:`global_options`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from designer import __version__
from designer.completion import SHELLS
from designer.mission.settings import DESIGN_KINDS
from designer.mission.templates import TEMPLATES
from designer.prove.confidence import probability
from designer.simulation.processes import PROCESSES

#: The commands that draw figures, and so take --format and --dpi.
FIGURE_COMMANDS = ("run", "validate", "compare", "map")

FORCE_HELP = "write into an --out folder designer did not write (its other files are kept)"


DESCRIPTION = ("Design, optimise and prove GPS-switching trajectories for an agent mapping a scalar field "
               "in a GPS-denied region.")
EPILOG = ("exit codes: 0 done and validated; 1 done, but a validation check failed (reproduce: a number "
          "differs); 2 bad input, an infeasible mission or a refused output folder; 3 internal error; 130 interrupted; "
          "141 the output's reader closed it. -q, -v and --debug go before or after the command.")


def parser() -> argparse.ArgumentParser:
    """The ``designer`` command line: one sub-command per command, the global options on both sides."""
    parser = argparse.ArgumentParser(prog="designer", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"designer {__version__}")
    global_options(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="design, simulate, validate and map a mission; write results/<mission>/")
    run.add_argument("mission", type=Path, help="mission YAML file")
    run.add_argument("--out", type=Path, help="output folder (default: results/<mission name>)")
    run.add_argument("--design", choices=DESIGN_KINDS, help="override the mission's design.kind")
    run.add_argument("--force", action="store_true", help=FORCE_HELP)
    check = sub.add_parser("check", help="validate the mission file and estimate from necessary bounds whether it is feasible")
    check.add_argument("mission", type=Path, help="mission YAML file")
    check.add_argument("--show", action="store_true", help="print the resolved mission, every default filled in (YAML)")
    val = sub.add_parser("validate", help="prove the design under many random disturbances and the worst cases")
    val.add_argument("mission", type=Path, help="mission YAML file")
    val.add_argument("--seeds", type=int, default=200, help="random disturbance draws (default 200)")
    val.add_argument("--design", choices=DESIGN_KINDS, help="override the mission's design.kind")
    val.add_argument("--out", type=Path, help="output folder (default: results/<mission name>)")
    val.add_argument("--jobs", type=int, help="worker processes of a local Dask cluster to spread the runs over "
                     "(default: one per core from 8 batches of random runs on, else 1: this process)")
    val.add_argument("--scheduler", help="run the batches on the existing Dask cluster at this address (tcp://HOST:PORT)")
    val.add_argument("--force", action="store_true", help=FORCE_HELP)
    val.add_argument("--falsify", action="store_true", help="also search for the disturbance that breaks the design (designer.prove.falsify)")
    val.add_argument("--budget", type=int, default=2000, help="with --falsify: simulated runs of the evolution after the constants (default 2000)")
    val.add_argument("--process", choices=PROCESSES, help="disturbance process of the random runs (default: the mission's, if named, else mixture)")
    val.add_argument("--confidence", type=probability, default=0.95, help="confidence of the failure bound, in (0, 1) (default 0.95)")
    val.add_argument("--target", type=probability, help="stop once the failure bound is below this probability, or a run fails (at most --seeds runs)")
    val.add_argument("--set", dest="space", choices=("ball", "box", "both"), default="both",
                     help="with --falsify: the disturbance set searched: the ball ‖g‖ ≤ ḡ the certificate covers, the "
                          "mission's box [low, high]^n, or both (default)")
    val.add_argument("--directions", type=int, help="with --falsify: constant directions on the ḡ-sphere tried first "
                                                    "(default 360 in 2-D, 1000 in 3-D)")
    cmp_ = sub.add_parser("compare", help="heuristic against optimised design on the same seeds")
    cmp_.add_argument("mission", type=Path, help="mission YAML file")
    cmp_.add_argument("--seeds", type=int, default=3, help="disturbance seeds simulated for each design (default 3)")
    cmp_.add_argument("--max-cycles", type=int, default=100, help="most cycles when bisecting the least feasible v_max (default 100)")
    cmp_.add_argument("--out", type=Path, help="output folder (default: results/<mission name>)")
    cmp_.add_argument("--force", action="store_true", help=FORCE_HELP)
    mp = sub.add_parser("map", help="refit the map from a saved run, without re-simulating; or, with --seeds, "
                                    "map many runs and report the metrics' spread")
    mp.add_argument("mission", type=Path, help="mission YAML file (its map settings are used)")
    mp.add_argument("--run", type=Path, help="saved run (default: results/<mission name>/run.npz)")
    mp.add_argument("--seeds", type=int, help="instead of refitting the saved run, simulate this many disturbance "
                                              "seeds and map each run (map_seeds.json/.md, fig_map_seeds.png)")
    mp.add_argument("--design", choices=DESIGN_KINDS, help="with --seeds: override the mission's design.kind")
    mp.add_argument("--out", type=Path, help="output folder (default: the run's folder, or results/<mission name>)")
    mp.add_argument("--force", action="store_true", help=FORCE_HELP)
    _flight_and_files(sub)
    sw = sub.add_parser("sweep", help="design, check and map a mission at every point of a parameter grid")
    sw.add_argument("mission", type=Path, help="mission YAML file")
    sw.add_argument("--vary", action="append", default=[], metavar="KEY=VALUES",
                    help="a mission-file entry and its values: a list (design.v_max=4,6,8), a range LO:HI:N "
                         "(design.v_max=2:10:9) or simplex:STEP (design.weights=simplex:0.1); repeat for a grid")
    sw.add_argument("--zip", action="store_true", help="walk the --vary lists together instead of over their full grid")
    sw.add_argument("--design", choices=(*DESIGN_KINDS, "both"), default="both", help="designs at each point (default both)")
    sw.add_argument("--validate", type=int, default=0, metavar="K", help="random seeds per point and design, with the worst cases (default 0)")
    sw.add_argument("--least-v-max", action="store_true", help="also bisect each point's least feasible v_max (slow)")
    sw.add_argument("--out", type=Path, help="output folder (default: results/<mission name>/sweep)")
    sw.add_argument("--force", action="store_true", help=FORCE_HELP)
    sw.add_argument("--jobs", type=int, help="worker processes of a local Dask cluster (default: one per core; 1: this process)")
    sw.add_argument("--scheduler", help="run on the existing Dask cluster at this address (tcp://HOST:PORT)")
    sw.add_argument("--resume", action="store_true", help="keep the rows of an earlier run of this sweep in --out; compute the rest")
    for command in sub.choices.values():  # the global options after the command too (as before it)
        global_options(command, argparse.SUPPRESS)
    return parser


def global_options(parser: argparse.ArgumentParser, default) -> None:
    """-q, -v and --debug on ``parser``: the main one (``default`` False) or a command's (``default``
    SUPPRESS, so that an option not given after the command keeps its value from before it)."""
    talk = parser.add_mutually_exclusive_group()
    talk.add_argument("-q", "--quiet", action="store_true", default=default, help="only warnings and errors on stderr (no progress)")
    talk.add_argument("-v", "--verbose", action="store_true", default=default, help="also debug messages on stderr")
    parser.add_argument("--debug", action="store_true", default=default,
                        help="on an internal error, the traceback on stderr instead of in designer-error.log")


def _flight_and_files(sub) -> None:
    """The commands that read or make files rather than designs: reproduce, export and init."""
    rep = sub.add_parser("reproduce", help="rerun a results folder from its summary.json provenance and report every "
                                           "number that differs")
    rep.add_argument("folder", type=Path, help="results folder holding summary.json (e.g. results/paper)")
    rep.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance of a number (default 1e-6)")
    rep.add_argument("--atol", type=float, default=1e-9, help="absolute tolerance of a number (default 1e-9)")
    exp = sub.add_parser("export", help="the reference trajectory sampled at a controller rate, for a real robot")
    exp.add_argument("folder", type=Path, help="results folder holding summary.json (e.g. results/paper)")
    exp.add_argument("--rate", type=float, default=50.0, help="samples per second (default 50 Hz)")
    exp.add_argument("--format", choices=("csv", "json"), default="csv", help="file format (default csv)")
    exp.add_argument("--out", type=Path, help="output file (default: FOLDER/reference.csv or .json)")
    exp.add_argument("--axes", choices=("enu", "ned"), default="enu",
                     help="axes of the reference: enu (the mission's x, y, z as east, north, up; default) or ned")
    exp.add_argument("--origin", metavar="LAT,LON,ALT",
                     help="WGS-84 latitude, longitude (degrees) and height (m) of the mission's (0, 0, 0): adds "
                          "lat_deg, lon_deg, alt_m (default: the mission's export.origin)")
    exp.add_argument("--setpoints", action="store_true", help="also write FOLDER/setpoints.csv, a PX4 TrajectorySetpoint stream (NED)")
    exp.add_argument("--geojson", action="store_true",
                     help="also write FOLDER/mission.geojson: path flown, GPS regions, reference (needs an origin)")
    exp.add_argument("--force", action="store_true", help="replace an existing --out file outside a results folder "
                                                          "(never a link or a folder)")
    for name in FIGURE_COMMANDS:
        sub.choices[name].add_argument("--format", help="figure formats, comma-separated from png, pdf, svg (default png; png is always written)")
        sub.choices[name].add_argument("--dpi", type=int, help="resolution of the PNG figures (default 170)")
    init = sub.add_parser("init", help="write a commented mission file that runs as it is, to start from")
    init.add_argument("--template", choices=tuple(TEMPLATES), default="paper", help="the kind of mission (default paper)")
    init.add_argument("--out", type=Path, default=Path("mission.yaml"), help="the new file (default mission.yaml; never overwritten)")
    comp = sub.add_parser("completion", help="print a shell completion script: source <(designer completion bash)")
    comp.add_argument("shell", choices=SHELLS, help="the shell the script is for")
