//! Small shared helpers: argument checks and symmetric-matrix chores.

use super::error::LtiError;
use crate::linalg::Mat;
use faer::MatRef;

pub(crate) fn shape(m: MatRef<'_, f64>) -> String {
    format!("{}x{}", m.nrows(), m.ncols())
}

pub(crate) fn check_finite(what: &str, m: MatRef<'_, f64>) -> Result<(), LtiError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(LtiError::NonFinite {
                    what: what.to_string(),
                });
            }
        }
    }
    Ok(())
}

pub(crate) fn check_shape(
    what: &str,
    m: MatRef<'_, f64>,
    rows: usize,
    cols: usize,
) -> Result<(), LtiError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(LtiError::dims(what, format!("{rows}x{cols}"), shape(m)));
    }
    check_finite(what, m)
}

pub(crate) fn check_square(what: &str, m: MatRef<'_, f64>) -> Result<usize, LtiError> {
    if m.nrows() != m.ncols() {
        return Err(LtiError::dims(what, "a square matrix", shape(m)));
    }
    check_finite(what, m)?;
    Ok(m.nrows())
}

/// (M + M^T) / 2: solvers return symmetric matrices exactly, not up to rounding.
pub(crate) fn symmetrise(m: MatRef<'_, f64>) -> Mat {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

/// Frobenius norm. A plain sum of squares: faer's `norm_l2` guards every element against
/// overflow with three scaled accumulators, which made it as costly as the LU inverse in each
/// sign-function step. The guarded norm is the fallback when the sum leaves the range where
/// squaring is exact enough (above 1e150 or below 1e-150 in magnitude).
pub(crate) fn fro(m: MatRef<'_, f64>) -> f64 {
    let ss = sum_of_squares(m);
    if ss.is_finite() && (1e-300..=1e300).contains(&ss) {
        ss.sqrt()
    } else if ss == 0.0 && is_zero(m) {
        0.0
    } else {
        m.norm_l2()
    }
}

fn is_zero(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)] == 0.0))
}

/// `sum m_ij^2` with four independent accumulators over each contiguous column.
fn sum_of_squares(m: MatRef<'_, f64>) -> f64 {
    let mut acc = [0.0f64; 4];
    for j in 0..m.ncols() {
        let col = m.col(j);
        if let Some(c) = col.try_as_col_major() {
            let s = c.as_slice();
            let mut chunks = s.chunks_exact(4);
            for ch in &mut chunks {
                for k in 0..4 {
                    acc[k] += ch[k] * ch[k];
                }
            }
            for (k, x) in chunks.remainder().iter().enumerate() {
                acc[k] += x * x;
            }
        } else {
            for i in 0..m.nrows() {
                let x = col[i];
                acc[i % 4] += x * x;
            }
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

pub(crate) fn all_finite(m: MatRef<'_, f64>) -> bool {
    check_finite("", m).is_ok()
}

/// Weights above this overflow the Riccati solvers' products (`X B R^-1 B^T X` squares them).
pub(crate) const MAX_WEIGHT: f64 = 1e150;

/// A weight whose entries the Riccati solvers can square without overflow.
fn check_weight_magnitude(what: &str, m: MatRef<'_, f64>) -> Result<(), LtiError> {
    let largest = crate::linalg::max_abs(m);
    if largest > MAX_WEIGHT {
        return Err(LtiError::InvalidArgument {
            what: what.to_string(),
            detail: format!(
                "has an entry of magnitude {largest:e}, above {MAX_WEIGHT:e}, which the Riccati \
                 solvers cannot square in double precision; only the ratio of Q and R sets the \
                 LQR gain, so scale both down together"
            ),
        });
    }
    Ok(())
}

/// The symmetric positive definite check used for weights: entries below [`MAX_WEIGHT`],
/// symmetric to 1e-10 relative and a Cholesky factor exists.
pub(crate) fn check_spd(what: &str, m: MatRef<'_, f64>) -> Result<(), LtiError> {
    check_weight_magnitude(what, m)?;
    let scale = fro(m).max(f64::MIN_POSITIVE);
    let asym = fro((m - m.transpose()).as_ref());
    if asym > 1e-10 * scale {
        return Err(LtiError::NotPositiveDefinite {
            what: format!("{what} (not symmetric: |M - M^T|_F = {asym:e})"),
        });
    }
    symmetrise(m)
        .llt(faer::Side::Lower)
        .map(|_| ())
        .map_err(|_| LtiError::NotPositiveDefinite {
            what: what.to_string(),
        })
}

/// Symmetric positive semidefinite check (smallest eigenvalue >= -1e-12 * scale).
pub(crate) fn check_psd(what: &str, m: MatRef<'_, f64>) -> Result<(), LtiError> {
    check_weight_magnitude(what, m)?;
    let scale = fro(m).max(f64::MIN_POSITIVE);
    let asym = fro((m - m.transpose()).as_ref());
    if asym > 1e-10 * scale {
        return Err(LtiError::InvalidArgument {
            what: what.to_string(),
            detail: format!("must be symmetric, |M - M^T|_F = {asym:e}"),
        });
    }
    let ev = symmetrise(m)
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .map_err(|_| LtiError::NoConvergence {
            what: format!("symmetric eigenvalues of {what}"),
        })?;
    if let Some(&lo) = ev.first()
        && lo < -1e-12 * scale
    {
        return Err(LtiError::InvalidArgument {
            what: what.to_string(),
            detail: format!("must be positive semidefinite, smallest eigenvalue {lo:e}"),
        });
    }
    Ok(())
}

/// A seeded stream of uniform numbers in `[-0.5, 0.5)` (a 64-bit LCG, its top 53 bits) for
/// test matrices and MSR's rounding check.
pub(crate) fn uniform_stream(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_weight_is_refused_for_its_size_not_as_indefinite() {
        let r = Mat::from_fn(1, 1, |_, _| 1e308);
        let msg = check_spd("R", r.as_ref()).unwrap_err().to_string();
        assert!(
            msg.contains("1e308") && msg.contains("scale both down"),
            "{msg}"
        );
        let q = Mat::identity(2, 2) * 1e200;
        assert!(
            check_psd("Q", q.as_ref())
                .unwrap_err()
                .to_string()
                .contains("1e200")
        );
        // Large but representable weights pass.
        let ok = Mat::identity(2, 2) * 1e100;
        assert!(check_spd("R", ok.as_ref()).is_ok() && check_psd("Q", ok.as_ref()).is_ok());
    }

    #[test]
    fn fro_agrees_with_the_guarded_norm_at_every_scale() {
        let mut next = uniform_stream(3);
        let base = Mat::from_fn(37, 29, |_, _| next());
        for scale in [1.0, 1e-200, 1e200, 1e-160, 1e160] {
            let m = Mat::from_fn(37, 29, |i, j| scale * base[(i, j)]);
            let want = m.norm_l2();
            for got in [fro(m.as_ref()), fro(m.transpose())] {
                assert!(
                    (got - want).abs() <= 1e-14 * want,
                    "{scale:e}: {got:e} vs {want:e}"
                );
            }
        }
        assert_eq!(fro(Mat::zeros(5, 4).as_ref()), 0.0);
        assert_eq!(fro(Mat::zeros(0, 0).as_ref()), 0.0);
        let mut bad = base.clone();
        bad[(3, 4)] = f64::NAN;
        assert!(fro(bad.as_ref()).is_nan());
        bad[(3, 4)] = f64::INFINITY;
        assert_eq!(fro(bad.as_ref()), f64::INFINITY);
    }
}
