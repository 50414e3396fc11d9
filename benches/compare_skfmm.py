"""Compares `trihelper bench fmm` with scikit-fmm on the same grids (issue 4).

For each of several seeded 480x480 grids with obstacles (outer wall, rooms with doors, boxes) it
writes a binary PGM, times `skfmm.distance` on a masked array (obstacles masked, phi = 0 at the
goal, dx = 1, the same order), runs the Rust solver on the same PGM and goal with `--dump`, and
reports both median times, the speedup and the mean relative difference of the distance fields
over the cells both solvers call reachable (the goal cell, distance 0, excluded).
Run through compare_skfmm.sh, which installs scikit-fmm and numpy.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import skfmm


def make_grid(size, seed):
    """1 = traversible. Rooms (3x3 layout, 3-cell walls with doors) plus random boxes."""
    rng = np.random.default_rng(seed)
    g = np.ones((size, size), dtype=np.uint8)
    t = 3
    g[:t, :] = 0
    g[-t:, :] = 0
    g[:, :t] = 0
    g[:, -t:] = 0
    third = size // 3
    for k in (1, 2):
        pos = k * third + int(rng.integers(-size // 24, size // 24 + 1))
        g[:, pos:pos + t] = 0
        for _ in range(int(rng.integers(1, 3))):
            d = int(rng.integers(t + 2, size - 22))
            g[d:d + 18, pos:pos + t] = 1
        pos = k * third + int(rng.integers(-size // 24, size // 24 + 1))
        g[pos:pos + t, :] = 0
        for _ in range(int(rng.integers(1, 3))):
            d = int(rng.integers(t + 2, size - 22))
            g[pos:pos + t, d:d + 18] = 1
    for _ in range(25):
        h, w = int(rng.integers(6, size // 10 + 7)), int(rng.integers(6, size // 10 + 7))
        r, c = int(rng.integers(t, size - h - t)), int(rng.integers(t, size - w - t))
        g[r:r + h, c:c + w] = 0
    return g


def pick_goal(g, rng):
    free = np.argwhere(g > 0)
    r, c = free[int(rng.integers(len(free)))]
    return int(r), int(c)


def write_pgm(path, g):
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (g.shape[1], g.shape[0]))
        f.write(np.where(g > 0, 255, 0).astype(np.uint8).tobytes())


def skfmm_field(g, goal, order):
    phi = np.ones(g.shape, dtype=np.float64)
    phi[goal] = 0.0
    return skfmm.distance(np.ma.MaskedArray(phi, g == 0), dx=1, order=order)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", required=True, help="trihelper binary (run as `BIN bench fmm ...`)")
    ap.add_argument("--grids", type=int, default=5)
    ap.add_argument("--size", type=int, default=480)
    ap.add_argument("--repeat", type=int, default=20, help="solves per round and side")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds per grid")
    ap.add_argument("--order", type=int, default=1, choices=(1, 2))
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--workdir", default=None)
    args = ap.parse_args()

    workdir = args.workdir or tempfile.mkdtemp(prefix="fmm-compare-")
    os.makedirs(workdir, exist_ok=True)
    cmd0 = [args.bin, "bench", "fmm"]
    rng = np.random.default_rng(args.seed)
    sk_all, ours_all, sk_cpu_all, ours_cpu_all, diffs, paired = [], [], [], [], [], []
    manifest = []
    print(f"# skfmm {skfmm.__version__}, numpy {np.__version__}, order {args.order}, "
          f"{args.grids} grids {args.size}x{args.size}, {args.rounds} rounds x {args.repeat} repeats, "
          f"workdir {workdir}, "
          f"{os.cpu_count()} cpus, load average {os.getloadavg()[0]:.1f}")
    print(f"{'grid':>4} {'goal':>9} {'reach':>7} {'skfmm_ms':>9} {'ours_ms':>8} {'speedup':>8} "
          f"{'sk_cpu':>7} {'our_cpu':>7} {'cpu_x':>6} {'mean_rel':>9} {'max_rel':>8}")
    for k in range(args.grids):
        g = make_grid(args.size, args.seed * 1000 + k)
        goal = pick_goal(g, rng)
        pgm = os.path.join(workdir, f"grid{k}.pgm")
        dump = os.path.join(workdir, f"grid{k}.f32")
        write_pgm(pgm, g)
        manifest.append({"pgm": pgm, "goal": [goal[0], goal[1]]})
        with open(os.path.join(workdir, "grids.json"), "w") as f:
            json.dump(manifest, f)  # for benches/fmm_ab.py

        ref = skfmm_field(g, goal, args.order)  # warm-up
        # Interleaved rounds: a burst of scikit-fmm solves, then a burst of ours, `rounds`
        # times, so that both see the same machine (a shared machine's speed drifts by tens
        # of percent over seconds). Per grid and side: the median of the round medians.
        sk_r, sk_cpu_r, ours_r, ours_cpu_r = [], [], [], []
        for r in range(args.rounds):
            times, cpu = [], []
            for _ in range(args.repeat):
                c0 = time.thread_time()
                t0 = time.perf_counter()
                ref = skfmm_field(g, goal, args.order)
                times.append((time.perf_counter() - t0) * 1e3)
                cpu.append((time.thread_time() - c0) * 1e3)
            sk_r.append(statistics.median(times))
            sk_cpu_r.append(statistics.median(cpu))
            cmd = cmd0 + ["--grid", pgm, "--goal", f"{goal[0]},{goal[1]}",
                          "--repeat", str(args.repeat), "--order", str(args.order)]
            if r == 0:
                cmd += ["--dump", dump]
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(res.stderr, file=sys.stderr)
                sys.exit(f"solver failed: {' '.join(cmd)}")
            report = json.loads(res.stdout.strip().splitlines()[-1])
            ours_r.append(report["median_ms"])
            ours_cpu_r.append(report.get("cpu_median_ms", float("nan")))
        sk_ms, sk_cpu = statistics.median(sk_r), statistics.median(sk_cpu_r)
        our_ms, our_cpu = statistics.median(ours_r), statistics.median(ours_cpu_r)
        paired.extend(a / b for a, b in zip(sk_r, ours_r))
        ours = np.fromfile(dump, dtype="<f4").reshape(g.shape).astype(np.float64)

        ref_ok = ~np.ma.getmaskarray(ref)
        refv = np.ma.getdata(ref)
        both = ref_ok & np.isfinite(ours) & (refv > 0)
        rel = np.abs(ours[both] - refv[both]) / refv[both]
        only_sk = int((ref_ok & ~np.isfinite(ours)).sum())
        only_ours = int((~ref_ok & np.isfinite(ours)).sum())
        sk_all.append(sk_ms)
        ours_all.append(our_ms)
        sk_cpu_all.append(sk_cpu)
        ours_cpu_all.append(our_cpu)
        diffs.append(float(rel.mean()))
        print(f"{k:>4} {goal[0]:>4},{goal[1]:<4} {int(both.sum()) + 1:>7} {sk_ms:>9.2f} "
              f"{our_ms:>8.3f} {sk_ms / our_ms:>8.1f} "
              f"{sk_cpu:>7.2f} {our_cpu:>7.3f} "
              f"{sk_cpu / our_cpu:>6.1f} {rel.mean():>9.2e} "
              f"{rel.max():>8.2e}" + (f"  reach-mismatch sk-only {only_sk} ours-only {only_ours}"
                                      if only_sk or only_ours else ""))
    sk_med = statistics.median(sk_all)
    ours_med = statistics.median(ours_all)
    speedup = sk_med / ours_med
    cpu_speedup = statistics.median(sk_cpu_all) / statistics.median(ours_cpu_all)
    mean_rel = float(np.mean(diffs))
    print(f"skfmm median {sk_med:.2f} ms | ours median {ours_med:.3f} ms | speedup {speedup:.1f}x | "
          f"mean relative difference {mean_rel * 100:.4f} %")
    print(f"cpu time: skfmm median {statistics.median(sk_cpu_all):.2f} ms | ours median "
          f"{statistics.median(ours_cpu_all):.3f} ms | speedup {cpu_speedup:.1f}x")
    paired_speedup = statistics.median(paired)
    print(f"paired: median of the {len(paired)} per-round speedups {paired_speedup:.1f}x "
          f"(range {min(paired):.1f}-{max(paired):.1f}x)")
    ok = speedup >= 10.0 and mean_rel <= 0.01
    print("PASS (>= 10x faster, <= 1 % mean relative difference)" if ok else "FAIL")
    print(json.dumps({"skfmm_median_ms": sk_med, "ours_median_ms": ours_med, "speedup": speedup,
                      "cpu_speedup": cpu_speedup, "paired_speedup": paired_speedup, "mean_rel_diff": mean_rel, "order": args.order, "grids": args.grids,
                      "rounds": args.rounds, "repeat": args.repeat, "pass": ok}))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
