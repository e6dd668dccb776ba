#!/usr/bin/env bash
# The walk engine over seeds no test uses: `gaitgen evolve walk` with the shipped run's options
# (scripts/ship-results.sh: population 24, 250 generations of 16 s episodes) for each seed, then
# its figures (benchmarks/walk_engine.py: random joystick schedules, start and stop, goto; median
# and worst over the seeds). A killed run continues from its checkpoint.
#   scripts/walk-seeds.sh              seeds 41 42 43 44 45
#   scripts/walk-seeds.sh 41 42        only these
#   GAIT=benchmarks/walk-uniform.toml OUT=runs/walk-uniform scripts/walk-seeds.sh
#                                      the engine trained on uniform draws only (`[command] surface
#                                      = 0`, the walk shipped before the edges: docs/results.md)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(41 42 43 44 45)
options="--population 24 --generations 250 --episode 16"
gait=${GAIT:-walk}
runs=${OUT:-runs/walk-seeds}
results=()
mkdir -p "$runs"
for seed in "${seeds[@]}"; do
  out=$runs/s$seed
  if [ -f "$out/checkpoint" ]; then
    # shellcheck disable=SC2086
    .venv/bin/gaitgen evolve "$gait" --seed "$seed" $options --out "$out" --resume --json > "$out.json"
  else
    # shellcheck disable=SC2086
    .venv/bin/gaitgen evolve "$gait" --seed "$seed" $options --out "$out" --json > "$out.json"
  fi
  results+=("$out/best.json")
done
.venv/bin/python benchmarks/walk_engine.py "${results[@]}" --robustness --json > "$runs/figures.json"
cat "$runs/figures.json"
