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

/// The velocity jump of an impulse `p` under `impulse`: [`velocity_jump`], or that direction
/// scaled so that the CoM velocity jumps by exactly `p / m` (`ImpulseModel::ComMomentum`).
pub fn velocity_jump_as(
    model: &Model,
    theta: &[f64],
    p: f64,
    impulse: super::settings::ImpulseModel,
) -> Result<DVector<f64>> {
    let jump = velocity_jump(model, theta, p)?;
    match impulse {
        super::settings::ImpulseModel::MassShared => Ok(jump),
        super::settings::ImpulseModel::ComMomentum => {
            // CoM velocity of the mass-shared jump: Jx M^-1 Jx^T p (< p / m, since the links
            // are coupled); rescale to p / m.
            let vx = model.com_jacobian_x(theta)?.dot(&jump);
            let want = p / model.total_mass();
            if p == 0.0 {
                return Ok(jump);
            }
            if !(vx.is_finite() && vx.abs() > 0.0) {
                return Err(super::PendulumError::Settings(
                    "impulse = \"com_momentum\": the CoM cannot move horizontally at this pose"
                        .into(),
                ));
            }
            Ok(jump * (want / vx))
        }
    }
}
