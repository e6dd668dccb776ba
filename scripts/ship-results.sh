#!/usr/bin/env bash
# Regenerate the evolved results shipped in src/gaitgen/gaits/results/ (what `gaitgen replay NAME`,
# `race NAME`, `transfer NAME`, `robustness NAME` and `deploy NAME` run without evolving first):
# one `gaitgen evolve GAIT --seed 21` with the defaults per shipped gait. Same seed, same best.json,
# so the files are reproduced exactly; a killed run continues where it stopped.
#   scripts/ship-results.sh                 every shipped gait
#   scripts/ship-results.sh frontal ...     only these
set -euo pipefail
cd "$(dirname "$0")/.."
seed=${SEED:-21}
gaits=("$@")
[ ${#gaits[@]} -gt 0 ] || gaits=(frontal lateral-left lateral-right turn-left turn-right frontal-feedback frontal-robust frontal-sprint)
for gait in "${gaits[@]}"; do
  out=runs/ship/$gait-s$seed
  if [ -f "$out/checkpoint" ]; then
    .venv/bin/gaitgen evolve --out "$out" --resume
  else
    .venv/bin/gaitgen evolve "$gait" --seed "$seed" --out "$out"
  fi
  cp "$out/best.json" "src/gaitgen/gaits/results/$gait.json"
done
