#!/bin/bash
# One VPR benchmark evaluation as a Slurm job array: each array task evaluates one shard of
# the database rows against every query and writes its partial result.
#   JOB=$(sbatch --parsable --array=0-99 vpr_eval.sbatch)
#   sbatch --dependency=afterok:$JOB --wrap "submerge merge parts/*.part --json result.json"
#SBATCH --job-name=vpr-eval
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=01:00:00
set -euo pipefail
DATA=${DATA:-data}   # db.npy, queries.npy, positions.npz on a filesystem every node sees
mkdir -p parts
submerge --quiet --threads "${SLURM_CPUS_PER_TASK:-1}" vpr-eval \
  --database method="$DATA/db.npy" --queries "$DATA/queries.npy" \
  --positions "$DATA/positions.npz" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
  --partial "parts/$SLURM_ARRAY_TASK_ID.part"
