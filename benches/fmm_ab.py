"""A/B timing of two or more builds of the FMM solver on the comparison grids.

Alternates the binaries (`trihelper` builds, each run as `BIN bench fmm ...`) in short bursts,
round after round, so that they all see the same machine: a shared machine's speed drifts by tens
of percent over seconds, far more than most code changes. Per binary and round it sums the
fastest solve of a short burst over the grids; it prints each binary's median over the rounds,
the ratio of that median to the first binary's, and the median of the per-round ratios.

Usage: python3 benches/fmm_ab.py --workdir W [--rounds 10] [--repeat 5] [--order 1] BIN_A BIN_B ...
W is a folder written by `benches/compare_skfmm.sh --workdir W` (its grids.json lists the
grids and goals).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys


def solve_ms(binary, pgm, goal, repeat, order):
    cmd = [binary, "bench", "fmm", "--grid", pgm, "--goal", f"{goal[0]},{goal[1]}",
           "--repeat", str(repeat), "--order", str(order)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])["min_ms"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workdir", required=True)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5, help="solves per burst (the fastest counts)")
    ap.add_argument("--order", type=int, default=1, choices=(1, 2))
    ap.add_argument("bins", nargs="+")
    args = ap.parse_args()
    manifest = os.path.join(args.workdir, "grids.json")
    if not os.path.exists(manifest):
        sys.exit(f"{manifest} is missing: run benches/compare_skfmm.sh --workdir {args.workdir} first")
    with open(manifest) as f:
        grids = json.load(f)
    sums = {b: [] for b in args.bins}
    for r in range(args.rounds):
        for b in args.bins:
            sums[b].append(sum(solve_ms(b, g["pgm"], g["goal"], args.repeat, args.order) for g in grids))
        print(f"round {r + 1}/{args.rounds}", file=sys.stderr)
    first = args.bins[0]
    base = statistics.median(sums[first])
    for b in args.bins:
        med = statistics.median(sums[b])
        per_round = statistics.median(x / y for x, y in zip(sums[b], sums[first]))
        print(f"{b}: median {med:.3f} ms over {len(grids)} grids, {med / base:.3f} of {first} "
              f"(median per-round ratio {per_round:.3f})")


if __name__ == "__main__":
    main()
