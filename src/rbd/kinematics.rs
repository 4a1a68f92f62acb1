//! Forward kinematics: joint placements, body twists and accelerations, frame placements.

use super::model::{Data, Model};
use super::spatial::{Motion, SE3};
use nalgebra::DVector;

/// Placements `liMi` and `oMi` of every joint at configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &DVector<f64>) {
    for (i, j) in model.joints.iter().enumerate() {
        let jm = j.kind.transform(&q.as_slice()[j.idx_q..j.idx_q + j.nq()]);
        data.li_m_i[i] = j.placement.compose(&jm);
        data.o_m_i[i] = match j.parent {
            Some(p) => data.o_m_i[p].compose(&data.li_m_i[i]),
            None => data.li_m_i[i],
        };
    }
}

/// Placements plus body twists `data.v` and spatial accelerations `data.a` (LOCAL, without
/// gravity) for joint velocity `v` and acceleration `a`.
pub fn forward_kinematics_second_order(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) {
    forward_kinematics(model, data, q);
    for (i, j) in model.joints.iter().enumerate() {
        let (iv, nv) = (j.idx_v, j.nv());
        let vj = j.kind.velocity(&v.as_slice()[iv..iv + nv]);
        let aj = j.kind.velocity(&a.as_slice()[iv..iv + nv]);
        let (vp, ap) = match j.parent {
            Some(p) => (data.v[p], data.a[p]),
            None => (Motion::ZERO, Motion::ZERO),
        };
        let vi = data.li_m_i[i].act_inv_motion(&vp) + vj;
        // The joint subspaces are constant in the child frame, so the only velocity-product
        // term is the transport `v_i x v_J`.
        data.a[i] = data.li_m_i[i].act_inv_motion(&ap) + aj + vi.cross(&vj);
        data.v[i] = vi;
    }
}

/// World placement of a frame (after [`forward_kinematics`]).
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> SE3 {
    let f = &model.frames[frame];
    match f.parent_joint {
        Some(j) => data.o_m_i[j].compose(&f.placement),
        None => f.placement,
    }
}

/// Frame twist in the frame's own (LOCAL) coordinates (after the second-order pass).
pub fn frame_velocity(model: &Model, data: &Data, frame: usize) -> Motion {
    let f = &model.frames[frame];
    match f.parent_joint {
        Some(j) => f.placement.act_inv_motion(&data.v[j]),
        None => Motion::ZERO,
    }
}

/// Frame spatial acceleration in LOCAL coordinates (after the second-order pass). With zero
/// joint acceleration this is `Jdot qdot` of the LOCAL frame Jacobian.
pub fn frame_acceleration(model: &Model, data: &Data, frame: usize) -> Motion {
    let f = &model.frames[frame];
    match f.parent_joint {
        Some(j) => f.placement.act_inv_motion(&data.a[j]),
        None => Motion::ZERO,
    }
}

/// Classical acceleration of the frame origin (linear part `a + omega x v`) with the spatial
/// angular acceleration, LOCAL coordinates.
pub fn frame_classical_acceleration(model: &Model, data: &Data, frame: usize) -> Motion {
    let v = frame_velocity(model, data, frame);
    let a = frame_acceleration(model, data, frame);
    Motion::new(a.linear + v.angular.cross(&v.linear), a.angular)
}
