//! Continuous Lyapunov equations `A X + X A^T + Q = 0` by the matrix-sign-function method.
//!
//! Why the sign function and not Bartels-Stewart: faer 0.24 keeps its (real or complex) Schur
//! form private, and the sign iteration needs only LU inverses, which faer does fast. For a
//! Hurwitz `A` the Newton iteration `A_{k+1} = (A_k / c_k + c_k A_k^{-1}) / 2` converges
//! quadratically to `-I`, and the same iteration on the block upper triangular matrix
//! `[[A, Q], [0, -A^T]]` carries `Q_{k+1} = (Q_k / c_k + c_k A_k^{-1} Q_k A_k^{-T}) / 2` to
//! `2 X` (Roberts 1971; determinant scaling `c_k = |det A_k|^{1/n}`, Byers 1987). The sequence
//! `(c_k, A_k^{-1})` does not depend on `Q`, so [`LyapSolver`] keeps it and solves any number of
//! right-hand sides (both gramians of balanced truncation, the residual-correction step) with
//! two matrix products per step. One step of residual correction follows every solve.

use super::error::LtiError;
use super::sign::{MAX_ITER, Sign, SignFailure, sign};
use super::util::{check_shape, check_square, fro, symmetrise};
use crate::linalg::Mat;
use faer::MatRef;

/// A factored Lyapunov operator of a Hurwitz (or anti-Hurwitz) matrix `A`.
#[derive(Debug, Clone)]
pub struct LyapSolver {
    a: Mat,
    /// `(c_k, A_k^{-1})` of every sign-function step.
    steps: Vec<(f64, Mat)>,
    /// -1 when A is Hurwitz (sign(A) = -I), +1 when anti-Hurwitz (sign(A) = +I).
    sign: f64,
}

impl LyapSolver {
    /// Runs the sign iteration on `A`. Errors if `A` has eigenvalues on both sides of (or on)
    /// the imaginary axis.
    pub fn new(a: MatRef<'_, f64>) -> Result<Self, LtiError> {
        let n = check_square("lyap: A", a)?;
        if n == 0 {
            return Ok(LyapSolver {
                a: a.to_owned(),
                steps: Vec::new(),
                sign: -1.0,
            });
        }
        let Sign { value: ak, steps } = sign(a, true).map_err(|e| LtiError::NotStable {
            detail: match e {
                SignFailure::Singular => "a sign-function iterate is singular: A has an eigenvalue on the imaginary axis".to_string(),
                SignFailure::NoConvergence => format!(
                    "the sign iteration did not converge in {MAX_ITER} steps (eigenvalues on or very near the imaginary axis)"
                ),
            },
        })?;
        // The limit is sign(A): -I for Hurwitz A, +I for anti-Hurwitz, anything else for a
        // spectrum on both sides of the axis.
        let sign = if ak[(0, 0)] < 0.0 { -1.0 } else { 1.0 };
        let dev =
            fro(Mat::from_fn(n, n, |i, j| ak[(i, j)] - if i == j { sign } else { 0.0 }).as_ref());
        if dev > 1e-6 * (n as f64).sqrt() {
            return Err(LtiError::NotStable {
                detail: format!(
                    "A has eigenvalues on both sides of the imaginary axis (|sign(A) -/+ I|_F = {dev:.3e})"
                ),
            });
        }
        Ok(LyapSolver {
            a: a.to_owned(),
            steps,
            sign,
        })
    }

    /// Order of `A`.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// True when `A` is Hurwitz (all eigenvalues in the open left half plane).
    pub fn is_hurwitz(&self) -> bool {
        self.sign < 0.0
    }

    /// Number of sign-function steps the factorisation took.
    pub fn iterations(&self) -> usize {
        self.steps.len()
    }

    fn apply(&self, q: MatRef<'_, f64>, transposed: bool) -> Mat {
        let mut qk = q.to_owned();
        for (c, inv) in &self.steps {
            let t = if transposed {
                inv.transpose() * &qk * inv
            } else {
                inv * &qk * inv.transpose()
            };
            qk = Mat::from_fn(qk.nrows(), qk.ncols(), |i, j| {
                0.5 * (qk[(i, j)] / c + c * t[(i, j)])
            });
        }
        // X = -sign * Q_inf / 2.
        let f = -0.5 * self.sign;
        Mat::from_fn(qk.nrows(), qk.ncols(), |i, j| f * qk[(i, j)])
    }

    fn residual(&self, x: MatRef<'_, f64>, q: MatRef<'_, f64>, transposed: bool) -> Mat {
        let ax = if transposed {
            self.a.transpose() * x
        } else {
            &self.a * x
        };
        Mat::from_fn(x.nrows(), x.ncols(), |i, j| {
            ax[(i, j)] + ax[(j, i)] + q[(i, j)]
        })
    }

    fn solve_imp(&self, q: MatRef<'_, f64>, transposed: bool) -> Result<Mat, LtiError> {
        let n = self.n();
        check_shape("lyap: Q", q, n, n)?;
        let symmetric = fro((q - q.transpose()).as_ref()) <= 1e-14 * fro(q);
        // The residual formula A X + (A X)^T below assumes a symmetric X, i.e. a symmetric Q;
        // a non-symmetric Q is solved without correction.
        let mut x = self.apply(q, transposed);
        if symmetric {
            x = symmetrise(x.as_ref());
            let r = self.residual(x.as_ref(), q, transposed);
            let e = self.apply(r.as_ref(), transposed);
            let x1 = symmetrise((&x + &e).as_ref());
            let r1 = self.residual(x1.as_ref(), q, transposed);
            if fro(r1.as_ref()) < fro(r.as_ref()) {
                x = x1;
            }
        }
        if !super::util::all_finite(x.as_ref()) {
            return Err(LtiError::NonFinite {
                what: "Lyapunov solution".to_string(),
            });
        }
        Ok(x)
    }

    /// `A^T X + X A + Q = 0` without the residual-correction step: for callers that correct
    /// the result themselves (Newton-Kleinman steps).
    pub(crate) fn solve_transposed_uncorrected(&self, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
        check_shape("lyap: Q", q, self.n(), self.n())?;
        let x = self.apply(q, true);
        if !super::util::all_finite(x.as_ref()) {
            return Err(LtiError::NonFinite {
                what: "Lyapunov solution".to_string(),
            });
        }
        Ok(x)
    }

    /// `A X + X A^T + Q = 0`.
    pub fn solve(&self, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
        self.solve_imp(q, false)
    }

    /// `A^T X + X A + Q = 0` (observability gramian form), from the same factorisation.
    pub fn solve_transposed(&self, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
        self.solve_imp(q, true)
    }
}

/// Largest order for which [`lyap`] falls back to the Kronecker form when `A` has eigenvalues
/// on both sides of the imaginary axis (an n^2 x n^2 LU).
pub const KRONECKER_MAX_N: usize = 40;

/// Solves `A X + X A^T + Q = 0` (python-control's `lyap(A, Q)`). `A` with all eigenvalues
/// strictly on one side of the imaginary axis (every use here: gramians, Newton steps) goes
/// through the sign function at any order; a mixed spectrum is solved in Kronecker form
/// `(I (x) A + A (x) I) vec X = -vec Q` up to order [`KRONECKER_MAX_N`]. A unique solution needs
/// `l_i + l_j != 0` for all eigenvalue pairs; otherwise the error says so.
pub fn lyap(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
    match LyapSolver::new(a) {
        Ok(s) => s.solve(q),
        Err(LtiError::NotStable { detail }) if a.nrows() <= KRONECKER_MAX_N => {
            kronecker(a, q).map_err(|e| match e {
                LtiError::SingularMatrix { .. } => LtiError::NotStable {
                    detail: format!(
                        "{detail}; the Kronecker form is singular too (two eigenvalues with l_i + l_j = 0)"
                    ),
                },
                e => e,
            })
        }
        Err(e) => Err(e),
    }
}

fn kronecker(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat, LtiError> {
    use faer::linalg::solvers::Solve;
    let n = a.nrows();
    check_shape("lyap: Q", q, n, n)?;
    // vec is column-major: X[(i, j)] -> i + n j; (A X)[(i, j)] = sum_k A[i,k] X[k,j],
    // (X A^T)[(i, j)] = sum_k X[i,k] A[j,k].
    let mut k = Mat::zeros(n * n, n * n);
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for l in 0..n {
                k[(row, l + n * j)] += a[(i, l)];
                k[(row, i + n * l)] += a[(j, l)];
            }
        }
    }
    let lu = k.full_piv_lu();
    let u = lu.U();
    let (mut umax, mut umin) = (0.0f64, f64::INFINITY);
    for i in 0..n * n {
        umax = umax.max(u[(i, i)].abs());
        umin = umin.min(u[(i, i)].abs());
    }
    if umin <= 1e-13 * umax {
        return Err(LtiError::SingularMatrix {
            what: "Kronecker Lyapunov operator".to_string(),
        });
    }
    let rhs = Mat::from_fn(n * n, 1, |r, _| -q[(r % n, r / n)]);
    let v = lu.solve(&rhs);
    let x = Mat::from_fn(n, n, |i, j| v[(i + n * j, 0)]);
    let symmetric = fro((q - q.transpose()).as_ref()) <= 1e-14 * fro(q);
    Ok(if symmetric { symmetrise(x.as_ref()) } else { x })
}

/// Relative residual `|A X + X A^T + Q|_F / (2 |A|_F |X|_F + |Q|_F)`.
pub fn lyap_residual(a: MatRef<'_, f64>, x: MatRef<'_, f64>, q: MatRef<'_, f64>) -> f64 {
    let r = a * x + x * a.transpose() + q;
    fro(r.as_ref()) / (2.0 * fro(a) * fro(x) + fro(q)).max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;

    #[test]
    fn scalar_and_closed_form_2x2() {
        // a x + x a + q = 0 -> x = -q / (2a).
        let x = lyap(
            from_rows(&[&[-2.0]]).as_ref(),
            from_rows(&[&[3.0]]).as_ref(),
        )
        .unwrap();
        assert!((x[(0, 0)] - 0.75).abs() < 1e-15);
        // Controllability gramian of the damped oscillator xdd + 2 z w xd + w^2 x = u:
        // P = diag(1 / (4 z w^3), 1 / (4 z w)).
        let (w, z) = (3.0, 0.2);
        let a = from_rows(&[&[0.0, 1.0], &[-w * w, -2.0 * z * w]]);
        let q = from_rows(&[&[0.0, 0.0], &[0.0, 1.0]]);
        let p = lyap(a.as_ref(), q.as_ref()).unwrap();
        assert!((p[(0, 0)] - 1.0 / (4.0 * z * w * w * w)).abs() < 1e-14);
        assert!((p[(1, 1)] - 1.0 / (4.0 * z * w)).abs() < 1e-14);
        assert!(p[(0, 1)].abs() < 1e-14);
    }

    #[test]
    fn anti_stable_and_mixed_spectra() {
        let a = from_rows(&[&[1.0, 2.0], &[0.0, 3.0]]);
        let q = from_rows(&[&[1.0, 0.5], &[0.5, 2.0]]);
        let x = lyap(a.as_ref(), q.as_ref()).unwrap();
        assert!(lyap_residual(a.as_ref(), x.as_ref(), q.as_ref()) < 1e-15);
        // Mixed spectrum: the Kronecker fallback; the LyapSolver itself refuses.
        let mixed = from_rows(&[&[1.0, 0.3], &[0.0, -2.0]]);
        let x = lyap(mixed.as_ref(), q.as_ref()).unwrap();
        assert!(lyap_residual(mixed.as_ref(), x.as_ref(), q.as_ref()) < 1e-15);
        assert!(matches!(
            LyapSolver::new(mixed.as_ref()),
            Err(LtiError::NotStable { .. })
        ));
        // Eigenvalues 1 and -1: l_1 + l_2 = 0, no unique solution.
        let singular = from_rows(&[&[1.0, 0.0], &[0.0, -1.0]]);
        assert!(matches!(
            lyap(singular.as_ref(), q.as_ref()),
            Err(LtiError::NotStable { .. })
        ));
        let axis = from_rows(&[&[0.0, 1.0], &[-1.0, 0.0]]);
        assert!(matches!(
            lyap(axis.as_ref(), q.as_ref()),
            Err(LtiError::NotStable { .. })
        ));
    }
}
