#!/bin/bash
# The predictors under sensor noise (README "Motion prediction",
# results/PREDICTION.md "Under sensor noise"): both FMPs calibrated on 5 mm
# noisy, Kalman-filtered training windows (the suites' sensor), then Table 2,
# Table 1 and the uncertainty experiment at 0, 10 and 20 mm noise. Needs
# Human3.6M (../shared/data/h36m or $SAFEHRI_DATA).
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
D=${SAFEHRI_DATA:-../shared/data/h36m}
mkdir -p results/noise results/logs
for M in fmp-default fmp-walking; do
  $B calibrate --data "$D" --predictor models/$M --noise-m 0.005 | tee results/logs/calibrate-$M.log
done
for N in 0 0.01 0.02; do
  for P in srnn8 mao256; do
    $B experiment table2 --data "$D" --fmp models/fmp-default --seq2seq models/seq2seq-default \
       --protocol $P --noise-m $N --json results/noise/table2-$P-noise$N.json | tee results/noise/table2-$P-noise$N.txt
  done
  $B experiment table1 --data "$D" --fmp models/fmp-walking --seq2seq models/seq2seq-walking --protocol mao256 \
     --noise-m $N --json results/noise/table1-mao256-noise$N.json | tee results/noise/table1-mao256-noise$N.txt
  for M in fmp-default fmp-walking; do
    $B experiment uncertainty --data "$D" --predictor models/$M --protocol mao256 --noise-m $N \
       --json results/noise/uncertainty-$M-noise$N.json | tee results/noise/uncertainty-$M-noise$N.txt
  done
done
