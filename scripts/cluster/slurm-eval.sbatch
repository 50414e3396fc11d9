#!/usr/bin/env bash
# Slurm job array for a sharded evaluation: `sbatch --array=1-10 scripts/cluster/slurm-eval.sbatch
# --episodes 1000`, then `scripts/cluster/merge.sh` once every task is done (docs/cluster.md).
# Each task is one shard (SLURM_ARRAY_TASK_ID) on one node with 2 cores; a failed or
# preempted task is resumed by submitting the same array index again.
#SBATCH --job-name=trihelper-eval
#SBATCH --array=1-10
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=04:00:00
#SBATCH --output=trihelper-eval-%A_%a.log
set -euo pipefail
export SHARDS="${SHARDS:-${SLURM_ARRAY_TASK_COUNT:-10}}"
export OUT="${OUT:-out/cluster}"
here="$(dirname "$0")"
# Under sbatch the script is copied away from the repository: find the shard script there.
[ -x "$here/eval-shard.sh" ] || here="${SLURM_SUBMIT_DIR:-.}/scripts/cluster"
exec bash "$here/eval-shard.sh" "$@"
