#!/bin/bash
# One shard of a safehri suite per Slurm array task. Submit from the
# repository's root (scenarios' model paths are relative to it):
#
#   sbatch --array=0-15 --export=ALL,SUITE=scenarios/h36m/panda-crossing.toml,OUT=results/shards,SHARDS=16 \
#     tools/slurm/suite-array.sbatch
#   # when every task is done:
#   safehri merge --out results/all results/shards/shard-*
#   safehri report results/all
#
# SUITE: the suite or scenario file; OUT: a folder on storage every node
# sees; SHARDS: the number of shards (the array's size, given explicitly: a
# resubmitted task's array is smaller than the first); SAFEHRI_BIN: the
# binary (default: safehri on PATH). A task that is cancelled, fails or runs
# out of time resumes where it stopped when resubmitted with the same index
# and SHARDS (`sbatch --array=K ...`): finished episodes are files and are
# not rerun.
#SBATCH --job-name=safehri-suite
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
: "${SUITE:?export SUITE (the suite file) with sbatch --export=ALL,SUITE=...}"
: "${OUT:?export OUT (the shards folder) with sbatch --export=ALL,OUT=...}"
: "${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=0-N}"
: "${SHARDS:?export SHARDS (the number of shards: the array size) with sbatch --export=ALL,SHARDS=...}"
cd "${SLURM_SUBMIT_DIR:-.}"
exec "${SAFEHRI_BIN:-safehri}" suite "$SUITE" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" --out "$OUT/shard-${SLURM_ARRAY_TASK_ID}"
