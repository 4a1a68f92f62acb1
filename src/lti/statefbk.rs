//! State feedback: LQR and the controllability / observability tests.

use super::care::{Refine, care_g, check_and_gain_matrix};
use super::error::LtiError;
use super::minreal::krylov_basis;
use super::util::{check_square, shape};
use crate::linalg::{C64, Mat};
use faer::MatRef;
use faer::linalg::solvers::Solve;

/// Continuous LQR: `u = -K x` minimising `int x^T Q x + u^T R u`.
#[derive(Debug, Clone)]
pub struct Lqr {
    /// m x n gain, `K = R^-1 B^T S`.
    pub k: Mat,
    /// Stabilising Riccati solution.
    pub s: Mat,
    /// Eigenvalues of `A - B K`.
    pub poles: Vec<C64>,
}

/// python-control's `lqr(A, B, Q, R)`.
pub fn lqr(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<Lqr, LtiError> {
    lqr_imp(a, b, q, r, Refine::Full)
}

pub(crate) fn lqr_imp(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    refine: Refine,
) -> Result<Lqr, LtiError> {
    check_and_gain_matrix(a, b, q, r)?;
    let llt = super::util::symmetrise(r)
        .llt(faer::Side::Lower)
        .map_err(|_| LtiError::NotPositiveDefinite {
            what: "lqr: R".to_string(),
        })?;
    lqr_checked(a, b, q, &llt, refine)
}

/// [`lqr`] for arguments already checked, with the Cholesky factor of `R`: MSR's reduced
/// problems, whose weights are blocks of weights it checked once (the checks' symmetric
/// eigenvalue solves were 4 % of an MSR run).
pub(crate) fn lqr_checked(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r_llt: &faer::linalg::solvers::Llt<f64>,
    refine: Refine,
) -> Result<Lqr, LtiError> {
    let g = super::util::symmetrise((b * r_llt.solve(b.transpose())).as_ref());
    let super::care::CareSolution { x: s, poles, .. } = care_g(a, g.as_ref(), q, refine)?;
    let k = r_llt.solve(b.transpose() * &s);
    Ok(Lqr { k, s, poles })
}

/// Controllability matrix `[B, A B, ..., A^{n-1} B]` (for display and small checks; use
/// [`ctrb_rank`] for a numerically sound rank).
pub fn ctrb(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<Mat, LtiError> {
    let n = check_square("ctrb: A", a)?;
    if b.nrows() != n {
        return Err(LtiError::dims("ctrb: B", format!("{n} rows"), shape(b)));
    }
    let m = b.ncols();
    let mut out = Mat::zeros(n, n * m);
    let mut blk = b.to_owned();
    for k in 0..n {
        out.as_mut().submatrix_mut(0, k * m, n, m).copy_from(&blk);
        blk = a * &blk;
    }
    Ok(out)
}

/// Observability matrix `[C; C A; ...; C A^{n-1}]`.
pub fn obsv(a: MatRef<'_, f64>, c: MatRef<'_, f64>) -> Result<Mat, LtiError> {
    if c.ncols() != a.nrows() {
        return Err(LtiError::dims(
            "obsv: C",
            format!("{} columns", a.nrows()),
            shape(c),
        ));
    }
    Ok(ctrb(a.transpose(), c.transpose())?.transpose().to_owned())
}

/// Dimension of the controllable subspace of `(A, B)`, by the orthogonal staircase
/// (block Krylov with re-orthogonalisation); a direction counts when its singular value
/// exceeds `tol * max(|A|_F, |B|_F, 1)`.
pub fn ctrb_rank(a: MatRef<'_, f64>, b: MatRef<'_, f64>, tol: f64) -> Result<usize, LtiError> {
    Ok(krylov_basis(a, b, tol)?.ncols())
}

/// Dimension of the observable subspace of `(A, C)` (dual of [`ctrb_rank`]).
pub fn obsv_rank(a: MatRef<'_, f64>, c: MatRef<'_, f64>, tol: f64) -> Result<usize, LtiError> {
    if c.ncols() != a.nrows() {
        return Err(LtiError::dims(
            "obsv_rank: C",
            format!("{} columns", a.nrows()),
            shape(c),
        ));
    }
    Ok(krylov_basis(a.transpose(), c.transpose(), tol)?.ncols())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;
    use crate::lti::care::care_residual;

    #[test]
    fn lqr_of_the_double_integrator() {
        // K = [1, sqrt3], poles -(sqrt3 +- i) / 2.
        let a = from_rows(&[&[0.0, 1.0], &[0.0, 0.0]]);
        let b = from_rows(&[&[0.0], &[1.0]]);
        let q = Mat::identity(2, 2);
        let r = Mat::identity(1, 1);
        let l = lqr(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap();
        assert!((l.k[(0, 0)] - 1.0).abs() < 1e-13);
        assert!((l.k[(0, 1)] - 3f64.sqrt()).abs() < 1e-13);
        for p in &l.poles {
            assert!((p.re + 3f64.sqrt() / 2.0).abs() < 1e-12);
            assert!((p.im.abs() - 0.5).abs() < 1e-12);
        }
        let res =
            care_residual(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref(), l.s.as_ref()).unwrap();
        assert!(res < 1e-15, "{res:e}");
    }

    #[test]
    fn ranks_of_a_partly_controllable_pair() {
        let a = from_rows(&[&[-1.0, 0.0, 0.0], &[0.0, -2.0, 0.0], &[0.0, 0.0, -3.0]]);
        let b = from_rows(&[&[1.0], &[1.0], &[0.0]]);
        let c = from_rows(&[&[1.0, 0.0, 1.0]]);
        assert_eq!(ctrb_rank(a.as_ref(), b.as_ref(), 1e-10).unwrap(), 2);
        assert_eq!(obsv_rank(a.as_ref(), c.as_ref(), 1e-10).unwrap(), 2);
        let cm = ctrb(a.as_ref(), b.as_ref()).unwrap();
        assert_eq!((cm.nrows(), cm.ncols()), (3, 3));
        assert_eq!(cm[(1, 2)], 4.0);
        let om = obsv(a.as_ref(), c.as_ref()).unwrap();
        assert_eq!((om.nrows(), om.ncols()), (3, 3));
        assert_eq!(om[(2, 2)], 9.0);
    }
}
