#!/bin/bash
# side by side: $1 label, $2 binary
cd /work/main
out=/tmp/prof/sbs-$1; rm -rf $out-one $out-other
s=$(date +%s.%N)
$2 suite /tmp/prof/one.toml --jobs 1 --out $out-one > /dev/null
m=$(date +%s.%N)
$2 suite /tmp/prof/other.toml --jobs 1 --out $out-other > /dev/null
e=$(date +%s.%N)
echo "$1 crossing-walking-1 $(echo "$m - $s" | bc) s; beside-eating-1+unlike-greeting-1 $(echo "$e - $m" | bc) s"
