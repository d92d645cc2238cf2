#!/usr/bin/env bash
# The QR keypoint benchmarks of README "Results" (issue #12), one at a time, resumable: a run whose
# last budget is already in benchmarks/results/qr_keypoint.jsonl is skipped.  Run it alone.
#   bash benchmarks/qr_keypoint.sh [LABEL ...]      # no labels: every run below, in this order
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results/qr_keypoint.jsonl
runs=(
  # label | pipeline | budgets (minutes) | overrides (2 evaluation repeats at each budget)
  "kp-nav-s0|pipelines/qr_nav.yaml|5 10 20|eval.repeats=2"
  "kp-pnp-s0|pipelines/qr_pnp.yaml|5 10 20 30|eval.repeats=2"
  "kp-nav-s1|pipelines/qr_nav.yaml|5 10|seed=1 eval.repeats=2"
  "kp-nav-s2|pipelines/qr_nav.yaml|5 10|seed=2 eval.repeats=2"
  "kp-pnp-s1|pipelines/qr_pnp.yaml|30|seed=1 eval.repeats=2"
  "kp-pnp-s2|pipelines/qr_pnp.yaml|30|seed=2 eval.repeats=2"
)
done_already() {  # label, last budget: is that budget recorded?
  python - "$out" "$1" "$2" <<'PY'
import json, sys
path, label, last = sys.argv[1], sys.argv[2], float(sys.argv[3])
try:
    lines = [json.loads(x) for x in open(path)]
except FileNotFoundError:
    lines = []
sys.exit(0 if any(r["label"] == label and r["train_minutes"] >= last for r in lines) else 1)
PY
}
for run in "${runs[@]}"; do
  IFS='|' read -r label pipeline budgets overrides <<<"$run"
  if [ $# -gt 0 ] && [[ " $* " != *" $label "* ]]; then continue; fi
  last="${budgets##* }"
  if done_already "$label" "$last"; then echo "skip $label (recorded)"; continue; fi
  sets=()
  for o in $overrides; do sets+=(--set "$o"); done
  # shellcheck disable=SC2086
  python benchmarks/train_eval.py "$pipeline" --minutes $budgets "${sets[@]}" --label "$label" --out "$out"
done
