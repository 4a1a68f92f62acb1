//! Ground reaction force (paper Eq. 2) from the link CoM accelerations, and the CoP.
//!
//! This is the reference path (plain matrices, one call per state): the RK4 loop uses the
//! equivalent affine form `fy = f0 + c . tau` of [`super::model::Dynamics`], and the tests check
//! the two against each other.

use nalgebra::{DVector, Vector2};

use super::Result;
use super::model::Model;

/// Joint accelerations `thetadd = M^-1 (tau - H - Phi)`.
pub fn joint_accelerations(
    model: &Model,
    theta: &[f64],
    thetadot: &[f64],
    tau: &[f64],
) -> Result<DVector<f64>> {
    model.check_len(tau)?;
    let m = model.mass_matrix(theta)?;
    let rhs = DVector::from_column_slice(tau)
        - model.coriolis(theta, thetadot)?
        - model.gravity(theta)?;
    Ok(super::model::solve_mass(m, &rhs))
}

/// Accelerations of the link CoMs (paper Eq. 9): each CoM accelerates with its lower joint plus
/// the tangential (`phidd x r`) and centripetal (`-phid^2 r`) terms of its own link.
pub fn link_com_accelerations(
    model: &Model,
    theta: &[f64],
    thetadot: &[f64],
    tau: &[f64],
) -> Result<Vec<Vector2<f64>>> {
    let qdd = joint_accelerations(model, theta, thetadot, tau)?;
    let phi = model.absolute_angles(theta)?;
    let phid = model.absolute_angles(thetadot)?;
    let phidd = model.absolute_angles(qdd.as_slice())?;
    let mut a_joint = Vector2::zeros();
    let mut out = Vec::with_capacity(model.n());
    for (k, link) in model.links().iter().enumerate() {
        let (s, c) = phi[k].sin_cos();
        // d/dt (sin, cos) = phid (cos, -sin); second derivative adds -phid^2 (sin, cos).
        let acc_unit = Vector2::new(c, -s) * phidd[k] - Vector2::new(s, c) * phid[k] * phid[k];
        out.push(a_joint + acc_unit * link.lc);
        a_joint += acc_unit * link.length;
    }
    Ok(out)
}

/// GRF `F = A m + F_g` (Eq. 2): the sum of the link momenta rates plus the body weight.
pub fn grf(model: &Model, theta: &[f64], thetadot: &[f64], tau: &[f64]) -> Result<Vector2<f64>> {
    let acc = link_com_accelerations(model, theta, thetadot, tau)?;
    let mut f = Vector2::new(0.0, model.g() * model.total_mass());
    for (a, link) in acc.iter().zip(model.links()) {
        f += a * link.mass;
    }
    Ok(f)
}

/// CoP from the moment balance of the massless foot about the ankle: `xi = -tau1 / fy`
/// (docs/conventions.md sign; the paper's Eq. 3 writes `+tau1 / fy` with its own torque sign).
pub fn cop(tau1: f64, fy: f64) -> f64 {
    -tau1 / fy
}
