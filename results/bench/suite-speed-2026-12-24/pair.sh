#!/bin/bash
# pair.sh A B toml: run suites of toml with binaries A and B at the same time, one job each
cd /work/main
a=$1; b=$2; t=$3
rm -rf /tmp/prof/out-A /tmp/prof/out-B
( s=$(date +%s.%N); $a suite $t --jobs 1 --out /tmp/prof/out-A > /dev/null 2>&1; e=$(date +%s.%N); echo "A $(basename $a) $(echo "$e - $s" | bc)" ) &
( s=$(date +%s.%N); $b suite $t --jobs 1 --out /tmp/prof/out-B > /dev/null 2>&1; e=$(date +%s.%N); echo "B $(basename $b) $(echo "$e - $s" | bc)" ) &
wait
