#!/usr/bin/env bash
# Compares the Rust FMM (`trihelper bench fmm`) with scikit-fmm on seeded 480x480 grids with
# obstacles: prints both median solve times, the speedup and the mean relative difference.
#
# Usage: benches/compare_skfmm.sh [--grids N] [--rounds N] [--repeat N] [--order 1|2] [--size N] [--seed N]
# Env:   TRIHELPER_BIN  trihelper binary, run as `$TRIHELPER_BIN bench fmm ...` (default:
#                       target/release/trihelper, built if missing)
#        SKFMM_VENV     virtual environment to use/create (default: a folder under $TMPDIR)
# The grids and goals are listed in WORKDIR/grids.json (--workdir), which benches/fmm_ab.py reads.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
target="${CARGO_TARGET_DIR:-$root/target}"
bin="${TRIHELPER_BIN:-$target/release/trihelper}"
venv="${SKFMM_VENV:-${TMPDIR:-/tmp}/trihelper-skfmm-venv}"

if [ ! -x "$venv/bin/python" ]; then
    echo "creating venv $venv" >&2
    python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import skfmm, numpy" 2>/dev/null; then
    echo "installing scikit-fmm and numpy into $venv" >&2
    "$venv/bin/pip" install --quiet scikit-fmm numpy
fi
if [ ! -x "$bin" ]; then
    echo "building $bin" >&2
    (cd "$root" && cargo build --release -p trihelper)
fi
exec "$venv/bin/python" "$here/compare_skfmm.py" --bin "$bin" "$@"
