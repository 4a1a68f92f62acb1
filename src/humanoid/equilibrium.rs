//! Equilibrium torques: the minimum-norm `tau0` with `S^T tau0 + Jc^T fc0 = g(q0)`
//! (docs/conventions.md). The contact wrenches are free; among the torque/wrench pairs that hold the
//! robot, the one with least joint effort is chosen, which also fixes the internal wrench
//! between the feet.

use super::HumanoidError;
use super::constraints::contact_jacobian;
use super::robot::Robot;
use crate::rbd::{self, Data};
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Debug)]
pub struct Equilibrium {
    pub tau0: DVector<f64>,
    pub fc0: DVector<f64>,
    /// `|S^T tau0 + Jc^T fc0 - g(q0)|_inf`.
    pub residual: f64,
}

pub fn equilibrium(robot: &Robot, data: &mut Data) -> Result<Equilibrium, HumanoidError> {
    let (nv, na) = (robot.nv(), robot.na());
    let g = rbd::gravity(&robot.model, data, &robot.q0);
    let jc = contact_jacobian(robot, data, &robot.q0);
    let nc = jc.nrows();
    // KKT of  min |tau|^2 / 2  s.t.  [S^T Jc^T] [tau; fc] = g. The Hessian is singular in fc,
    // but positive definite on the constraint's null space because Jc has full row rank.
    let nz = na + nc;
    let mut k = DMatrix::zeros(nz + nv, nz + nv);
    for i in 0..na {
        k[(i, i)] = 1.0;
    }
    let mut a = DMatrix::zeros(nv, nz);
    for (i, &iv) in robot.actuated.iter().enumerate() {
        a[(iv, i)] = 1.0;
    }
    a.columns_mut(na, nc).copy_from(&jc.transpose());
    k.view_mut((nz, 0), (nv, nz)).copy_from(&a);
    k.view_mut((0, nz), (nz, nv)).copy_from(&a.transpose());
    let mut rhs = DVector::zeros(nz + nv);
    rhs.rows_mut(nz, nv).copy_from(&g);
    let sol = k.lu().solve(&rhs).ok_or_else(|| {
        HumanoidError::Numerics(
            "equilibrium KKT system is singular: the feet cannot carry the robot's weight with \
             these joints (check the foot frames)"
                .to_string(),
        )
    })?;
    let tau0 = sol.rows(0, na).into_owned();
    let fc0 = sol.rows(na, nc).into_owned();
    let residual = (&a * sol.rows(0, nz) - &g).amax();
    Ok(Equilibrium {
        tau0,
        fc0,
        residual,
    })
}
