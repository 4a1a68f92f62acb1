//! Forward dynamics by Cholesky factorisation of the CRBA mass matrix:
//! `a = M(q)^-1 (tau - h(q, v))`.

use super::RbdError;
use super::crba::crba;
use super::model::{Data, Model};
use super::rnea::bias;
use nalgebra::DVector;

/// Joint accelerations produced by joint forces `tau` at `(q, v)`.
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<DVector<f64>, RbdError> {
    model.check_sizes(q, Some(v))?;
    if tau.len() != model.nv {
        return Err(RbdError::Size(format!(
            "tau has {} entries, model '{}' expects nv = {}",
            tau.len(),
            model.name,
            model.nv
        )));
    }
    let h = bias(model, data, q, v);
    let m = crba(model, data, q).clone();
    let chol = m.cholesky().ok_or_else(|| {
        RbdError::Model(format!(
            "mass matrix of '{}' is not positive definite (a body without mass or inertia at \
             the end of a chain?)",
            model.name
        ))
    })?;
    Ok(chol.solve(&(tau - h)))
}

/// Kinetic energy `v^T M v / 2` (uses the twists of the last second-order pass through `v`).
pub fn kinetic_energy(model: &Model, data: &mut Data, q: &DVector<f64>, v: &DVector<f64>) -> f64 {
    let z = DVector::zeros(model.nv);
    super::kinematics::forward_kinematics_second_order(model, data, q, v, &z);
    model
        .joints
        .iter()
        .zip(&data.v)
        .map(|(j, vi)| j.inertia.kinetic_energy(vi))
        .sum()
}

/// Potential energy in the model's gravity field (zero at the world origin).
pub fn potential_energy(model: &Model, data: &mut Data, q: &DVector<f64>) -> f64 {
    super::kinematics::forward_kinematics(model, data, q);
    model
        .joints
        .iter()
        .zip(&data.o_m_i)
        .map(|(j, om)| -j.inertia.mass * model.gravity.dot(&om.act_point(&j.inertia.lever)))
        .sum()
}
