//! The kinematic tree (`Model`, immutable) and its workspace (`Data`, allocated once, reused by
//! every algorithm).
//!
//! Configuration `q` (length `nq`) and velocity `v` (length `nv`) follow pinocchio: a free-flyer
//! takes `q = [x, y, z, qx, qy, qz, qw]` (position in the parent frame, unit quaternion) and
//! `v = [v_lin; omega]` in its own (LOCAL) frame; revolute and prismatic joints take one of each.

use super::RbdError;
use super::spatial::{Inertia, Motion, SE3, exp6};
use nalgebra::{DMatrix, DVector, Quaternion, UnitQuaternion, Vector3};

/// The motion a joint allows between its parent body and its child body.
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// 6-DOF root: position then orientation.
    FreeFlyer,
    /// Rotation about a unit axis of the joint frame (URDF revolute and continuous).
    Revolute { axis: Vector3<f64> },
    /// Translation along a unit axis of the joint frame.
    Prismatic { axis: Vector3<f64> },
}

impl JointKind {
    pub fn nq(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 7,
            _ => 1,
        }
    }

    pub fn nv(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 6,
            _ => 1,
        }
    }

    /// Transform from the joint's frame at zero to the child body frame (`jM(q)`).
    pub fn transform(&self, q: &[f64]) -> SE3 {
        match self {
            JointKind::FreeFlyer => {
                let quat = UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5]));
                SE3::from_quaternion_translation(&quat, Vector3::new(q[0], q[1], q[2]))
            }
            JointKind::Revolute { axis } => SE3::from_axis_angle(axis, q[0]),
            JointKind::Prismatic { axis } => SE3::new(nalgebra::Matrix3::identity(), axis * q[0]),
        }
    }

    /// Column `k` of the motion subspace `S` (in the child body frame).
    pub fn subspace(&self, k: usize) -> Motion {
        match self {
            JointKind::FreeFlyer => {
                let mut m = Motion::ZERO;
                if k < 3 {
                    m.linear[k] = 1.0;
                } else {
                    m.angular[k - 3] = 1.0;
                }
                m
            }
            JointKind::Revolute { axis } => Motion::new(Vector3::zeros(), *axis),
            JointKind::Prismatic { axis } => Motion::new(*axis, Vector3::zeros()),
        }
    }

    /// Joint twist `S v_j`.
    pub fn velocity(&self, v: &[f64]) -> Motion {
        match self {
            JointKind::FreeFlyer => Motion::new(
                Vector3::new(v[0], v[1], v[2]),
                Vector3::new(v[3], v[4], v[5]),
            ),
            JointKind::Revolute { axis } => Motion::new(Vector3::zeros(), axis * v[0]),
            JointKind::Prismatic { axis } => Motion::new(axis * v[0], Vector3::zeros()),
        }
    }
}

/// One joint of the tree with the body it carries.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Parent joint (`None`: the world).
    pub parent: Option<usize>,
    /// Parent joint frame -> this joint's frame at `q = 0` (`liMi` at zero).
    pub placement: SE3,
    /// The carried body's inertia (fixed children merged in), in this joint's frame.
    pub inertia: Inertia,
    pub idx_q: usize,
    pub idx_v: usize,
    /// Largest actuator effort (N m or N) the joint's motor gives; `INFINITY` when the model
    /// states none (URDF `<limit effort>` absent or 0).
    pub effort_limit: f64,
}

impl Joint {
    pub fn nq(&self) -> usize {
        self.kind.nq()
    }
    pub fn nv(&self) -> usize {
        self.kind.nv()
    }
}

/// A named frame rigidly attached to a joint's body (every URDF link has one).
#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    /// `None`: attached to the world.
    pub parent_joint: Option<usize>,
    /// Joint frame -> this frame.
    pub placement: SE3,
}

/// A kinematic tree with joints sorted so that a parent precedes its children.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub joints: Vec<Joint>,
    pub frames: Vec<Frame>,
    /// Gravity acceleration in the world frame (default `[0, 0, -9.81]`).
    pub gravity: Vector3<f64>,
    pub nq: usize,
    pub nv: usize,
}

impl Model {
    /// An empty tree (add joints with [`Model::add_joint`]).
    pub fn new(name: &str) -> Self {
        Model {
            name: name.to_string(),
            joints: Vec::new(),
            frames: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            nq: 0,
            nv: 0,
        }
    }

    /// Appends a joint; its parent must already be in the tree. Returns the joint index.
    pub fn add_joint(
        &mut self,
        name: &str,
        kind: JointKind,
        parent: Option<usize>,
        placement: SE3,
        inertia: Inertia,
    ) -> Result<usize, RbdError> {
        if let Some(p) = parent
            && p >= self.joints.len()
        {
            return Err(RbdError::Model(format!(
                "joint '{name}': parent joint index {p} is not in the tree ({} joints so far)",
                self.joints.len()
            )));
        }
        if self.joints.iter().any(|j| j.name == name) {
            return Err(RbdError::Model(format!("duplicate joint name '{name}'")));
        }
        let (nq, nv) = (kind.nq(), kind.nv());
        self.joints.push(Joint {
            name: name.to_string(),
            kind,
            parent,
            placement,
            inertia,
            idx_q: self.nq,
            idx_v: self.nv,
            effort_limit: f64::INFINITY,
        });
        self.nq += nq;
        self.nv += nv;
        Ok(self.joints.len() - 1)
    }

    pub fn add_frame(&mut self, name: &str, parent_joint: Option<usize>, placement: SE3) -> usize {
        self.frames.push(Frame {
            name: name.to_string(),
            parent_joint,
            placement,
        });
        self.frames.len() - 1
    }

    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Total mass.
    pub fn mass(&self) -> f64 {
        self.joints.iter().map(|j| j.inertia.mass).sum()
    }

    /// `q` with every joint at zero and free-flyers at the identity.
    pub fn neutral(&self) -> DVector<f64> {
        let mut q = DVector::zeros(self.nq);
        for j in &self.joints {
            if j.kind == JointKind::FreeFlyer {
                q[j.idx_q + 6] = 1.0;
            }
        }
        q
    }

    /// Checks the lengths of `q` and `v`.
    pub fn check_sizes(&self, q: &DVector<f64>, v: Option<&DVector<f64>>) -> Result<(), RbdError> {
        if q.len() != self.nq {
            return Err(RbdError::Size(format!(
                "configuration has {} entries, model '{}' expects nq = {}",
                q.len(),
                self.name,
                self.nq
            )));
        }
        if let Some(v) = v
            && v.len() != self.nv
        {
            return Err(RbdError::Size(format!(
                "velocity has {} entries, model '{}' expects nv = {}",
                v.len(),
                self.name,
                self.nv
            )));
        }
        Ok(())
    }

    /// `q (+) v`: the configuration reached from `q` after one unit of time at velocity `v`
    /// (free-flyers move on SE(3) with their body twist).
    pub fn integrate(&self, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        let mut out = q.clone();
        for j in &self.joints {
            let (iq, iv) = (j.idx_q, j.idx_v);
            match j.kind {
                JointKind::FreeFlyer => {
                    let m0 = j.kind.transform(&q.as_slice()[iq..iq + 7]);
                    let dv = Motion::new(
                        Vector3::new(v[iv], v[iv + 1], v[iv + 2]),
                        Vector3::new(v[iv + 3], v[iv + 4], v[iv + 5]),
                    );
                    let m1 = m0.compose(&exp6(&dv));
                    let quat = UnitQuaternion::from_rotation_matrix(
                        &nalgebra::Rotation3::from_matrix_unchecked(m1.rotation),
                    );
                    out[iq] = m1.translation.x;
                    out[iq + 1] = m1.translation.y;
                    out[iq + 2] = m1.translation.z;
                    out[iq + 3] = quat.i;
                    out[iq + 4] = quat.j;
                    out[iq + 5] = quat.k;
                    out[iq + 6] = quat.w;
                }
                _ => out[iq] = q[iq] + v[iv],
            }
        }
        out
    }

    /// `dq/dt` for velocity `v` (length `nq`): what an ODE integrator on the raw coordinates needs.
    pub fn q_dot(&self, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        let mut qd = DVector::zeros(self.nq);
        for j in &self.joints {
            let (iq, iv) = (j.idx_q, j.idx_v);
            match j.kind {
                JointKind::FreeFlyer => {
                    let m = j.kind.transform(&q.as_slice()[iq..iq + 7]);
                    let pd = m.rotation * Vector3::new(v[iv], v[iv + 1], v[iv + 2]);
                    let w = Quaternion::new(0.0, v[iv + 3], v[iv + 4], v[iv + 5]);
                    let quat = Quaternion::new(q[iq + 6], q[iq + 3], q[iq + 4], q[iq + 5]);
                    let dquat = quat * w * 0.5;
                    qd[iq] = pd.x;
                    qd[iq + 1] = pd.y;
                    qd[iq + 2] = pd.z;
                    qd[iq + 3] = dquat.i;
                    qd[iq + 4] = dquat.j;
                    qd[iq + 5] = dquat.k;
                    qd[iq + 6] = dquat.w;
                }
                _ => qd[iq] = v[iv],
            }
        }
        qd
    }

    /// Renormalises every free-flyer quaternion (after an integrator step on raw coordinates).
    pub fn normalize(&self, q: &mut DVector<f64>) {
        for j in &self.joints {
            if j.kind == JointKind::FreeFlyer {
                let iq = j.idx_q;
                let n =
                    (q[iq + 3].powi(2) + q[iq + 4].powi(2) + q[iq + 5].powi(2) + q[iq + 6].powi(2))
                        .sqrt();
                for k in 3..7 {
                    q[iq + k] /= n;
                }
            }
        }
    }

    /// Joints from `joint` up to the root (the joints whose motion moves `joint`'s body).
    pub fn support(&self, joint: usize) -> Vec<usize> {
        let mut out = vec![joint];
        let mut j = joint;
        while let Some(p) = self.joints[j].parent {
            out.push(p);
            j = p;
        }
        out
    }
}

/// Workspace of the algorithms: one per thread, allocated once by [`Data::new`].
#[derive(Clone, Debug)]
pub struct Data {
    /// Parent joint frame -> joint frame at the current `q`.
    pub li_m_i: Vec<SE3>,
    /// World -> joint frame at the current `q`.
    pub o_m_i: Vec<SE3>,
    /// Body twists (LOCAL).
    pub v: Vec<Motion>,
    /// Body spatial accelerations (LOCAL).
    pub a: Vec<Motion>,
    /// The world's upward gravity acceleration seen in each body frame (RNEA).
    pub a_gravity: Vec<Motion>,
    /// Body wrenches (RNEA backward pass).
    pub f: Vec<super::spatial::Force>,
    /// Composite rigid-body inertias (CRBA).
    pub ycrb: Vec<Inertia>,
    /// Joint-space mass matrix (CRBA fills both triangles).
    pub m: DMatrix<f64>,
    /// Generalised forces (RNEA output).
    pub tau: DVector<f64>,
    /// Subtree mass and first moment (world frame) for the CoM Jacobian.
    pub subtree_mass: Vec<f64>,
    pub subtree_moment: Vec<Vector3<f64>>,
}

impl Data {
    pub fn new(model: &Model) -> Self {
        let n = model.joints.len();
        Data {
            li_m_i: vec![SE3::identity(); n],
            o_m_i: vec![SE3::identity(); n],
            v: vec![Motion::ZERO; n],
            a: vec![Motion::ZERO; n],
            a_gravity: vec![Motion::ZERO; n],
            f: vec![super::spatial::Force::ZERO; n],
            ycrb: vec![Inertia::zero(); n],
            m: DMatrix::zeros(model.nv, model.nv),
            tau: DVector::zeros(model.nv),
            subtree_mass: vec![0.0; n],
            subtree_moment: vec![Vector3::zeros(); n],
        }
    }
}
