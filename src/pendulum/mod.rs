//! The sagittal n-link inverted pendulum on a flat massless foot: dynamics, the LQR / ATR / UTR
//! balance strategies, impulse bounds and pose optimisation (ATR/UTR paper).
//!
//! Coordinates follow `docs/conventions.md` (section ATR/UTR): `theta1` is the absolute shank angle
//! from vertical (positive leaning forward, +x), `theta2..n` are joint angles and the absolute
//! link angles are `phi = L theta`. For n links `L[i][j] = s_j` for `j <= i` (else 0) with
//! alternating signs `s = (+1, -1, +1, -1, ...)`: the chain alternates knee-like joints (positive
//! flexion bends the link above backwards) and hip-like joints (positive flexion bends it
//! forwards). For n = 3 this is `[[1,0,0],[1,-1,0],[1,-1,1]]`.

pub mod bounds;
pub mod cli;
pub mod grf;
pub mod impulse;
pub mod model;
pub mod neldermead;
pub mod pose;
pub mod robust;
pub mod settings;
pub mod simulate;
pub mod strategy;

pub use bounds::{
    Bounds, BoundsDetail, bound, bound_near, bounds, bounds_detail, bounds_near, bounds_of,
};
pub use model::{Link, Model};
pub use settings::Settings;
pub use simulate::{Failure, SimOptions, SimResult, Trajectory, Workspace, simulate_in};
pub use strategy::{Controller, Mode, Strategy};

/// Everything that can go wrong in this module, with what was expected.
#[derive(Debug, thiserror::Error)]
pub enum PendulumError {
    #[error("invalid link {index}: {what}")]
    InvalidLink { index: usize, what: String },
    #[error("expected {expected} joint angles for a {expected}-link model, got {got}")]
    WrongLength { expected: usize, got: usize },
    #[error("unknown link set '{0}' (expected 'atlas3')")]
    UnknownLinks(String),
    #[error("unknown strategy '{0}' (expected one of lqr, atr, utr)")]
    UnknownStrategy(String),
    #[error("unknown pose criterion '{0}' (expected one of sse, lqr, atr, utr)")]
    UnknownCriterion(String),
    #[error(
        "CoM height {y_com} m is not reachable by any admissible pose (reachable: from about \
         {y_min:.4} m up to {y_max:.4} m)"
    )]
    Unreachable { y_com: f64, y_min: f64, y_max: f64 },
    #[error("LQR design failed: {0}")]
    Lqr(String),
    #[error("invalid setting: {0}")]
    Settings(String),
    #[error("optimiser failed: {0}")]
    Optimiser(String),
}

pub type Result<T> = std::result::Result<T, PendulumError>;
