//! Every numerical choice of the ATR/UTR reproduction, with the `docs/conventions.md` defaults.

use serde::{Deserialize, Serialize};

use super::{PendulumError, Result};
use crate::search::check_resolution;

/// Most integration steps one simulation may take (`horizon / dt`).
pub const MAX_STEPS: usize = 1_000_000;

/// Settings of the model environment, simulation, controller design, bisection and pose
/// optimisation. Study TOML files override any subset (unknown keys are errors).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Gravitational acceleration (m/s^2).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub g: f64,
    /// Support polygon (massless flat foot) `[x_min, x_max]` (m).
    #[serde(deserialize_with = "crate::serde_checks::finite_pair")]
    pub foot: [f64; 2],
    /// Region of Trust `[x_min, x_max]` (m) where the CoP must stay.
    #[serde(deserialize_with = "crate::serde_checks::finite_pair")]
    pub rot: [f64; 2],
    /// RK4 step (s).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub dt: f64,
    /// Simulated time after the impulse (s).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub horizon: f64,
    /// Convergence at the horizon: `max|theta - theta*|` (rad).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub theta_tol: f64,
    /// Convergence at the horizon: `max|thetadot|` (rad/s).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub thetadot_tol: f64,
    /// Failure if any absolute link angle exceeds this in magnitude (rad), when
    /// `link_angle_fails`; steady-state poses keep `pose.link_margin` inside it either way.
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub max_link_angle: f64,
    /// Whether a link leaning past `max_link_angle` fails a run. The paper states no fall rule
    /// (a fall then fails by not converging); this one is docs/conventions.md's.
    pub link_angle_fails: bool,
    /// Whether the body reaching the ground fails a run: a joint above the ankle, or the top
    /// of the last link, at or below the ankle's height (`y <= 0`; the foot is massless and
    /// flat, so the ankle is at ground level, as the CoP formula takes it). Off by default
    /// (docs/conventions.md fixes the link-angle rule); with `link_angle_fails = false` it is a
    /// fall rule that lets a crouched thigh pass the horizontal.
    pub ground_fails: bool,
    /// Whether the foot losing contact (`fy <= 0` under ATR's or UTR's adapted torque) fails a
    /// run. The paper "assume[s] the foot does not slide or lift off" and never tests it;
    /// `ignored` reads that as a foot that holds. The switching law is the same either way
    /// (with `fy <= 0` the default CoP is undefined, so the strategy adapts, and LQR alone
    /// fails by `cop_outside_rot`).
    pub lift_off: LiftOff,
    /// LQR state weight on angle deviations (`Q = diag(q_angle.., q_rate..)`).
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub q_angle: f64,
    /// LQR state weight on angular rates.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub q_rate: f64,
    /// LQR input weight (`R = r I`).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub r: f64,
    /// Bisection range upper end (kg m/s); the range is `[0, p_max]`.
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub p_max: f64,
    /// Bisection tolerance (kg m/s).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub p_tol: f64,
    /// First bracket step (kg m/s) when a bisection starts from a guess (pose refinement).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub bracket_step: f64,
    /// How UTR scales the LQR torque (the paper leaves the split open).
    pub utr_scale: UtrScale,
    /// How an impulse at the CoM becomes joint velocities.
    pub impulse: ImpulseModel,
    /// Pose optimisation budgets.
    pub pose: PoseSettings,
}

/// UTR's reading of "scale the joint torques": `alpha tau_LQR` (the paper's literal words,
/// gravity compensation scaled too) or `Phi(theta*) + alpha (tau_LQR - Phi(theta*))` (feedback
/// only).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UtrScale {
    #[default]
    All,
    Feedback,
}

/// What `fy <= 0` (the ground would have to pull on the foot) does to a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LiftOff {
    /// The run fails (`ground_contact_lost`): docs/conventions.md.
    #[default]
    Fails,
    /// The foot holds: the paper's assumption taken literally.
    Ignored,
}

/// The velocity jump of an impulse `p` at the CoM from rest.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImpulseModel {
    /// Each link receives `p m_i / m` at its CoM: `dthetadot = M^-1 Jx^T p`.
    #[default]
    MassShared,
    /// The same direction, scaled so the CoM velocity jumps by exactly `p / m`.
    ComMomentum,
}

/// Budgets of the pose optimisers (see `pose.rs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseSettings {
    /// Grid points per joint dimension of the global stage of the effort optimiser.
    #[serde(deserialize_with = "crate::serde_checks::count_in_usize::<_, 2, 10000>")]
    pub effort_grid: usize,
    /// Nelder-Mead iterations of the effort optimiser's local stage.
    #[serde(deserialize_with = "crate::serde_checks::count_in::<_, 0, 1000000>")]
    pub effort_iters: u64,
    /// The robust search's global stage evaluates every feasible pose of a `robust_grid^(n-1)`
    /// grid over the family at one height: `u = (x_com, phi_3..phi_n)` over the support and
    /// the link-angle limits, on both knee branches ([`super::robust::FamilyCell`]).
    #[serde(deserialize_with = "crate::serde_checks::count_in_usize::<_, 2, 10000>")]
    pub robust_grid: usize,
    /// Bisection tolerance (kg m/s) of the global stage (the local stage uses `p_tol`).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub grid_p_tol: f64,
    /// Number of best grid points refined locally by the robust optimiser.
    #[serde(deserialize_with = "crate::serde_checks::count_in_usize::<_, 0, 1000>")]
    pub robust_starts: usize,
    /// Nelder-Mead iterations per local refinement of the robust optimiser.
    #[serde(deserialize_with = "crate::serde_checks::count_in::<_, 0, 1000000>")]
    pub robust_iters: u64,
    /// Local refinements start only from global samples whose smaller bound is at least this
    /// fraction of the strongest sample's.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub weak_fraction: f64,
    /// Steady-state poses keep every absolute link angle this far (rad) inside the simulation's
    /// `max_link_angle` failure limit.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub link_margin: f64,
    /// Weight of the steady-state effort (N^2 m^2) added to `(p+ + p-)^2` to break ties.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub tie_weight: f64,
    /// A neighbouring height's optimum is a continuation start only if its posture lies more
    /// than this many family-grid cells (in every posture coordinate's largest difference) from
    /// the height's own first-pass optimum or from an earlier start, or on the other knee
    /// branch: closer, the local search walks into the basin it has already searched. `0`
    /// restarts from every distinct neighbour.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub continuation_radius: f64,
}

impl Default for PoseSettings {
    fn default() -> Self {
        Self {
            effort_grid: 41,
            effort_iters: 200,
            robust_grid: 16,
            grid_p_tol: 0.5,
            robust_starts: 2,
            robust_iters: 20,
            weak_fraction: 0.6,
            link_margin: 0.05,
            tie_weight: 1e-8,
            continuation_radius: 0.5,
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            g: 9.81,
            foot: [-0.05, 0.20],
            rot: [-0.04, 0.18],
            dt: 1e-3,
            horizon: 5.0,
            theta_tol: 0.01,
            thetadot_tol: 0.01,
            max_link_angle: std::f64::consts::FRAC_PI_2,
            link_angle_fails: true,
            ground_fails: false,
            lift_off: LiftOff::Fails,
            q_angle: 1.0,
            q_rate: 0.0,
            r: 0.1,
            p_max: 300.0,
            p_tol: 0.01,
            bracket_step: 1.0,
            utr_scale: UtrScale::All,
            impulse: ImpulseModel::MassShared,
            pose: PoseSettings::default(),
        }
    }
}

impl Settings {
    /// Rejects settings no simulation could run with.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str| Err(PendulumError::Settings(what.to_string()));
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.g) {
            return bad("g must be > 0");
        }
        let [a, b] = self.rot;
        let [fa, fb] = self.foot;
        let ordered = a.is_finite() && b.is_finite() && a < b;
        if !ordered || fa > a || b > fb {
            return bad("rot must be an interval [a, b], a < b, inside the foot");
        }
        if a >= 0.0 || b <= 0.0 {
            return bad(
                "rot must contain the ankle x = 0 (the strategies scale torques towards it)",
            );
        }
        if !(positive(self.dt) && self.horizon.is_finite() && self.horizon >= self.dt) {
            return bad("need dt > 0 and horizon >= dt");
        }
        // A bisection runs dozens of these simulations per bound: a mistyped horizon must not
        // turn into a run of days.
        let steps = self.horizon / self.dt;
        if steps > MAX_STEPS as f64 {
            return Err(PendulumError::Settings(format!(
                "horizon / dt = {} s / {} s = {steps:e} steps per simulation; expected at most \
                 {MAX_STEPS:e} (shorten the horizon or raise dt)",
                self.horizon, self.dt
            )));
        }
        // Finite bounds keep every bisection and bracket finite: at most
        // log2(p_max / p_tol) + log2(p_max / bracket_step) + 2 trials per bound.
        if !(positive(self.p_max) && positive(self.p_tol) && positive(self.bracket_step)) {
            return bad("need finite p_max > 0, p_tol > 0 and bracket_step > 0");
        }
        if self.p_tol > self.p_max {
            return Err(PendulumError::Settings(format!(
                "p_tol ({}) must not exceed p_max ({}): the bisection would stop at once",
                self.p_tol, self.p_max
            )));
        }
        for (key, v) in [("p_tol", self.p_tol), ("bracket_step", self.bracket_step)] {
            check_resolution(key, v, ("p_max", self.p_max), "kg m/s")
                .map_err(PendulumError::Settings)?;
        }
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(positive(self.r) && nonneg(self.q_angle) && nonneg(self.q_rate)) {
            return bad("need finite r > 0, q_angle >= 0, q_rate >= 0");
        }
        if !(positive(self.theta_tol) && positive(self.thetadot_tol)) {
            return bad("need finite theta_tol > 0 and thetadot_tol > 0");
        }
        self.pose.validate(self.max_link_angle, self.p_max)
    }
}

impl PoseSettings {
    /// Largest grid points per dimension (and local starts) a study may ask for.
    pub const MAX_GRID: usize = 10000;

    fn validate(&self, max_link_angle: f64, p_max: f64) -> Result<()> {
        let bad = |what: &str| Err(PendulumError::Settings(what.to_string()));
        let grids = [self.effort_grid, self.robust_grid];
        if grids.iter().any(|g| !(2..=Self::MAX_GRID).contains(g)) {
            return bad("pose grids need 2 to 10000 points per dimension");
        }
        if self.robust_starts > 1000
            || self.effort_iters > 1_000_000
            || self.robust_iters > 1_000_000
        {
            return bad(
                "pose budgets: robust_starts <= 1000, effort_iters and robust_iters <= 1e6",
            );
        }
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(self.grid_p_tol.is_finite() && self.grid_p_tol > 0.0) {
            return bad("pose.grid_p_tol must be a finite number > 0");
        }
        check_resolution(
            "pose.grid_p_tol",
            self.grid_p_tol,
            ("p_max", p_max),
            "kg m/s",
        )
        .map_err(PendulumError::Settings)?;
        if !(nonneg(self.weak_fraction) && nonneg(self.tie_weight) && nonneg(self.link_margin)) {
            return bad("pose.weak_fraction, tie_weight and link_margin must be finite and >= 0");
        }
        if !(max_link_angle.is_finite() && max_link_angle > self.link_margin) {
            return bad("need a finite max_link_angle > pose.link_margin");
        }
        Ok(())
    }
}
