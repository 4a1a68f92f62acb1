//! Perturbation bounds `p+` and `p-` by bisection of the largest impulse a strategy recovers from.
//!
//! The admissible set is assumed to be an interval around 0 (docs/conventions.md); `p-` is reported as a
//! signed, non-positive number so that `(p+ + p-)^2` measures asymmetry.

use serde::{Deserialize, Serialize};
use std::convert::Infallible;

use super::Result;
use super::impulse::velocity_jump_as;
use super::model::Model;
use super::settings::Settings;
use super::simulate::{Failure, SimOptions, SimResult, Workspace, simulate_in};
use super::strategy::{Controller, Strategy};
use crate::search::{self, Boundary, Trial};

/// Bounds of one strategy at one pose (kg m/s); `p_minus <= 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    pub p_plus: f64,
    pub p_minus: f64,
}

impl Bounds {
    /// The smaller magnitude (Fig. 6).
    pub fn min_magnitude(&self) -> f64 {
        self.p_plus.min(-self.p_minus)
    }
    /// `J = (p+ + p-)^2`.
    pub fn asymmetry_cost(&self) -> f64 {
        (self.p_plus + self.p_minus).powi(2)
    }
}

/// One run from rest at `theta*` after an impulse `p` at the CoM: the same run the bisection
/// judges at `p` (the velocity jump scaled from the unit jump).
pub fn run_impulse(
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    p: f64,
    opts: SimOptions,
) -> Result<SimResult> {
    Ok(Trials::new(model, ctrl, settings)?.run(p, opts))
}

/// Largest impulse magnitude in direction `sign` (+1 forward, -1 backward) the controller
/// recovers from, to `p_tol` on `[0, p_max]`.
pub fn bound(model: &Model, ctrl: &Controller, settings: &Settings, sign: f64) -> Result<f64> {
    bound_near(model, ctrl, settings, sign, None)
}

/// [`bound`] with the bracket grown from a guess (steps `bracket_step`, doubling) instead of
/// starting from `[0, p_max]`: fewer runs when a nearby pose's bound is known. The answer is the
/// same boundary to `p_tol` (on an interval-shaped admissible set) but not bit-identical to the
/// unguessed one, so callers that need determinism must derive the guess deterministically.
pub fn bound_near(
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    sign: f64,
    guess: Option<f64>,
) -> Result<f64> {
    let mut trials = Trials::new(model, ctrl, settings)?;
    if !trials.recovers(0.0) {
        return Ok(0.0);
    }
    Ok(bisect(&mut trials, sign, guess).0)
}

/// Impulse runs of one controller from rest at `theta*`, with reused buffers.
struct Trials<'a> {
    model: &'a Model,
    ctrl: &'a Controller,
    settings: &'a Settings,
    ws: Workspace,
    /// Velocity jump of a unit impulse; the jump is linear in p, so it is solved once.
    unit_jump: Vec<f64>,
    qd: Vec<f64>,
}

impl<'a> Trials<'a> {
    fn new(model: &'a Model, ctrl: &'a Controller, settings: &'a Settings) -> Result<Self> {
        let unit_jump = velocity_jump_as(model, &ctrl.theta_star, 1.0, settings.impulse)?
            .as_slice()
            .to_vec();
        Ok(Self {
            model,
            ctrl,
            settings,
            ws: Workspace::new(model.n()),
            qd: vec![0.0; model.n()],
            unit_jump,
        })
    }

    /// The run after the signed impulse `p`.
    fn run(&mut self, p: f64, opts: SimOptions) -> SimResult {
        for (q, j) in self.qd.iter_mut().zip(&self.unit_jump) {
            *q = j * p;
        }
        simulate_in(
            &mut self.ws,
            self.model,
            self.ctrl,
            self.settings,
            &self.ctrl.theta_star,
            &self.qd,
            opts,
        )
    }

    /// Whether the controller recovers from the signed impulse `p`.
    fn recovers(&mut self, p: f64) -> bool {
        self.trial(p).is_survived()
    }

    /// The signed impulse `p`'s run as a trial, failing with its rule.
    fn trial(&mut self, p: f64) -> Trial<Failure> {
        match self.run(p, SimOptions::default()).failure {
            None => Trial::Survived,
            Some(f) => Trial::Failed(f),
        }
    }
}

/// [`bound_near`] once the unpushed run is known to succeed: the bound and the rule that failed
/// the smallest failed impulse above it (`None` if `p_max` was recovered).
fn bisect(trials: &mut Trials, sign: f64, guess: Option<f64>) -> (f64, Option<Failure>) {
    let settings = trials.settings;
    let trial = |p: f64| Ok::<_, Infallible>(trials.trial(p * sign));
    let guess = guess.map(|g| (g, settings.bracket_step));
    let Ok(b) = search::largest_survived_from(trial, settings.p_max, settings.p_tol, guess);
    match b {
        Boundary::AllSurvived => (settings.p_max, None),
        // Not reached: the zero impulse is known to be recovered and is never tried again.
        Boundary::ZeroFails(f) => (0.0, Some(f)),
        Boundary::Between(b) => (b.survived, Some(b.failure)),
    }
}

/// Most simulations one [`scan_impulses`] may run: a scan is a check, not a sweep, and a
/// mistyped range must not allocate or run without bound.
pub const MAX_SCAN_IMPULSES: usize = 100_000;

/// Outcomes of the impulses `k step` (k = 1, 2, ...) up to `upto` (kg m/s) in direction `sign`:
/// `(p, recovered)`. The bisection assumes the recovered impulses form an interval around 0;
/// a recovery above a failure on this grid shows where they do not.
pub fn scan_impulses(
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    sign: f64,
    step: f64,
    upto: f64,
) -> Result<Vec<(f64, bool)>> {
    if !(step > 0.0 && step.is_finite() && upto.is_finite()) {
        return Err(super::PendulumError::Settings(format!(
            "an impulse scan needs a finite step > 0 and a finite end, got step {step}, end {upto}"
        )));
    }
    let count = upto / step;
    if count > MAX_SCAN_IMPULSES as f64 {
        return Err(super::PendulumError::Settings(format!(
            "an impulse scan up to {upto} kg m/s in steps of {step} kg m/s runs {count:e} \
             simulations; expected at most {MAX_SCAN_IMPULSES} (raise the step or lower the end)"
        )));
    }
    let mut trials = Trials::new(model, ctrl, settings)?;
    Ok(search::scan(step, upto, |p| trials.recovers(sign * p)))
}

/// Both bounds of a designed controller (the two bisections run in parallel).
pub fn bounds_of(model: &Model, ctrl: &Controller, settings: &Settings) -> Result<Bounds> {
    bounds_near(model, ctrl, settings, None)
}

/// [`bounds_of`] with guesses (see [`bound_near`]).
pub fn bounds_near(
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    guess: Option<Bounds>,
) -> Result<Bounds> {
    bounds_detail(model, ctrl, settings, guess).map(|d| d.bounds)
}

/// Bounds with the rule that limits each: the failure of the smallest failed impulse just past
/// it (the failure of the unpushed run for both when that fails; `None` when `p_max` itself
/// was recovered).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundsDetail {
    pub bounds: Bounds,
    pub limit_plus: Option<Failure>,
    pub limit_minus: Option<Failure>,
}

impl BoundsDetail {
    /// Either bound is set by the convergence rule at the horizon, not by a fall.
    pub fn convergence_limited(&self) -> bool {
        [self.limit_plus, self.limit_minus].contains(&Some(Failure::NotConverged))
    }
}

/// [`bounds_near`] with each bound's limiting rule.
pub fn bounds_detail(
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    guess: Option<Bounds>,
) -> Result<BoundsDetail> {
    // One unpushed run serves both directions (it is a full-horizon success, the dearest kind).
    let mut forward = Trials::new(model, ctrl, settings)?;
    if let Trial::Failed(f) = forward.trial(0.0) {
        return Ok(BoundsDetail {
            bounds: Bounds {
                p_plus: 0.0,
                p_minus: 0.0,
            },
            limit_plus: Some(f),
            limit_minus: Some(f),
        });
    }
    let mut backward = Trials::new(model, ctrl, settings)?;
    let (gp, gm) = (guess.map(|g| g.p_plus), guess.map(|g| -g.p_minus));
    let ((p, lp), (m, lm)) = rayon::join(
        || bisect(&mut forward, 1.0, gp),
        || bisect(&mut backward, -1.0, gm),
    );
    Ok(BoundsDetail {
        bounds: Bounds {
            p_plus: p,
            p_minus: -m,
        },
        limit_plus: lp,
        limit_minus: lm,
    })
}

/// Whether a bound set by the convergence rule depends on the horizon: each
/// convergence-limited bound is bisected again with twice the horizon (from the first as its
/// guess), and one that moves by more than `2 p_tol` is horizon-limited. A bound set by a fall
/// is never, so its direction is not run again, and the first bound that moves decides.
pub fn horizon_limited(
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    detail: &BoundsDetail,
) -> Result<bool> {
    if !detail.convergence_limited() {
        return Ok(false);
    }
    let long = Settings {
        horizon: 2.0 * settings.horizon,
        ..settings.clone()
    };
    let moved = |a: f64, b: f64| (a - b).abs() > 2.0 * settings.p_tol;
    let nc = Some(Failure::NotConverged);
    let sides = [
        (detail.limit_plus, detail.bounds.p_plus, 1.0),
        (detail.limit_minus, -detail.bounds.p_minus, -1.0),
    ];
    let mut trials = Trials::new(model, ctrl, &long)?;
    // Without a recovery from rest over the long horizon both bounds would be 0.
    let recovers_at_rest = trials.recovers(0.0);
    for (limit, b, sign) in sides {
        if limit != nc {
            continue;
        }
        let again = if recovers_at_rest {
            bisect(&mut trials, sign, Some(b)).0
        } else {
            0.0
        };
        if moved(b, again) {
            return Ok(true);
        }
    }
    Ok(false)
}

/// Designs the LQR about `theta_star` and bisects both bounds of `strategy`.
pub fn bounds(
    model: &Model,
    theta_star: &[f64],
    strategy: Strategy,
    settings: &Settings,
) -> Result<Bounds> {
    settings.validate()?;
    let ctrl = Controller::design(model, theta_star, strategy, settings)?;
    bounds_of(model, &ctrl, settings)
}
