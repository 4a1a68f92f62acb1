//! What the humanoid study kinds (`tmsr`, `tmsr_sim`) share: the model and MSR settings of
//! their study files, and the task-reduced controller model built from them.

use crate::humanoid::control::ReducedModel;
use crate::humanoid::{
    LinearModel, LinearizeOptions, MinimalModel, Robot, TaskSpec, linearize, minimal_realization,
    task_output,
};
use crate::linalg::Mat;
use crate::lti::{self, MsrOptions, StateSpace};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// URDF file, relative to the study file.
    pub urdf: String,
    /// Foot frames welded to the ground.
    pub feet: Vec<String>,
    /// Joint angles (rad) of the standing pose; unlisted joints at zero.
    #[serde(default, deserialize_with = "super::config::value::finite_map")]
    pub pose: BTreeMap<String, f64>,
    /// When set and the URDF is missing, the study is skipped with this hint instead of failing
    /// (for third-party robots installed by `make models`).
    #[serde(default)]
    pub missing_hint: Option<String>,
}

/// What determines the linear model, for sweep points: the robot file's SHA-256 (not its path,
/// and not `missing_hint`), the feet, the pose and the linearisation.
#[derive(Debug, Clone, Serialize)]
pub struct ModelKey<'a> {
    pub urdf_sha256: String,
    pub feet: &'a [String],
    pub pose: &'a BTreeMap<String, f64>,
    pub linearize: &'a LinearizeOptions,
}

/// The robot of a study file, read once: standing on its feet, linearised and minimal.
pub struct LoadedModel<'a> {
    pub robot: Robot,
    pub lin: LinearModel,
    pub min: MinimalModel,
    pub key: ModelKey<'a>,
}

/// Reads the URDF once (its text both builds the robot and fingerprints the model) and
/// linearises it at the pose.
pub fn load_model<'a>(
    urdf: &Path,
    cfg: &'a ModelConfig,
    linearize_opts: &'a LinearizeOptions,
) -> Result<LoadedModel<'a>> {
    let text =
        std::fs::read_to_string(urdf).with_context(|| format!("reading {}", urdf.display()))?;
    let model = crate::rbd::load_urdf_str(
        &text,
        &urdf.display().to_string(),
        crate::rbd::RootJoint::FreeFlyer,
    )?;
    let robot = Robot::new(model, &cfg.feet, &cfg.pose)?;
    let lin = linearize(&robot, linearize_opts)?;
    let min = minimal_realization(&lin)?;
    Ok(LoadedModel {
        robot,
        lin,
        min,
        key: ModelKey {
            urdf_sha256: super::cache::digest(text.as_bytes()),
            feet: &cfg.feet,
            pose: &cfg.pose,
            linearize: linearize_opts,
        },
    })
}

/// MSR settings (docs/conventions.md defaults).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MsrConfig {
    /// Unstable when Re > pole_tol inside MSR.
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub pole_tol: f64,
    /// eps of FBR's regularised Riccati equation.
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub fbr_regularization: f64,
    /// LQR weights `Q = q_weight I` (on the minimal states) and `R = r_weight I`.
    #[serde(deserialize_with = "super::config::value::weight")]
    pub q_weight: f64,
    #[serde(deserialize_with = "super::config::value::weight")]
    pub r_weight: f64,
    /// Required decay `Re < -margin` of the closed loop (0: the paper's criterion).
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub stability_margin: f64,
    /// Reruns on rounding-level perturbations of A that must agree before an r_min counts as
    /// decided (0: the eigenvalue bounds alone decide).
    pub rounding_runs: usize,
    /// Relative size of those perturbations (each entry of A times `1 + rho xi`).
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub rounding_perturbation: f64,
}

impl Default for MsrConfig {
    fn default() -> Self {
        MsrConfig {
            pole_tol: 1e-9,
            fbr_regularization: 1e-8,
            q_weight: 1.0,
            r_weight: 1.0,
            stability_margin: 0.0,
            rounding_runs: MsrOptions::default().rounding_runs,
            rounding_perturbation: MsrOptions::default().rounding_perturbation,
        }
    }
}

/// MSR's options from the study's settings, with `Q = q_weight I` (n x n) and
/// `R = r_weight I` (m x m).
pub fn msr_options(cfg: &MsrConfig, n: usize, m: usize, margin: f64, scan_all: bool) -> MsrOptions {
    MsrOptions {
        q: Some(Mat::identity(n, n) * cfg.q_weight),
        r: Some(Mat::identity(m, m) * cfg.r_weight),
        pole_tol: cfg.pole_tol,
        fbr_regularization: cfg.fbr_regularization,
        stability_margin: margin,
        scan_all,
        rounding_runs: cfg.rounding_runs,
        rounding_perturbation: cfg.rounding_perturbation,
    }
}

/// The minimal system with a task's output matrix.
pub fn task_system(
    lin: &LinearModel,
    min: &MinimalModel,
    task: &str,
    spec: &TaskSpec,
) -> Result<StateSpace> {
    let out = task_output(lin, task, spec)?;
    Ok(StateSpace::new(
        min.a.clone(),
        min.b.clone(),
        min.output(&out.c),
    )?)
}

/// A task's reduced controller model in full-state coordinates: MSR's `r_min`, or a fixed
/// `order` (e.g. the paper's r) with the same construction.
pub fn reduced_model(
    lin: &LinearModel,
    min: &MinimalModel,
    task: &str,
    spec: &TaskSpec,
    cfg: &MsrConfig,
    order: Option<usize>,
) -> Result<ReducedModel> {
    let sys = task_system(lin, min, task, spec)?;
    // The simulation uses the controller, not the verdict on r_min: no rounding check.
    let opts = MsrOptions {
        rounding_runs: 0,
        ..msr_options(cfg, sys.n(), sys.m(), cfg.stability_margin, false)
    };
    let r = match order {
        None => lti::msr(&sys, &opts).with_context(|| format!("MSR of task '{task}'"))?,
        Some(r) => lti::msr_at_order(&sys, r, &opts)
            .with_context(|| format!("MSR of task '{task}' at r = {r}"))?,
    };
    Ok(ReducedModel::from_msr(&r, &min.um))
}
