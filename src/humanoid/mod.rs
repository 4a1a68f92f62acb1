//! The foot-constrained humanoid of the TMSR paper (Sec. IV) built from any URDF: standing
//! pose, foot welds, equilibrium torques, the linearised constrained dynamics, its minimal
//! realisation and the task output matrices.

pub mod closed_loop;
pub mod constraints;
pub mod control;
pub mod equilibrium;
pub mod kkt;
pub mod lift_sweep;
pub mod linearize;
pub mod minimal;
pub mod motions;
pub mod push;
pub mod robot;
pub mod sim;
pub mod tasks;

pub use constraints::{contact_drift, contact_jacobian};
pub use equilibrium::{Equilibrium, equilibrium};
pub use kkt::{
    ConstrainedAcceleration, constrained_dynamics_derivative_at_rest, constrained_forward_dynamics,
};
pub use linearize::{LinearModel, LinearizeMethod, LinearizeOptions, linearize};
pub use minimal::{MinimalModel, minimal_realization};
pub use robot::Robot;
pub use tasks::{TaskOutput, TaskSpec, glob_match, task_output};

use crate::lti::LtiError;
use crate::rbd::RbdError;

/// Everything that can go wrong building the humanoid's linear model.
#[derive(Debug, thiserror::Error)]
pub enum HumanoidError {
    #[error(transparent)]
    Rbd(#[from] RbdError),
    #[error(transparent)]
    Lti(#[from] LtiError),
    #[error("{what} '{name}' is not in the model{}", close_hint(.close))]
    Unknown {
        what: &'static str,
        name: String,
        close: Vec<String>,
    },
    #[error("robot: {0}")]
    Robot(String),
    #[error("task '{task}': {message}")]
    Task { task: String, message: String },
    #[error("numerics: {0}")]
    Numerics(String),
}

fn close_hint(close: &[String]) -> String {
    if close.is_empty() {
        String::new()
    } else {
        format!(" (closest names: {})", close.join(", "))
    }
}
