#!/usr/bin/env bash
# After every shard of a sharded run has finished: merge OUT/shard-*/ into OUT/all/ (eval), or
# each method's shards into OUT/all/<method>/ and print the ablation tables (COMMAND=ablate).
# Settings as eval-shard.sh (OUT, COMMAND, TRIHELPER); for ablate, pass the same arguments as the
# shards got (--episodes, --preset, ...) so that the tables cover the same episodes.
set -euo pipefail
out="${OUT:?set OUT to the run folder}"
bin="${TRIHELPER:-trihelper}"
shopt -s nullglob
shards=("$out"/shard-*)
[ ${#shards[@]} -gt 0 ] || { echo "merge.sh: no $out/shard-* folders" >&2; exit 2; }
if [ "${COMMAND:-eval}" = ablate ]; then
  for m in "${shards[0]}"/*/; do
    m="$(basename "$m")"
    "$bin" merge "${shards[@]/%//$m}" --out "$out/all/$m" > /dev/null
  done
  # Every episode is in place: ablate finds nothing to run and prints the tables.
  exec "$bin" ablate --quiet --out "$out/all" "$@"
fi
exec "$bin" merge "${shards[@]}" --out "$out/all"
