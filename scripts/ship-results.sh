#!/usr/bin/env bash
# Regenerate the evolved results shipped in src/gaitgen/gaits/results/ (what `gaitgen replay NAME`,
# `race NAME`, `transfer NAME`, `robustness NAME` and `deploy NAME` run without evolving first):
# one `gaitgen evolve GAIT --seed 21` (SEED_OF below: another) with the defaults per shipped gait (ROBOT:GAIT: on that robot, shipped as
# ROBOT-GAIT; the Booster T1's frontal is t1:frontal) (the walk engine's gait, `walk`, with
# the options of RUN_OPTIONS below: a population of 24, 250 generations of 16 s episodes). Same seed and the versions of
# constraints.txt, same best.json, so the files are reproduced exactly; a killed run continues where it
# stopped. A result ships only if it also walks 300 s and survives 20 perturbed starts
# (`gaitgen replay --seconds 300`, `gaitgen replay --trials 20`); the checks are written beside the run.
#   scripts/ship-results.sh                 every shipped gait
#   scripts/ship-results.sh frontal ...     only these (t1:frontal: the T1's)
#   scripts/ship-results.sh --test-walk     the tests' walk, tests/data/frontal-walk.json
#                                           (`gaitgen evolve frontal` with every default, seed 0)
set -euo pipefail
cd "$(dirname "$0")/.."
seed=${SEED:-21}
gaits=("$@")
[ ${#gaits[@]} -gt 0 ] || gaits=(frontal lateral-left lateral-right turn-left turn-right frontal-feedback frontal-robust frontal-sprint walk t1:frontal)
declare -A RUN_OPTIONS=([walk]="--population 24 --generations 250 --episode 16")
# seed 21 evolves no walk on the T1 (it shuffles 0.15 m in 30 s and falls: not shipped); the T1's is seed 1.
# The walk engine's seed 21 turns in place at 0.3 rad/s for 1.0 and hardly walks backward; seed 42 of the same
# gait meets the same figures and turns at 0.6 (docs/results.md, "The walk engine"): it ships, seed 21 joins
# the seeds no test uses
declare -A SEED_OF=([t1:frontal]=1 [walk]=42)

evolve() {  # evolve [ROBOT:]GAIT SEED OUT: a fresh run, or the rest of a killed one
  local options=${RUN_OPTIONS[$1]:-}
  local gait=$1
  if [[ $gait == *:* ]]; then options="$options --robot ${gait%%:*}"; gait=${gait#*:}; fi
  set -- "$gait" "$2" "$3"
  if [ -f "$3/checkpoint" ] && ! cmp -s "$3/gait.toml" "src/gaitgen/gaits/$1.toml"; then
    # a resume evolves the run's own copy of the gait: an edited gait file starts the run again
    echo "ship-results: src/gaitgen/gaits/$1.toml changed since $3 was started: starting it again" >&2
    rm -rf "$3"
  fi
  if [ -f "$3/checkpoint" ]; then
    # shellcheck disable=SC2086
    .venv/bin/gaitgen evolve "$1" --seed "$2" $options --out "$3" --resume
  else
    # shellcheck disable=SC2086
    .venv/bin/gaitgen evolve "$1" --seed "$2" $options --out "$3"
  fi
}

check() {  # check OUT: 300 s without a fall and 20 of 20 perturbed starts, or stop
  .venv/bin/gaitgen replay "$1/best.json" --seconds 300 --json > "$1/replay-300s.json"
  .venv/bin/gaitgen replay "$1/best.json" --trials 20 --json > "$1/trials-20.json"
  .venv/bin/python - "$1" <<'PY'
import json, sys
out = sys.argv[1]
long, trials = (json.load(open(f"{out}/{name}")) for name in ("replay-300s.json", "trials-20.json"))
if long["fell"] or trials["survived"] != trials["trials"]:
    sys.exit(f"ship-results: {out}/best.json is not shipped: fell in 300 s: {long['fell']}, "
             f"perturbed starts survived {trials['survived']} of {trials['trials']}")
PY
}

if [ "${gaits[0]}" = "--test-walk" ]; then
  out=runs/ship/test-walk-s0
  evolve frontal 0 "$out"
  check "$out"
  cp "$out/best.json" tests/data/frontal-walk.json
  exit 0
fi
for gait in "${gaits[@]}"; do
  name=${gait/:/-}  # t1:frontal (the Booster T1's frontal) ships as t1-frontal
  run_seed=${SEED_OF[$gait]:-$seed}
  out=runs/ship/$name-s$run_seed
  evolve "$gait" "$run_seed" "$out"
  check "$out"
  cp "$out/best.json" "src/gaitgen/gaits/results/$name.json"
done
