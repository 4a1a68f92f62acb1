//! Minimal realisation by the Kalman decomposition: keep the controllable part, then the
//! observable part of that, both found with the orthogonal staircase (block Krylov).

use super::error::LtiError;
use super::statespace::StateSpace;
use super::util::{check_finite, check_square, fro, shape};
use crate::linalg::Mat;
use faer::MatRef;

/// Orthonormal basis (n x k) of the controllable subspace of `(A, B)`.
///
/// Staircase: orthonormalise `B`, then repeatedly multiply the newest block by `A`,
/// orthogonalise it (twice, classical Gram-Schmidt with re-orthogonalisation) against
/// everything found so far and keep the directions whose singular values exceed the
/// threshold. The threshold is `tol * |B|_F` for the first block and `tol * |A|_F` for the
/// later ones, since those blocks are `A` times orthonormal columns.
pub fn krylov_basis(a: MatRef<'_, f64>, b: MatRef<'_, f64>, tol: f64) -> Result<Mat, LtiError> {
    let n = check_square("controllable subspace: A", a)?;
    if b.nrows() != n {
        return Err(LtiError::dims(
            "controllable subspace: B",
            format!("{n} rows"),
            shape(b),
        ));
    }
    check_finite("controllable subspace: B", b)?;
    if !(tol >= 0.0 && tol.is_finite()) {
        return Err(LtiError::InvalidArgument {
            what: "tol".to_string(),
            detail: format!("must be finite and >= 0, got {tol}"),
        });
    }
    let mut v = Mat::zeros(n, 0);
    let mut w = b.to_owned();
    let mut thr = tol * fro(b);
    let norm_a = fro(a);
    while v.ncols() < n && w.ncols() > 0 {
        for _ in 0..2 {
            if v.ncols() > 0 {
                let proj = v.transpose() * &w;
                w = &w - &v * &proj;
            }
        }
        let svd = w.thin_svd().map_err(|_| LtiError::NoConvergence {
            what: "SVD in the controllability staircase".to_string(),
        })?;
        let s = svd.S().column_vector();
        let keep = (0..s.nrows())
            .filter(|&i| s[i] > thr && s[i] > 0.0)
            .count()
            .min(n - v.ncols());
        if keep == 0 {
            break;
        }
        let new = svd.U().subcols(0, keep).to_owned();
        let mut grown = Mat::zeros(n, v.ncols() + keep);
        grown.as_mut().subcols_mut(0, v.ncols()).copy_from(&v);
        grown.as_mut().subcols_mut(v.ncols(), keep).copy_from(&new);
        v = grown;
        w = a * &new;
        thr = tol * norm_a;
    }
    Ok(v)
}

/// Minimal realisation `{U A U^T, U B, C U^T}` with `x_min = U x`, `U` (n_min x n) with
/// orthonormal rows: first the controllable subspace of `(A, B)`, then the observable
/// subspace of the controllable part. `tol` is relative (see [`krylov_basis`]); 1e-9 is a
/// reasonable choice for models assembled in double precision.
pub fn minreal(sys: &StateSpace, tol: f64) -> Result<(StateSpace, Mat), LtiError> {
    let v = krylov_basis(sys.a.as_ref(), sys.b.as_ref(), tol)?;
    let ac = v.transpose() * &sys.a * &v;
    let bc = v.transpose() * &sys.b;
    let cc = &sys.c * &v;
    let w = krylov_basis(ac.transpose(), cc.transpose(), tol)?;
    let am = w.transpose() * &ac * &w;
    let bm = w.transpose() * &bc;
    let cm = &cc * &w;
    let u = w.transpose() * v.transpose();
    Ok((StateSpace::new(am, bm, cm)?, u))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;

    #[test]
    fn removes_an_uncontrollable_and_an_unobservable_mode() {
        // Modes -1 (controllable, observable), -2 (uncontrollable), -3 (unobservable).
        let a = from_rows(&[&[-1.0, 0.0, 0.0], &[0.0, -2.0, 0.0], &[0.0, 0.0, -3.0]]);
        let b = from_rows(&[&[1.0], &[0.0], &[1.0]]);
        let c = from_rows(&[&[2.0, 1.0, 0.0]]);
        let sys = StateSpace::new(a, b, c).unwrap();
        let (m, u) = minreal(&sys, 1e-9).unwrap();
        assert_eq!(m.n(), 1);
        assert!((m.a[(0, 0)] + 1.0).abs() < 1e-14);
        // Same transfer function: C B product (Markov parameter) preserved.
        assert!(((&m.c * &m.b)[(0, 0)] - 2.0).abs() < 1e-14);
        assert!(((&u * u.transpose())[(0, 0)] - 1.0).abs() < 1e-14);
    }
}
