"""Time each stage of `designer run` on a mission (default problems/paper.yaml); prints, never asserts.

    python bench/bench_pipeline.py [MISSION.yaml] [--design heuristic|optimised] [--repeat N]

Target (issue 2): the whole run, figures included, under 20 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from designer.mission.model import load_mission
from designer.mission.settings import DESIGN_KINDS
from designer.pipeline import run_mission
from designer.report.files import write_results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mission", nargs="?", default=str(Path(__file__).resolve().parents[1] / "problems" / "paper.yaml"))
    parser.add_argument("--design", choices=DESIGN_KINDS)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    rows: dict[str, list[float]] = {}
    for _ in range(args.repeat):
        start = time.perf_counter()
        mission = load_mission(args.mission)
        loaded = time.perf_counter()
        result = run_mission(mission, args.design)
        with tempfile.TemporaryDirectory() as tmp:
            _, written = write_results(result, Path(tmp) / mission.name)
        total = time.perf_counter() - start
        for stage, seconds in {"load": loaded - start, **written["timing"], "total": total}.items():
            rows.setdefault(stage, []).append(seconds)

    print(f"{args.mission}: design {result.design.kind}, {result.design.cycles} cycles, "
          f"{result.run.t.size - 1} simulation steps, {args.repeat} repeats")
    print(f"{'stage':<16}{'median s':>10}{'min s':>10}")
    for stage, values in rows.items():
        print(f"{stage:<16}{statistics.median(values):>10.3f}{min(values):>10.3f}")
    print(f"target: total < 20 s  ->  {'met' if statistics.median(rows['total']) < 20 else 'NOT met'}")


if __name__ == "__main__":
    main()
