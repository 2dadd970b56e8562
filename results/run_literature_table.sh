#!/usr/bin/env bash
# The literature's benchmark on S11 (issue 15): mao256 windows,
# root-relative (local frame), at 80/160/320/400/560/1000 ms, for the
# baselines and the local-frame models; then the table with ratios to S11's
# own zero-velocity (results/literature_table.py). Needs Human3.6M and
# models/*-local (and models/fmp-local-h192 where it is). The shipped networks predict the 17-joint set, so every row
# is averaged over those 17 joints (eval refuses a 17-joint model the
# literature's 32-joint averaging); the baselines' 32-joint figures go
# beside them (results/literature/s11-*.json) to show what the joint set moves.
# Usage: results/run_literature_table.sh [BIN]
set -euo pipefail
B=${1:-target/release/safehri}
D=results/literature/j17
mkdir -p "$D"
base=(--protocol mao256 --frame local --horizons-ms 80,160,320,400,560,1000 --subject "${SUBJECT:-S11}")
common=("${base[@]}" --joints 17)
s=${SUBJECT:-S11}; s=${s,,}
for b in zero-velocity constant-velocity; do
  "$B" eval --predictor $b "${base[@]}" --joints 32 --json "results/literature/$s-$b.json"
done
"$B" eval --predictor zero-velocity "${common[@]}" --json "$D/$s-zero-velocity.json"
"$B" eval --predictor constant-velocity "${common[@]}" --json "$D/$s-constant-velocity.json"
"$B" eval --predictor models/seq2seq-local "${common[@]}" --json "$D/$s-seq2seq-local.json"
"$B" eval --predictor models/fmp-local "${common[@]}" --json "$D/$s-fmp-local.json"
"$B" eval --predictor models/fmp-local --umd "${common[@]}" --json "$D/$s-fmp-local-umd.json"
"$B" eval --predictor models/fmp-local --umd --oms "${common[@]}" --json "$D/$s-fmp-local-umd-oms.json"
# The larger model of item 4 (hidden 192, the same step budget).
if [ -d models/fmp-local-h192 ]; then
  "$B" eval --predictor models/fmp-local-h192 "${common[@]}" --json "$D/$s-fmp-local-h192.json"
  "$B" eval --predictor models/fmp-local-h192 --umd "${common[@]}" --json "$D/$s-fmp-local-h192-umd.json"
  "$B" eval --predictor models/fmp-local-h192 --umd --oms "${common[@]}" --json "$D/$s-fmp-local-h192-umd-oms.json"
fi
python3 results/literature_table.py "$D" "$s" > "$D/$s-table.md"
cat "$D/$s-table.md"
