#!/usr/bin/env bash
# The literature's benchmark on S11 (issue 15): mao256 windows,
# root-relative (local frame), at 80/160/320/400/560/1000 ms, for the
# baselines and the local-frame models; then the tables with ratios to S11's
# own zero-velocity (results/literature_table.py). Needs Human3.6M and
# models/*-local (and models/fmp-local-h192, models/*-local-j22 where they
# are). Two tables: the 17-joint models averaged over their 17 joints
# (results/literature/j17/), and the 22-joint models averaged over the 32
# joints as the published figures are (results/literature/j32/: eval
# completes a 22-joint prediction to the 32, duplicates from their twins
# and static joints from the truth).
# Usage: results/run_literature_table.sh [BIN]
set -euo pipefail
B=${1:-target/release/safehri}
D=results/literature/j17
mkdir -p "$D"
base=(--protocol mao256 --frame local --horizons-ms 80,160,320,400,560,1000 --subject "${SUBJECT:-S11}")
common=("${base[@]}" --joints 17)
s=${SUBJECT:-S11}; s=${s,,}
D32=results/literature/j32
mkdir -p "$D32"
j32=("${base[@]}" --joints 32)
# A learned FMP's three rows (mean, + UMD, + UMD + OMS) into folder $2,
# with the eval options after it; skipped when the model is not there.
fmp_rows() {
  local m=$1 d=$2; shift 2
  [ -d "models/$m" ] || return 0
  "$B" eval --predictor "models/$m" "$@" --json "$d/$s-$m.json"
  "$B" eval --predictor "models/$m" --umd "$@" --json "$d/$s-$m-umd.json"
  "$B" eval --predictor "models/$m" --umd --oms "$@" --json "$d/$s-$m-umd-oms.json"
}
for b in zero-velocity constant-velocity; do
  "$B" eval --predictor $b "${j32[@]}" --json "$D32/$s-$b.json"
done
"$B" eval --predictor zero-velocity "${common[@]}" --json "$D/$s-zero-velocity.json"
"$B" eval --predictor constant-velocity "${common[@]}" --json "$D/$s-constant-velocity.json"
"$B" eval --predictor models/seq2seq-local "${common[@]}" --json "$D/$s-seq2seq-local.json"
fmp_rows fmp-local "$D" "${common[@]}"
# The larger model of item 4 (hidden 192, the same step budget).
fmp_rows fmp-local-h192 "$D" "${common[@]}"
python3 results/literature_table.py "$D" "$s" > "$D/$s-table.md"
cat "$D/$s-table.md"
# The 22-joint models (results/run_j22_models.sh), scored over the 32. Their
# UMD is calibrated with the global reduction (the 22-joint set has no root).
if [ -d models/seq2seq-local-j22 ]; then
  "$B" eval --predictor models/seq2seq-local-j22 "${j32[@]}" --json "$D32/$s-seq2seq-local-j22.json"
fi
fmp_rows fmp-local-j22 "$D32" "${j32[@]}"
fmp_rows mlp-local-j22 "$D32" "${j32[@]}"
python3 results/literature_table.py "$D32" "$s" > "$D32/$s-table.md"
cat "$D32/$s-table.md"
