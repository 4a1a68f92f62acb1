//! Residuals of the Lyapunov and Riccati equations in double-double arithmetic, for iterative
//! refinement whose corrections are not rounding noise.
//!
//! Why: a residual `A X + X A^T + W` formed in double carries an error of about
//! `u |A| |X|`, the same size as the residual of the exactly rounded solution. A correction
//! step solved from it moves `X` by noise amplified through the (often ill-conditioned)
//! Lyapunov operator: on TALOS's FBR gramians it lowered the residual and raised the error
//! to 3e-5. With the residual exact to about `u^2`, each step multiplies the error by about
//! `cond u` (classical mixed-precision refinement, Higham, *Accuracy and Stability*, ch. 12),
//! and two steps reach the solution of the stored data to working precision.
//!
//! Products use Dot2 (Ogita, Rump and Oishi 2005): `TwoProd` by a fused multiply-add and
//! `TwoSum` accumulation, which is as accurate as a sum in twice the working precision.

use crate::linalg::Mat;
use faer::MatRef;

#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Column-major copy of `m`.
fn col_major(m: MatRef<'_, f64>) -> Vec<f64> {
    let (r, c) = (m.nrows(), m.ncols());
    (0..r * c).map(|k| m[(k % r, k / r)]).collect()
}

crate::linalg::avx2_dispatch! {
    fma:
    /// Dot2 products need a real fused multiply-add: `f64::mul_add` is one instruction where
    /// the CPU has FMA (enabled here at run time), and a correct, slower library call elsewhere.
    fn gemm_dd_kernel(
        a: &[f64],
        b: &[f64],
        m: usize,
        k: usize,
        n: usize,
        hi: &mut [f64],
        lo: &mut [f64],
    ) => gemm_dd_any;
}

/// `hi + lo = A B` (`A` m x k, `B` k x n, all column-major), as if summed in twice the working
/// precision: `s` accumulates the rounded products by `TwoSum`, `c` the rounding errors of
/// both. The inner loop runs down a column of `A`, so it vectorises.
#[inline(always)]
fn gemm_dd_any(a: &[f64], b: &[f64], m: usize, k: usize, n: usize, hi: &mut [f64], lo: &mut [f64]) {
    for j in 0..n {
        let s = &mut hi[j * m..(j + 1) * m];
        let c = &mut lo[j * m..(j + 1) * m];
        s.fill(0.0);
        c.fill(0.0);
        for l in 0..k {
            let f = b[l + j * k];
            if f == 0.0 {
                continue;
            }
            let col = &a[l * m..(l + 1) * m];
            for ((s, c), &x) in s.iter_mut().zip(c.iter_mut()).zip(col) {
                let p = x * f;
                let e = x.mul_add(f, -p);
                let (t, q) = two_sum(*s, p);
                *s = t;
                *c += e + q;
            }
        }
    }
    // Normalise: hi the rounded sum, lo what is left.
    for (s, c) in hi.iter_mut().zip(lo.iter_mut()) {
        let (t, e) = two_sum(*s, *c);
        *s = t;
        *c = e;
    }
}

/// `A B` in double-double, as `(hi, lo)` with `hi = fl(A B)` to within an ulp and
/// `hi + lo` exact to about `n u^2 |A| |B|`.
pub(crate) fn matmul_dd(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> (Mat, Mat) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    assert_eq!(b.nrows(), k, "matmul_dd: inner dimensions differ");
    let (ac, bc) = (col_major(a), col_major(b));
    let (mut hi, mut lo) = (vec![0.0; m * n], vec![0.0; m * n]);
    gemm_dd_kernel(&ac, &bc, m, k, n, &mut hi, &mut lo);
    let to_mat = |v: &[f64]| Mat::from_fn(m, n, |i, j| v[i + j * m]);
    (to_mat(&hi), to_mat(&lo))
}

/// `M X + X M^T + W` for a symmetric `X` (`M = A`, or `A^T` when `transposed`), formed in
/// double-double and rounded once. Only `X`'s symmetry is assumed: then `X M^T = (M X)^T`
/// exactly. `W` need not be symmetric; the result is symmetric when it is.
pub(crate) fn lyap_residual_dd(
    a: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    transposed: bool,
) -> Mat {
    let (hi, lo) = if transposed {
        matmul_dd(a.transpose(), x)
    } else {
        matmul_dd(a, x)
    };
    let n = x.nrows();
    Mat::from_fn(n, n, |i, j| {
        let (s, e1) = two_sum(hi[(i, j)], hi[(j, i)]);
        let (s, e2) = two_sum(s, w[(i, j)]);
        s + (e1 + e2 + lo[(i, j)] + lo[(j, i)])
    })
}

/// The Riccati residual `A^T X + X A - X G X + Q` for a symmetric `X`, formed in
/// double-double and rounded once, and the scale `2 |A^T X|_F + |X G X|_F + |Q|_F` of the
/// relative residual.
pub(crate) fn care_residual_dd(
    a: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> (Mat, f64) {
    let (ax_hi, ax_lo) = matmul_dd(a.transpose(), x);
    let (xg_hi, xg_lo) = matmul_dd(x, g);
    // X G X = (hi + lo) X: hi X in double-double; lo X is u times smaller, so its own
    // rounding error is of order u^2.
    let (xgx_hi, xgx_lo) = matmul_dd(xg_hi.as_ref(), x);
    let xgx_lo = xgx_lo + xg_lo * x;
    let n = x.nrows();
    let r = Mat::from_fn(n, n, |i, j| {
        let (s, e1) = two_sum(ax_hi[(i, j)], ax_hi[(j, i)]);
        let (s, e2) = two_sum(s, -xgx_hi[(i, j)]);
        let (s, e3) = two_sum(s, q[(i, j)]);
        s + (e1 + e2 + e3 + ax_lo[(i, j)] + ax_lo[(j, i)] - xgx_lo[(i, j)])
    });
    let fro = super::util::fro;
    let scale = (2.0 * fro(ax_hi.as_ref()) + fro(xgx_hi.as_ref()) + fro(q)).max(f64::MIN_POSITIVE);
    (r, scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 40-bit integers times 2^-40: products need 80 bits (so TwoProd matters), every value
    /// involved is a multiple of 2^-80, and every sum of products fits an i128, so the exact
    /// product is known.
    fn dyadic(rows: usize, cols: usize, seed: u64) -> (Mat, Vec<i128>) {
        let mut next = crate::lti::util::uniform_stream(seed);
        let ints: Vec<i128> = (0..rows * cols)
            .map(|_| ((next() - 0.5) * 2f64.powi(40)) as i128)
            .collect();
        let m = Mat::from_fn(rows, cols, |i, j| {
            ints[i + j * rows] as f64 * 2f64.powi(-40)
        });
        (m, ints)
    }

    #[test]
    fn double_double_products_are_exact_to_about_u_squared() {
        let u = f64::EPSILON / 2.0;
        for (m, k, n, seed) in [(1, 1, 1, 1), (5, 7, 3, 2), (52, 52, 52, 3), (31, 8, 17, 4)] {
            let (a, ai) = dyadic(m, k, seed);
            let (b, bi) = dyadic(k, n, seed + 50);
            let (hi, lo) = matmul_dd(a.as_ref(), b.as_ref());
            let plain = &a * &b;
            let (mut worst_dd, mut worst_plain) = (0.0f64, 0.0f64);
            for j in 0..n {
                for i in 0..m {
                    // Everything in units of 2^-80.
                    let exact: i128 = (0..k).map(|l| ai[i + l * m] * bi[l + j * k]).sum();
                    let hi_units = hi[(i, j)] * 2f64.powi(80);
                    assert_eq!(hi_units.fract(), 0.0, "hi is a multiple of 2^-80");
                    let rest = (exact - hi_units as i128) as f64 * 2f64.powi(-80);
                    let size: f64 = (0..k).map(|l| (a[(i, l)] * b[(l, j)]).abs()).sum();
                    worst_dd = worst_dd.max((rest - lo[(i, j)]).abs() / size);
                    let plain_err = (exact as f64 * 2f64.powi(-80) - plain[(i, j)]).abs();
                    worst_plain = worst_plain.max(plain_err / size);
                }
            }
            assert!(
                worst_dd <= 4.0 * k as f64 * u * u,
                "{m}x{k}x{n}: double-double error {worst_dd:e}"
            );
            if k >= 7 {
                // The test can tell the difference: the plain product is wrong at the u level.
                assert!(worst_plain > 1e6 * worst_dd.max(u * u), "{worst_plain:e}");
            }
        }
    }

    #[test]
    fn residuals_agree_with_their_definitions_and_vanish_at_an_exact_solution() {
        // X symmetric and A, X dyadic with short numerators: A X + X A^T is exact in double,
        // so W = -(A X + X A^T) makes X an exact solution, and the residual must be 0.
        let n = 9;
        let mut next = crate::lti::util::uniform_stream(7);
        let mut small = || ((next() - 0.5) * 64.0).round() / 8.0;
        let a = Mat::from_fn(n, n, |_, _| small());
        let f = Mat::from_fn(n, n, |_, _| small());
        let x = &f + f.transpose();
        let w = -(&a * &x + &x * a.transpose());
        let r = lyap_residual_dd(a.as_ref(), x.as_ref(), w.as_ref(), false);
        assert_eq!(crate::linalg::max_abs(r.as_ref()), 0.0);
        let wt = -(a.transpose() * &x + &x * &a);
        let r = lyap_residual_dd(a.as_ref(), x.as_ref(), wt.as_ref(), true);
        assert_eq!(crate::linalg::max_abs(r.as_ref()), 0.0);
        // Riccati: Q = -(A^T X + X A - X G X) with G symmetric, exact in double.
        let h = Mat::from_fn(n, n, |_, _| small());
        let g = &h * h.transpose();
        let q = -(a.transpose() * &x + &x * &a - &x * &g * &x);
        let (r, scale) = care_residual_dd(a.as_ref(), g.as_ref(), q.as_ref(), x.as_ref());
        assert_eq!(crate::linalg::max_abs(r.as_ref()), 0.0);
        assert!(scale > 0.0);
        // A perturbed X: the residual is the operator applied to the perturbation.
        let mut y = x.clone();
        y[(2, 3)] += 0.125;
        y[(3, 2)] += 0.125;
        let r = lyap_residual_dd(a.as_ref(), y.as_ref(), w.as_ref(), false);
        let d = &y - &x;
        let expect = &a * &d + &d * a.transpose();
        assert_eq!(crate::linalg::max_abs((&r - &expect).as_ref()), 0.0);
    }
}
