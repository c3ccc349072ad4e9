#!/bin/bash
# Merges the shard folders written by eval_array.sbatch into OUT/merged (see docs/cluster.md).
#
#   sbatch --dependency=afterok:<array job id> deploy/slurm/eval_merge.sbatch runs/baselines
#SBATCH --job-name=shopfloor-merge
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=shopfloor-merge-%j.out
set -euo pipefail

out=${1:?usage: sbatch deploy/slurm/eval_merge.sbatch OUT}
shopfloor=${SHOPFLOOR:-shopfloor}
export SHOPFLOOR_NO_PROGRESS=1
exec "$shopfloor" merge "$out"/shard-* --out "$out/merged" --jobs "${SLURM_CPUS_PER_TASK:-1}"
