//! The matrix sign function by the scaled Newton iteration (the one kernel behind `lyap` and the
//! Hamiltonian of `care`), and the stable part of a system from the spectral projector it gives.
//!
//! `A_{k+1} = (A_k / c_k + c_k A_k^{-1}) / 2` converges quadratically to `sign(A)` when no
//! eigenvalue of `A` lies on the imaginary axis (Roberts 1971). Determinant scaling
//! `c_k = |det A_k|^{1/n}` (Byers 1987) shortens the slow initial phase; it is switched off once
//! a step is small, where it would only perturb the quadratic phase. The iteration stops one
//! step after the relative step first falls below [`STEP_TOL`]: with quadratic convergence that
//! extra step reaches rounding level. It stops at once when Newton's
//! error recursion already puts the iterate at rounding level.

use super::error::LtiError;
use super::statespace::StateSpace;
use super::util::fro;
use crate::linalg::Mat;
use faer::MatRef;

/// Steps before the iteration gives up.
pub(crate) const MAX_ITER: usize = 100;
/// Relative step size below which the iteration is considered converged.
const STEP_TOL: f64 = 1e-10;
/// Relative step size below which determinant scaling is switched off.
const SCALING_OFF: f64 = 1e-3;

/// The limit of the iteration and the number of steps it took.
#[derive(Debug, Clone)]
pub(crate) struct Sign {
    /// `sign(A)`.
    pub value: Mat,
    /// Only the tests look (quadratic convergence takes a handful).
    #[cfg_attr(not(test), allow(dead_code))]
    pub steps: usize,
}

/// Why the iteration found no sign. Callers word it for their problem (a Lyapunov operator, a
/// Hamiltonian), so this carries no text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SignFailure {
    /// An iterate is singular: an eigenvalue on the imaginary axis.
    Singular,
    /// No convergence in [`MAX_ITER`] steps: eigenvalues on or very near the axis.
    NoConvergence,
}

/// `sign(A)` of a square `A` by the scaled Newton iteration.
pub(crate) fn sign(a: MatRef<'_, f64>) -> Result<Sign, SignFailure> {
    sign_within(a, MAX_ITER)
}

fn sign_within(a: MatRef<'_, f64>, max_iter: usize) -> Result<Sign, SignFailure> {
    let n = a.nrows();
    let mut steps = 0;
    let mut ak = a.to_owned();
    if n == 0 {
        return Ok(Sign { value: ak, steps });
    }
    let mut next = Mat::zeros(n, n);
    let mut scaling = true;
    let mut converged_once = false;
    let (mut inv, mut pivots) = (Vec::new(), Vec::new());
    for _ in 0..max_iter {
        let Some(log_det) = crate::linalg::inverse_log_det(ak.as_ref(), &mut inv, &mut pivots)
        else {
            return Err(SignFailure::Singular);
        };
        let c = if scaling {
            (log_det / n as f64).exp()
        } else {
            1.0
        };
        // The update, its step and its norm in one pass over contiguous columns: this loop
        // and the norms were as costly as the LU inverse on the 88 x 88 Hamiltonians.
        let (mut step2, mut next2) = (0.0f64, 0.0f64);
        for j in 0..n {
            let (a, x, y) = (
                ak.col_as_slice(j),
                &inv[j * n..(j + 1) * n],
                next.col_as_slice_mut(j),
            );
            for i in 0..n {
                let v = 0.5 * (a[i] / c + c * x[i]);
                let d = v - a[i];
                step2 += d * d;
                next2 += v * v;
                y[i] = v;
            }
        }
        let in_range = |s: f64| s.is_finite() && (1e-300..=1e300).contains(&s);
        let (step, norm2) = if in_range(step2) && in_range(next2) {
            ((step2 / next2).sqrt(), next2)
        } else {
            let norm = fro(next.as_ref());
            (
                fro((&next - &ak).as_ref()) / norm.max(f64::MIN_POSITIVE),
                norm * norm,
            )
        };
        steps += 1;
        std::mem::swap(&mut ak, &mut next);
        if step < SCALING_OFF {
            scaling = false;
        }
        if converged_once {
            return Ok(Sign { value: ak, steps });
        }
        if step < STEP_TOL {
            // Newton's error recursion `E_{k+1} = X_k^{-1} E_k^2 / 2` with `|X_k^{-1}| ~ |S|`
            // puts the new iterate within `step^2 |S|_F^2 / 2` (relative) of the limit: when
            // that is below rounding the extra step would change nothing.
            if 0.5 * step * step * norm2 < f64::EPSILON {
                return Ok(Sign { value: ak, steps });
            }
            converged_once = true;
        }
    }
    // Convergence seen on the very last step is accepted without its extra step: the iterate
    // is already within STEP_TOL of its limit.
    if converged_once {
        Ok(Sign { value: ak, steps })
    } else {
        Err(SignFailure::NoConvergence)
    }
}

/// Singular values of the spectral projector above this count as its rank (a projector's
/// singular values are 0 or >= 1).
const PROJECTOR_RANK_TOL: f64 = 1e-8;

/// The stable part `{W_s A V_s, W_s B, C V_s}` of a system with no pole in `[-shift, 0]`, from
/// the spectral projector `P = (I - sign(A + shift I)) / 2` onto the stable invariant subspace:
/// `V_s` an orthonormal basis of its range, `W_s = V_s^T P`. Why a shift: marginal poles at 0
/// must count as unstable here (their Hankel singular values are infinite), and the sign of a
/// matrix with eigenvalues on the axis does not exist.
pub fn stable_part(sys: &StateSpace, shift: f64) -> Result<StateSpace, LtiError> {
    let n = sys.n();
    let shifted = Mat::from_fn(n, n, |i, j| {
        sys.a[(i, j)] + if i == j { shift } else { 0.0 }
    });
    let s = sign(shifted.as_ref())
        .map_err(|e| match e {
            SignFailure::Singular => LtiError::SingularMatrix {
                what: "stable part: a sign-function iterate of A + shift I (a pole at -shift?)"
                    .to_string(),
            },
            SignFailure::NoConvergence => LtiError::NoConvergence {
                what: format!(
                    "stable part: the sign iteration of A + shift I ({MAX_ITER} steps; poles near -shift?)"
                ),
            },
        })?
        .value;
    let p = Mat::from_fn(n, n, |i, j| {
        0.5 * (if i == j { 1.0 } else { 0.0 } - s[(i, j)])
    });
    let svd = p.thin_svd().map_err(|_| LtiError::NoConvergence {
        what: "SVD of the spectral projector".to_string(),
    })?;
    let sv = svd.S().column_vector();
    let k = (0..sv.nrows())
        .filter(|&i| sv[i] > PROJECTOR_RANK_TOL)
        .count();
    let vs = svd.U().subcols(0, k).to_owned();
    let ws = vs.transpose() * &p;
    StateSpace::new(&ws * &sys.a * &vs, &ws * &sys.b, &sys.c * &vs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{from_rows, max_abs};
    use faer::linalg::solvers::DenseSolveCore;

    #[test]
    fn sign_of_a_diagonalisable_matrix_is_v_sign_lambda_v_inverse() {
        let v = from_rows(&[
            &[1.0, 0.3, -0.2, 0.1],
            &[0.2, 1.0, 0.4, 0.0],
            &[-0.1, 0.5, 1.0, 0.3],
            &[0.0, 0.2, -0.3, 1.0],
        ]);
        let vinv = v.partial_piv_lu().inverse();
        let lambda = [-3.0, -0.5, 0.7, 20.0];
        let diag = |f: &dyn Fn(f64) -> f64| {
            Mat::from_fn(4, 4, |i, j| if i == j { f(lambda[i]) } else { 0.0 })
        };
        let a = &v * diag(&|l| l) * &vinv;
        let expect = &v * diag(&f64::signum) * &vinv;
        let s = sign(a.as_ref()).unwrap();
        let err = max_abs((&s.value - &expect).as_ref());
        assert!(err < 1e-13, "{err:e}");
        // Quadratic convergence: a handful of steps.
        assert!((3..20).contains(&s.steps), "{}", s.steps);
    }

    #[test]
    fn eigenvalues_on_the_axis_are_reported() {
        // A zero eigenvalue makes the first iterate singular.
        let singular = from_rows(&[&[0.0, 1.0], &[0.0, -1.0]]);
        assert_eq!(sign(singular.as_ref()).unwrap_err(), SignFailure::Singular);
        // +-i: the first step maps both eigenvalues to 0 exactly.
        let rotation = from_rows(&[&[0.0, 1.0], &[-1.0, 0.0]]);
        assert_eq!(sign(rotation.as_ref()).unwrap_err(), SignFailure::Singular);
        // Eigenvalues spread over sixteen decades, one of them 1e-8 from the axis: determinant
        // scaling cannot equalise three magnitudes at once, so three steps are too few.
        let near_axis = from_rows(&[&[1e-8, 1.0, 0.0], &[0.0, 1.0, 1.0], &[0.0, 0.0, 1e8]]);
        assert_eq!(
            sign_within(near_axis.as_ref(), 3).unwrap_err(),
            SignFailure::NoConvergence
        );
        assert!(sign(near_axis.as_ref()).is_ok());
    }

    #[test]
    fn stable_part_keeps_exactly_the_stable_modes() {
        // Modal blocks -1, -2 (stable), 0 (marginal), 3 (unstable), mixed by a similarity.
        let d = from_rows(&[
            &[-1.0, 0.0, 0.0, 0.0],
            &[0.0, -2.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 3.0],
        ]);
        let t = from_rows(&[
            &[1.0, 0.2, 0.0, 0.1],
            &[0.0, 1.0, 0.3, 0.0],
            &[0.1, 0.0, 1.0, 0.2],
            &[0.0, 0.4, 0.0, 1.0],
        ]);
        let tinv = t.partial_piv_lu().inverse();
        let b = from_rows(&[&[1.0], &[0.5], &[-1.0], &[2.0]]);
        let c = Mat::identity(4, 4);
        let sys = StateSpace::new(&t * &d * &tinv, &t * &b, c.clone()).unwrap();
        let part = stable_part(&sys, 0.5).unwrap();
        assert_eq!(part.n(), 2);
        let mut ev: Vec<f64> = crate::lti::eigvals(part.a.as_ref())
            .unwrap()
            .iter()
            .map(|p| p.re)
            .collect();
        ev.sort_by(f64::total_cmp);
        assert!(
            (ev[0] + 2.0).abs() < 1e-10 && (ev[1] + 1.0).abs() < 1e-10,
            "{ev:?}"
        );
        // Same HSVs as the stable modal subsystem written down directly.
        let vs = Mat::from_fn(4, 2, |i, j| t[(i, j)]);
        let ws = Mat::from_fn(2, 4, |i, j| tinv[(i, j)]);
        let direct = StateSpace::new(
            Mat::from_fn(2, 2, |i, j| d[(i, j)]),
            &ws * &t * &b,
            &c * &vs,
        )
        .unwrap();
        let (h1, h2) = (
            crate::lti::hsvd(&part).unwrap(),
            crate::lti::hsvd(&direct).unwrap(),
        );
        for (x, y) in h1.iter().zip(&h2) {
            assert!((x - y).abs() < 1e-9 * h2[0], "{h1:?} vs {h2:?}");
        }
        // A pole exactly at -shift makes A + shift I singular.
        let at_shift = StateSpace::new(
            from_rows(&[&[-1.0, 0.0], &[0.0, 2.0]]),
            from_rows(&[&[1.0], &[1.0]]),
            Mat::identity(2, 2),
        )
        .unwrap();
        assert!(matches!(
            stable_part(&at_shift, 1.0),
            Err(LtiError::SingularMatrix { .. })
        ));
    }
}
