#!/bin/bash
# One shard of a shopfloor evaluation per Slurm array task (see docs/cluster.md).
#
#   sbatch --array=0-7 deploy/slurm/eval_array.sbatch experiments/baselines.ron runs/baselines
#   sbatch --dependency=afterok:<array job id> deploy/slurm/eval_merge.sbatch runs/baselines
#
# or, with per-task logs, failed-shard reports and resubmission, deploy/slurm/shopfloor-slurm.
#
# The array index is the shard: task i runs shard i/N into OUT/shard-i, where N is the third
# argument (default: the array's task count). Passing N lets `--array=2,5` rerun just shards 2
# and 5 of 8. Tasks are independent and deterministic: a requeued or preempted task continues
# its own folder (--resume) and ends with exactly the rows an uninterrupted task would have
# written. Each task records its exit code in OUT/status/shard-i.exit (read by
# `shopfloor-slurm status`).
#
# For tests only: a task whose index is in SHOPFLOOR_SLURM_FAIL_SHARDS (e.g. "1,3") fails on
# purpose, before it runs anything.
#SBATCH --job-name=shopfloor-eval
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=shopfloor-eval-%A_%a.out
set -euo pipefail

usage="usage: sbatch --array=0-<N-1> deploy/slurm/eval_array.sbatch EXPERIMENT OUT [N]"
experiment=${1:?$usage}
out=${2:?$usage}
index=${SLURM_ARRAY_TASK_ID:?run this script as an array job: $usage}
count=${3:-${SLURM_ARRAY_TASK_COUNT:?$usage}}
shopfloor=${SHOPFLOOR:-shopfloor}  # a release build: cargo build --release, target/release/shopfloor
if ((index >= count)); then
    echo "error: array index $index is not a shard of $count (0..$((count - 1)))" >&2
    exit 2
fi

mkdir -p "$out/status"
status="$out/status/shard-$index.exit"
rm -f "$status"
trap 'rc=$?; echo "task ended at $(date +%s.%N) with exit code $rc"; echo "$rc" >"$status.tmp" && mv "$status.tmp" "$status"' EXIT
echo "shard $index/$count of $experiment on $(hostname -s), job ${SLURM_ARRAY_JOB_ID:-?}_$index"
echo "task started at $(date +%s.%N) ($(date -u +%FT%TZ))"

if [[ ",${SHOPFLOOR_SLURM_FAIL_SHARDS:-}," == *",$index,"* ]]; then
    echo "error: shard $index fails on purpose (SHOPFLOOR_SLURM_FAIL_SHARDS=$SHOPFLOOR_SLURM_FAIL_SHARDS)" >&2
    exit 3
fi

export SHOPFLOOR_NO_PROGRESS=1
"$shopfloor" eval "$experiment" \
    --shard "$index/$count" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$out/shard-$index" \
    --resume --no-plots
