#!/usr/bin/env bash
# Trains the 22-joint root-relative models of the literature's 32-joint
# averaging (issue 15): models/fmp-local-j22 and models/seq2seq-local-j22,
# with fmp-local's and seq2seq-local's settings and step budgets (FMP 9301
# steps, β-NLL 0.5; Seq2Seq 13827), clean, both at once, one thread each.
# The FMP trains on the native engine (the default for the FMP on a CPU
# since item 3; fmp-local trained through burn). Rerunning resumes.
# Usage: results/run_j22_models.sh BIN OUTDIR
set -euo pipefail
BIN=${1:-target/release/safehri}
OUT=${2:-/tmp/train-j22}
mkdir -p "$OUT" results/logs
resume() { [ -d "$1/checkpoint" ] && echo --resume || true; }
RAYON_NUM_THREADS=1 "$BIN" train --model fmp --frame local --joints 22 --beta-nll 0.5 --steps 9301 \
  --out "$OUT/fmp-local-j22" $(resume "$OUT/fmp-local-j22") >> results/logs/train-fmp-local-j22.log 2>&1 &
RAYON_NUM_THREADS=1 "$BIN" train --model seq2seq --frame local --joints 22 --steps 13827 \
  --out "$OUT/seq2seq-local-j22" $(resume "$OUT/seq2seq-local-j22") >> results/logs/train-seq2seq-local-j22.log 2>&1 &
wait
