#!/usr/bin/env python3
"""How accurate is the FBR Riccati solution, and the Hankel singular values built on it?
stance's `care` against scipy's, both refined by Newton-Kleinman steps whose residual is
computed in long double (numpy's 80-bit extended precision).

Rerun (needs `pip install numpy scipy`):
    cargo run --release --example task_system -- studies/tmsr_urdf_example.toml com /tmp/tc
    cargo build --release --example care_csv --example lyap_csv
    cargo run --release -- reduce --a /tmp/tc/A.csv --b /tmp/tc/B.csv --c /tmp/tc/C.csv \
        --out /tmp/tc/red --rounding-runs 0
    python3 tools/riccati_check.py /tmp/tc [/tmp/tc/red/hsv.csv]
Prints the relative distances between stance's N, scipy's N and the refined N, the residuals,
Hankel singular values 32-37 from the refined N with refined gramians (the reference), and the
largest HSV differences from it of scipy (unrefined) and of `stance reduce` (its hsv.csv, when
given).
"""

import os
import subprocess
import sys

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402
from scipy import linalg  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from gramian_check import hsv, load, refine  # noqa: E402

EXE = os.path.join(os.path.dirname(__file__), "..", "target", "release", "examples", "care_csv")
LD = np.longdouble
EPS = 1e-8


def care_residual(a, g, q, x):
    """A^T X + X A - X G X + Q in long double, rounded to double."""
    a, g, q, x = (v.astype(LD) for v in (a, g, q, x))
    return (a.T @ x + x @ a - x @ g @ x + q).astype(float)


def newton_refine(a, g, q, x, steps=3):
    for _ in range(steps):
        ac = a - g @ x
        e = linalg.solve_continuous_lyapunov(ac.T, -care_residual(a, g, q, x))
        x = x + e
        x = 0.5 * (x + x.T)
    return x


def main():
    folder = sys.argv[1]
    a, b, c = (load(os.path.join(folder, f)) for f in ("A.csv", "B.csv", "C.csv"))
    n, m = b.shape
    g, q = b @ b.T, c.T @ c + EPS * np.eye(n)
    out = os.path.join(folder, "rc_N.csv")
    subprocess.run([EXE, *(os.path.join(folder, f) for f in ("A.csv", "B.csv", "C.csv")), out],
                   check=True)
    ns = load(out)
    nsp = linalg.solve_continuous_are(a, b, q, np.eye(m))
    ref = newton_refine(a, g, q, nsp)
    ref_from_stance = newton_refine(a, g, q, ns)
    size = np.linalg.norm(ref)
    scale = 2 * np.linalg.norm(a) * size + np.linalg.norm(ref @ g @ ref)
    rel = lambda x: np.linalg.norm(x - ref) / size  # noqa: E731
    print(f"|N| {size:.4g}; refined from scipy vs refined from stance {rel(ref_from_stance):.1e}")
    for name, x in (("stance", ns), ("scipy", nsp)):
        print(f"{name:7s} vs refined {rel(x):.2e}; residual / scale "
              f"{np.linalg.norm(care_residual(a, g, q, x)) / scale:.1e}")
    abar = a - g @ ref
    cbar = np.vstack([c, -b.T @ ref])
    p = refine(abar, linalg.solve_continuous_lyapunov(abar, -b @ b.T), b @ b.T)
    w = cbar.T @ cbar
    qq = refine(abar.T, linalg.solve_continuous_lyapunov(abar.T, -w), w)
    s = hsv(p, qq)
    print("HSV 32-37 reference          ", " ".join(f"{v:.5f}" for v in s[31:37]))
    nsc = len(s)
    sp = linalg.solve_continuous_lyapunov(a - g @ nsp, -b @ b.T)
    cs = np.vstack([c, -b.T @ nsp])
    sq = linalg.solve_continuous_lyapunov((a - g @ nsp).T, -cs.T @ cs)
    plain = hsv(sp, sq)
    print(f"scipy unrefined: largest HSV difference / largest HSV "
          f"{np.max(np.abs(plain - s)) / s[0]:.1e}")
    if len(sys.argv) > 2:
        ours = np.loadtxt(sys.argv[2], delimiter=",").ravel()
        print("HSV 32-37 from stance reduce ", " ".join(f"{v:.5f}" for v in ours[31:37]))
        print(f"stance: largest HSV difference / largest HSV "
              f"{np.max(np.abs(ours[:nsc] - s)) / s[0]:.1e}; relative to each, over the "
              f"first 40: {np.max(np.abs(ours[:40] - s[:40]) / s[:40]):.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
