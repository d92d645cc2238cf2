#!/usr/bin/env bash
# QR learning curves with keypoint networks, one run at a time, resumable.  Each run trains for
# its last budget in minutes (`secli train`, every checkpoint kept) into OUT/runs/LABEL, then the
# last checkpoint within each budget is scored into OUT/qr_keypoint.jsonl (benchmark records,
# benchmarks/checkpoint_curve.py).  Earlier figures: benchmarks/results/archive/qr_keypoint.jsonl.
#
#   bash benchmarks/probes/qr_keypoint.sh OUT [LABEL ...]   # no labels: every run below
set -euo pipefail
if [ $# -lt 1 ] || [ "$1" = "--help" ] || [ "$1" = "-h" ]; then
  sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
out="$(realpath -m "$1")"; shift
cd "$(dirname "$0")/../.."
runs=(
  # label | pipeline | budgets (minutes) | overrides (2 evaluation repeats at each budget)
  "kp-nav-s0|pipelines/qr_nav.yaml|5 10 20|eval.repeats=2"
  "kp-pnp-s0|pipelines/qr_pnp.yaml|5 10 20 30|eval.repeats=2"
  "kp-nav-s1|pipelines/qr_nav.yaml|5 10|seed=1 eval.repeats=2"
  "kp-nav-s2|pipelines/qr_nav.yaml|5 10|seed=2 eval.repeats=2"
  "kp-pnp-s1|pipelines/qr_pnp.yaml|30|seed=1 eval.repeats=2"
  "kp-pnp-s2|pipelines/qr_pnp.yaml|30|seed=2 eval.repeats=2"
)
for run in "${runs[@]}"; do
  IFS='|' read -r label pipeline budgets overrides <<<"$run"
  if [ $# -gt 0 ] && [[ " $* " != *" $label "* ]]; then continue; fi
  last="${budgets##* }"
  sets=(--set "train.minutes=$last" --set train.updates=100000000 --set train.keep=1000
        --set train.checkpoint_every=100)
  for o in $overrides; do sets+=(--set "$o"); done
  dir="$out/runs/$label"
  resume=(); [ -d "$dir/checkpoints" ] && resume=(--resume)
  secli train "$pipeline" "${sets[@]}" --run-dir "$dir" "${resume[@]}"
  # shellcheck disable=SC2086
  python benchmarks/checkpoint_curve.py "$dir" --name "$label" --out "$out/qr_keypoint.jsonl" \
    --minutes $budgets
done
