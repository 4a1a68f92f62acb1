//! Constrained forward dynamics of the welded robot (the KKT system)
//! `M qdd + h = S^T tau + Jc^T fc`, `Jc qdd + Jcdot qdot = 0`, solved through the Schur
//! complement `Jc M^-1 Jc^T` (the contact-space inverse inertia).

use super::HumanoidError;
use super::constraints::{contact_drift, contact_jacobian};
use super::robot::Robot;
use crate::rbd::{self, Data};
use nalgebra::DVector;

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
