//! Multi-input pole placement by the Kautsky-Nichols-Van Dooren method 0 (KNV 1985): choose
//! closed-loop eigenvectors `x_j` in the admissible subspaces `S_j = null(U1^T (A - l_j I))`
//! that are as orthogonal as possible (each sweep replaces `x_j` by the projection onto `S_j` of
//! the direction orthogonal to all other eigenvectors), then `K = Z^-1 U0^T (A - X L X^-1)`
//! with `B = [U0 U1] [Z; 0]`. Well-conditioned eigenvectors make the placed poles insensitive,
//! which is the point of the "robust" method. Complex poles are handled in complex arithmetic
//! with the partner eigenvector of a conjugate pair fixed to the conjugate, so `K` is real.

use super::eig::eigvals;
use super::error::LtiError;
use super::util::{check_square, fro, shape};
use crate::linalg::{C64, Mat};
use faer::MatRef;
use faer::linalg::solvers::DenseSolveCore;

type CMat = faer::Mat<C64>;

const MAX_SWEEPS: usize = 40;

/// Gain `K` (m x n) with `eig(A - B K) = poles` (python-control / scipy `place`). Complex
/// poles must come in conjugate pairs; a pole may be repeated at most `rank(B)` times.
pub fn place(a: MatRef<'_, f64>, b: MatRef<'_, f64>, poles: &[C64]) -> Result<Mat, LtiError> {
    let n = check_square("place: A", a)?;
    if b.nrows() != n {
        return Err(LtiError::dims("place: B", format!("{n} rows"), shape(b)));
    }
    super::util::check_finite("place: B", b)?;
    if poles.len() != n {
        return Err(LtiError::dims(
            "place: poles",
            format!("{n} poles"),
            poles.len(),
        ));
    }
    if poles.iter().any(|p| !p.re.is_finite() || !p.im.is_finite()) {
        return Err(LtiError::NonFinite {
            what: "place: poles".to_string(),
        });
    }
    let m = b.ncols();
    if n == 0 {
        return Ok(Mat::zeros(m, 0));
    }
    if m == 0 {
        return Err(LtiError::PolePlacement {
            detail: "B has no columns: no input to place poles with".to_string(),
        });
    }
    let scale = 1.0 + poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let pairs = pair_poles(poles, 1e-12 * scale)?;
    // QR of B: B = U [Z; 0].
    let qr = b.qr();
    let u = qr.compute_Q();
    let z = qr.R().submatrix(0, 0, m.min(n), m).to_owned();
    let zmax = (0..m.min(n)).map(|i| z[(i, i)].abs()).fold(0.0, f64::max);
    if m > n || (0..m).any(|i| z[(i, i)].abs() <= 1e-12 * zmax.max(f64::MIN_POSITIVE)) {
        return Err(LtiError::PolePlacement {
            detail: format!("B ({}) must have full column rank <= n", shape(b)),
        });
    }
    for p in &pairs {
        let mult = pairs
            .iter()
            .filter(|q| (q.pole - p.pole).norm() <= 1e-12 * scale)
            .count();
        if mult > m {
            return Err(LtiError::PolePlacement {
                detail: format!(
                    "pole {} repeated {mult} times, more than rank(B) = {m}",
                    p.pole
                ),
            });
        }
    }
    let u0 = u.as_ref().subcols(0, m);
    let u1 = u.as_ref().subcols(m, n - m);
    let ac = to_c(a);
    // Admissible eigenvector subspaces, orthonormal bases (n x m).
    let mut bases = Vec::with_capacity(n);
    for p in &pairs {
        bases.push(admissible_basis(&ac, u1, p.pole, m)?);
    }
    // Initial eigenvectors: distinct columns of the bases (repeated poles need distinct ones).
    let mut x = CMat::zeros(n, n);
    for (j, p) in pairs.iter().enumerate() {
        let s = &bases[j];
        let col = s.col(j % m).to_owned();
        set_eigvec(&mut x, j, p, col.as_ref(), s);
    }
    let mut last_det = log_abs_det(&x);
    for _ in 0..MAX_SWEEPS {
        for j in 0..n {
            if pairs[j].partner_of.is_some() {
                continue;
            }
            let y = orthogonal_direction(&x, j, pairs[j].partner);
            let s = &bases[j];
            let proj = s * (s.adjoint() * &y);
            set_eigvec(&mut x, j, &pairs[j], proj.col(0), s);
        }
        let det = log_abs_det(&x);
        if (det - last_det).abs() < 1e-8 {
            break;
        }
        last_det = det;
    }
    // A - B K = X L X^-1  =>  K = Z^-1 U0^T (A - X L X^-1).
    let xinv = x.partial_piv_lu().inverse();
    let xl = CMat::from_fn(n, n, |i, j| x[(i, j)] * pairs[j].pole);
    let target = &xl * &xinv;
    let mut rhs = Mat::from_fn(n, n, |i, j| a[(i, j)] - target[(i, j)].re);
    rhs = u0.transpose() * &rhs;
    let zinv = z.partial_piv_lu().inverse();
    let k = &zinv * &rhs;
    if !super::util::all_finite(k.as_ref()) {
        return Err(LtiError::PolePlacement {
            detail: "the eigenvector matrix is singular".to_string(),
        });
    }
    // Check the placement: each requested pole must be matched by a closed-loop pole.
    let achieved = eigvals((a - b * &k).as_ref())?;
    let err = match_error(poles, &achieved);
    let tol = 1e-6 * (scale + fro(a));
    if err > tol {
        return Err(LtiError::PolePlacement {
            detail: format!(
                "closed-loop poles differ from the requested ones by {err:.3e} (is (A, B) controllable?)"
            ),
        });
    }
    Ok(k)
}

#[derive(Debug, Clone, Copy)]
struct Placed {
    pole: C64,
    /// For the Im > 0 member of a conjugate pair: index of its partner.
    partner: Option<usize>,
    /// For the Im < 0 member: index of the member it is the conjugate of.
    partner_of: Option<usize>,
}

/// Orders poles: real ones, then conjugate pairs (Im > 0 first), checking the pairing.
fn pair_poles(poles: &[C64], tol: f64) -> Result<Vec<Placed>, LtiError> {
    let mut out = Vec::with_capacity(poles.len());
    let mut used = vec![false; poles.len()];
    for (i, p) in poles.iter().enumerate() {
        if p.im.abs() <= tol {
            used[i] = true;
            out.push(Placed {
                pole: C64::new(p.re, 0.0),
                partner: None,
                partner_of: None,
            });
        }
    }
    for i in 0..poles.len() {
        if used[i] || poles[i].im < 0.0 {
            continue;
        }
        let p = poles[i];
        let j = (0..poles.len())
            .find(|&j| !used[j] && poles[j].im < 0.0 && (poles[j] - p.conj()).norm() <= tol)
            .ok_or_else(|| LtiError::PolePlacement {
                detail: format!("complex pole {p} has no conjugate partner"),
            })?;
        used[i] = true;
        used[j] = true;
        let k = out.len();
        out.push(Placed {
            pole: p,
            partner: Some(k + 1),
            partner_of: None,
        });
        out.push(Placed {
            pole: p.conj(),
            partner: None,
            partner_of: Some(k),
        });
    }
    if let Some(i) = used.iter().position(|u| !u) {
        return Err(LtiError::PolePlacement {
            detail: format!("complex pole {} has no conjugate partner", poles[i]),
        });
    }
    Ok(out)
}

fn to_c(a: MatRef<'_, f64>) -> CMat {
    CMat::from_fn(a.nrows(), a.ncols(), |i, j| C64::new(a[(i, j)], 0.0))
}

/// Orthonormal basis of `null(U1^T (A - l I))` (n x m).
fn admissible_basis(ac: &CMat, u1: MatRef<'_, f64>, l: C64, m: usize) -> Result<CMat, LtiError> {
    let n = ac.nrows();
    if n == m {
        return Ok(CMat::identity(n, n));
    }
    let shifted = CMat::from_fn(n, n, |i, j| {
        ac[(i, j)] - if i == j { l } else { C64::new(0.0, 0.0) }
    });
    let mj = to_c(u1.transpose()) * &shifted;
    let svd = mj.svd().map_err(|_| LtiError::NoConvergence {
        what: "SVD in pole placement".to_string(),
    })?;
    Ok(svd.V().subcols(n - m, m).to_owned())
}

fn set_eigvec(x: &mut CMat, j: usize, p: &Placed, v: faer::ColRef<'_, C64>, s: &CMat) {
    let n = x.nrows();
    let mut v = v.to_owned();
    if p.partner.is_none() {
        // A real pole has a real admissible subspace: keep the eigenvector real.
        let mut re = faer::Col::<C64>::from_fn(n, |i| C64::new(v[i].re, 0.0));
        if re.norm_l2() < 1e-8 * v.norm_l2() {
            re = faer::Col::<C64>::from_fn(n, |i| C64::new(v[i].im, 0.0));
        }
        let proj = s * (s.adjoint() * &re);
        v = faer::Col::<C64>::from_fn(n, |i| C64::new(proj[i].re, 0.0));
    }
    let nrm = v.norm_l2();
    if nrm > 0.0 {
        for i in 0..n {
            v[i] /= nrm;
        }
    }
    for i in 0..n {
        x[(i, j)] = v[i];
    }
    if let Some(k) = p.partner {
        for i in 0..n {
            x[(i, k)] = v[i].conj();
        }
    }
}

/// Unit vector orthogonal to every column of `x` except `j` (and its conjugate partner,
/// which moves with it).
fn orthogonal_direction(x: &CMat, j: usize, partner: Option<usize>) -> CMat {
    let n = x.nrows();
    let others: Vec<usize> = (0..n).filter(|&c| c != j && Some(c) != partner).collect();
    let xo = CMat::from_fn(n, others.len(), |i, c| x[(i, others[c])]);
    let q = xo.qr().compute_Q();
    // The last column of the full Q is orthogonal to range(xo); with a partner removed too,
    // take the component of the current x_j in the complement instead.
    if partner.is_none() {
        q.as_ref().subcols(n - 1, 1).to_owned()
    } else {
        let k = others.len();
        let comp = q.as_ref().subcols(k, n - k).to_owned();
        let xj = CMat::from_fn(n, 1, |i, _| x[(i, j)]);
        let y = &comp * (comp.adjoint() * &xj);
        if y.norm_l2() > 1e-12 {
            y
        } else {
            comp.as_ref().subcols(0, 1).to_owned()
        }
    }
}

fn log_abs_det(x: &CMat) -> f64 {
    let lu = x.partial_piv_lu();
    let u = lu.U();
    (0..x.nrows()).map(|i| u[(i, i)].norm().ln()).sum()
}

/// Largest distance from a requested pole to its greedily matched achieved pole.
fn match_error(want: &[C64], got: &[C64]) -> f64 {
    let mut free: Vec<C64> = got.to_vec();
    let mut worst: f64 = 0.0;
    for w in want {
        let (idx, d) = free
            .iter()
            .enumerate()
            .map(|(i, g)| (i, (g - w).norm()))
            .fold((usize::MAX, f64::INFINITY), |acc, x| {
                if x.1 < acc.1 { x } else { acc }
            });
        if idx == usize::MAX {
            return f64::INFINITY;
        }
        worst = worst.max(d);
        free.swap_remove(idx);
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;

    #[test]
    fn single_input_double_integrator() {
        // s^2 + k2 s + k1 = (s + 1)(s + 2): K = [2, 3].
        let a = from_rows(&[&[0.0, 1.0], &[0.0, 0.0]]);
        let b = from_rows(&[&[0.0], &[1.0]]);
        let k = place(
            a.as_ref(),
            b.as_ref(),
            &[C64::new(-1.0, 0.0), C64::new(-2.0, 0.0)],
        )
        .unwrap();
        assert!((k[(0, 0)] - 2.0).abs() < 1e-12);
        assert!((k[(0, 1)] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn multi_input_with_complex_and_repeated_poles() {
        let a = from_rows(&[
            &[0.0, 1.0, 0.0, 0.0],
            &[2.0, 0.0, 1.0, 0.0],
            &[0.0, 0.0, 0.0, 1.0],
            &[1.0, 0.0, -3.0, 0.5],
        ]);
        let b = from_rows(&[&[0.0, 0.0], &[1.0, 0.0], &[0.0, 0.0], &[0.3, 1.0]]);
        let want = [
            C64::new(-1.0, 2.0),
            C64::new(-1.0, -2.0),
            C64::new(-3.0, 0.0),
            C64::new(-3.0, 0.0),
        ];
        let k = place(a.as_ref(), b.as_ref(), &want).unwrap();
        let got = eigvals((&a - &b * &k).as_ref()).unwrap();
        assert!(match_error(&want, &got) < 1e-8, "{got:?}");
    }

    #[test]
    fn unpaired_complex_pole_and_uncontrollable_pair_are_errors() {
        let a = from_rows(&[&[0.0, 1.0], &[0.0, 0.0]]);
        let b = from_rows(&[&[0.0], &[1.0]]);
        assert!(
            place(
                a.as_ref(),
                b.as_ref(),
                &[C64::new(-1.0, 1.0), C64::new(-1.0, 0.0)]
            )
            .is_err()
        );
        let a2 = from_rows(&[&[1.0, 0.0], &[0.0, 2.0]]);
        let b2 = from_rows(&[&[1.0], &[0.0]]);
        assert!(matches!(
            place(
                a2.as_ref(),
                b2.as_ref(),
                &[C64::new(-1.0, 0.0), C64::new(-2.0, 0.0)]
            ),
            Err(LtiError::PolePlacement { .. })
        ));
    }
}
