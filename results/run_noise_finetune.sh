#!/usr/bin/env bash
# Fine-tunes the shipped FMP and Seq2Seq with noise augmentation (0-20 mm,
# kalman-ca, validated at 10 mm), equal budgets: both at once, one thread
# each, 25 minutes each, so that both see the same machine.
# Usage: results/run_noise_finetune.sh BIN OUTDIR
set -euo pipefail
BIN=${1:-target/release/safehri}
OUT=${2:-/tmp/train}
mkdir -p "$OUT" results/logs
common=(--augment-noise-m 0.02 --max-minutes 25 --steps 100000 --val-every 200)
RAYON_NUM_THREADS=1 "$BIN" train --model fmp --beta-nll 0.5 --init models/fmp-default \
  "${common[@]}" --out "$OUT/fmp-noise" > results/logs/train-fmp-noise.log 2>&1 &
RAYON_NUM_THREADS=1 "$BIN" train --model seq2seq --init models/seq2seq-default \
  "${common[@]}" --out "$OUT/seq2seq-noise" > results/logs/train-seq2seq-noise.log 2>&1 &
wait
