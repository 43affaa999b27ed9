#!/usr/bin/env bash
# The measurements that take minutes by nature, at the full scale the README and the docs quote.
# The test command (scripts/test.sh) runs each in a short form; this runs them whole, in the
# Release build, and writes what they print to OUT/NAME.log (default OUT: runs/measure):
#   emulators  a policy trained in park flies a 200 m park test line through the Tello, the
#              AR.Drone 2.0 and the PX4 emulators, in real time, against the simulator directly
#              (docs/drones.md)
#   dagger     DAgger against behaviour cloning with the same labelled frames, over six seeds
#   browser    a scripted person relabels a 60 s flight at 1/3 speed in headless Chromium, and three
#              policies trained on its labels fly (docs/teaching.md; also writes OUT/browser.json)
#   cnn        the CNN learner at the paper's budget in dense (3 iterations of 400 m, seed 1), then
#              its largest train stage again alone (iteration 3's: every labelled frame of the
#              three iterations) under /usr/bin/time -v: wall time and peak memory on 2 threads,
#              and the same file byte for byte (docs/learners.md)
# Run it alone on the machine: the emulators and the browser keep real time.
# Usage: scripts/measure.sh [--out DIR] [NAME...]     (default: every NAME, in this order)
set -euo pipefail
cd "$(dirname "$0")/.."
out=runs/measure
names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    emulators|dagger|browser|cnn) names+=("$1"); shift ;;
    *) echo "usage: scripts/measure.sh [--out DIR] [emulators|dagger|browser|cnn]..." >&2; exit 2 ;;
  esac
done
[ ${#names[@]} -gt 0 ] || names=(emulators dagger browser cnn)
scripts/build.sh --target forestpilot --target field_tests --target dagger_tests
mkdir -p "$out"
export FORESTPILOT_TEST_SCALE=full
for name in "${names[@]}"; do
  echo "== $name ($out/$name.log)"
  start=$(date +%s)
  case "$name" in
    emulators) build/tests/field/field_tests --gtest_filter='EmulatorEquivalence.*' ;;
    dagger) build/tests/dagger/dagger_tests --gtest_filter='Dagger.BeatsBehaviourCloning*' ;;
    browser) /usr/bin/python3 tests/studio/browser/scripted_person.py --forestpilot build/apps/forestpilot \
               --mode full --work build/measure-browser --json "$out/browser.json" ;;
    cnn) run="$out/cnn-dagger"; rm -rf "$run" "$out/cnn-train"; mkdir -p "$out/cnn-train"
         build/apps/forestpilot dagger --world dense --seed 1 --learner cnn --out "$run"
         /usr/bin/time -v build/apps/forestpilot train --learner cnn --out "$out/cnn-train/policy-3.pt" \
           --data "$run/iteration-1.db" "$run/iteration-2.db" "$run/iteration-3.db" 2>&1 |
           grep -E "trained|cnn:|Elapsed \(wall|Maximum resident"
         cmp "$run/policy-3.pt" "$out/cnn-train/policy-3.pt" && echo "the same policy-3.pt, byte for byte" ;;
  esac 2>&1 | tee "$out/$name.log"
  echo "   $name: $(( $(date +%s) - start )) s"
done
