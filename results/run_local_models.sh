#!/usr/bin/env bash
# Trains the root-relative models of the literature's protocol
# (models/fmp-local, models/seq2seq-local; issue 15) with the global models'
# budget in optimiser steps: fmp-default had 5933 + 3368 steps (clean, then
# noise fine-tuning), seq2seq-default 9405 + 4422. The literature scores
# clean observations, so these train clean for the whole budget. Both at
# once, one thread each (as the global ones were); a step budget, not a
# time budget, so that other load on the machine only delays them.
# Rerunning resumes from each folder's checkpoint.
# Usage: results/run_local_models.sh BIN OUTDIR
set -euo pipefail
BIN=${1:-target/release/safehri}
OUT=${2:-/tmp/train-local}
mkdir -p "$OUT" results/logs
resume() { [ -d "$1/checkpoint" ] && echo --resume || true; }
RAYON_NUM_THREADS=1 "$BIN" train --model fmp --frame local --beta-nll 0.5 --steps 9301 \
  --out "$OUT/fmp-local" $(resume "$OUT/fmp-local") >> results/logs/train-fmp-local.log 2>&1 &
RAYON_NUM_THREADS=1 "$BIN" train --model seq2seq --frame local --steps 13827 \
  --out "$OUT/seq2seq-local" $(resume "$OUT/seq2seq-local") >> results/logs/train-seq2seq-local.log 2>&1 &
wait
