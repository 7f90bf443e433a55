#!/usr/bin/env bash
# Train the three shipped upper-layer policies (GRDF, GRDF-GT, RRL) and copy them into the
# package (grdf/rl/policies/<method>.npz + .json). Fixed seeds; the traffic is a documented
# mix: half the envs in Case 1 (cut-in), half in Case 2 (hard-brake). Rerunning the script
# resumes every run from its last checkpoint (runs/policies/<method>/checkpoint.pkl).
#
#   bash scripts/train_policies.sh [STEPS] [WORKERS]
#
# STEPS defaults to the budget the shipped policies were trained with (README, "Shipped
# policies"); the paper's is 1e6. The three runs go one after another, each on WORKERS
# processes (default 2), or side by side with PARALLEL=1 (one process each).
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS="${1:-61440}"
WORKERS="${2:-2}"
OUT="${OUT:-runs/policies}"
mkdir -p "$OUT"
run() {
  local method="$1" workers="$2"
  grdf train --method "$method" --scenario cut-in,hard-brake --steps "$STEPS" --envs 8 \
    --workers "$workers" --seed 0 --eval-every 20480 --eval-episodes 5 \
    --checkpoint-every 10240 --out "$OUT/$method" --quiet
}
# Copy into the package only when every run has finished: a run exporting while another's
# files were already copied would record a modified tree (git_dirty) in its JSON.
ship() {
  local method="$1"
  mkdir -p grdf/rl/policies
  cp "$OUT/$method/policy.npz" "grdf/rl/policies/$method.npz"
  cp "$OUT/$method/policy.json" "grdf/rl/policies/$method.json"
  cp "$OUT/$method/learning_curve.png" "docs/figures/learning_curve_$method.png"
}
METHODS=(grdf grdf-gt rrl)
if [[ "${PARALLEL:-0}" == "1" ]]; then
  pids=()
  for m in "${METHODS[@]}"; do run "$m" 1 > "$OUT.$m.log" 2>&1 & pids+=($!); done
  for p in "${pids[@]}"; do wait "$p"; done  # set -e: a failed run stops the script here
else
  for m in "${METHODS[@]}"; do run "$m" "$WORKERS"; done
fi
for m in "${METHODS[@]}"; do ship "$m"; done
