//! 6-D welds of the foot frames to the ground: the contact Jacobian `Jc` (6k x nv, each foot's
//! LOCAL frame Jacobian) and its drift `Jcdot qdot`.

use super::robot::Robot;
use crate::rbd::{self, Data};
use nalgebra::{DMatrix, DVector};

/// Stacked LOCAL Jacobians of the foot frames at `q` (runs forward kinematics).
pub fn contact_jacobian(robot: &Robot, data: &mut Data, q: &DVector<f64>) -> DMatrix<f64> {
    let model = &robot.model;
    rbd::forward_kinematics(model, data, q);
    let mut jc = DMatrix::zeros(6 * robot.feet.len(), model.nv);
    let mut j = DMatrix::zeros(6, model.nv);
    for (k, &f) in robot.feet.iter().enumerate() {
        rbd::frame_jacobian(model, data, f, &mut j);
        jc.rows_mut(6 * k, 6).copy_from(&j);
    }
    jc
}

/// `Jcdot qdot`: each foot frame's spatial acceleration at zero joint acceleration. The weld
/// holds the foot's LOCAL twist at zero, so its time derivative, the spatial (not classical)
/// acceleration, is what must vanish.
pub fn contact_drift(
    robot: &Robot,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> DVector<f64> {
    let model = &robot.model;
    let mut out = DVector::zeros(6 * robot.feet.len());
    if v.iter().all(|&x| x == 0.0) {
        return out;
    }
    let z = DVector::zeros(model.nv);
    rbd::forward_kinematics_second_order(model, data, q, v, &z);
    for (k, &f) in robot.feet.iter().enumerate() {
        let a = rbd::kinematics::frame_acceleration(model, data, f).to_vector();
        out.rows_mut(6 * k, 6).copy_from(&a);
    }
    out
}
