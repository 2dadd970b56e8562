#!/bin/bash
# The 22-joint root-relative MLP of the literature table (issue 26 item 1):
# trained clean on S1/S6/S7/S8 with selection on S9 (no noise augmentation,
# as fmp-local-j22), its UMD calibrated on S9 with the global reduction
# (the 22-joint set has no root), then its three rows of the 32-joint
# table (results/literature/j32). Needs Human3.6M.
# Usage: results/mlp/run_literature.sh [MINUTES]
# MODEL (default models/mlp-local-j22) and TRAIN_FLAGS (extra `train`
# options, e.g. "--predicted 25 --lr-final 1e-5") and STEPS run a
# variant, EVAL_FLAGS extra `eval` options (a model that predicts 25
# frames is scored with "--predicted 25": the windows are the same, their
# starts do not depend on it); its rows join the same table.
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
D=${SAFEHRI_DATA:-../shared/data/h36m}
M=${MODEL:-models/mlp-local-j22}
N=$(basename "$M")
if [ ! -f "$M/model.json" ]; then
  # shellcheck disable=SC2086 # TRAIN_FLAGS is a list of options
  RAYON_NUM_THREADS=1 $B train --data "$D" --model mlp --frame local --joints 22 \
    --subjects S1,S6,S7,S8 --val-subject S9 --max-minutes "${1:-70}" --steps "${STEPS:-100000}" \
    ${TRAIN_FLAGS:-} --out "$M" 2>&1 | tee "results/mlp/train-$N.log"
fi
$B calibrate --data "$D" --predictor "$M" --subjects S9 --reduction global | tee "results/mlp/calibrate-$N.log"
# shellcheck disable=SC2206 # EVAL_FLAGS is a list of options
j32=(--protocol mao256 --frame local --horizons-ms 80,160,320,400,560,1000 --subject S11 --joints 32 --samples 64 ${EVAL_FLAGS:-})
O=results/literature/j32
$B eval --data "$D" --predictor "$M" "${j32[@]}" --json "$O/s11-$N.json" | tee "$O/s11-$N.log"
$B eval --data "$D" --predictor "$M" --umd "${j32[@]}" --json "$O/s11-$N-umd.json" | tee "$O/s11-$N-umd.log"
$B eval --data "$D" --predictor "$M" --umd --oms "${j32[@]}" --json "$O/s11-$N-umd-oms.json" | tee "$O/s11-$N-umd-oms.log"
python3 results/literature_table.py "$O" s11 > "$O/s11-table.md"
cat "$O/s11-table.md"
