#!/usr/bin/env bash
# Paper-scale Ant on one accelerator inside 8 minutes of wall clock, compile included.
#
#   bash benchmarks/device/ant.sh OUT_DIR [PIPELINE] [TRAIN_MINUTES]
#
# Defaults: pipelines/ant.yaml (|pi| = 1352, B = 128, Brax's spring backend, train.devices auto)
# and 4 minutes of training.  Writes into OUT_DIR (which must not exist): bench.json / bench.md
# (`secli bench`: the compile time and ms per update at the pipeline's size, against this
# device's matmul rate), run/ (the run directory), eval.json (`secli eval --json`: the held-out
# Ĩ reached) and times.txt (each stage's wall clock in seconds).  tests/test_benchmark_scripts.py
# runs it on pipelines/ant_smoke.yaml.
set -euo pipefail
out="${1:?usage: bash benchmarks/device/ant.sh OUT_DIR [PIPELINE] [TRAIN_MINUTES]}"
pipeline="${2:-pipelines/ant.yaml}"
minutes="${3:-4}"
if [[ -e "$out" ]]; then
  echo "ant.sh: error: $out exists; give a new folder" >&2
  exit 2
fi
mkdir -p "$out"
stage() {  # stage NAME COMMAND...: run it, append "NAME SECONDS" to times.txt
  local name="$1" start
  shift
  start=$(date +%s)
  "$@"
  echo "$name $(($(date +%s) - start))" >>"$out/times.txt"
}
evaluate() { secli eval "$out/run" --json >"$out/eval.json"; }
stage bench secli bench "$pipeline" --sizes 1 --repeats 3 --out "$out/bench.json" --out "$out/bench.md"
stage train secli train "$pipeline" --run-dir "$out/run" --set "train.minutes=$minutes"
stage eval evaluate
cat "$out/bench.md" "$out/times.txt" "$out/eval.json"
