#!/usr/bin/env python3
"""Hankel singular values of FBR's stabilised system (TMSR Algorithm 2 with docs/conventions.md's
regularisation) by scipy, against the hsv.csv files `stance reduce` writes.

    pip install numpy scipy
    cargo run --release --example task_system -- studies/tmsr_urdf_example.toml com /tmp/sys
    stance reduce --a /tmp/sys/A.csv --b /tmp/sys/B.csv --c /tmp/sys/C.csv --out /tmp/red
    python3 tools/fbr_scipy.py /tmp/sys /tmp/red [more reduce output folders ...]

Independent of stance: scipy's Schur-based Riccati and Lyapunov solvers (LAPACK), the HSVs as
sqrt(eig(P Q)) rather than the square-root method. Prints the largest deviation of each
hsv.csv from scipy's values, relative to the largest HSV and relative to each value.
"""
import sys

import numpy as np
import scipy.linalg as sl


def main():
    sysdir, outs = sys.argv[1], sys.argv[2:]
    a, b, c = (np.loadtxt(f"{sysdir}/{m}.csv", delimiter=",", ndmin=2) for m in "ABC")
    n = a.shape[0]
    eps = 1e-8
    nric = sl.solve_continuous_are(a, b, c.T @ c + eps * np.eye(n), np.eye(b.shape[1]))
    k = -b.T @ nric
    abar = a + b @ k
    cbar = np.vstack([c, k])
    p = sl.solve_continuous_lyapunov(abar, -b @ b.T)
    q = sl.solve_continuous_lyapunov(abar.T, -cbar.T @ cbar)
    hsv = np.sort(np.sqrt(np.abs(np.linalg.eigvals(p @ q))))[::-1]
    res_p = np.linalg.norm(abar @ p + p @ abar.T + b @ b.T) / np.linalg.norm(b @ b.T)
    res_q = np.linalg.norm(abar.T @ q + q @ abar + cbar.T @ cbar) / np.linalg.norm(cbar.T @ cbar)
    print(f"scipy: n = {n}, |N|_F = {np.linalg.norm(nric):.3e}, closed-loop abscissa "
          f"{max(np.linalg.eigvals(abar).real):.3e}, gramian residuals {res_p:.1e} {res_q:.1e}")
    print("scipy hsv (first 5, last 5):", " ".join(f"{v:.10g}" for v in hsv[:5]), "...",
          " ".join(f"{v:.6g}" for v in hsv[-5:]))
    for out in outs:
        ours = np.loadtxt(f"{out}/hsv.csv", delimiter=",").ravel()
        d = np.abs(ours - hsv)
        k_abs = int(np.argmax(d))
        rel = d / hsv
        k_rel = int(np.argmax(rel))
        print(f"{out}: max |ours - scipy| / hsv_1 = {d[k_abs] / hsv[0]:.2e} (index {k_abs + 1}: "
              f"{ours[k_abs]:.10g} vs {hsv[k_abs]:.10g}); max relative {rel[k_rel]:.2e} "
              f"(index {k_rel + 1}: {ours[k_rel]:.6g} vs {hsv[k_rel]:.6g})")


if __name__ == "__main__":
    main()
