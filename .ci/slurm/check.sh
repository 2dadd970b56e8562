#!/usr/bin/env bash
# The README's Slurm recipe run for real (issue 14): a single-node cluster on
# localhost, tools/slurm/suite-array.sbatch submitted as a 4-task array over
# a small suite (.ci/slurm/suite.toml), merged with `safehri merge`, and
# compared with an unsharded run of the same suite, episode by episode, in
# every field but the latencies (.ci/slurm/same_episodes.py). Then one task
# is killed with scancel after its first episode, resubmitted alone, and must
# finish without rerunning the episodes it had written. Run by .ci/run where it can install packages; by hand:
#
#   SAFEHRI_BIN=target/release/safehri .ci/slurm/check.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="$(realpath "${SAFEHRI_BIN:?set SAFEHRI_BIN to the safehri binary}")"
work="$(realpath -m "${SLURM_WORK:-$(mktemp -d)}")"
rm -rf "$work" && mkdir -p "$work"
suite=.ci/slurm/suite.toml
shards=4
log() { echo "slurm check: $*"; }

SLURM_DIR="$work/slurm" .ci/slurm/start.sh > "$work/env"
# shellcheck disable=SC1091
source "$work/env"
stop() {
  scancel --quiet --user=root 2>/dev/null || true
  for pid in "$work"/slurm/run/*.pid "$work"/slurm/munge/munged.pid; do
    [ -f "$pid" ] && kill "$(cat "$pid")" 2>/dev/null || true
  done
}
trap stop EXIT

# Waits until job $1 has left the queue; fails if any of its tasks did not
# end COMPLETED (scontrol keeps finished jobs for MinJobAge, 300 s).
wait_job() {
  while squeue -h -j "$1" 2>/dev/null | grep -q .; do sleep 1; done
  local bad
  bad=$(scontrol -o show job "$1" | grep -v 'JobState=COMPLETED' || true)
  if [ -n "$bad" ]; then
    log "job $1 has tasks that did not complete:"
    echo "$bad" | grep -o 'JobId=[^ ]* .*JobState=[^ ]*' | sed 's/ .*JobState=/ /'
    return 1
  fi
}

submit() { # submit ARRAY OUT_FOLDER
  sbatch --parsable --array="$1" --chdir="$PWD" --output="$work/slurm-%A_%a.out" \
    --export=ALL,SUITE="$suite",OUT="$2",SHARDS="$shards",SAFEHRI_BIN="$bin" \
    tools/slurm/suite-array.sbatch
}

# 1. The array, the merge, and the unsharded run.
job=$(submit "0-$((shards - 1))" "$work/shards")
log "submitted array job $job ($shards tasks)"
wait_job "$job"
log "$shards array tasks completed"
"$bin" merge --out "$work/merged" "$work"/shards/shard-*
"$bin" suite "$suite" --jobs 2 --out "$work/unsharded" > "$work/unsharded.log"
python3 .ci/slurm/same_episodes.py "$work/merged" "$work/unsharded"
whole=$(find "$work/unsharded/episodes" -name '*.json' | wc -l)
log "the merge of $shards shards equals the unsharded run ($whole episodes)"

# 2. Kill a task after its first episode; resubmitted, it resumes.
out="$work/resume"
job=$(submit 1 "$out")
episodes="$out/shard-1/episodes"
for _ in $(seq 600); do
  n=$( (find "$episodes" -name '*.json' 2>/dev/null || true) | wc -l)
  [ "$n" -ge 1 ] && break
  sleep 0.2
done
scancel "$job"
while squeue -h -j "$job" 2>/dev/null | grep -q .; do sleep 0.5; done
find "$episodes" -name '*.json' -printf '%P %T@ %i\n' | sort > "$work/before.txt"
done_before=$(wc -l < "$work/before.txt")
expected=$(find "$work/shards/shard-1/episodes" -name '*.json' | wc -l)
[ "$done_before" -ge 1 ] && [ "$done_before" -lt "$expected" ] || {
  log "the cancelled task had written $done_before of $expected episodes; the check needs some but not all"
  exit 1
}
log "task cancelled with $done_before of $expected episodes written"
job=$(submit 1 "$out")
wait_job "$job"
grep -h "already done" "$work"/slurm-"$job"_1.out
grep -q "$((expected - done_before)) episodes run, $done_before already done" "$work"/slurm-"$job"_1.out || {
  log "the resubmitted task did not resume from $done_before episodes"
  exit 1
}
# The episodes written before the cancel are the same files, untouched.
find "$episodes" -name '*.json' -printf '%P %T@ %i\n' | sort | join - "$work/before.txt" \
  | awk '$2 != $4 || $3 != $5 { bad = 1 } END { exit bad }' || {
  log "an episode written before the cancel was rewritten"
  exit 1
}
python3 .ci/slurm/same_episodes.py "$out/shard-1" "$work/shards/shard-1"
log "the resubmitted task resumed: $((expected - done_before)) run, $done_before kept"
log "passed"
