//! Recursive Newton-Euler inverse dynamics: `tau = M(q) a + h(q, v)`, with the gravity vector
//! `g(q) = rnea(q, 0, 0)` and the bias `h(q, v) = rnea(q, v, 0)` (Coriolis, centrifugal, gravity).

use super::kinematics::forward_kinematics_second_order;
use super::model::{Data, Model};
use super::spatial::Motion;
use nalgebra::DVector;

/// Joint forces that produce acceleration `a` at `(q, v)` in the model's gravity field.
pub fn rnea(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> DVector<f64> {
    forward_kinematics_second_order(model, data, q, v, a);
    // Gravity enters as an upward acceleration of the world (Featherstone's trick); it is added
    // here rather than in the kinematics so that `data.a` stays the true body acceleration.
    let a_grav = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    let mut ag = vec![Motion::ZERO; model.joints.len()];
    for (i, j) in model.joints.iter().enumerate() {
        let parent_g = match j.parent {
            Some(p) => ag[p],
            None => a_grav,
        };
        ag[i] = data.li_m_i[i].act_inv_motion(&parent_g);
        let acc = data.a[i] + ag[i];
        let inertia = &j.inertia;
        data.f[i] =
            inertia.mul_motion(&acc) + data.v[i].cross_force(&inertia.mul_motion(&data.v[i]));
    }
    let mut tau = DVector::zeros(model.nv);
    for i in (0..model.joints.len()).rev() {
        let j = &model.joints[i];
        for k in 0..j.nv() {
            tau[j.idx_v + k] = j.kind.subspace(k).dot(&data.f[i]);
        }
        if let Some(p) = j.parent {
            let fp = data.li_m_i[i].act_force(&data.f[i]);
            data.f[p] += fp;
        }
    }
    data.tau.copy_from(&tau);
    tau
}

/// Generalised gravity `g(q)`.
pub fn gravity(model: &Model, data: &mut Data, q: &DVector<f64>) -> DVector<f64> {
    let z = DVector::zeros(model.nv);
    rnea(model, data, q, &z, &z)
}

/// Nonlinear effects `h(q, v) = C(q, v) v + g(q)`.
pub fn bias(model: &Model, data: &mut Data, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
    let z = DVector::zeros(model.nv);
    rnea(model, data, q, v, &z)
}
