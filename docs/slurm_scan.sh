#!/bin/bash
# A fleet log scored on a Slurm cluster without Dask: a job array of `lidarq scan --shard I/N`
# (each task one deterministic part of the inputs), then one `lidarq merge` once all succeed.
#
#   sbatch --export=ALL,INPUT=/data/fleet/2026-11,OUT=/scratch/$USER/lidarq docs/slurm_scan.sh
#
# A task that is pre-empted or requeued resumes its own part (--resume: nothing lost, nothing
# scored twice); the merge runs only after every task of the array succeeded.
#SBATCH --job-name=lidarq-scan
#SBATCH --array=0-31
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=lidarq-scan-%A_%a.log
set -euo pipefail

INPUT=${INPUT:?the directory of frames (or captures, bags) to scan}
OUT=${OUT:?a directory on a shared file system for the parts and the result}
OPTIONS=${OPTIONS:---sensor hdl64}  # every frame option of lidarq scan; or --config FILE
mkdir -p "$OUT"

# shellcheck disable=SC2086  # OPTIONS is a list of words
lidarq scan "$INPUT" --recursive $OPTIONS \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
  --output "$OUT/part-$SLURM_ARRAY_TASK_ID.jsonl" --resume

# The last task to start queues the merge, to run once the whole array has succeeded.
if [ "$SLURM_ARRAY_TASK_ID" -eq "$SLURM_ARRAY_TASK_MAX" ]; then
  sbatch --job-name=lidarq-merge --dependency="afterok:$SLURM_ARRAY_JOB_ID" \
    --wrap "lidarq merge --force '$OUT/all.jsonl' '$OUT'/part-*.jsonl"
fi
