#!/usr/bin/env bash
# The main job: builds the forestpilot command line (only that target; scripts/build.sh builds
# everything), then trains a controller with DAgger in the embedded simulator, evaluates it against
# the baselines and writes a report (runs/quick/report.md).
# Usage: scripts/demo.sh [extra options for `forestpilot reproduce`]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh --target forestpilot
exec build/apps/forestpilot reproduce --quick --out runs/quick "$@"
