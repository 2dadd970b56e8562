#!/bin/bash
# The MLP of issue 26 item 1, end to end: train under the protocol
# (S1,S6,S7,S8; model selection on S9; 0-20 mm noise augmentation; one
# thread; a wall-clock budget), calibrate its UMD and σ factor on S9 (5 mm
# noisy, filtered windows, as the shipped FMP's), then run_eval.sh on S11.
# MODEL names the folder, MINUTES the budget, STEPS the step budget (an lr
# decay ends there), TRAIN_FLAGS extra train flags.
# Needs Human3.6M (../shared/data/h36m or $SAFEHRI_DATA).
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
D=${SAFEHRI_DATA:-../shared/data/h36m}
MODEL=${MODEL:-models/mlp-default}
MINUTES=${MINUTES:-60}
name=$(basename "$MODEL")
mkdir -p results/mlp
RAYON_NUM_THREADS=1 $B train --data "$D" --model mlp ${TRAIN_FLAGS:-} --subjects S1,S6,S7,S8 --val-subject S9 \
   --augment-noise-m 0.02 --max-minutes "$MINUTES" --steps "${STEPS:-100000}" --out "$MODEL" 2>&1 | tee results/mlp/train-$name.log
$B calibrate --data "$D" --predictor "$MODEL" --subjects S9 --noise-m 0.005 | tee results/mlp/calibrate-$name.log
PREDICTORS="$MODEL" results/mlp/run_eval.sh
