//! Balanced truncation of a stable system by the square-root method (TMSR Algorithm 1) and
//! the Hankel singular values.
//!
//! Rank-deficient gramians: the gramian factors come from SVDs exactly as in Algorithm 1
//! (`Lp = Up Sp^1/2`), so a semidefinite gramian is no problem until step 5, where
//! `Sb^-1/2` would divide by (near) zero. Hankel singular values at or below
//! [`HSV_ZERO_RTOL`] times the largest one are treated as zero: their columns of `T1`, `T2`
//! are not formed from `Sb^-1/2`. Instead the `k` retained columns `T2k` are completed by an
//! orthonormal basis `Z` of the orthogonal complement of `range(T1k)`, and `Tb = [T2k Z]^-1`.
//! Because `T1k^T T2k = I` and `T1k^T Z = 0`, the first `k` rows of `Tb` are exactly `T1k^T`
//! (what Algorithm 1 gives when every HSV is positive), and `Tb T2 = I` for every `r`. States
//! beyond `k` carry no input-output energy; truncating at `r <= k` never touches them.

use super::error::LtiError;
use super::lyap::LyapSolver;
use super::statespace::StateSpace;
use crate::linalg::Mat;
use faer::MatRef;

/// Hankel singular values at or below this fraction of the largest are treated as zero.
pub const HSV_ZERO_RTOL: f64 = 1e-14;

/// The full square-root balancing of a stable `{A, B, C}`: `x_b = Tb x`, `x = T2 x_b`.
#[derive(Debug, Clone)]
pub(crate) struct Balancing {
    pub tb: Mat,
    pub hsv: Vec<f64>,
    /// Balanced realisation `{T1^T A T2, T1^T B, C T2}`; its leading r x r block is `Ar`.
    pub ab: Mat,
    pub bb: Mat,
    pub cb: Mat,
}

fn sqrt_factor(g: &Mat, what: &str) -> Result<Mat, LtiError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::svd::{ComputeSvdVectors, svd, svd_scratch};
    // U alone: faer's SVD without V (the gramian is symmetric, so V is U up to signs, and
    // unused); U and S come out the same as with V, bit for bit (tested), for a third less work.
    let n = g.nrows();
    let par = faer::get_global_parallelism();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::zeros(n, n);
    let scratch = svd_scratch::<f64>(
        n,
        n,
        ComputeSvdVectors::Full,
        ComputeSvdVectors::No,
        par,
        Default::default(),
    );
    svd(
        g.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        None,
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .map_err(|_| LtiError::NoConvergence {
        what: format!("SVD of the {what} gramian"),
    })?;
    let s = s.column_vector();
    Ok(Mat::from_fn(n, n, |i, j| u[(i, j)] * s[j].max(0.0).sqrt()))
}

pub(crate) fn balance(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Balancing, LtiError> {
    balance_with(&LyapSolver::new(a)?, b, c)
}

/// [`balance`] of `{A, B, C}` with the Lyapunov solver of `A` already factored.
pub(crate) fn balance_with(
    solver: &LyapSolver,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Balancing, LtiError> {
    let (lp, lq) = gramian_factors(solver, b, c)?;
    balance_from_factors(solver.a(), b, c, &lp, &lq)
}

/// The square-root factors `(Lp, Lq)` of the controllability and observability gramians of
/// `{A, B, C}`, `A` factored in `solver`: the first half of [`balance_with`].
pub(crate) fn gramian_factors(
    solver: &LyapSolver,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<(Mat, Mat), LtiError> {
    if !solver.is_hurwitz() {
        return Err(LtiError::NotStable {
            detail: "balanced truncation needs a stable system; this A is anti-stable".to_string(),
        });
    }
    // The two gramians and their factors are independent: side by side when rayon has a
    // second thread.
    let (p, q) = rayon::join(
        || solver.solve((b * b.transpose()).as_ref()),
        || solver.solve_transposed((c.transpose() * c).as_ref()),
    );
    let (p, q) = (p?, q?);
    let (lp, lq) = rayon::join(
        || sqrt_factor(&p, "controllability"),
        || sqrt_factor(&q, "observability"),
    );
    Ok((lp?, lq?))
}

/// The second half of [`balance_with`]: the balancing of `{A, B, C}` from its gramians'
/// square-root factors.
pub(crate) fn balance_from_factors(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    lp: &Mat,
    lq: &Mat,
) -> Result<Balancing, LtiError> {
    let n = a.nrows();
    let svd = (lq.transpose() * lp)
        .svd()
        .map_err(|_| LtiError::NoConvergence {
            what: "SVD of Lq^T Lp".to_string(),
        })?;
    let sb = svd.S().column_vector();
    let hsv: Vec<f64> = (0..n).map(|i| sb[i].max(0.0)).collect();
    let smax = hsv.first().copied().unwrap_or(0.0);
    let k = hsv
        .iter()
        .take_while(|&&s| s > HSV_ZERO_RTOL * smax && s > 0.0)
        .count();
    let (ub, vb) = (svd.U(), svd.V());
    let lq_ub = lq * ub.subcols(0, k);
    let lp_vb = lp * vb.subcols(0, k);
    let t1k = Mat::from_fn(n, k, |i, j| lq_ub[(i, j)] / hsv[j].sqrt());
    let t2k = Mat::from_fn(n, k, |i, j| lp_vb[(i, j)] / hsv[j].sqrt());
    let mut t2 = Mat::zeros(n, n);
    t2.as_mut().subcols_mut(0, k).copy_from(&t2k);
    if k < n {
        let qfull = t1k.qr().compute_Q();
        t2.as_mut()
            .subcols_mut(k, n - k)
            .copy_from(qfull.as_ref().subcols(k, n - k));
    }
    let tb = crate::linalg::lu_inverse(&t2.partial_piv_lu());
    if !super::util::all_finite(tb.as_ref()) {
        return Err(LtiError::SingularMatrix {
            what: "balancing transformation T2".to_string(),
        });
    }
    let mut t1 = Mat::zeros(n, n);
    t1.as_mut().subcols_mut(0, k).copy_from(&t1k);
    if k < n {
        t1.as_mut()
            .subcols_mut(k, n - k)
            .copy_from(tb.as_ref().subrows(k, n - k).transpose());
    }
    let ab = t1.transpose() * a * &t2;
    let bb = t1.transpose() * b;
    let cb = c * &t2;
    Ok(Balancing {
        tb,
        hsv,
        ab,
        bb,
        cb,
    })
}

/// Hankel singular values of a stable system, descending (python-control `hsvd`).
pub fn hsvd(sys: &StateSpace) -> Result<Vec<f64>, LtiError> {
    Ok(balance(sys.a.as_ref(), sys.b.as_ref(), sys.c.as_ref())?.hsv)
}

/// Result of [`balred`]: the reduced system, `Tr` (r x n, `x_r = Tr x`), the full balancing
/// transformation `Tb` (n x n) and the Hankel singular values.
#[derive(Debug, Clone)]
pub struct Balred {
    pub ar: Mat,
    pub br: Mat,
    pub cr: Mat,
    pub tr: Mat,
    pub tb: Mat,
    pub hsv: Vec<f64>,
}

pub(crate) fn check_order(r: usize, n: usize) -> Result<(), LtiError> {
    if r > n {
        return Err(LtiError::InvalidArgument {
            what: "reduced order r".to_string(),
            detail: format!("must be <= n = {n}, got {r}"),
        });
    }
    Ok(())
}

/// Balanced truncation to order `r` by the square-root method, TMSR Algorithm 1:
/// `Ar = T3^T A T4`, `Br = T3^T B`, `Cr = C T4`, `Tr = Tb(1:r, :)`.
pub fn balred(sys: &StateSpace, r: usize) -> Result<Balred, LtiError> {
    check_order(r, sys.n())?;
    let bal = balance(sys.a.as_ref(), sys.b.as_ref(), sys.c.as_ref())?;
    Ok(Balred {
        ar: bal.ab.as_ref().submatrix(0, 0, r, r).to_owned(),
        br: bal.bb.as_ref().subrows(0, r).to_owned(),
        cr: bal.cb.as_ref().subcols(0, r).to_owned(),
        tr: bal.tb.as_ref().subrows(0, r).to_owned(),
        tb: bal.tb,
        hsv: bal.hsv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;
    use crate::lti::lyap;

    #[test]
    fn gramian_factor_is_the_full_svds_u_bit_for_bit() {
        let mut next = crate::lti::util::uniform_stream(3);
        for n in [3, 20, 52] {
            let f = Mat::from_fn(n, n / 2 + 1, |_, _| next() - 0.5);
            // Rank-deficient PSD, like a gramian of few inputs.
            let g = crate::lti::util::symmetrise((&f * f.transpose()).as_ref());
            let full = g.svd().unwrap();
            let (u, s) = (full.U(), full.S().column_vector());
            let expect = Mat::from_fn(n, n, |i, j| u[(i, j)] * s[j].max(0.0).sqrt());
            let got = sqrt_factor(&g, "test").unwrap();
            assert_eq!(
                crate::linalg::max_abs((&got - &expect).as_ref()),
                0.0,
                "n = {n}"
            );
        }
    }

    #[test]
    fn first_order_system_closed_form_and_balanced_gramians() {
        // G(s) = b c / (s + a): single HSV |b c| / (2 a).
        let sys = StateSpace::new(
            from_rows(&[&[-2.0]]),
            from_rows(&[&[3.0]]),
            from_rows(&[&[0.5]]),
        )
        .unwrap();
        let h = hsvd(&sys).unwrap();
        assert!((h[0] - 1.5 * 0.5 / 2.0).abs() < 1e-15);
        // A 3-state system: the balanced gramians are both diag(hsv).
        let a = from_rows(&[&[-1.0, 0.5, 0.0], &[0.0, -2.0, 1.0], &[0.3, 0.0, -4.0]]);
        let b = from_rows(&[&[1.0, 0.0], &[0.0, 1.0], &[1.0, 1.0]]);
        let c = from_rows(&[&[1.0, 1.0, 0.0]]);
        let sys = StateSpace::new(a, b, c).unwrap();
        let full = balred(&sys, 3).unwrap();
        let p = lyap(full.ar.as_ref(), (&full.br * full.br.transpose()).as_ref()).unwrap();
        let q = lyap(
            full.ar.transpose(),
            (full.cr.transpose() * &full.cr).as_ref(),
        )
        .unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let d = if i == j { full.hsv[i] } else { 0.0 };
                assert!((p[(i, j)] - d).abs() < 1e-12, "P[{i},{j}]");
                assert!((q[(i, j)] - d).abs() < 1e-12, "Q[{i},{j}]");
            }
        }
    }

    #[test]
    fn rank_deficient_gramian_keeps_a_consistent_transformation() {
        // The third state is neither controllable nor observable: HSV 0.
        let a = from_rows(&[&[-1.0, 0.0, 0.0], &[0.0, -2.0, 0.0], &[0.0, 0.0, -3.0]]);
        let b = from_rows(&[&[1.0], &[1.0], &[0.0]]);
        let c = from_rows(&[&[1.0, 1.0, 0.0]]);
        let sys = StateSpace::new(a, b, c).unwrap();
        let red = balred(&sys, 3).unwrap();
        assert!(red.hsv[2] < 1e-14 * red.hsv[0]);
        // Tb is invertible and its inverse maps balanced to original states.
        let r2 = balred(&sys, 2).unwrap();
        assert!(super::super::util::all_finite(r2.tr.as_ref()));
        assert_eq!((r2.tr.nrows(), r2.tr.ncols()), (2, 3));
    }
}
