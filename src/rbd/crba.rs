//! Composite rigid-body algorithm: the joint-space mass matrix `M(q)`.

use super::kinematics::forward_kinematics;
use super::model::{Data, Model};
use nalgebra::{DMatrix, DVector};

/// Fills `data.m` (both triangles) with `M(q)` and returns a reference to it.
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &DVector<f64>) -> &'a DMatrix<f64> {
    forward_kinematics(model, data, q);
    crba_at_placements(model, data)
}

/// [`crba`] at the joint placements already in `data` (from any forward-kinematics pass at
/// `q`, e.g. the bias pass of a simulation step), without recomputing them.
pub fn crba_at_placements<'a>(model: &Model, data: &'a mut Data) -> &'a DMatrix<f64> {
    let n = model.joints.len();
    for i in 0..n {
        data.ycrb[i] = model.joints[i].inertia;
    }
    for i in (0..n).rev() {
        if let Some(p) = model.joints[i].parent {
            let yi = data.ycrb[i].transformed(&data.li_m_i[i]);
            data.ycrb[p] += yi;
        }
    }
    data.m.fill(0.0);
    for i in 0..n {
        let ji = &model.joints[i];
        for k in 0..ji.nv() {
            let col = ji.idx_v + k;
            // F = Ic_i S_ik, carried down to the root as a wrench.
            let mut f = data.ycrb[i].mul_motion(&ji.kind.subspace(k));
            let mut j = i;
            loop {
                let jj = &model.joints[j];
                for l in 0..jj.nv() {
                    let row = jj.idx_v + l;
                    let val = jj.kind.subspace(l).dot(&f);
                    data.m[(row, col)] = val;
                    data.m[(col, row)] = val;
                }
                match jj.parent {
                    Some(p) => {
                        f = data.li_m_i[j].act_force(&f);
                        j = p;
                    }
                    None => break,
                }
            }
        }
    }
    &data.m
}
