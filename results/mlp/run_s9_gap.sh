#!/bin/bash
# Issue 26 item 4: the models trained on S1/S6/S7/S8 and selected on S9,
# scored on S9 (what selection saw) and on S11 (nothing fitted to it), mao256,
# 17 joints, global frame, 64 samples, clean and at 10 mm.
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
D=${SAFEHRI_DATA:-../shared/data/h36m}
H=80,160,320,400,560,1000,2000
for P in models/fmp-s9val models/mlp-default; do
  for S in S9 S11; do
    for N in 0 0.01; do
      name=$(basename "$P")-$S-noise$N
      $B eval --data "$D" --subject $S --protocol mao256 --frame global --predictor "$P" \
        --samples 64 --horizons-ms $H --noise-m $N --json results/mlp/s9/$name.json > results/mlp/s9/$name.txt
    done
  done
done
