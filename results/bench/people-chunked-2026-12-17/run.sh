#!/usr/bin/env bash
# (rerun after the per-thread chunking of 2026-12-17 evening, AMD EPYC)
# bench predict --people 1,2,4, batched (one predict_many call) against one
# after another, 3 rounds alternating 1 and 2 threads. Usage: run.sh BIN
set -euo pipefail
B=${1:-target/release/safehri}
D=$(dirname "$0")
for round in 1 2 3; do
  for th in 1 2; do
    RAYON_NUM_THREADS=$th "$B" bench predict --predictor models/fmp-default --people 1,2,4 \
      --json "$D/predict-fmp-${th}thread-round$round.json"
  done
done
