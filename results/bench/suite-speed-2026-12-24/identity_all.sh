#!/bin/bash
# For each suite: the old and the new binary at the same time, one job each; times and episode diff.
cd /work/main
OLD=$1; NEW=$2; R=/tmp/prof/ident
mkdir -p $R
for s in panda-shield ur5e-shield ur5e-crossing ur5e-beside ur5e-unlike; do
  rm -rf $R/old-$s $R/new-$s
  ( a=$(date +%s.%N); $OLD suite scenarios/h36m/$s.toml --jobs 1 --out $R/old-$s > /dev/null 2>&1; b=$(date +%s.%N); echo "$s old $(echo "$b - $a" | bc) s" ) &
  ( a=$(date +%s.%N); $NEW suite scenarios/h36m/$s.toml --jobs 1 --out $R/new-$s > /dev/null 2>&1; b=$(date +%s.%N); echo "$s new $(echo "$b - $a" | bc) s" ) &
  wait
  python3 tools/episode_diff.py $R/old-$s $R/new-$s | tail -3
done
