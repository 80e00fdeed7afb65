#!/usr/bin/env python3
"""Peer benchmark: scipy.linalg.solve_continuous_are on the CARE benchmark problems.

Times one call of solve_continuous_are(A, B, Q, R) on each problem file read by
the Rust criterion benchmark (`cargo bench -p ftc --bench care`, same ids):

    care/b747_nominal   configs/problems/care_b747_nominal.toml
    care/n50            configs/problems/care_n50.toml

Per problem it runs timeit.repeat with a call count chosen so that the whole
measurement takes about 1.5 s, reports the median and minimum time per call in
microseconds, and the relative residual

    ||A'X + XA - XGX + Q||_F / (||A'X||_F + ||XA||_F + ||XGX||_F + ||Q||_F),  G = B R^{-1} B'.

Rerun from the repository root:

    python3 benches/peers/care_scipy.py [--json results.json] [--seconds 1.5]

scipy's OpenBLAS is multithreaded by default; on small VMs the threading
overhead dominates (n = 50 was ~2x slower with 2 threads than with 1). For a
single-threaded peer run it with OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1.

With --json PATH it writes {"care/n50": {"median_us":.., "min_us":.., "relative_residual":..}, ...}.
"""

import argparse
import json
import os
import statistics
import timeit
import tomllib
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg as sla

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = {
    "care/b747_nominal": ROOT / "configs/problems/care_b747_nominal.toml",
    "care/n50": ROOT / "configs/problems/care_n50.toml",
}
REPEATS = 15


def relative_residual(A, B, Q, R, X):
    G = B @ np.linalg.solve(R, B.T)
    AtX, XA, XGX = A.T @ X, X @ A, X @ G @ X
    fro = np.linalg.norm
    return fro(AtX + XA - XGX + Q) / (fro(AtX) + fro(XA) + fro(XGX) + fro(Q))


def bench(path, seconds):
    data = tomllib.loads(path.read_text())
    A, B, Q, R = (np.array(data[k], dtype=float) for k in ("A", "B", "Q", "R"))
    solve = lambda: sla.solve_continuous_are(A, B, Q, R)  # noqa: E731
    X = solve()  # warm-up, and the answer whose residual we report
    timer = timeit.Timer(solve)
    number, t = timer.autorange()  # smallest count taking >= 0.2 s
    number = max(1, round(number * seconds / REPEATS / t))
    times = [t / number for t in timer.repeat(repeat=REPEATS, number=number)]
    return {
        "median_us": statistics.median(times) * 1e6,
        "min_us": min(times) * 1e6,
        "relative_residual": float(relative_residual(A, B, Q, R, X)),
        "n": A.shape[0], "m": B.shape[1], "calls": number * REPEATS,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the results to this JSON file")
    ap.add_argument("--seconds", type=float, default=1.5, help="time budget per problem")
    args = ap.parse_args()

    results = {pid: bench(path, args.seconds) for pid, path in PROBLEMS.items()}

    threads = os.environ.get("OPENBLAS_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "default"))
    print(f"scipy {scipy.__version__}, numpy {np.__version__}, BLAS threads: {threads}")
    print(f"{'problem':18} {'n':>3} {'m':>3} {'calls':>6} {'median (us)':>12} "
          f"{'min (us)':>10} {'rel. residual':>14}")
    for pid, r in results.items():
        print(f"{pid:18} {r['n']:3d} {r['m']:3d} {r['calls']:6d} {r['median_us']:12.1f} "
              f"{r['min_us']:10.1f} {r['relative_residual']:14.2e}")

    if args.json:
        keep = ("median_us", "min_us", "relative_residual")
        out = {pid: {k: r[k] for k in keep} for pid, r in results.items()}
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
