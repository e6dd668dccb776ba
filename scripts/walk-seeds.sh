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
#   JOBS=5 scripts/walk-seeds.sh       the seeds side by side, one physics thread each (the same
#                                      results as one at a time: they do not depend on the threads;
#                                      on 2 cores the five end in about the time of five in a row)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(41 42 43 44 45)
options="--population 24 --generations 250 --episode 16"
gait=${GAIT:-walk}
runs=${OUT:-runs/walk-seeds}
jobs=${JOBS:-1}
[ "$jobs" -gt 1 ] && options="$options --workers 1"
results=()
mkdir -p "$runs"
evolve() {  # side by side, each run's progress goes to its .err
  local seed=$1 out=$runs/s$1 resume="" err=/dev/stderr
  [ -f "$out/checkpoint" ] && resume="--resume"
  [ "$jobs" -gt 1 ] && err=$out.err
  # shellcheck disable=SC2086
  .venv/bin/gaitgen evolve "$gait" --seed "$seed" $options --out "$out" $resume --json > "$out.json" 2> "$err"
}
for seed in "${seeds[@]}"; do
  if [ "$jobs" -gt 1 ]; then
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n; done
    evolve "$seed" &
  else
    evolve "$seed"
  fi
  results+=("$runs/s$seed/best.json")
done
wait
.venv/bin/python benchmarks/walk_engine.py "${results[@]}" --robustness --json > "$runs/figures.json"
cat "$runs/figures.json"
