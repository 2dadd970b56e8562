#!/bin/bash
# Issue 26 item 4 for the Seq2Seq baseline: trained on S1,S6,S7,S8 with 0-20 mm
# noise augmentation (one run, where seq2seq-default was a clean run plus an
# augmented fine-tune), selected on S9, scored on S9 and S11 (mao256, 17 joints,
# global frame, clean and at 10 mm). One thread, a wall-clock budget.
# Needs Human3.6M (../shared/data/h36m or $SAFEHRI_DATA).
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
D=${SAFEHRI_DATA:-../shared/data/h36m}
MODEL=${MODEL:-models/seq2seq-s9val}
MINUTES=${MINUTES:-70}
name=$(basename "$MODEL")
RAYON_NUM_THREADS=1 $B train --data "$D" --model seq2seq --subjects S1,S6,S7,S8 --val-subject S9 \
   --augment-noise-m 0.02 --max-minutes "$MINUTES" --steps 100000 --out "$MODEL" 2>&1 | tee results/mlp/train-$name.log
H=80,160,320,400,560,1000,2000
for S in S9 S11; do
  for N in 0 0.01; do
    out=results/mlp/s9/$name-$S-noise$N
    RAYON_NUM_THREADS=1 $B eval --data "$D" --subject $S --protocol mao256 --frame global --predictor "$MODEL" \
      --samples 1 --horizons-ms $H --noise-m $N --json $out.json > $out.txt
  done
done
