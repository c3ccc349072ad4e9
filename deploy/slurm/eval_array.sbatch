#!/bin/bash
# One shard of a shopfloor evaluation per Slurm array task (see docs/cluster.md, "Shards").
#
#   sbatch --array=0-7 deploy/slurm/eval_array.sbatch experiments/baselines.ron runs/baselines
#   sbatch --dependency=afterok:<array job id> deploy/slurm/eval_merge.sbatch runs/baselines
#
# Task i of an N-task array runs shard i/N into OUT/shard-i. Tasks are independent and
# deterministic: a requeued or preempted task continues its own folder (--resume) and ends
# with exactly the rows an uninterrupted task would have written.
#SBATCH --job-name=shopfloor-eval
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=shopfloor-eval-%A_%a.out
set -euo pipefail

experiment=${1:?usage: sbatch --array=0-N deploy/slurm/eval_array.sbatch EXPERIMENT OUT}
out=${2:?usage: sbatch --array=0-N deploy/slurm/eval_array.sbatch EXPERIMENT OUT}
shopfloor=${SHOPFLOOR:-shopfloor}  # a release build: cargo build --release, target/release/shopfloor

# Arrays may start anywhere (--array=1-8); shards are 0-based.
index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
count=${SLURM_ARRAY_TASK_COUNT:?run this script as an array job: sbatch --array=0-N}

export SHOPFLOOR_NO_PROGRESS=1
exec "$shopfloor" eval "$experiment" \
    --shard "$index/$count" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$out/shard-$index" \
    --resume --no-plots
