#!/bin/bash
# The 22-joint root-relative MLP of the literature table (issue 26 item 1):
# trained clean on S1/S6/S7/S8 with selection on S9 (no noise augmentation,
# as fmp-local-j22), its UMD calibrated on S9 with the global reduction
# (the 22-joint set has no root), then its three rows of the 32-joint
# table (results/literature/j32). Needs Human3.6M.
# Usage: results/mlp/run_literature.sh [MINUTES]
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
D=${SAFEHRI_DATA:-../shared/data/h36m}
M=models/mlp-local-j22
if [ ! -f "$M/model.json" ]; then
  RAYON_NUM_THREADS=1 $B train --data "$D" --model mlp --frame local --joints 22 \
    --subjects S1,S6,S7,S8 --val-subject S9 --max-minutes "${1:-70}" --steps 100000 \
    --out "$M" 2>&1 | tee results/mlp/train-mlp-local-j22.log
fi
$B calibrate --data "$D" --predictor "$M" --subjects S9 --reduction global | tee results/mlp/calibrate-mlp-local-j22.log
j32=(--protocol mao256 --frame local --horizons-ms 80,160,320,400,560,1000 --subject S11 --joints 32 --samples 64)
O=results/literature/j32
$B eval --data "$D" --predictor "$M" "${j32[@]}" --json "$O/s11-mlp-local-j22.json" | tee "$O/s11-mlp-local-j22.log"
$B eval --data "$D" --predictor "$M" --umd "${j32[@]}" --json "$O/s11-mlp-local-j22-umd.json" | tee "$O/s11-mlp-local-j22-umd.log"
$B eval --data "$D" --predictor "$M" --umd --oms "${j32[@]}" --json "$O/s11-mlp-local-j22-umd-oms.json" | tee "$O/s11-mlp-local-j22-umd-oms.log"
python3 results/literature_table.py "$O" s11 > "$O/s11-table.md"
cat "$O/s11-table.md"
