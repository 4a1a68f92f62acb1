//! Steady-state poses for a CoM height: the family of admissible poses and the least-effort
//! pose (paper Eq. 15). The most symmetric-robust poses are searched in `robust.rs`.
//!
//! The equality `y_com = y_des` is removed by parametrisation: for joint angles `theta2..n`,
//! `m y_com = Rc cos(theta1 + gamma)` and `m x_com = Rc sin(theta1 + gamma)`, so `theta1` has the
//! two closed-form solutions `-gamma +- acos(m y_des / Rc)`, one with the CoM in front of the ankle
//! (branch +1) and one behind it (branch -1). What remains is a bounded search over
//! `theta2..n in [0, pi]^(n-1)` per branch, with the inequalities as penalties: a dense grid
//! (global stage) then Nelder-Mead (local stage, `neldermead.rs`).

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use super::model::Model;
use super::settings::Settings;
use super::strategy::Strategy;
use super::{PendulumError, Result};

/// A steady-state pose with its CoM and effort `Phi^T Phi` (N^2 m^2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub theta: Vec<f64>,
    pub x_com: f64,
    pub y_com: f64,
    pub effort: f64,
}

impl Pose {
    pub fn new(model: &Model, theta: &[f64]) -> Result<Self> {
        let c = model.com(theta)?;
        Ok(Self {
            theta: theta.to_vec(),
            x_com: c.x,
            y_com: c.y,
            effort: effort(model, theta)?,
        })
    }
}

/// What a pose is optimal for: least steady-state effort, or the most symmetric bounds of a
/// strategy. Written `sse`, `lqr`, `atr`, `utr` (in study files, tables and on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Criterion {
    /// Least steady-state effort (Eq. 15).
    Sse,
    /// Most symmetric bounds for a strategy.
    Robust(Strategy),
}

impl Criterion {
    /// Least effort first, then robust per strategy in [`Strategy::ALL`] order.
    pub const ALL: [Criterion; 4] = [
        Criterion::Sse,
        Criterion::Robust(Strategy::Lqr),
        Criterion::Robust(Strategy::Atr),
        Criterion::Robust(Strategy::Utr),
    ];

    pub fn name(self) -> &'static str {
        match self {
            Criterion::Sse => "sse",
            Criterion::Robust(s) => s.name(),
        }
    }

    /// Position in [`Criterion::ALL`].
    pub fn index(self) -> usize {
        match self {
            Criterion::Sse => 0,
            Criterion::Robust(s) => {
                1 + Strategy::ALL
                    .iter()
                    .position(|x| *x == s)
                    .expect("Strategy::ALL lists every strategy")
            }
        }
    }
}

impl std::fmt::Display for Criterion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Criterion {
    type Err = PendulumError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sse" => Ok(Criterion::Sse),
            other => other
                .parse()
                .map(Criterion::Robust)
                .map_err(|_| PendulumError::UnknownCriterion(s.to_string())),
        }
    }
}

impl Serialize for Criterion {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Criterion {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The optimal pose of a criterion, with the robust optimiser's cost evaluations (0 for `Sse`).
pub fn optimal_pose(
    model: &Model,
    y_des: f64,
    criterion: Criterion,
    settings: &Settings,
) -> Result<(Pose, usize)> {
    match criterion {
        Criterion::Sse => effort_pose(model, y_des, settings).map(|p| (p, 0)),
        Criterion::Robust(st) => super::robust::robust_pose_alone(model, y_des, st, settings)
            .map(|r| (r.pose, r.evaluations)),
    }
}

/// `settings` with everything [`effort_pose`] does not read reset to its default, so a cache key
/// built from it changes exactly when the least-effort pose can (the model's `g` is kept: the
/// model is built from it).
pub fn effort_pose_settings(settings: &Settings) -> Settings {
    let d = Settings::default();
    let p = &settings.pose;
    Settings {
        g: settings.g,
        foot: settings.foot,
        rot: settings.rot,
        max_link_angle: settings.max_link_angle,
        pose: super::settings::PoseSettings {
            effort_grid: p.effort_grid,
            effort_iters: p.effort_iters,
            link_margin: p.link_margin,
            ..d.pose.clone()
        },
        ..d
    }
}

/// Steady-state effort `Phi(theta)^T Phi(theta)`.
pub fn effort(model: &Model, theta: &[f64]) -> Result<f64> {
    Ok(model.gravity(theta)?.norm_squared())
}

/// Upright CoM height (the largest reachable).
pub fn max_com_height(model: &Model) -> f64 {
    model.mass_moments().iter().sum::<f64>() / model.total_mass()
}

/// Completes `theta2..n` with the `theta1` of the given branch (+1: CoM in front of the ankle),
/// or returns how far `y_des` is out of reach (m) if it cannot be met.
pub fn complete(
    model: &Model,
    rest: &[f64],
    y_des: f64,
    branch: f64,
) -> std::result::Result<Vec<f64>, f64> {
    let h = model.mass_moments();
    let mut beta = 0.0;
    let (mut a, mut b) = (h[0], 0.0);
    for (k, r) in rest.iter().enumerate() {
        beta += model.signs()[k + 1] * r;
        a += h[k + 1] * beta.cos();
        b += h[k + 1] * beta.sin();
    }
    let rc = a.hypot(b);
    let ratio = model.total_mass() * y_des / rc;
    if ratio.is_nan() || ratio.abs() > 1.0 {
        return Err((model.total_mass() * y_des - rc).abs() / model.total_mass());
    }
    let t1 = -b.atan2(a) + branch * ratio.acos();
    let mut theta = Vec::with_capacity(rest.len() + 1);
    theta.push(t1);
    theta.extend_from_slice(rest);
    Ok(theta)
}

/// Total violation of the inequalities of Eq. 15, `x_com` in the RoT and every absolute link
/// angle within `max_link_angle - pose.link_margin` (0 if feasible).
/// For n links the torso constraint `theta1 - theta2 + theta3 >= 0` reads "the last link does
/// not lean back": `phi_n >= 0`.
pub fn violation(model: &Model, theta: &[f64], settings: &Settings) -> f64 {
    let below = |v: f64, lo: f64| (lo - v).max(0.0);
    let mut v = below(theta[0], 0.0) + below(FRAC_PI_2, theta[0]);
    for t in &theta[1..] {
        v += below(*t, 0.0) + below(PI, *t);
    }
    let mut phi = vec![0.0; theta.len()];
    model.absolute(theta, &mut phi);
    v += below(phi[theta.len() - 1], 0.0);
    // A pose on the simulation's link-angle failure boundary fails at the slightest push, so
    // steady-state poses keep a margin from it.
    let limit = settings.max_link_angle - settings.pose.link_margin;
    for p in &phi {
        v += (p.abs() - limit).max(0.0);
    }
    let x = model.com_phi(&phi).x;
    v + below(x, settings.rot[0]) + below(settings.rot[1], x)
}

const INFEASIBLE: f64 = 1e12;

/// Grid over `[0, pi]^d` (at most ~20000 points whatever `d`).
fn grid(d: usize, per_dim: usize, lo: &[f64], hi: &[f64]) -> Vec<Vec<f64>> {
    let per_dim = if d == 0 {
        1
    } else {
        per_dim.min((20000f64.powf(1.0 / d as f64)) as usize).max(2)
    };
    let total = per_dim.pow(d as u32);
    (0..total)
        .map(|mut idx| {
            (0..d)
                .map(|j| {
                    let i = idx % per_dim;
                    idx /= per_dim;
                    lo[j] + (hi[j] - lo[j]) * i as f64 / (per_dim - 1) as f64
                })
                .collect()
        })
        .collect()
}

/// Nelder-Mead from `x0` (simplex edge `step`, stepping inwards at the `pi` bound).
fn nelder_mead<F: FnMut(&[f64]) -> f64>(
    cost: F,
    x0: &[f64],
    step: f64,
    iters: u64,
) -> (Vec<f64>, f64) {
    let step = if x0.iter().any(|x| x + step > PI) {
        -step
    } else {
        step
    };
    super::neldermead::minimize(cost, x0, step, iters, 0.0)
}

/// The feasible joint-angle box at this height (from a dense feasibility scan), per branch.
fn feasible_points(
    model: &Model,
    y_des: f64,
    settings: &Settings,
    per_dim: usize,
) -> Vec<(f64, Vec<f64>)> {
    let d = model.n() - 1;
    let pts = grid(d, per_dim, &vec![0.0; d], &vec![PI; d]);
    let mut out = Vec::new();
    for branch in [1.0, -1.0] {
        for rest in &pts {
            if let Ok(theta) = complete(model, rest, y_des, branch)
                && violation(model, &theta, settings) == 0.0
            {
                out.push((branch, rest.clone()));
            }
        }
    }
    out
}

/// Lowest CoM height of an admissible pose (Eq. 15's inequalities) on a grid of every joint
/// angle (`pose.effort_grid` points per joint, at most ~200000 poses): an estimate from above.
pub fn min_com_height(model: &Model, settings: &Settings) -> f64 {
    let n = model.n();
    let mut lo = vec![0.0; n];
    let mut hi = vec![PI; n];
    (lo[0], hi[0]) = (0.0, FRAC_PI_2);
    let per_dim = settings
        .pose
        .effort_grid
        .min((200000f64.powf(1.0 / n as f64)) as usize)
        .max(2);
    let total = per_dim.pow(n as u32);
    let mut phi = vec![0.0; n];
    let mut best = f64::INFINITY;
    let mut theta = vec![0.0; n];
    for mut idx in 0..total {
        for j in 0..n {
            let i = idx % per_dim;
            idx /= per_dim;
            theta[j] = lo[j] + (hi[j] - lo[j]) * i as f64 / (per_dim - 1) as f64;
        }
        if violation(model, &theta, settings) == 0.0 {
            model.absolute(&theta, &mut phi);
            best = best.min(model.com_phi(&phi).y);
        }
    }
    best
}

/// The error for a CoM height no admissible pose reaches, with the reachable range.
pub fn unreachable(model: &Model, y_des: f64, settings: &Settings) -> PendulumError {
    PendulumError::Unreachable {
        y_com: y_des,
        y_min: min_com_height(model, settings),
        y_max: max_com_height(model),
    }
}

/// `Ok` if some admissible pose on the effort optimiser's grid has CoM height `y_des`.
pub fn check_reachable(model: &Model, y_des: f64, settings: &Settings) -> Result<()> {
    let reachable = y_des.is_finite()
        && y_des > 0.0
        && y_des <= max_com_height(model)
        && !feasible_points(model, y_des, settings, settings.pose.effort_grid).is_empty();
    if reachable {
        Ok(())
    } else {
        Err(unreachable(model, y_des, settings))
    }
}

/// Least steady-state effort pose at CoM height `y_des` (Eq. 15 with `x_com` in the RoT).
pub fn effort_pose(model: &Model, y_des: f64, settings: &Settings) -> Result<Pose> {
    settings.validate()?;
    if !y_des.is_finite() {
        return Err(unreachable(model, y_des, settings));
    }
    let cands = feasible_points(model, y_des, settings, settings.pose.effort_grid);
    let score = |branch: f64, rest: &[f64]| -> f64 {
        match complete(model, rest, y_des, branch) {
            Ok(theta) => {
                let v = violation(model, &theta, settings);
                let e = effort(model, &theta).unwrap_or(INFEASIBLE);
                if v > 0.0 { INFEASIBLE * (1.0 + v) } else { e }
            }
            Err(miss) => INFEASIBLE * (2.0 + miss),
        }
    };
    let start = cands
        .iter()
        .map(|(b, r)| (score(*b, r), *b, r.clone()))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .ok_or_else(|| unreachable(model, y_des, settings))?;
    let step = PI / (settings.pose.effort_grid - 1) as f64;
    let (best, cost) = nelder_mead(
        |r| score(start.1, r),
        &start.2,
        step,
        settings.pose.effort_iters,
    );
    let rest = if cost <= start.0 { best } else { start.2 };
    let theta =
        complete(model, &rest, y_des, start.1).map_err(|_| unreachable(model, y_des, settings))?;
    Pose::new(model, &theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn criteria_keep_their_names_and_indices() {
        for (i, c) in Criterion::ALL.into_iter().enumerate() {
            assert_eq!(c.index(), i);
            assert_eq!(c.name().parse::<Criterion>().unwrap(), c);
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{}\"", c.name()));
            assert_eq!(serde_json::from_str::<Criterion>(&json).unwrap(), c);
        }
        assert_eq!(" SSE ".parse::<Criterion>().unwrap(), Criterion::Sse);
        let err = serde_json::from_str::<Criterion>("\"ssf\"").unwrap_err();
        assert!(err.to_string().contains("ssf"), "{err}");
    }

    #[test]
    fn the_effort_pose_reads_only_its_settings() {
        let model = Model::from_name("atlas3", 9.81).unwrap();
        let mut s = Settings::default();
        s.pose.effort_grid = 11;
        s.pose.effort_iters = 40;
        let mut other = s.clone();
        other.p_tol = 0.5;
        other.horizon = 1.0;
        other.r = 1.0;
        other.pose.robust_iters = 3;
        other.pose.tie_weight = 1.0;
        assert_eq!(effort_pose_settings(&s), effort_pose_settings(&other));
        let pose = effort_pose(&model, 0.8, &s).unwrap();
        assert_eq!(effort_pose(&model, 0.8, &other).unwrap(), pose);
        assert_eq!(
            effort_pose(&model, 0.8, &effort_pose_settings(&other)).unwrap(),
            pose
        );
        let mut budget = s.clone();
        budget.pose.link_margin = 0.2;
        assert_ne!(effort_pose_settings(&budget), effort_pose_settings(&s));
    }
}
