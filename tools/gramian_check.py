#!/usr/bin/env python3
"""How accurate are the FBR gramians? stance's Lyapunov solver against scipy's, and both
refined with residuals computed in long double (numpy's 80-bit extended precision), on the
stabilised system of FBR (Algorithm 2 steps 1-3, scipy's Riccati solution).

Rerun (needs `pip install numpy scipy`):
    cargo run --release --example task_system -- studies/tmsr_urdf_example.toml com /tmp/tc
    cargo build --release --example lyap_csv
    python3 tools/gramian_check.py /tmp/tc [N.csv]
Prints, for each gramian, the two solvers' relative difference and their residuals, then
Hankel singular values 32-37 from stance's gramians, scipy's, and each refined by two
extended-precision correction steps X += lyap(A, -(A X + X A^T + W)). stance solves Q as MSR
does (`LyapSolver::solve_transposed`, from the Schur form of A-bar) and, for comparison, from a
Schur form of A-bar^T (`LyapSolver::solve` of the transpose).
"""

import os
import subprocess
import sys

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402
from scipy import linalg  # noqa: E402

EXE = os.path.join(os.path.dirname(__file__), "..", "target", "release", "examples", "lyap_csv")
LD = np.longdouble


def load(path):
    return np.atleast_2d(np.loadtxt(path, delimiter=",", ndmin=2))


def residual(a, x, w):
    """A X + X A^T + W in long double, rounded to double."""
    a, x, w = (v.astype(LD) for v in (a, x, w))
    return (a @ x + x @ a.T + w).astype(float)


def stance_lyap(a, w, folder, transposed=False):
    """A X + X A^T + W = 0 by stance; with `transposed`, the same equation handed to stance as
    `A'^T X + X A' + W = 0` with `A' = A^T` (the path of the observability gramian in MSR)."""
    paths = [os.path.join(folder, f) for f in ("gc_A.csv", "gc_W.csv", "gc_X.csv")]
    np.savetxt(paths[0], a.T if transposed else a, delimiter=",", fmt="%.17g")
    np.savetxt(paths[1], w, delimiter=",", fmt="%.17g")
    subprocess.run([EXE, *paths] + (["--transposed"] if transposed else []), check=True)
    return load(paths[2])


def refine(a, x, w, steps=2):
    for _ in range(steps):
        x = x + linalg.solve_continuous_lyapunov(a, -residual(a, x, w))
    return x


def hsv(p, q):
    up, sp, _ = linalg.svd(p)
    uq, sq, _ = linalg.svd(q)
    lp, lq = up * np.sqrt(np.maximum(sp, 0)), uq * np.sqrt(np.maximum(sq, 0))
    return linalg.svd(lq.T @ lp, compute_uv=False)


def main():
    folder = sys.argv[1]
    a, b, c = (load(os.path.join(folder, f)) for f in ("A.csv", "B.csv", "C.csv"))
    n, m = b.shape
    if len(sys.argv) > 2:  # another Riccati solution, e.g. stance's
        nric = load(sys.argv[2])
    else:
        nric = linalg.solve_continuous_are(a, b, c.T @ c + 1e-8 * np.eye(n), np.eye(m))
    abar = a - b @ b.T @ nric
    cbar = np.vstack([c, -b.T @ nric])
    got = {}
    for name, aa, w, tr in (
        ("P", abar, b @ b.T, False),
        ("Q", abar.T, cbar.T @ cbar, True),
        ("Q by a Schur form of A^T", abar.T, cbar.T @ cbar, False),
    ):
        xs, xp = stance_lyap(aa, w, folder, tr), linalg.solve_continuous_lyapunov(aa, -w)
        scale = 2 * np.linalg.norm(aa) * np.linalg.norm(xp)
        print(
            f"{name}: |X| {np.linalg.norm(xp):.4g}, stance vs scipy "
            f"{np.linalg.norm(xs - xp) / np.linalg.norm(xp):.2e}; residual / (2|A||X|): "
            f"stance {np.linalg.norm(residual(aa, xs, w)) / scale:.1e}, "
            f"scipy {np.linalg.norm(residual(aa, xp, w)) / scale:.1e}; refined stance vs "
            f"refined scipy {np.linalg.norm(refine(aa, xs, w) - refine(aa, xp, w)) / np.linalg.norm(xp):.1e}"
        )
        got[name] = (xs, xp, refine(aa, xs, w), refine(aa, xp, w))
    for i, label in enumerate(("stance", "scipy", "stance refined", "scipy refined")):
        s = hsv(got["P"][i], got["Q"][i])
        print(f"HSV 32-37 from {label:15s}", " ".join(f"{v:.5f}" for v in s[31:37]))
    s = hsv(got["P"][0], got["Q by a Schur form of A^T"][0])
    print("HSV 32-37 from stance, Q by a Schur form of A^T", " ".join(f"{v:.5f}" for v in s[31:37]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
