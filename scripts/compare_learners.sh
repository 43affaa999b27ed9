#!/usr/bin/env bash
# A learner trained by DAgger in dense and flown in dense and in the three forests that no training
# flight saw (docs/learners.md#the-cnn-learner). For each DAgger seed S: `dagger --world dense --seed S`
# with the learner and the budget; then the policy DAgger returns flies, without takeover, 20
# unseen lines of 100 m (lines S+10 to S+29 of world seed S; --lines N: S+10 to S+N+9) in dense and
# in each of worlds/unseen-*.yaml; last, each forest's distance per failure pooled over the seeds.
# With --forest park: `dagger --world park --seed S`, flown on the same 20 lines for every seed in
# park and in park-test (lines 11 to 30 of world seed 1; --lines N: 11 to N+10); last, both pooled.
#
# Usage: scripts/compare_learners.sh [--learner ridge|boosted|cnn] [--forest dense|park]
#                                    [--budget paper|larger] [--iterations N] [--threads N]
#                                    [--options JSON] [--lines N] [--select RULE] [--out DIR] SEED...
#   --budget paper   3 iterations of 400 m in 4 flights, the default expert (the paper's protocol;
#                    in park 333.3 m, the paper's 1 km of training flights there)
#   --budget larger  4 iterations of 800 m in 4 flights, the expert on the current view only
#                    (--expert-memory 0: what it knows is what the frame shows)
#   --iterations     DAgger iterations instead of the budget's 3 or 4, each of the budget's distance
#   --threads        rollouts in parallel and the CNN's torch threads (default 1: the CNN's file
#                    depends on its thread count, and the docs' numbers were made with 1)
#   --options        more of the learner's options (--learner-options), a JSON object, e.g.
#                    '{"mirror_average": true}'; give such a run its own --out
#   --lines          unseen lines of 100 m per forest and seed (default 20: 2 km)
#   --select         the policy DAgger returns: imitation (default) or last (dagger --select)
# Writes OUT/LEARNER-BUDGET-S/ (the DAgger run) and OUT/LEARNER-BUDGET-S.WORLD.json (each test);
# prints one line per test and the pooled lines. Default OUT: runs/compare (runs/compare-park with
# --forest park).
set -euo pipefail
cd "$(dirname "$0")/.."
learner=cnn forest=dense budget=paper iterations="" threads=1 options='{}' lines=20 select=imitation
out="" seeds=()
usage() {
  echo "usage: scripts/compare_learners.sh [--learner ridge|boosted|cnn] [--forest dense|park]" \
    "[--budget paper|larger] [--iterations N] [--threads N] [--options JSON] [--lines N]" \
    "[--select RULE] [--out DIR] SEED..." >&2
  exit 2
}
while [ $# -gt 0 ]; do
  case "$1" in
    --learner) learner="${2:-}"; shift 2 ;;
    --forest) forest="${2:-}"; shift 2 ;;
    --budget) budget="${2:-}"; shift 2 ;;
    --iterations) iterations="${2:-}"; shift 2 ;;
    --threads) threads="${2:-}"; shift 2 ;;
    --options) options="${2:-}"; shift 2 ;;
    --lines) lines="${2:-}"; shift 2 ;;
    --select) select="${2:-}"; shift 2 ;;
    --out) out="${2:-}"; shift 2 ;;
    [0-9]*) seeds+=("$1"); shift ;;
    *) usage ;;
  esac
done
[ ${#seeds[@]} -gt 0 ] || usage
[[ "$lines" =~ ^[1-9][0-9]*$ ]] || { echo "compare_learners.sh: --lines must be a whole number >= 1, not '$lines'" >&2; exit 2; }
[ -z "$iterations" ] || [[ "$iterations" =~ ^[1-9][0-9]*$ ]] ||
  { echo "compare_learners.sh: --iterations must be a whole number >= 1, not '$iterations'" >&2; exit 2; }
# the learner's options: its defaults here, then --options over them
merged() {
  python3 -c 'import json, sys; d = json.loads(sys.argv[1]); d.update(json.loads(sys.argv[2])); print(json.dumps(d))' \
    "$1" "$options" 2> /dev/null ||
    { echo "compare_learners.sh: --options is not a JSON object: $options" >&2; exit 2; }
}
case "$learner" in
  ridge) train=(--frames none)
    [ "$options" = '{}' ] || train+=(--learner-options "$options") ;;
  boosted) train=(--frames none --learner boosted --learner-options "$(merged '{"max_bin": 64}')") ;;
  cnn) train=(--learner cnn --learner-options "$(merged "{\"threads\": $threads}")") ;;
  *) echo "compare_learners.sh: unknown learner '$learner' (ridge, boosted or cnn)" >&2; exit 2 ;;
esac
# the training forest, the test worlds, and the paper's distance per iteration there
case "$forest" in
  dense) worlds=(dense worlds/unseen-birches.yaml worlds/unseen-old-growth.yaml
                 worlds/unseen-noisy-camera.yaml)
    paper_m=400 out=${out:-runs/compare} ;;
  park) worlds=(park park-test) paper_m=333.3333 out=${out:-runs/compare-park} ;;
  *) echo "compare_learners.sh: unknown forest '$forest' (dense or park)" >&2; exit 2 ;;
esac
case "$budget" in
  paper) train+=(--iterations "${iterations:-3}" --distance-per-iteration "$paper_m") ;;
  larger) train+=(--iterations "${iterations:-4}" --distance-per-iteration 800 --expert-memory 0) ;;
  *) echo "compare_learners.sh: unknown budget '$budget' (paper or larger)" >&2; exit 2 ;;
esac
test_lines() {  # SEED: --world-seed and --seeds of its test lines
  if [ "$forest" = park ]; then echo "1 11-$((lines + 10))"
  else echo "$1 $(($1 + 10))-$(($1 + lines + 9))"; fi
}
scripts/build.sh --target forestpilot
F=build/apps/forestpilot
mkdir -p "$out"
for seed in "${seeds[@]}"; do
  run="$out/$learner-$budget-$seed"
  rm -rf "$run"
  $F dagger --world "$forest" --seed "$seed" --threads "$threads" "${train[@]}" --select "$select" \
    --out "$run" 2>&1 |
    tee "$run.dagger.log" | grep -E "iteration [0-9]+/[0-9]+:|^best policy"
  policy=$(sed -n 's/^best policy: [^ ]* (\(.*\)), [0-9]* labelled frames.*/\1/p' "$run.dagger.log")
  [ -n "$policy" ] || { echo "compare_learners.sh: no best policy in $run.dagger.log" >&2; exit 1; }
  read -r world_seed line_seeds <<< "$(test_lines "$seed")"
  for world in "${worlds[@]}"; do
    tag=$(basename "$world" .yaml)
    $F evaluate --world "$world" --world-seed "$world_seed" --policy "$policy" \
      --seeds "$line_seeds" --distance 100 --threads "$threads" \
      --out "$run.$tag.json" > "$run.$tag.log" 2>&1
    echo "$learner $budget seed $seed $tag: $(grep -A1 '^pilot' "$run.$tag.log" | tail -1)"
  done
done
for world in "${worlds[@]}"; do
  tag=$(basename "$world" .yaml)
  files=()
  for seed in "${seeds[@]}"; do files+=("$out/$learner-$budget-$seed.$tag.json"); done
  echo "$learner $budget, seeds ${seeds[*]}, $tag: $(scripts/pool_evaluations.py "${files[@]}")"
done
if [ "$forest" = park ]; then  # the issue's park target counts both test worlds
  files=()
  for seed in "${seeds[@]}"; do files+=("$out/$learner-$budget-$seed".park{,-test}.json); done
  echo "$learner $budget, seeds ${seeds[*]}, park and park-test: $(scripts/pool_evaluations.py "${files[@]}")"
fi
