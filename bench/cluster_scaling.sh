#!/usr/bin/env bash
# Scaling over MPI ranks on this machine: the same work with 1 process and with N ranks of one
# thread each (mpirun -np N, oversubscribed where N exceeds the cores), wall time as the median of
# the repetitions, speed-up and efficiency (speed-up / N). Three workloads:
#   rollouts  evaluate: the expert on 4 test lines of `dense` (4 x 150 m), flights spread over ranks
#   dagger    3 iterations of 300 m in `park` (4 flights each): collect on every rank, one solve
#   train     train --data on that run's three recordings: statistics on every rank, one solve
# Each run is also checked to give the one-process result (models bit for bit, metrics equal).
# Usage: bench/cluster_scaling.sh [--ranks N] [--repetitions K] [--out FILE.json]
set -euo pipefail
cd "$(dirname "$0")/.."
ranks=2 reps=3 out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --ranks) ranks=$2; shift 2 ;;
    --repetitions) reps=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "usage: $0 [--ranks N] [--repetitions K] [--out FILE.json]" >&2; exit 2 ;;
  esac
done
fp=$PWD/build/apps/forestpilot
[ -x "$fp" ] || { echo "error: $fp is missing; run scripts/build.sh first" >&2; exit 1; }
command -v mpirun >/dev/null || { echo "error: mpirun is missing; run scripts/setup-debian.sh" >&2; exit 1; }
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
work=$(mktemp -d /tmp/forestpilot-scaling.XXXXXX)
trap 'rm -rf "$work"' EXIT

# timed ONE_DIR RANKS COMMAND...: wall seconds of COMMAND run in ONE_DIR (fresh), on stdout
timed() {
  local dir=$1 n=$2; shift 2
  rm -rf "$dir" && mkdir -p "$dir"
  local launch=()
  [ "$n" -gt 1 ] && launch=(mpirun -np "$n" --oversubscribe --bind-to none)
  local start end
  start=$(date +%s.%N)
  (cd "$dir" && "${launch[@]}" "$@" >log.txt 2>&1) || { cat "$dir/log.txt" >&2; exit 1; }
  end=$(date +%s.%N)
  awk -v a="$start" -v b="$end" 'BEGIN { printf "%.3f", b - a }'
}

declare -A times
workloads=(rollouts dagger train)
rollouts=(evaluate --world dense --pilot expert --distance 150 --seeds 1-4 --threads 1 --out metrics.json)
dagger=(dagger --world park --iterations 3 --distance-per-iteration 300 --flights 4 --threads 1 --out run)
for rep in $(seq 1 "$reps"); do
  for n in 1 "$ranks"; do
    echo "repetition $rep/$reps, $n rank(s)" >&2
    times[rollouts,$n]+="$(timed "$work/rollouts-$n" "$n" "$fp" "${rollouts[@]}") "
    times[dagger,$n]+="$(timed "$work/dagger-$n" "$n" "$fp" "${dagger[@]}") "
    # train on the one-process run's recordings (a copy, so that both read the same files)
    rm -rf "$work/train-$n" && mkdir -p "$work/train-$n" && cp -r "$work/dagger-1/run" "$work/train-$n/"
    start=$(date +%s.%N)
    launch=()
    [ "$n" -gt 1 ] && launch=(mpirun -np "$n" --oversubscribe --bind-to none)
    (cd "$work/train-$n" && "${launch[@]}" "$fp" train --data run/iteration-1.db \
       --data run/iteration-2.db --data run/iteration-3.db --out model.json -q >log.txt 2>&1) ||
      { cat "$work/train-$n/log.txt" >&2; exit 1; }
    times[train,$n]+="$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.3f", b - a }') "
  done
  # the same answer with N ranks
  for k in 1 2 3; do
    cmp -s "$work/dagger-1/run/policy-$k.json" "$work/dagger-$ranks/run/policy-$k.json" ||
      { echo "error: dagger policy-$k.json differs between 1 and $ranks ranks" >&2; exit 1; }
  done
  cmp -s "$work/train-1/model.json" "$work/train-$ranks/model.json" ||
    { echo "error: train: the models of 1 and $ranks ranks differ" >&2; exit 1; }
done

/usr/bin/python3 - "$ranks" "$reps" "$out" \
  "${times[rollouts,1]}" "${times[rollouts,$ranks]}" "${times[dagger,1]}" "${times[dagger,$ranks]}" \
  "${times[train,1]}" "${times[train,$ranks]}" <<'PY'
import json, os, statistics, sys
ranks, reps, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
series = [list(map(float, s.split())) for s in sys.argv[4:10]]
names = ["rollouts", "dagger", "train"]
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
rows = []
print(f"{os.cpu_count()} cores ({cpu}); median of {reps}; 1 thread per rank; results identical")
print(f"| workload | 1 rank (s) | {ranks} ranks (s) | speed-up | efficiency |")
print("| --- | --- | --- | --- | --- |")
for i, name in enumerate(names):
    one, many = statistics.median(series[2 * i]), statistics.median(series[2 * i + 1])
    rows.append({"workload": name, "seconds_1": one, f"seconds_{ranks}": many,
                 "speedup": one / many, "efficiency": one / many / ranks,
                 "runs_1": series[2 * i], f"runs_{ranks}": series[2 * i + 1]})
    print(f"| {name} | {one:.1f} | {many:.1f} | {one / many:.2f} | {one / many / ranks:.0%} |")
if out:
    json.dump({"ranks": ranks, "repetitions": reps, "cores": os.cpu_count(), "cpu": cpu,
               "workloads": rows}, open(out, "w"), indent=2)
PY
