//! Constrained forward dynamics of the welded robot (the KKT system)
//! `M qdd + h = S^T tau + Jc^T fc`, `Jc qdd + Jcdot qdot = 0`, solved through the Schur
//! complement `Jc M^-1 Jc^T` (the contact-space inverse inertia).

use super::HumanoidError;
use super::constraints::{contact_drift, contact_jacobian};
use super::robot::Robot;
use crate::rbd::{self, Data};
use nalgebra::{DMatrix, DVector};

/// Joint accelerations and the contact wrenches (in the feet's LOCAL frames) that hold the
/// feet still.
#[derive(Clone, Debug)]
pub struct ConstrainedAcceleration {
    pub qdd: DVector<f64>,
    pub fc: DVector<f64>,
}

pub fn constrained_forward_dynamics(
    robot: &Robot,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<ConstrainedAcceleration, HumanoidError> {
    let model = &robot.model;
    let h = rbd::bias(model, data, q, v);
    let drift = contact_drift(robot, data, q, v);
    let jc = contact_jacobian(robot, data, q);
    let m = rbd::crba(model, data, q).clone();
    let chol = m.cholesky().ok_or_else(|| {
        HumanoidError::Numerics("mass matrix is not positive definite".to_string())
    })?;
    let mut rhs = -h;
    for (i, &iv) in robot.actuated.iter().enumerate() {
        rhs[iv] += tau[i];
    }
    let a_free = chol.solve(&rhs);
    let minv_jct = chol.solve(&jc.transpose());
    let schur = &jc * &minv_jct;
    let schur_chol = schur.cholesky().ok_or_else(|| {
        HumanoidError::Numerics(
            "Jc M^-1 Jc^T is singular: the foot constraints are redundant (two feet on one body?)"
                .to_string(),
        )
    })?;
    let fc = schur_chol.solve(&(-drift - &jc * &a_free));
    let qdd = a_free + minv_jct * &fc;
    Ok(ConstrainedAcceleration { qdd, fc })
}

/// The constrained accelerations at rest (`v = 0`) and their exact derivative with respect to
/// the configuration through its tangent space (nv x nv, column `k` along velocity coordinate
/// `k`, as [`crate::rbd::Model::integrate`] perturbs `q`).
///
/// Differentiating `M qdd + g = S^T tau + Jc^T fc`, `Jc qdd = 0` gives the same KKT system for
/// `(dqdd, dfc)` with right-hand sides `-d(M qdd + g) + dJc^T fc` and `-dJc qdd`. The drift
/// `Jcdot v` is quadratic in `v`, so its configuration derivative vanishes at rest.
pub fn constrained_dynamics_derivative_at_rest(
    robot: &Robot,
    data: &mut Data,
    q: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<(ConstrainedAcceleration, DMatrix<f64>), HumanoidError> {
    let model = &robot.model;
    let nv = model.nv;
    let rest = constrained_forward_dynamics(robot, data, q, &DVector::zeros(nv), tau)?;
    let mut r1 = -rbd::rnea_derivative_at_rest(model, data, q, &rest.qdd);
    let mut r2 = DMatrix::zeros(6 * robot.feet.len(), nv);
    for (p, &f) in robot.feet.iter().enumerate() {
        let fc = rest.fc.rows(6 * p, 6);
        for (k, dj) in rbd::frame_jacobian_derivative(model, data, q, f)
            .iter()
            .enumerate()
        {
            r1.column_mut(k).gemv_tr(1.0, dj, &fc, 1.0);
            r2.column_mut(k)
                .rows_mut(6 * p, 6)
                .gemv(-1.0, dj, &rest.qdd, 0.0);
        }
    }
    let jc = contact_jacobian(robot, data, q);
    let chol = rbd::crba(model, data, q)
        .clone()
        .cholesky()
        .ok_or_else(|| HumanoidError::Numerics("mass matrix is not positive definite".into()))?;
    let minv_jct = chol.solve(&jc.transpose());
    let minv_r1 = chol.solve(&r1);
    let schur = (&jc * &minv_jct)
        .cholesky()
        .ok_or_else(|| HumanoidError::Numerics("Jc M^-1 Jc^T is singular".into()))?;
    let dfc = schur.solve(&(r2 - &jc * &minv_r1));
    Ok((rest, minv_r1 + minv_jct * dfc))
}
