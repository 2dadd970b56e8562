#!/usr/bin/env bash
# safehri against its PyTorch twin, side by side in one run each (issue 15):
# N = 64 prediction with the shipped model's weights (6 rounds) and training
# windows per second (3 rounds), 1 and 2 threads alternating within a round.
# Usage: run.sh BIN PYTHON (PYTHON: an interpreter with torch)
set -euo pipefail
B=${1:-target/release/safehri}
PY=${2:-python3}
D=$(dirname "$0")
"$B" bench predict --predictor models/fmp-default --peer benches/fmp_torch.py --python "$PY" \
  --rounds 6 --threads 1,2 --json "$D/predict-h96.json"
"$B" bench train --peer benches/fmp_torch.py --python "$PY" \
  --rounds 3 --threads 1,2 --json "$D/train-h96.json"
