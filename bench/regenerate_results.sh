#!/usr/bin/env bash
# Regenerate results/<mission>/ for every mission of problems/ (except too_slow.yaml, which is
# refused by design) with the settings the committed results were made with:
#   designer run; designer validate (1000 seeds with falsification for the paper, 20 for the
#   105-cycle perimeter loop, 200 elsewhere, the lagged paper's included: its 1000 seeds and
#   falsification take some 20 minutes); designer compare on seeds 0-2 (--max-cycles as below);
#   designer map --seeds 20 (not for the perimeter loop).
# Usage: bash bench/regenerate_results.sh [MISSION ...]   (default: all), from the repository root.
set -euo pipefail
cd "$(dirname "$0")/.."
missions=("$@")
if [ ${#missions[@]} -eq 0 ]; then
  missions=(paper lawnmower_field lawnmower_map lawnmower_survey pipeline_inspection urban_canyon underwater_thermal current_drift perimeter_loop paper_lagged)
fi
for m in "${missions[@]}"; do
  out="results/$m"
  case "$m" in
    paper) seeds=1000; falsify=(--falsify); cycles=100 ;;
    perimeter_loop) seeds=20; falsify=(); cycles=20 ;;
    paper_lagged) seeds=200; falsify=(); cycles=100 ;;
    lawnmower_field|lawnmower_map|pipeline_inspection) seeds=200; falsify=(); cycles=20 ;;
    *) seeds=200; falsify=(); cycles=5 ;;
  esac
  start=$(date +%s)
  python -m designer -q run "problems/$m.yaml" --out "$out" || [ $? -eq 1 ]
  python -m designer -q validate "problems/$m.yaml" --seeds "$seeds" "${falsify[@]}" --out "$out" || [ $? -eq 1 ]
  python -m designer -q compare "problems/$m.yaml" --seeds 3 --max-cycles "$cycles" --out "$out"
  if [ "$m" != perimeter_loop ]; then
    python -m designer -q map "problems/$m.yaml" --seeds 20 --out "$out"
  fi
  echo "$m: $(( $(date +%s) - start )) s"
done
