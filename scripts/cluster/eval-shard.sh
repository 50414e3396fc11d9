#!/usr/bin/env bash
# One shard of a sharded `trihelper eval` (or `ablate`), for job arrays: Slurm, a Kubernetes
# indexed Job, or a plain loop. docs/cluster.md shows all three.
#
# The shard number K comes from the scheduler:
#   SLURM_ARRAY_TASK_ID   (Slurm array, 1-based: --array=1-N)
#   JOB_COMPLETION_INDEX  (Kubernetes indexed Job, 0-based)
#   SHARD_INDEX           (anything else, 1-based)
# Settings (environment):
#   SHARDS     the number of shards N (required)
#   OUT        the run's root folder; this shard writes OUT/shard-K (required)
#   COMMAND    eval (default) or ablate
#   TRIHELPER  the binary (default: trihelper on PATH)
# Every argument is passed on to trihelper, e.g. --episodes 1000 --method trihelper.
set -euo pipefail

n="${SHARDS:?set SHARDS to the number of shards}"
out="${OUT:?set OUT to the run folder (each shard writes OUT/shard-K)}"
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  k="$SLURM_ARRAY_TASK_ID"
elif [ -n "${JOB_COMPLETION_INDEX:-}" ]; then
  k=$((JOB_COMPLETION_INDEX + 1))
elif [ -n "${SHARD_INDEX:-}" ]; then
  k="$SHARD_INDEX"
else
  echo "eval-shard.sh: no shard number: set SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or SHARD_INDEX" >&2
  exit 2
fi
if ! [ "$k" -ge 1 ] 2>/dev/null || [ "$k" -gt "$n" ]; then
  echo "eval-shard.sh: shard $k is outside 1..$n (SHARDS=$n)" >&2
  exit 2
fi
cmd="${COMMAND:-eval}"
case "$cmd" in eval|ablate) ;; *) echo "eval-shard.sh: COMMAND must be eval or ablate, not $cmd" >&2; exit 2 ;; esac
echo "shard $k/$n -> $out/shard-$k" >&2
exec "${TRIHELPER:-trihelper}" "$cmd" --quiet --shard "$k/$n" --out "$out/shard-$k" "$@"
