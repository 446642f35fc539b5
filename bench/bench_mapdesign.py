"""Time ``design.objective: map`` (designer.planning.mapdesign) on the lawn mower missions; prints, never asserts.

Two missions: problems/lawnmower_field.yaml with a ``map.prior`` (length scale 0.8 m, the wet
patches' width; signal variance 2; noise variance sensor.sigma²) and a time budget of ``--factor``
(1.5) × its time-optimal design's mission time (that design is made first, untimed), judged over its
own field.domain; and problems/lawnmower_map.yaml as written (the plot's bounding box as the domain,
budget 12.65 s). For each: the search's wall-clock time (the design stage of ``designer run``), the
candidates it evaluated, the variables it chose, and the predicted mean / max posterior std of the
chosen design against the time-optimal one's::

    python bench/bench_mapdesign.py [--factor 1.5] [--missions lawnmower_field lawnmower_map]
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

from designer.mission.model import load_mission, parse_mission
from designer.pipeline import assessed_design, designed
from designer.progress import quiet

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
PRIOR = {"length_scale": 0.8, "signal_variance": 2.0, "noise_variance": 0.0025}


def with_budget(name: str, factor: float):
    """The mission ``name`` of problems/; one without objective: map gets the prior and a budget of
    ``factor`` × its time-optimal mission time."""
    m = load_mission(PROBLEMS / f"{name}.yaml")
    if m.design.objective == "map":
        return m
    with quiet():
        fastest = assessed_design(m).design.mission_time
    data = copy.deepcopy(m.raw)
    data["design"].update(objective="map", map_objective={"time_budget": round(factor * fastest, 3)})
    data.setdefault("map", {})["prior"] = PRIOR
    return parse_mission(data, source=m.source, name=m.name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factor", type=float, default=1.5, help="the budget, × the time-optimal mission time")
    parser.add_argument("--missions", nargs="+", default=["lawnmower_field", "lawnmower_map"])
    args = parser.parse_args()
    for name in args.missions:
        m = with_budget(name, args.factor)
        start = time.perf_counter()
        with quiet():
            _, choice = designed(m)
        seconds = time.perf_counter() - start
        first, chosen, o = choice.time_optimal, choice.chosen, m.design.map_objective
        print(f"{name}: budget {o.time_budget:g} s, {o.measure} std over field.domain {m.field.domain}, "
              f"vary {', '.join(o.vary)}: {seconds:.1f} s, {len(choice.candidates)} candidates")
        for label, c in (("time-optimal", first), ("map objective", chosen)):
            print(f"  {label:13s} {c.point.describe()}: {c.cycles} cycles, {c.mission_time:.4g} s, "
                  f"std mean {c.mean_std:.4f} / max {c.max_std:.4f}")
        print(f"  change        mean {chosen.mean_std / first.mean_std - 1:+.1%}, max {chosen.max_std / first.max_std - 1:+.1%}")


if __name__ == "__main__":
    main()
