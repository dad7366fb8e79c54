#!/usr/bin/env bash
# The world-model step side by side, alternating: nn bf16, nn f32, PyTorch f32, PyTorch bf16
# autocast, ROUNDS times each; prints each run's median step time and the medians of the ratios.
# Usage: crates/nn/tools/bench_vs_torch.sh [PYTHON (with torch)] [ROUNDS=3] [STEPS=8]
set -euo pipefail
cd "$(dirname "$0")/../../.."
PY=${1:-python3}
ROUNDS=${2:-3}
STEPS=${3:-8}
BENCH=crates/nn/tools/torch_world_model_step.py
cargo build --release -q -p nn --example world_model_step
EX=target/release/examples/world_model_step
ms() { grep '^RESULT' | awk '{print $5}'; }
declare -a NB NF TF TB
for r in $(seq "$ROUNDS"); do
  NB+=("$(NN_COMPUTE=bf16 $EX full "$STEPS" | ms)")
  NF+=("$(NN_COMPUTE=f32 $EX full "$STEPS" | ms)")
  TF+=("$("$PY" "$BENCH" full "$STEPS" | ms)")
  TB+=("$(BF16=1 "$PY" "$BENCH" full "$STEPS" | ms)")
  echo "round $r: nn-bf16 ${NB[-1]} ms, nn-f32 ${NF[-1]} ms, torch-f32 ${TF[-1]} ms, torch-bf16 ${TB[-1]} ms"
done
"$PY" - "${NB[*]}" "${NF[*]}" "${TF[*]}" "${TB[*]}" <<'PYEOF'
import statistics as st, sys
nb, nf, tf, tb = ([float(x) for x in a.split()] for a in sys.argv[1:5])
med = st.median
print(f"medians: nn-bf16 {med(nb):.0f} ms, nn-f32 {med(nf):.0f} ms, torch-f32 {med(tf):.0f} ms, torch-bf16 {med(tb):.0f} ms")
print(f"median ratios (per round): nn-bf16/torch-bf16 {med([a/b for a,b in zip(nb,tb)]):.2f}, "
      f"nn-bf16/torch-f32 {med([a/b for a,b in zip(nb,tf)]):.2f}, nn-f32/torch-f32 {med([a/b for a,b in zip(nf,tf)]):.2f}, "
      f"nn-bf16/nn-f32 {med([a/b for a,b in zip(nb,nf)]):.2f}")
PYEOF
