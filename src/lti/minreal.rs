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
/// Speed (this runs on every unstable pole of `stance reduce`): a `C` with more rows than
/// states is first replaced by the triangle `R` of `C = Q R`, which leaves `|[A - lambda I; C] v|`
/// and so every singular value unchanged; a real `lambda` is tested in real arithmetic, a complex
/// one in complex arithmetic, and the conjugate of a pair already tested shares its answer
/// (`[A - conj(lambda) I; C]` is the conjugate matrix). Tests keep the real embedding of the
/// uncompressed complex matrix as the reference.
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
    let scale = fro(a).max(fro(c)).max(f64::MIN_POSITIVE);
    let c = compress_rows(c);
    // `[A - lambda I; C]^T [A - lambda I; C] >= C^T C`, so sigma_min(C) bounds every mode's
    // sigma_min from below: a C that sees every state direction (twice the threshold, against
    // rounding) hides no mode, whatever lambda is. One small SVD instead of one per mode.
    if c.nrows() == n && n > 0 {
        let s = c.singular_values().map_err(|_| LtiError::NoConvergence {
            what: "PBH test: singular values of C".to_string(),
        })?;
        if s.iter().cloned().fold(f64::INFINITY, f64::min) >= 2.0 * tol * scale {
            return Ok(Vec::new());
        }
    }
    let mut hidden = Vec::new();
    let mut tested: Vec<(C64, bool)> = Vec::new();
    for &lambda in modes {
        let known = tested
            .iter()
            .find(|(z, _)| *z == lambda || (lambda.im != 0.0 && *z == lambda.conj()))
            .map(|&(_, h)| h);
        let is_hidden = match known {
            Some(h) => h,
            None => {
                let h = pbh_sigma_min(a, c.as_ref(), lambda)? < tol * scale;
                tested.push((lambda, h));
                h
            }
        };
        if is_hidden {
            hidden.push(lambda);
        }
    }
    Ok(hidden)
}

/// `C` itself when it has at most as many rows as columns, else the `n x n` triangle `R` of its
/// QR factorisation (`C^T C = R^T R`).
fn compress_rows(c: MatRef<'_, f64>) -> Mat {
    let n = c.ncols();
    if c.nrows() <= n {
        return c.to_owned();
    }
    c.qr().R().subrows(0, n).to_owned()
}

/// The smallest singular value of `[A - lambda I; C]`.
fn pbh_sigma_min(a: MatRef<'_, f64>, c: MatRef<'_, f64>, lambda: C64) -> Result<f64, LtiError> {
    let (n, p) = (a.nrows(), c.nrows());
    let failed = |_| LtiError::NoConvergence {
        what: "PBH test: singular values of [A - lambda I; C]".to_string(),
    };
    let s = if lambda.im == 0.0 {
        Mat::from_fn(n + p, n, |i, j| {
            if i < n {
                a[(i, j)] - if i == j { lambda.re } else { 0.0 }
            } else {
                c[(i - n, j)]
            }
        })
        .singular_values()
        .map_err(failed)?
    } else {
        faer::Mat::<C64>::from_fn(n + p, n, |i, j| {
            if i < n {
                C64::new(a[(i, j)], 0.0) - if i == j { lambda } else { C64::new(0.0, 0.0) }
            } else {
                C64::new(c[(i - n, j)], 0.0)
            }
        })
        .singular_values()
        .map_err(failed)?
    };
    Ok(s.iter().cloned().fold(f64::INFINITY, f64::min))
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
    /// The smallest singular value of `[A - lambda I; C]` through the real embedding
    /// `[[Re M, -Im M], [Im M, Re M]]` of the uncompressed matrix (each singular value twice).
    fn sigma_min_embedded(a: &Mat, c: &Mat, lambda: C64) -> f64 {
        let (n, p) = (a.nrows(), c.nrows());
        let rows = n + p;
        let re = |i: usize, j: usize| {
            if i < n {
                a[(i, j)] - if i == j { lambda.re } else { 0.0 }
            } else {
                c[(i - n, j)]
            }
        };
        let im = |i: usize, j: usize| if i == j { -lambda.im } else { 0.0 };
        let m = Mat::from_fn(2 * rows, 2 * n, |i, j| {
            let (bi, ii) = (i / rows, i % rows);
            let (bj, jj) = (j / n, j % n);
            match (bi, bj) {
                (0, 0) | (1, 1) => re(ii, jj),
                (0, 1) => -im(ii, jj),
                _ => im(ii, jj),
            }
        });
        let s = m.singular_values().unwrap();
        s.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn compressed_real_and_complex_pbh_agree_with_the_real_embedding() {
        let mut next = crate::lti::util::uniform_stream(11);
        let n = 9;
        let a = Mat::from_fn(n, n, |_, _| next());
        // Wide, square and tall C: the tall one (p > n) is compressed to its QR triangle.
        for p in [2, 9, 23] {
            let c = Mat::from_fn(p, n, |_, _| next());
            let cc = compress_rows(c.as_ref());
            assert_eq!(cc.nrows(), p.min(n));
            for lambda in [
                C64::new(0.37, 0.0),
                C64::new(-1.2, 0.8),
                C64::new(0.4, -2.5),
            ] {
                let fast = pbh_sigma_min(a.as_ref(), cc.as_ref(), lambda).unwrap();
                let slow = sigma_min_embedded(&a, &c, lambda);
                assert!(
                    (fast - slow).abs() < 1e-13 * slow.max(1.0),
                    "{fast:e} {slow:e}"
                );
            }
        }
        // A C of full column rank sees every mode (the sigma_min(C) bound), here even the exact
        // eigenvalues of A; a rank-deficient square C still hides the mode in its null space.
        let a = from_rows(&[&[0.5, 1.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 2.0]]);
        let modes = [C64::new(0.5, 0.0), C64::new(-1.0, 0.0), C64::new(2.0, 0.0)];
        let full = Mat::from_fn(4, 3, |i, j| if i == j { 1.0 } else { 0.1 * (i + j) as f64 });
        assert!(
            pbh_unobservable(a.as_ref(), full.as_ref(), &modes, 1e-8)
                .unwrap()
                .is_empty()
        );
        let deficient = from_rows(&[&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[1.0, 1.0, 0.0]]);
        let hidden = pbh_unobservable(a.as_ref(), deficient.as_ref(), &modes, 1e-8).unwrap();
        assert_eq!(hidden, vec![C64::new(2.0, 0.0)]);
        // An exact eigenvalue hidden from C: sigma_min at rounding level both ways.
        let a = from_rows(&[&[0.5, 1.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 2.0]]);
        let c = Mat::from_fn(5, 3, |i, j| if j == 2 { 0.0 } else { (i + j) as f64 + 1.0 });
        let lambda = C64::new(2.0, 0.0);
        let cc = compress_rows(c.as_ref());
        assert!(pbh_sigma_min(a.as_ref(), cc.as_ref(), lambda).unwrap() < 1e-14);
        assert!(sigma_min_embedded(&a, &c, lambda) < 1e-14);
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
