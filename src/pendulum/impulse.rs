//! An impulse at the CoM from rest: the joint-velocity jump `M^-1 Jx^T p`.

use nalgebra::DVector;

use super::Result;
use super::model::Model;

/// Joint velocities right after a horizontal impulse `p` (kg m/s, +x forward) at the CoM.
///
/// Each link receives `p m_i / m` at its CoM, whose generalised impulse sums to `Jx^T p`
/// (`Jx` = x-row of the CoM Jacobian); the momentum balance `M dthetadot = Jx^T p` gives the jump.
pub fn velocity_jump(model: &Model, theta: &[f64], p: f64) -> Result<DVector<f64>> {
    let m = model.mass_matrix(theta)?;
    let rhs = model.com_jacobian_x(theta)? * p;
    Ok(super::model::solve_mass(m, &rhs))
}
