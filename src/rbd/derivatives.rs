//! Exact configuration derivatives at rest (`v = 0`) of inverse dynamics and of LOCAL frame
//! Jacobians, the ingredients of an exact linearisation of constrained dynamics about an
//! equilibrium.
//!
//! The derivative along velocity coordinate `k` of joint `K` is taken through the tangent space
//! as [`Model::integrate`] perturbs `q`: a free-flyer by its body twist, a revolute or prismatic
//! joint additively. Both move every body of `K`'s subtree by the same rigid motion, whose world
//! twist is `K`'s own motion-subspace column `xi = s_k` (world coordinates, at the world origin).
//! In world coordinates every quantity of a moved body is then simply transported:
//! `d s = xi x s`, `d I = xi x* I - I xi x`. What is not transported (gravity, the acceleration
//! of `K`'s parent) gives the derivative; the closed forms below follow from that and from the
//! duality `(xi x s) . f = -s . (xi x* f)`. This is the `v = 0` special case of Carpentier and
//! Mansard's RNEA derivatives (RSS 2018), which is all a linearisation about rest needs.

use super::kinematics::forward_kinematics;
use super::model::{Data, Model};
use super::spatial::{Force, Inertia, Motion};
use nalgebra::{DMatrix, DVector, Vector3};

/// World-frame quantities of one forward pass at `q`, shared by the derivative routines.
struct WorldPass {
    /// Motion-subspace columns in world coordinates, by velocity index.
    s: Vec<Motion>,
    /// Joint of each velocity index.
    joint_of: Vec<usize>,
    /// `ancestor[i * n + j]`: joint `i` is `j` or one of `j`'s ancestors.
    ancestor: Vec<bool>,
    n: usize,
}

impl WorldPass {
    fn new(model: &Model, data: &mut Data, q: &DVector<f64>) -> Self {
        forward_kinematics(model, data, q);
        let n = model.joints.len();
        let mut s = Vec::with_capacity(model.nv);
        let mut joint_of = Vec::with_capacity(model.nv);
        for (i, j) in model.joints.iter().enumerate() {
            for k in 0..j.nv() {
                s.push(data.o_m_i[i].act_motion(&j.kind.subspace(k)));
                joint_of.push(i);
            }
        }
        let mut ancestor = vec![false; n * n];
        for j in 0..n {
            for i in model.support(j) {
                ancestor[i * n + j] = true;
            }
        }
        WorldPass {
            s,
            joint_of,
            ancestor,
            n,
        }
    }

    /// Joint `i` is `j` or above it.
    fn above(&self, i: usize, j: usize) -> bool {
        self.ancestor[i * self.n + j]
    }
}

/// `d/dq rnea(q, 0, a)` (nv x nv): the configuration derivative of `M(q) a + g(q)` at rest.
///
/// With `f_b = I_b (a_b + a_g)` the world wrench of body `b` and `F_j`, `Ic_j` the wrench and
/// composite inertia of joint `j`'s subtree, the column of coordinate `k` (joint `K`, world twist
/// `xi`, `c = a_g + a_parent(K)`) is `-s_j . Ic_j (xi x c)` for `j` in `K`'s subtree and
/// `s_j . (xi x* F_K - Ic_K (xi x c))` for `j` above `K`.
pub fn rnea_derivative_at_rest(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    a: &DVector<f64>,
) -> DMatrix<f64> {
    let w = WorldPass::new(model, data, q);
    let n = model.joints.len();
    let a_grav = Motion::new(-model.gravity, Vector3::zeros());
    // World spatial accelerations at v = 0 (no velocity-product terms) and body wrenches.
    let mut acc = vec![Motion::ZERO; n];
    let mut inertia: Vec<Inertia> = Vec::with_capacity(n);
    let mut wrench = vec![Force::ZERO; n];
    for (i, j) in model.joints.iter().enumerate() {
        let mut ai = j.parent.map_or(Motion::ZERO, |p| acc[p]);
        for k in 0..j.nv() {
            ai += w.s[j.idx_v + k] * a[j.idx_v + k];
        }
        acc[i] = ai;
        let ib = j.inertia.transformed(&data.o_m_i[i]);
        wrench[i] = ib.mul_motion(&(ai + a_grav));
        inertia.push(ib);
    }
    for i in (0..n).rev() {
        if let Some(p) = model.joints[i].parent {
            let (yi, fi) = (inertia[i], wrench[i]);
            inertia[p] += yi;
            wrench[p] += fi;
        }
    }
    let mut out = DMatrix::zeros(model.nv, model.nv);
    for k in 0..model.nv {
        let kj = w.joint_of[k];
        let xi = w.s[k];
        let c = model.joints[kj].parent.map_or(Motion::ZERO, |p| acc[p]) + a_grav;
        let xc = xi.cross(&c);
        let above_k = xi.cross_force(&wrench[kj]) - inertia[kj].mul_motion(&xc);
        for j in 0..model.nv {
            let jj = w.joint_of[j];
            out[(j, k)] = if w.above(kj, jj) {
                -w.s[j].dot(&inertia[jj].mul_motion(&xc))
            } else if w.above(jj, kj) {
                w.s[j].dot(&above_k)
            } else {
                0.0
            };
        }
    }
    out
}

/// `d J / d q_k` of the LOCAL Jacobian of `frame` (one 6 x nv matrix per velocity coordinate
/// `k`). Column `i` changes only when joint(i) is strictly above joint(k) and both support the
/// frame: the frame then moves with `xi = s_k` while `s_i` stays, giving `Ad(fMo) (s_i x s_k)`.
pub fn frame_jacobian_derivative(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    frame: usize,
) -> Vec<DMatrix<f64>> {
    let w = WorldPass::new(model, data, q);
    let mut out = vec![DMatrix::zeros(6, model.nv); model.nv];
    let Some(fj) = model.frames[frame].parent_joint else {
        return out;
    };
    let o_m_f = super::kinematics::frame_placement(model, data, frame);
    for (k, dk) in out.iter_mut().enumerate() {
        let kj = w.joint_of[k];
        if !w.above(kj, fj) {
            continue;
        }
        for i in 0..model.nv {
            let ij = w.joint_of[i];
            if ij != kj && w.above(ij, kj) {
                let col = o_m_f.act_inv_motion(&w.s[i].cross(&w.s[k])).to_vector();
                dk.set_column(i, &col);
            }
        }
    }
    out
}
