//! Rigid-body dynamics on kinematic trees loaded from URDF (pinocchio-style `Model` + `Data`).
//!
//! Conventions: spatial vectors linear part first; Jacobians and body twists in LOCAL frames
//! unless said otherwise; a free-flyer's `q` is position then quaternion `(x, y, z, w)` and its
//! velocity is its body twist.

pub mod com;
pub mod crba;
pub mod derivatives;
pub mod dynamics;
pub mod jacobian;
pub mod kinematics;
pub mod model;
pub mod rnea;
pub mod spatial;
pub mod urdf;

pub use com::{center_of_mass, com_jacobian};
pub use crba::{crba, crba_at_placements};
pub use derivatives::{frame_jacobian_derivative, rnea_derivative_at_rest};
pub use dynamics::{forward_dynamics, kinetic_energy, potential_energy};
pub use jacobian::{FrameDrift, frame_drift, frame_jacobian};
pub use kinematics::{forward_kinematics, forward_kinematics_second_order, frame_placement};
pub use model::{Data, Frame, Joint, JointKind, Model};
pub use rnea::{bias, gravity, rnea};
pub use spatial::{Force, Inertia, Motion, SE3};
pub use urdf::{RootJoint, load_urdf, load_urdf_str};

/// Everything that can go wrong building or using a model.
#[derive(Debug, thiserror::Error)]
pub enum RbdError {
    /// A URDF that cannot be used; the message names the file and the element.
    #[error("{file}: {message}")]
    Urdf { file: String, message: String },
    #[error("model: {0}")]
    Model(String),
    #[error("wrong size: {0}")]
    Size(String),
}
