"""What a checked change of a mission costs: ``Mission.replace`` (the whole file read again) beside
the heuristic design it precedes in the weights search; prints, never asserts.

    python bench/bench_mission.py [MISSION.yaml ...] [--repeat N]

Default: every file of problems/. ``designer.campaign.weights.best_weights`` pays one replace per weight of
the simplex grid (171 at the default step 0.05), so the ratio is its overhead over the designs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from designer.mission.model import load_mission
from designer.planning.heuristic import heuristic_design


def _best(repeat: int, call) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    problems = sorted((Path(__file__).resolve().parents[1] / "problems").glob("*.yaml"))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("missions", nargs="*", default=[str(p) for p in problems])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    print(f"{'mission':<28} {'load ms':>9} {'replace ms':>11} {'heuristic ms':>13} {'replace/heuristic':>18}")
    ratios = []
    for path in args.missions:
        m = load_mission(path)
        load = _best(args.repeat, lambda: load_mission(path))
        change = _best(args.repeat, lambda: m.replace("design.weights", [0.3, 0.4, 0.3]))
        design = _best(args.repeat, lambda: heuristic_design(m))
        ratios.append(change / design)
        print(f"{Path(path).stem:<28} {load * 1e3:9.2f} {change * 1e3:11.2f} {design * 1e3:13.2f} {change / design:18.3f}")
    print(f"median replace/heuristic: {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
