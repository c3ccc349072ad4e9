#!/bin/bash
# One training run (arm x seed cell) of a shopfloor learning experiment per Slurm array task
# (see docs/cluster.md, "Training sweeps"):
#
#   n=$(shopfloor experiment experiments/table2.ron --list | wc -l)
#   jid=$(sbatch --parsable --array=0-$((n - 1)) deploy/slurm/train_array.sbatch experiments/table2.ron runs/table2)
#   sbatch --dependency=afterok:$jid --wrap "shopfloor experiment experiments/table2.ron --collect --out runs/table2"
#
# or deploy/slurm/shopfloor-slurm submit train ... The array index is the cell of
# `shopfloor experiment FILE --list`: task i trains cell i into its own run folder
# OUT/<label>-s<seed> (checkpoints, episodes.csv, summary.json). A requeued task resumes from
# its last checkpoint and ends with the same bytes as an uninterrupted run. Each task records
# its exit code in OUT/status/shard-i.exit.
#
# For tests only: a task whose index is in SHOPFLOOR_SLURM_FAIL_SHARDS fails on purpose.
#SBATCH --job-name=shopfloor-train
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --output=shopfloor-train-%A_%a.out
set -euo pipefail

usage="usage: sbatch --array=0-<cells-1> deploy/slurm/train_array.sbatch EXPERIMENT OUT"
experiment=${1:?$usage}
out=${2:?$usage}
index=${SLURM_ARRAY_TASK_ID:?run this script as an array job: $usage}
shopfloor=${SHOPFLOOR:-shopfloor}

mkdir -p "$out/status"
status="$out/status/shard-$index.exit"
rm -f "$status"
trap 'rc=$?; echo "task ended at $(date +%s.%N) with exit code $rc"; echo "$rc" >"$status.tmp" && mv "$status.tmp" "$status"' EXIT
echo "cell $index of $experiment on $(hostname -s), job ${SLURM_ARRAY_JOB_ID:-?}_$index"
echo "task started at $(date +%s.%N) ($(date -u +%FT%TZ))"

if [[ ",${SHOPFLOOR_SLURM_FAIL_SHARDS:-}," == *",$index,"* ]]; then
    echo "error: cell $index fails on purpose (SHOPFLOOR_SLURM_FAIL_SHARDS=$SHOPFLOOR_SLURM_FAIL_SHARDS)" >&2
    exit 3
fi

export SHOPFLOOR_NO_PROGRESS=1
"$shopfloor" experiment "$experiment" --cell "$index" --out "$out"
