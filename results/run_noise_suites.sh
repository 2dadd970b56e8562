#!/bin/bash
# The S11 suites observed with 20 mm sensor noise (`<arm>-<group>-noise20`,
# the shipped model calibrated at 5 mm): reports in
# ${REPORT_OUT:-results/suites}/<arm>-noise20/ (README "Human3.6M suites").
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
OUT=${SUITE_OUT:-/tmp/safehri-suites}
for arm in ${ARMS:-panda}; do
  for group in crossing beside unlike; do
    $B suite scenarios/h36m/$arm-$group-noise20.toml --jobs ${JOBS:-2} --out $OUT/$arm-$group-noise20
  done
  $B merge --out $OUT/$arm-noise20 $OUT/$arm-crossing-noise20 $OUT/$arm-beside-noise20 $OUT/$arm-unlike-noise20
  $B report $OUT/$arm-noise20 --out ${REPORT_OUT:-results/suites}/$arm-noise20
done
