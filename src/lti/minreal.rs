//! Minimal realisation by the Kalman decomposition: keep the controllable part, then the
//! observable part of that, both found with the orthogonal staircase (block Krylov).

use super::error::LtiError;
use super::statespace::StateSpace;
use super::util::{check_finite, check_square, fro, shape};
use crate::linalg::{C64, Mat};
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

/// The eigenvalues in `modes` that `C` cannot see, by the PBH test: `lambda` is unobservable
/// when the smallest singular value of `[A - lambda I; C]` is below `tol * max(|A|_F, |C|_F)`.
///
/// The complex matrix is tested through its real embedding `[[Re M, -Im M], [Im M, Re M]]`,
/// whose singular values are those of `M`, each twice.
pub fn pbh_unobservable(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    modes: &[C64],
    tol: f64,
) -> Result<Vec<C64>, LtiError> {
    let n = check_square("PBH test: A", a)?;
    if c.ncols() != n {
        return Err(LtiError::dims(
            "PBH test: C",
            format!("{n} columns"),
            shape(c),
        ));
    }
    check_finite("PBH test: C", c)?;
    let p = c.nrows();
    let scale = fro(a).max(fro(c)).max(f64::MIN_POSITIVE);
    let mut hidden = Vec::new();
    for &lambda in modes {
        let re = |i: usize, j: usize| {
            if i < n {
                a[(i, j)] - if i == j { lambda.re } else { 0.0 }
            } else {
                c[(i - n, j)]
            }
        };
        let im = |i: usize, j: usize| if i == j { -lambda.im } else { 0.0 };
        let rows = n + p;
        let m = Mat::from_fn(2 * rows, 2 * n, |i, j| {
            let (bi, ii) = (i / rows, i % rows);
            let (bj, jj) = (j / n, j % n);
            match (bi, bj) {
                (0, 0) | (1, 1) => re(ii, jj),
                (0, 1) => -im(ii, jj),
                _ => im(ii, jj),
            }
        });
        let s = m.singular_values().map_err(|_| LtiError::NoConvergence {
            what: "PBH test: singular values of [A - lambda I; C]".to_string(),
        })?;
        let smin = s.iter().cloned().fold(f64::INFINITY, f64::min);
        if smin < tol * scale {
            hidden.push(lambda);
        }
    }
    Ok(hidden)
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
    #[test]
    fn pbh_finds_the_unstable_modes_that_c_cannot_see() {
        // +1 is hidden from C, +2 (a rotation pair 2 +- 3i) is seen through its first state.
        let a = from_rows(&[&[1.0, 0.0, 0.0], &[0.0, 2.0, 3.0], &[0.0, -3.0, 2.0]]);
        let c = from_rows(&[&[0.0, 1.0, 0.0]]);
        let modes = [C64::new(1.0, 0.0), C64::new(2.0, 3.0), C64::new(2.0, -3.0)];
        let hidden = pbh_unobservable(a.as_ref(), c.as_ref(), &modes, 1e-8).unwrap();
        assert_eq!(hidden, vec![C64::new(1.0, 0.0)]);
        // The pair is hidden from an output that sees only the first state.
        let c1 = from_rows(&[&[1.0, 0.0, 0.0]]);
        let hidden = pbh_unobservable(a.as_ref(), c1.as_ref(), &modes, 1e-8).unwrap();
        assert_eq!(hidden, modes[1..].to_vec());
    }
}
