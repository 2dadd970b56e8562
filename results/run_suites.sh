#!/bin/bash
# Runs the S11 scenario suites (needs Human3.6M) and writes their reports to
# ${REPORT_OUT:-results/suites}/<arm>/ (README "Scenario suites"). Episodes go
# to ${SUITE_OUT:-/tmp/safehri-suites}; rerunning resumes.
set -euo pipefail
B=${SAFEHRI_BIN:-target/release/safehri}
OUT=${SUITE_OUT:-/tmp/safehri-suites}
for arm in ${ARMS:-panda ur5e}; do
  for group in crossing beside unlike; do
    $B suite scenarios/h36m/$arm-$group.toml --jobs ${JOBS:-2} --out $OUT/$arm-$group
    $B report $OUT/$arm-$group --out ${REPORT_OUT:-results/suites}/$arm-$group
  done
  $B merge --out $OUT/$arm $OUT/$arm-crossing $OUT/$arm-beside $OUT/$arm-unlike
  $B report $OUT/$arm --out ${REPORT_OUT:-results/suites}/$arm
done
