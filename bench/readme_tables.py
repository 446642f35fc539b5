"""Patch the README's tables from the committed results (run after bench/regenerate_results.sh).

Rewrites, from results/<mission>/{summary,compare,validation}.json and compare.md:
- the Quick start's table of `designer run problems/paper.yaml` (the lines `designer run` prints);
- every comparison table that follows a `**<mission>**` heading or the paper's
  "`designer compare problems/paper.yaml` (3 seeds; ...)" line (the rows of that compare.md);
- the columns of the missions table that come from the results (cycles and mission times, least
  feasible v_max, heuristic, validation), keeping each row's description and any note after the
  certified margin.

Usage: python bench/readme_tables.py [--check]   (--check: exit 1 if the README would change)
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "results"


def _json(mission: str, name: str) -> dict:
    return json.loads((RESULTS / mission / f"{name}.json").read_text())


def _compare_rows(mission: str) -> list[str]:
    return [line for line in (RESULTS / mission / "compare.md").read_text().splitlines() if line.startswith("|")]


def _replace_table_after(lines: list[str], start: int, rows: list[str]) -> list[str]:
    """Replace the first Markdown table at or after line ``start`` by ``rows``."""
    i = start
    while not lines[i].startswith("|"):
        i += 1
    j = i
    while j < len(lines) and lines[j].startswith("|"):
        j += 1
    return lines[:i] + rows + lines[j:]


def _comparisons(lines: list[str]) -> list[str]:
    for mission in sorted(p.name for p in RESULTS.iterdir() if (p / "compare.md").exists()):
        markers = [f"**{mission}**"]
        if mission == "paper":
            markers.append("`designer compare problems/paper.yaml` (3 seeds; `results/paper/compare.md`):")
        for k, line in enumerate(lines):
            if line.strip() in markers:
                lines = _replace_table_after(lines, k + 1, _compare_rows(mission))
    return lines


def _design(entry: dict) -> str:
    return f"{entry['cycles']}, {entry['mission_time']:.3f} s" if "cycles" in entry else "—"


def _mission_row(row: str) -> str:
    cells = [c.strip() for c in row.strip().strip("|").split("|")]
    mission = cells[0].strip("`")
    if not (RESULTS / mission / "compare.json").exists():
        return row
    s, c, val = _json(mission, "summary"), _json(mission, "compare"), _json(mission, "validation")
    least = f"{c['optimised']['min_feasible_v_max']:.3f} / {c['optimised_paper_bound']['min_feasible_v_max']:.3f} (≤ {c['max_cycles']})"
    runs = sum(case["runs"] for case in val["cases"].values())
    passed = sum(case["passed"] for case in val["cases"].values())
    worst = max(case["max_V_ratio"]["max"] for case in val["cases"].values())
    note = re.sub(r"^.*?certified margin [^)]*\)", "", cells[6])
    validated = f"{passed}/{runs} passed (worst V/V_u {worst:.3f}, certified margin {val['certified_margin']:.3g}){note}"
    cells[2:7] = [_design(s["design"]), _design(c["optimised_paper_bound"]), least, _design(c["heuristic"]), validated]
    return "| " + " | ".join(cells) + " |"


def _missions_table(lines: list[str]) -> list[str]:
    for k, line in enumerate(lines):
        if line.startswith("| mission | what it models | optimised (certified, sharp bound)"):
            j = k + 2
            while j < len(lines) and lines[j].startswith("| `"):
                lines[j] = _mission_row(lines[j])
                j += 1
            break
    return lines


def _quick_start(lines: list[str]) -> list[str]:
    s = _json("paper", "summary")
    d, v, mp = s["design"], s["validation"], s["map"]
    k = next(i for i, line in enumerate(lines) if line.startswith("  mission     paper (problems/paper.yaml)"))
    models = ", ".join(f"{name} {mp[name]['nrmse']:.3f}/{mp[name]['nrmse_band']:.3f}" for name in mp if isinstance(mp[name], dict))
    for i in range(k, k + 8):
        if lines[i].startswith("  design "):
            lines[i] = (f"  design      {d['kind']}, {d['cycles']} cycles, mission time {d['mission_time']:.3f} s, "
                        f"peak speed {d['peak_speed']:.3f} m/s")
        elif lines[i].startswith("  simulation "):
            lines[i] = (f"  simulation  max V/V_u {v['max_V_ratio']:.3f}, {v['dwell_violations']} dwell violations, "
                        f"{v['gps_flickers']} GPS flickers")
        elif lines[i].startswith("  map "):
            lines[i] = f"  map         {mp['measurements']} samples; nRMSE grid/band: {models}"
        elif lines[i].startswith("  validation "):
            lines[i] = "  validation  PASSED" if v["passed"] else "  validation  FAILED"
    return lines


def main(argv: list[str]) -> int:
    text = README.read_text(encoding="utf-8")
    lines = _quick_start(_missions_table(_comparisons(text.splitlines())))
    new = "\n".join(lines) + "\n"
    if "--check" in argv:
        return int(new != text)
    README.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
