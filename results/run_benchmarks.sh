#!/bin/bash
# Side-by-side benchmark rounds (README "Benchmarks", results/PREDICTION.md):
# each round runs the Rust figure and its peer back to back, so the ratio holds
# even when the machine's speed drifts. One thread per side for the predictor
# (the like-for-like comparison on a shared 2-core machine).
#   SAFEHRI_BIN=... PY=/path/to/python-with-torch ROUNDS=3 results/run_benchmarks.sh
# JSON per run goes to ${BENCH_OUT:-results/bench/rounds-<date>}; PyTorch rounds are
# skipped (and say so) when $PY cannot import torch.
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
PY=${PY:-python3}
OUT=${BENCH_OUT:-results/bench/rounds-$(date +%F)}
ROUNDS=${ROUNDS:-3}
mkdir -p "$OUT"
torch=1
if ! "$PY" -c "import torch" 2>/dev/null; then
  echo "PyTorch not importable by $PY: PyTorch peers SKIPPED"
  torch=0
fi
one() { RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 "$@"; }
for r in $(seq 1 "$ROUNDS"); do
  echo "== round $r (load: $(cut -d' ' -f1 /proc/loadavg))"
  $B bench world --json "$OUT/world-panda-r$r.json"
  $B bench world --robot robots/ur5e_like.urdf --json "$OUT/world-ur5e-r$r.json"
  one $B bench predict --predictor models/fmp-default --json "$OUT/rust-predict-h96-1t-r$r.json"
  if [ $torch = 1 ]; then
    one "$PY" benches/fmp_torch.py --hidden 96 --samples 64 --iters 50 --threads 1 \
      --json "$OUT/torch-predict-h96-1t-r$r.json"
  fi
  one $B bench predict --hidden 1440 --iters 10 --json "$OUT/rust-predict-h1440-1t-r$r.json"
  if [ $torch = 1 ]; then
    one "$PY" benches/fmp_torch.py --hidden 1440 --samples 64 --iters 10 --threads 1 \
      --json "$OUT/torch-predict-h1440-1t-r$r.json"
  fi
  one $B bench train --model fmp --hidden 96 --batch 128 --steps 10 --json "$OUT/rust-train-h96-1t-r$r.json"
  if [ $torch = 1 ]; then
    one "$PY" benches/fmp_torch.py --hidden 96 --train --batch 128 --steps 10 --threads 1 \
      --json "$OUT/torch-train-h96-1t-r$r.json"
  fi
done
