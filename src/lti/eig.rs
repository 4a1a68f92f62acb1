//! Eigenvalues of a real matrix and the stable / unstable / marginal classification of poles.

use super::error::LtiError;
use super::util::{check_square, fro};
use crate::linalg::C64;
use faer::MatRef;

/// Eigenvalues closer than `CLUSTER_RTOL * |A|_F` are replaced by their mean.
///
/// Why: a defective eigenvalue (a Jordan block of size k, e.g. the double zero eigenvalues of
/// a humanoid's unactuated, unstiffened directions) is perturbed by the QR algorithm's backward
/// error `u |A|` into a ring of radius about `(u |A| c)^(1/k)` (c the block's coupling); for
/// k = 2 that is up to ~1e-8 |A|, far above a pole tolerance of 1e-9, so half of each double
/// zero would be reported unstable. The mean of the ring (a trace) is well conditioned.
/// Measured on 44-state humanoid-like models with eight double-zero blocks: ring radius
/// <= 2.6e-9 |A|_F, pairwise distance <= 5.2e-9 |A|_F, so 1e-7 leaves a factor of about 20.
/// The price: genuinely distinct eigenvalues closer than this (numerically indistinguishable
/// from a multiple eigenvalue anyway) are merged too. Blocks of size >= 3 spread further
/// (~(u)^(1/3) |A|) and are not refined.
pub const CLUSTER_RTOL: f64 = 1e-7;

/// Eigenvalues of the square real matrix `a` (faer's Hessenberg-QR eigen solver), with tight
/// clusters replaced by their mean (see [`CLUSTER_RTOL`]). Complex eigenvalues come in exactly
/// conjugate pairs. Sorted by real part, then imaginary part.
pub fn eigvals(a: MatRef<'_, f64>) -> Result<Vec<C64>, LtiError> {
    let raw = eigvals_unrefined(a)?;
    let scale = fro(a);
    Ok(merge_clusters(raw, CLUSTER_RTOL * scale))
}

/// faer's eigenvalues without cluster refinement, sorted by real part then imaginary part.
pub fn eigvals_unrefined(a: MatRef<'_, f64>) -> Result<Vec<C64>, LtiError> {
    check_square("eigvals: A", a)?;
    if a.nrows() == 0 {
        return Ok(Vec::new());
    }
    let mut ev = a.eigenvalues().map_err(|_| LtiError::NoConvergence {
        what: "eigenvalue QR iteration".to_string(),
    })?;
    sort_poles(&mut ev);
    Ok(ev)
}

fn sort_poles(ev: &mut [C64]) {
    ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
}

/// Single-linkage clusters within `radius`, each replaced by its mean.
fn merge_clusters(ev: Vec<C64>, radius: f64) -> Vec<C64> {
    let n = ev.len();
    if n < 2 || radius <= 0.0 {
        return ev;
    }
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            if (ev[i] - ev[j]).norm() <= radius {
                let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                if ri != rj {
                    parent[rj] = ri;
                }
            }
        }
    }
    let mut sum = vec![C64::new(0.0, 0.0); n];
    let mut count = vec![0usize; n];
    for (i, &e) in ev.iter().enumerate() {
        let r = root(&mut parent, i);
        sum[r] += e;
        count[r] += 1;
    }
    let mut out: Vec<C64> = (0..n)
        .map(|i| {
            let r = root(&mut parent, i);
            sum[r] / count[r] as f64
        })
        .collect();
    // A cluster that straddles the real axis has a real mean up to rounding; make it exact
    // so that conjugate symmetry survives the refinement.
    for (i, e) in out.iter_mut().enumerate() {
        if count[root(&mut parent, i)] > 1 && e.im.abs() <= 1e-15 * radius.max(e.norm()) {
            e.im = 0.0;
        }
    }
    sort_poles(&mut out);
    out
}

/// Largest real part of `a`'s eigenvalues (-inf for an empty matrix).
pub fn spectral_abscissa(a: MatRef<'_, f64>) -> Result<f64, LtiError> {
    Ok(abscissa_of(&eigvals(a)?))
}

/// Largest real part of a set of poles (-inf when empty).
pub fn abscissa_of(poles: &[C64]) -> f64 {
    poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max)
}

/// How many poles lie right of `tol`, left of `-tol`, and in between.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct PoleCounts {
    pub unstable: usize,
    pub stable: usize,
    pub marginal: usize,
}

/// Unstable `Re > tol`, stable `Re < -tol`, marginal otherwise (CONVENTIONS.md).
pub fn pole_counts(poles: &[C64], tol: f64) -> PoleCounts {
    let mut c = PoleCounts::default();
    for p in poles {
        if p.re > tol {
            c.unstable += 1;
        } else if p.re < -tol {
            c.stable += 1;
        } else {
            c.marginal += 1;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{Mat, from_rows};

    #[test]
    fn eigenvalues_of_a_rotation_generator_and_a_diagonal_block() {
        let a = from_rows(&[&[0.0, -2.0, 0.0], &[2.0, 0.0, 0.0], &[0.0, 0.0, -3.0]]);
        let ev = eigvals(a.as_ref()).unwrap();
        assert_eq!(ev.len(), 3);
        assert!((ev[0].re + 3.0).abs() < 1e-12);
        assert!((ev[1] - C64::new(0.0, -2.0)).norm() < 1e-12);
        assert!((ev[2] - C64::new(0.0, 2.0)).norm() < 1e-12);
        assert_eq!(
            pole_counts(&ev, 1e-9),
            PoleCounts {
                unstable: 0,
                stable: 1,
                marginal: 2
            }
        );
    }

    /// Double zero eigenvalues (Jordan blocks) hidden by a dense orthogonal similarity must be
    /// classified marginal at tol = 1e-9, as the humanoid's are.
    #[test]
    fn jordan_blocks_at_zero_are_marginal_after_a_similarity() {
        let n = 8;
        let mut j = Mat::zeros(n, n);
        // Two 2x2 Jordan blocks at 0, a saddle +-1.5, a stable pair -1 +- 2i.
        j[(0, 1)] = 1.0;
        j[(2, 3)] = 1.0;
        j[(4, 4)] = 1.5;
        j[(5, 5)] = -1.5;
        j[(6, 6)] = -1.0;
        j[(6, 7)] = 2.0;
        j[(7, 6)] = -2.0;
        j[(7, 7)] = -1.0;
        let m = Mat::from_fn(n, n, |i, k| {
            ((i * 7 + k * 3) as f64).sin() + if i == k { 3.0 } else { 0.0 }
        });
        let q = m.qr().compute_Q();
        let a = &q * &j * q.transpose();
        let counts = pole_counts(&eigvals(a.as_ref()).unwrap(), 1e-9);
        assert_eq!(
            counts,
            PoleCounts {
                unstable: 1,
                stable: 3,
                marginal: 4
            }
        );
        // Without the refinement the ring radius is ~1e-8, above the tolerance.
        let raw = eigvals_unrefined(a.as_ref()).unwrap();
        let spread = raw
            .iter()
            .filter(|p| p.norm() < 1e-3)
            .map(|p| p.norm())
            .fold(0.0, f64::max);
        assert!(
            spread > 1e-12,
            "the test matrix should be perturbed: {spread:e}"
        );
    }

    /// A genuine slow saddle (+-1e-3) in a matrix of norm ~2e3 stays one unstable and one
    /// stable pole: the cluster radius (2e-4 here) is below their distance.
    #[test]
    fn a_slow_saddle_in_a_stiff_matrix_is_not_merged() {
        let d = [1e-3, -1e-3, 1e3, -2e3];
        let m = Mat::from_fn(4, 4, |i, k| {
            ((i * 5 + k * 2) as f64).cos() + if i == k { 2.0 } else { 0.0 }
        });
        let q = m.qr().compute_Q();
        let a = &q * Mat::from_fn(4, 4, |i, k| if i == k { d[i] } else { 0.0 }) * q.transpose();
        let ev = eigvals(a.as_ref()).unwrap();
        assert_eq!(
            pole_counts(&ev, 1e-9),
            PoleCounts {
                unstable: 2,
                stable: 2,
                marginal: 0
            }
        );
        assert!((ev[1].re + 1e-3).abs() < 1e-9 && (ev[2].re - 1e-3).abs() < 1e-9);
    }

    #[test]
    fn rejects_non_square() {
        let a = Mat::zeros(2, 3);
        assert!(matches!(
            eigvals(a.as_ref()),
            Err(LtiError::DimensionMismatch { .. })
        ));
    }
}
