//! TEMPORARY stand-in for `crate::lti::lqr` until the `lti` branch is merged: the continuous
//! algebraic Riccati equation by the (determinant-scaled) matrix sign function of the
//! Hamiltonian (Roberts 1980). Same signature and result shape as the `lti` function.

use nalgebra::DMatrix;

use crate::linalg::{C64, Mat, from_na, to_na};

pub struct Lqr {
    pub k: Mat,
    pub s: Mat,
    pub poles: Vec<C64>,
}

pub fn lqr(
    a: faer::MatRef<'_, f64>,
    b: faer::MatRef<'_, f64>,
    q: faer::MatRef<'_, f64>,
    r: faer::MatRef<'_, f64>,
) -> Result<Lqr, String> {
    let (a, b, q, r) = (to_na(a), to_na(b), to_na(q), to_na(r));
    let n = a.nrows();
    let rinv = r.clone().try_inverse().ok_or("R is singular")?;
    let g = &b * &rinv * b.transpose();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(&a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    for _ in 0..100 {
        let zi = z
            .clone()
            .try_inverse()
            .ok_or("Hamiltonian has eigenvalues on the imaginary axis")?;
        let c = z.determinant().abs().powf(-1.0 / (2.0 * n as f64));
        let next = (&z * c + zi / c) * 0.5;
        let diff = (&next - &z).norm() / next.norm();
        z = next;
        if diff < 1e-13 {
            break;
        }
    }
    // sign(Z) W: [W12; W22 + I] X = -[W11 + I; W21]
    let mut lhs = DMatrix::zeros(2 * n, n);
    let mut rhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let x = lhs.svd(true, true).solve(&rhs, 1e-14)?;
    let x = (&x + x.transpose()) * 0.5;
    let k = &rinv * b.transpose() * &x;
    let acl = &a - &b * &k;
    let poles = acl
        .complex_eigenvalues()
        .iter()
        .map(|e| C64::new(e.re, e.im))
        .collect();
    Ok(Lqr {
        k: from_na(&k),
        s: from_na(&x),
        poles,
    })
}
