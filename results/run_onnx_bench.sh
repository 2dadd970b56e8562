#!/usr/bin/env bash
# N = 64 prediction of the shipped FMP three ways, alternating in rounds, one
# thread each: safehri's native path (models/fmp-default), the same model as
# ONNX through tract (models/fmp-default.onnx), and PyTorch with the same
# weights (benches/fmp_torch.py --weights). PYTHON: an interpreter with torch.
set -euo pipefail
cd "$(dirname "$0")/.."
B="${SAFEHRI_BIN:-${CARGO_TARGET_DIR:-target}/release/safehri}"
PY="${PYTHON:-python3}"
OUT="${OUT:-results/bench/onnx-$(date +%F)}"
ROUNDS="${ROUNDS:-3}"
mkdir -p "$OUT"
weights="$(mktemp)"
trap 'rm -f "$weights"' EXIT
"$B" export-weights models/fmp-default --json "$weights" > /dev/null
for r in $(seq "$ROUNDS"); do
  RAYON_NUM_THREADS=1 "$B" bench predict --predictor models/fmp-default --json "$OUT/native-$r.json"
  RAYON_NUM_THREADS=1 "$B" bench predict --predictor models/fmp-default.onnx --json "$OUT/onnx-$r.json"
  "$PY" benches/fmp_torch.py --weights "$weights" --threads 1 --samples 64 --json "$OUT/torch-$r.json"
done
