#!/bin/bash
# timed_suites.sh BIN OUT: the steps of results/run_suites.sh for the Panda, each timed
set -euo pipefail
cd /work/main
B=$1; OUT=$2; REP=$OUT/reports; rm -rf $OUT; mkdir -p $REP
t() { local s=$(date +%s.%N); "$@" > /dev/null 2>&1; local e=$(date +%s.%N); echo "$(echo "$e - $s" | bc) s: ${*:1:3}"; }
S=$(date +%s.%N)
for group in crossing beside unlike; do
  t $B suite scenarios/h36m/panda-$group.toml --jobs 2 --out $OUT/panda-$group
  t $B report $OUT/panda-$group --out $REP/panda-$group
done
t $B merge --out $OUT/panda $OUT/panda-crossing $OUT/panda-beside $OUT/panda-unlike
t $B report $OUT/panda --out $REP/panda
E=$(date +%s.%N); echo "total $(echo "$E - $S" | bc) s"
