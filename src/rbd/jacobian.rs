//! Frame Jacobians in the frame's own (LOCAL) coordinates and their drift `Jdot qdot`.

use super::kinematics::{
    forward_kinematics_second_order, frame_acceleration, frame_classical_acceleration,
    frame_placement,
};
use super::model::{Data, Model};
use super::spatial::Motion;
use nalgebra::{DMatrix, DVector};

/// `J` (6 x nv) with `[v; omega]_frame = J v` in LOCAL coordinates, after forward kinematics.
/// Writes into `out` (resized if needed) so that a caller can reuse the buffer.
pub fn frame_jacobian(model: &Model, data: &Data, frame: usize, out: &mut DMatrix<f64>) {
    if out.nrows() != 6 || out.ncols() != model.nv {
        *out = DMatrix::zeros(6, model.nv);
    } else {
        out.fill(0.0);
    }
    let Some(parent) = model.frames[frame].parent_joint else {
        return;
    };
    let o_m_f_inv = frame_placement(model, data, frame).inverse();
    let mut j = Some(parent);
    while let Some(ji) = j {
        let joint = &model.joints[ji];
        let f_m_j = o_m_f_inv.compose(&data.o_m_i[ji]);
        for k in 0..joint.nv() {
            let col = f_m_j.act_motion(&joint.kind.subspace(k)).to_vector();
            out.set_column(joint.idx_v + k, &col);
        }
        j = joint.parent;
    }
}

/// A frame's accelerations at zero joint acceleration, in its LOCAL frame: the drift terms of
/// the contact constraints it can carry.
#[derive(Debug, Clone, Copy)]
pub struct FrameDrift {
    /// `Jdot v` of the LOCAL frame Jacobian (the spatial acceleration): the drift of a 6-D weld
    /// that holds the frame's twist at zero.
    pub spatial: Motion,
    /// The classical acceleration of the frame origin (`a + omega x v` in the linear part): the
    /// drift of a point contact.
    pub classical: Motion,
}

/// Both drifts of `frame` at `(q, v)`, from one second-order kinematics pass.
pub fn frame_drift(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    frame: usize,
) -> FrameDrift {
    forward_kinematics_second_order(model, data, q, v, &DVector::zeros(model.nv));
    FrameDrift {
        spatial: frame_acceleration(model, data, frame),
        classical: frame_classical_acceleration(model, data, frame),
    }
}
