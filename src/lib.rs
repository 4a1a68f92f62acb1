//! stance: reproduces, checks and extends two papers on humanoid standing balance.
//!
//! - [`lti`]: linear systems: Lyapunov, Riccati, LQR, pole placement, BT, FBR, MSR, minreal.
//! - [`rbd`]: rigid-body dynamics on kinematic trees loaded from URDF.
//! - [`humanoid`]: the foot-constrained humanoid, its linearisation and task outputs (TMSR).
//! - [`pendulum`]: the sagittal n-link model with LQR, ATR and UTR (ATR/UTR paper).
//! - [`search`]: the largest load survived, by bisection, and the grid scan that checks it.
//! - [`serde_checks`]: the number checks every settings struct of a study file uses.
//! - [`study`]: TOML study files, the parallel sweep engine and its cache.
//! - [`report`]: CSV tables, SVG figures, `summary.json` and the HTML index.

pub mod cli;
pub mod humanoid;
pub mod linalg;
pub mod lti;
pub mod pendulum;
pub mod rbd;
pub mod report;
pub mod search;
pub mod serde_checks;
pub mod study;
