#!/usr/bin/env python3
"""TMSR Algorithm 3 (minimum stable reduction) in numpy/scipy, timed: the reference that
`stance reduce` is compared with (issue 8).

Conventions are docs/conventions.md's (section TMSR): FBR Riccati
`A^T N + N A - N B B^T N + C^T C + eps I = 0` (eps = 1e-8), K = -B^T N, square-root balanced
truncation (Algorithm 1) of {A + B K, B, [C; K]}, Ar = Abar_r - Br Kr, r from the number of
open-loop poles with Re > pole_tol (1e-9) up, reduced LQR with Qr = Tr Q Tr^T (Q = I), R = I,
stable when every eigenvalue of A - B Kr Tr has Re <= pole_tol.

Rerun (needs `pip install numpy scipy`):
    cargo run --release --example talos_system -- /tmp/talos
    python3 tools/msr_scipy.py /tmp/talos            # A.csv B.csv C.csv in that folder
    ./target/release/stance reduce --a /tmp/talos/A.csv --b /tmp/talos/B.csv \
        --c /tmp/talos/C.csv --out /tmp/talos/out --rounding-runs 0 --repeat 3   # "msr_seconds": fastest of 3
Prints r_min, the open-loop unstable count and the fastest of --runs (default 3) timings.
Single-threaded BLAS is the fair comparison with `stance reduce` (sequential faer): the script
sets OMP/OPENBLAS/MKL_NUM_THREADS=1 unless they are set already. Measured on the 2-core VM of
issue 8 (TALOS, n = 52, m = 32, p = 76, r_min = 15): 1 thread 33-46 ms, OpenBLAS's default
threads 0.41-1.6 s; the default is what inflates scipy to the "0.16-0.32 s" of the issue.
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy import linalg  # noqa: E402


def load(path):
    return np.atleast_2d(np.loadtxt(path, delimiter=",", ndmin=2))


def fbr_balance(a, b, c, eps):
    """Algorithm 2 steps 1-3 and Algorithm 1 on the stabilised system."""
    n, m = b.shape
    nric = linalg.solve_continuous_are(a, b, c.T @ c + eps * np.eye(n), np.eye(m))
    k = -b.T @ nric
    abar = a + b @ k
    cbar = np.vstack([c, k])
    p = linalg.solve_continuous_lyapunov(abar, -b @ b.T)
    q = linalg.solve_continuous_lyapunov(abar.T, -cbar.T @ cbar)
    up, sp, _ = linalg.svd(p)
    uq, sq, _ = linalg.svd(q)
    lp = up * np.sqrt(np.maximum(sp, 0.0))
    lq = uq * np.sqrt(np.maximum(sq, 0.0))
    ub, sb, vbt = linalg.svd(lq.T @ lp)
    t1 = lq @ ub / np.sqrt(sb)
    t2 = lp @ vbt.T / np.sqrt(sb)
    tb = linalg.inv(t2)
    return abar, t1, t2, tb, cbar, sb


def msr(a, b, c, eps=1e-8, pole_tol=1e-9, margin=0.0):
    n, m = b.shape
    p = c.shape[0]
    unstable = int(np.sum(np.linalg.eigvals(a).real > pole_tol))
    abar, t1, t2, tb, cbar, hsv = fbr_balance(a, b, c, eps)
    qw, rw = np.eye(n), np.eye(m)
    for r in range(unstable, n + 1):
        t3, t4, tr = t1[:, :r], t2[:, :r], tb[:r, :]
        br = t3.T @ b
        kr_fbr = (cbar @ t4)[p:, :]
        ar = t3.T @ abar @ t4 - br @ kr_fbr
        if r == 0:
            kr = np.zeros((m, 0))
        else:
            qr = tr @ qw @ tr.T
            try:
                x = linalg.solve_continuous_are(ar, br, qr, rw)
            except (linalg.LinAlgError, ValueError):
                continue
            kr = linalg.solve(rw, br.T @ x)
        poles = np.linalg.eigvals(a - b @ kr @ tr)
        if np.max(poles.real) <= (-margin if margin > 0 else pole_tol):
            return r, unstable, hsv
    return None, unstable, hsv


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir", help="folder with A.csv, B.csv, C.csv")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--eps", type=float, default=1e-8)
    ap.add_argument("--pole-tol", type=float, default=1e-9)
    ap.add_argument("--margin", type=float, default=0.0, help="stable: every Re <= -margin")
    ap.add_argument(
        "--perturb",
        type=float,
        default=0.0,
        help="also rerun on A with each entry times 1 + rho xi, xi uniform in [-1, 1) "
        "(stance's rounding check, here with numpy's generator): prints each r_min",
    )
    ap.add_argument("--seeds", type=int, default=20, help="reruns for --perturb")
    args = ap.parse_args()
    a, b, c = (load(os.path.join(args.dir, f)) for f in ("A.csv", "B.csv", "C.csv"))
    if args.perturb > 0:
        found = []
        for seed in range(1, args.seeds + 1):
            xi = np.random.default_rng(seed).uniform(-1.0, 1.0, a.shape)
            found.append(msr(a * (1.0 + args.perturb * xi), b, c, args.eps, args.pole_tol,
                             args.margin)[0])
        base = msr(a, b, c, args.eps, args.pole_tol, args.margin)[0]
        print(f"r_min = {base}; on {args.seeds} perturbations (rho = {args.perturb:g}): "
              f"{' '.join(str(k) for k in found)}")
        return 0
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        r_min, unstable, _ = msr(a, b, c, args.eps, args.pole_tol, args.margin)
        times.append(time.perf_counter() - t0)
    print(
        f"n = {a.shape[0]}, m = {b.shape[1]}, p = {c.shape[0]}: unstable = {unstable}, "
        f"r_min = {r_min}, fastest of {args.runs}: {min(times):.4f} s "
        f"(all: {', '.join(f'{t:.4f}' for t in times)})"
    )
    return 0 if r_min is not None else 1


if __name__ == "__main__":
    sys.exit(main())
