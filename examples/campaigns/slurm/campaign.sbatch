#!/bin/bash
# A granflow campaign as a Slurm job array: task I of N runs the I-th shard (one point at a time
# per core it is given), then one `granflow campaign merge` gathers the shards.
#
#   sbatch --array=1-8 examples/campaigns/slurm/campaign.sbatch examples/campaigns/thesis-framework.toml runs/thesis
#   # when every task has finished (or as a dependent job: sbatch --dependency=afterok:JOBID ...):
#   granflow campaign merge runs/thesis/shard-* --out runs/thesis/merged
#
# A task that is killed (time limit, preemption) loses nothing: resubmit the same array index
# and `--resume` continues its unfinished points from their checkpoints; finished points are
# never rerun. Shards are disjoint and deterministic (chains dealt round-robin), so the merged
# table does not depend on how many tasks ran at once.
#
# PBS/Torque: replace the #SBATCH lines by `#PBS -J 1-8` (PBS Pro) or `#PBS -t 1-8` (Torque)
# and SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT by PBS_ARRAY_INDEX (or PBS_ARRAYID) and the
# array size.

#SBATCH --job-name=granflow-campaign
#SBATCH --cpus-per-task=4
#SBATCH --time=12:00:00
#SBATCH --output=%x-%A_%a.out

set -euo pipefail
campaign=${1:?usage: sbatch --array=1-N campaign.sbatch CAMPAIGN.toml OUT_ROOT}
root=${2:?usage: sbatch --array=1-N campaign.sbatch CAMPAIGN.toml OUT_ROOT}
index=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=1-N)}
count=${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=1-N)}
out="$root/shard-$index"

resume=()
if [ -f "$out/campaign.json" ]; then
  resume=(--resume)
fi
exec granflow campaign "$campaign" --out "$out" --shard "$index/$count" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet "${resume[@]}"
