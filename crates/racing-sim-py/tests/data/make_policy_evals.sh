#!/usr/bin/env bash
# Regenerates the policy evaluations that tests/test_policy.py reproduces through
# lidar_racing.Policy: `dreamer eval --action mean` and `model-free eval` on two shipped policies,
# as JSON (run from anywhere; builds the two binaries in release).
set -euo pipefail
root="$(cd "$(dirname "$0")/../../../.." && pwd)"
out="$(cd "$(dirname "$0")" && pwd)"
cd "$root"
cargo build --quiet --release -p dreamer-agent --bin dreamer -p model-free --bin model-free
target/release/dreamer eval --checkpoint experiments/results/dreamer/proposed-columbia-s0/policy \
    --track columbia --action mean --episodes 2 --json >"$out/dreamer_eval_mean.json"
target/release/model-free eval --checkpoint experiments/results/model-free/ppo-austria-s0/policy \
    --track austria --episodes 2 --json >"$out/model_free_eval.json"
