//! Centre of mass of the whole tree and its Jacobian (world coordinates).

use super::kinematics::forward_kinematics;
use super::model::{Data, Model};
use nalgebra::{DMatrix, DVector, Vector3};

/// World position of the centre of mass at `q`.
pub fn center_of_mass(model: &Model, data: &mut Data, q: &DVector<f64>) -> Vector3<f64> {
    forward_kinematics(model, data, q);
    let mut moment = Vector3::zeros();
    for (j, om) in model.joints.iter().zip(&data.o_m_i) {
        moment += om.act_point(&j.inertia.lever) * j.inertia.mass;
    }
    moment / model.mass()
}

/// `Jcom` (3 x nv) with `d com / dt = Jcom v`.
pub fn com_jacobian(model: &Model, data: &mut Data, q: &DVector<f64>) -> DMatrix<f64> {
    forward_kinematics(model, data, q);
    let n = model.joints.len();
    for i in 0..n {
        let j = &model.joints[i];
        data.subtree_mass[i] = j.inertia.mass;
        data.subtree_moment[i] = data.o_m_i[i].act_point(&j.inertia.lever) * j.inertia.mass;
    }
    for i in (0..n).rev() {
        if let Some(p) = model.joints[i].parent {
            data.subtree_mass[p] += data.subtree_mass[i];
            let m = data.subtree_moment[i];
            data.subtree_moment[p] += m;
        }
    }
    let total = model.mass();
    let mut jc = DMatrix::zeros(3, model.nv);
    for i in 0..n {
        let j = &model.joints[i];
        for k in 0..j.nv() {
            // The joint's motion in world coordinates at the world origin moves every body of
            // its subtree; the subtree's CoM velocity is `v_o + omega_o x c`.
            let s = data.o_m_i[i].act_motion(&j.kind.subspace(k));
            let col = (s.linear * data.subtree_mass[i] + s.angular.cross(&data.subtree_moment[i]))
                / total;
            jc.set_column(j.idx_v + k, &col);
        }
    }
    jc
}
