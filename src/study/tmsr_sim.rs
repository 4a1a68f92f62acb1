//! Study kind `tmsr_sim`: the nonlinear half of the TMSR paper (Sec. V). The task-specific
//! reduced models of Table I control a floating-base simulation of the humanoid on compliant
//! feet, directly (reduced LQR + observer, Eq. 10) or through the analytic QP (Eqs. 11-24),
//! through a push, fast and slow arm swings and a hip rock-and-roll. Failure is judged by the
//! study file's rules; every verdict is computed from the simulations.

use super::StudyContext;
use super::humanoid_common::{
    LoadedModel, ModelConfig, ModelKey, MsrConfig, load_model, reduced_model,
};
use super::sim_pictures::{self, RobotDrawing};
use crate::humanoid::Robot;
use crate::humanoid::closed_loop::{
    ControllerKind, Failure, LiftRule, LiftThreshold, Outcome, Plant, RuleOutcome, RunSettings,
    run_experiment,
};
use crate::humanoid::control::ReducedModel;
use crate::humanoid::motions::MotionSpec;
use crate::humanoid::push::{PushBound, PushTrial};
use crate::humanoid::sim::Integrator;
use crate::humanoid::{LinearizeOptions, TaskSpec};
use crate::linalg::to_na;
use crate::rbd::JointKind;
use crate::report::player::player_html;
use crate::report::plot::{Figure, Marker, Panel, Series, Style};
use crate::report::{Cell, Claim, ClaimKind, Verdict};
use crate::search::{self, IntervalBreaks, interval_breaks};
use anyhow::{Context, Result, bail};
use nalgebra::{Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

mod contact;
mod contact_check;
mod lift;
pub use contact::ContactSweep;
pub use lift::LiftSweep;

/// One experiment: a controller with a task's reduced model through a motion.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    pub name: String,
    /// Task name (a `[tasks.<name>]` table).
    pub task: String,
    pub controller: ControllerKind,
    pub motion: MotionSpec,
    /// Reduced order; default MSR's r_min for the task (e.g. the paper's r to compare).
    #[serde(default)]
    pub r: Option<usize>,
    /// Simulated time (s); default `run.horizon`.
    #[serde(default, deserialize_with = "super::config::value::duration_opt")]
    pub horizon: Option<f64>,
    /// The paper's outcome and what it says (for the claim).
    #[serde(default)]
    pub paper_success: Option<bool>,
    #[serde(default)]
    pub paper_note: String,
}

/// A paper statement that compares experiments: the ones in `succeed` succeed and the ones in
/// `fail` fail (e.g. "R2 achieves the hip rock, R1 and R3 do not").
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    pub id: String,
    pub claim: String,
    #[serde(default)]
    pub succeed: Vec<String>,
    #[serde(default)]
    pub fail: Vec<String>,
}

/// Largest push each (controller, task) survives, by bisection on the force.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(try_from = "PushBoundsFields")]
pub struct PushBounds {
    pub enabled: bool,
    pub controllers: Vec<ControllerKind>,
    pub tasks: Vec<String>,
    /// Force interval (N) and resolution (N).
    pub max_force: f64,
    pub tolerance: f64,
    /// Simulated time per trial (s).
    pub horizon: f64,
    /// Also run every multiple of `scan_step` (N) up to `max_force`: the bisection assumes the
    /// survived pushes form an interval `[0, f*]`, and the scan shows whether they do.
    pub scan_step: Option<f64>,
}

/// The most pushes a scan may run per setup (each a simulation of `horizon`).
const MAX_SCAN_PUSHES: f64 = 10_000.0;

/// `[push_bounds]` as written, checked as a whole into [`PushBounds`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PushBoundsFields {
    enabled: bool,
    controllers: Vec<ControllerKind>,
    tasks: Vec<String>,
    #[serde(deserialize_with = "super::config::value::positive")]
    max_force: f64,
    #[serde(deserialize_with = "super::config::value::positive")]
    tolerance: f64,
    #[serde(deserialize_with = "super::config::value::duration")]
    horizon: f64,
    #[serde(default, deserialize_with = "super::config::value::positive_opt")]
    scan_step: Option<f64>,
}

impl TryFrom<PushBoundsFields> for PushBounds {
    type Error = String;

    fn try_from(f: PushBoundsFields) -> Result<Self, String> {
        if f.tolerance > f.max_force {
            return Err(format!(
                "tolerance = {} N must not exceed max_force = {} N: the bisection would stop at \
                 once",
                f.tolerance, f.max_force
            ));
        }
        crate::search::check_resolution("tolerance", f.tolerance, ("max_force", f.max_force), "N")?;
        if let Some(step) = f.scan_step {
            let pushes = f.max_force / step;
            if pushes > MAX_SCAN_PUSHES {
                return Err(format!(
                    "scan_step = {step:e} N gives {pushes:e} pushes per setup up to max_force = \
                     {} N; expected at most {MAX_SCAN_PUSHES:e} (raise scan_step or lower \
                     max_force)",
                    f.max_force
                ));
            }
        }
        Ok(PushBounds {
            enabled: f.enabled,
            controllers: f.controllers,
            tasks: f.tasks,
            max_force: f.max_force,
            tolerance: f.tolerance,
            horizon: f.horizon,
            scan_step: f.scan_step,
        })
    }
}

/// `[success_maps]`: the QP with each task's model over a grid of the parameters the paper
/// leaves open (the hip rock-and-roll's amplitude and period, the arm swing's amplitude and
/// duration), so that a claim is judged over a region instead of at one guess.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessMaps {
    pub enabled: bool,
    #[serde(deserialize_with = "super::config::value::nonempty")]
    pub tasks: Vec<String>,
    /// Also run every map at the paper's orders (`[paper_r]`), beside MSR's.
    #[serde(default)]
    pub paper_orders: bool,
    #[serde(default)]
    pub hip_rock: Option<HipRockMap>,
    #[serde(default)]
    pub arm_swing: Option<ArmSwingMap>,
}

/// The paper's task-specific pattern on a map: the `succeed` tasks succeed and the `fail`
/// tasks fail in the same cell.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MapPattern {
    pub claim: String,
    #[serde(default)]
    pub succeed: Vec<String>,
    #[serde(default)]
    pub fail: Vec<String>,
}

/// Hip rock-and-roll grid: equal roll and pitch amplitudes (rad) x period (s).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HipRockMap {
    #[serde(deserialize_with = "super::config::value::nonempty_positive")]
    pub amplitudes: Vec<f64>,
    #[serde(deserialize_with = "super::config::value::nonempty_positive")]
    pub periods: Vec<f64>,
    /// Simulated time per cell (s).
    #[serde(deserialize_with = "super::config::value::duration")]
    pub horizon: f64,
    /// The setting of the study's experiments, marked on the figure: `[amplitude, period]`.
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub marked: [f64; 2],
    pub pattern: MapPattern,
}

/// Arm swing grid: amplitude (rad, shoulder pitch) x duration (s).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSwingMap {
    #[serde(deserialize_with = "super::config::value::nonempty_finite")]
    pub amplitudes: Vec<f64>,
    #[serde(deserialize_with = "super::config::value::nonempty_positive")]
    pub durations: Vec<f64>,
    #[serde(deserialize_with = "super::config::value::duration")]
    pub horizon: f64,
    /// The paper's fast swing, marked on the figure: `[amplitude, duration]`.
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub marked: [f64; 2],
    pub pattern: MapPattern,
}

/// `[integrator_check]`: every experiment, and every push bound, again under a reference
/// integrator and step (the explicit 0.1 ms step the implicit one replaced), so that the
/// report shows whether the study's step changes an outcome.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorCheck {
    pub enabled: bool,
    pub integrator: Integrator,
    /// The reference's step (s).
    #[serde(deserialize_with = "super::config::value::positive")]
    pub dt: f64,
    /// Also bisect every `[push_bounds]` bound under the reference (no scan).
    #[serde(default)]
    pub push_bounds: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub model: ModelConfig,
    #[serde(default)]
    pub linearize: LinearizeOptions,
    #[serde(default)]
    pub msr: MsrConfig,
    pub tasks: BTreeMap<String, TaskSpec>,
    /// Task name -> the paper's label (R1..R4).
    #[serde(default)]
    pub labels: BTreeMap<String, String>,
    /// Task name -> the paper's r.
    #[serde(default)]
    pub paper_r: BTreeMap<String, usize>,
    #[serde(default)]
    pub run: RunSettings,
    pub experiments: Vec<Experiment>,
    #[serde(default)]
    pub comparisons: Vec<Comparison>,
    #[serde(default)]
    pub push_bounds: Option<PushBounds>,
    #[serde(default)]
    pub success_maps: Option<SuccessMaps>,
    #[serde(default)]
    pub integrator_check: Option<IntegratorCheck>,
    #[serde(default)]
    pub lift_sweep: Option<LiftSweep>,
    #[serde(default, deserialize_with = "contact::checked_sweep")]
    pub contact_sweep: Option<ContactSweep>,
    #[serde(default)]
    pub limits: Limits,
    #[serde(default)]
    pub report: ReportConfig,
}

/// Caps on the experiments, for the quick run: `[limits]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Caps every experiment's horizon (s).
    #[serde(default, deserialize_with = "super::config::value::duration_opt")]
    pub horizon: Option<f64>,
}

/// What the figures show: `[report]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// Reduced states shown per figure (largest RMS).
    pub states_shown: usize,
    /// Time between two snapshots of `snapshots_<experiment>.svg` (s); the failure instant is
    /// added to them.
    #[serde(deserialize_with = "super::config::value::positive")]
    pub snapshot_interval: f64,
    /// Time between two frames of `player.html` (s; at most one frame per trace sample).
    #[serde(deserialize_with = "super::config::value::positive")]
    pub player_interval: f64,
}

impl Default for ReportConfig {
    fn default() -> Self {
        ReportConfig {
            states_shown: 5,
            snapshot_interval: 0.2,
            player_interval: 0.02,
        }
    }
}

/// More snapshots than this in one strip is a mistyped interval, not a figure.
const MAX_SNAPSHOTS: f64 = 100.0;

#[derive(Serialize)]
struct Point<'a> {
    experiment: &'a Experiment,
    spec: &'a TaskSpec,
    model: &'a ModelKey<'a>,
    msr: &'a MsrConfig,
    run: &'a RunSettings,
    horizon_cap: Option<f64>,
}

/// Everything a push trial's outcome depends on besides the force: the controller, the task's
/// reduced model (its inputs) and the run settings.
#[derive(Serialize)]
struct PushSetup<'a> {
    controller: ControllerKind,
    task: &'a str,
    spec: &'a TaskSpec,
    model: &'a ModelKey<'a>,
    msr: &'a MsrConfig,
    run: &'a RunSettings,
    horizon: f64,
}

impl PushSetup<'_> {
    fn trial<'b>(&'b self, plant: &'b Plant<'b>, models: &'b Models<'_>) -> PushTrial<'b> {
        PushTrial {
            plant,
            model: &models[&(self.task, None)],
            controller: self.controller,
            run: self.run,
            horizon: self.horizon,
        }
    }
}

/// One bisection: a push setup on `[0, max_force]` to `tolerance`.
#[derive(Serialize)]
struct BoundPoint<'a> {
    setup: &'a PushSetup<'a>,
    max_force: f64,
    tolerance: f64,
}

/// One push of the scan.
#[derive(Serialize)]
struct ScanPoint<'a> {
    setup: &'a PushSetup<'a>,
    force: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct ScanResult {
    success: bool,
    failure: Option<Failure>,
    failure_time: Option<f64>,
    max_lift: f64,
    /// Under the study's lift rule; known when `[lift_sweep]` judged the push to its horizon.
    #[serde(default)]
    lift_threshold: LiftThreshold,
}

/// One setup's push scan as `(push, lift threshold)` pairs.
type ScanGrid = Vec<(f64, LiftThreshold)>;

/// The reduced models by (task, fixed order): `None` is MSR's r_min for the task.
type Models<'a> = BTreeMap<(&'a str, Option<usize>), ReducedModel>;

impl Experiment {
    fn model_id(&self) -> (&str, Option<usize>) {
        (&self.task, self.r)
    }
}

impl Config {
    /// The paper's name of a task's model (R1..R4), or the task's own name.
    fn label(&self, task: &str) -> String {
        self.labels
            .get(task)
            .cloned()
            .unwrap_or_else(|| task.to_string())
    }
}

fn motion_name(m: &MotionSpec) -> String {
    match m {
        MotionSpec::Stand => "stand".into(),
        MotionSpec::Push { force, .. } => format!("push {force:.0} N"),
        MotionSpec::ArmSwing { duration, .. } => format!("arm swing {duration:.1} s"),
        MotionSpec::HipRock { duration, .. } => format!("hip rock {duration:.1} s"),
    }
}

/// When a motion acts: its start, its end and what to call it on a plot.
fn motion_window(m: &MotionSpec) -> Option<(f64, f64, &'static str)> {
    match m {
        MotionSpec::Stand => None,
        MotionSpec::Push {
            start, duration, ..
        } => Some((*start, start + duration, "push")),
        MotionSpec::ArmSwing {
            start, duration, ..
        } => Some((*start, start + duration, "arm swing")),
        MotionSpec::HipRock {
            start, duration, ..
        } => Some((*start, start + duration, "hip rock")),
    }
}

/// The push the paper's Figs. 4-7 show a controller surviving: R4 direct 138 N, R1 with the QP
/// 143 N, as the figures mark it.
fn paper_push(c: ControllerKind) -> (f64, &'static str) {
    match c {
        ControllerKind::Direct => (138.0, "paper: R4 survives 138 N"),
        ControllerKind::Qp => (143.0, "paper: R1 survives 143 N"),
    }
}

/// Pushes (N) as a table cell's text, space-separated.
fn push_list(pushes: &[f64]) -> String {
    pushes
        .iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

fn controller_name(c: ControllerKind) -> &'static str {
    match c {
        ControllerKind::Direct => "direct",
        ControllerKind::Qp => "qp",
    }
}

/// The experiments, the push bounds and their scan, then one success map per motion: the order
/// `run` makes its sweeps in (see [`super::stage`]).
pub fn stages(cfg: &Config, _: &super::Source) -> Result<Vec<super::Stage>> {
    let mut stages = vec![super::Stage::first("experiments")];
    if let Some(b) = cfg.push_bounds.as_ref().filter(|b| b.enabled) {
        stages.push(super::Stage::first("push_bounds"));
        if b.scan_step.is_some() {
            stages.push(super::Stage::first("push_scan"));
        }
    }
    if let Some(m) = cfg.success_maps.as_ref().filter(|m| m.enabled) {
        for grid in map_grids(m) {
            stages.push(super::Stage::first(&format!("success_map_{}", grid.motion)));
        }
    }
    if let Some(c) = cfg.integrator_check.as_ref().filter(|c| c.enabled) {
        stages.push(super::Stage::first("integrator_check_experiments"));
        if c.push_bounds && cfg.push_bounds.as_ref().is_some_and(|b| b.enabled) {
            stages.push(super::Stage::first("integrator_check_push_bounds"));
        }
    }
    if let Some(c) = cfg.contact_sweep.as_ref().filter(|c| c.enabled) {
        stages.push(super::Stage::first("contact_sweep"));
        if let Some(check) = &c.integrator_check {
            stages.push(super::Stage::first("contact_sweep_integrator_check"));
            if check.confirm_dt.is_some() {
                stages.push(super::Stage::first("contact_sweep_integrator_confirm"));
                if !check.confirm_dt_fractions.is_empty() {
                    stages.push(super::Stage::first(
                        "contact_sweep_integrator_confirm_steps",
                    ));
                }
                if !check.study_dt_fractions.is_empty() {
                    stages.push(super::Stage::first("contact_sweep_integrator_steps"));
                }
            }
        }
    }
    Ok(stages)
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let urdf = ctx.resolve(&cfg.model.urdf);
    if !urdf.exists() {
        bail!("{}: URDF {} not found", ctx.name(), urdf.display());
    }
    check_names(cfg)?;
    check_snapshots(cfg)?;
    if let Some(c) = cfg.contact_sweep.as_ref().filter(|c| c.enabled) {
        c.check(cfg.experiments.len())?;
    }
    let loaded = load_model(&urdf, &cfg.model, &cfg.linearize)?;
    let models = reduced_models(cfg, &loaded)?;
    let (robot, lin) = (&loaded.robot, &loaded.lin);
    let plant = Plant::new(robot, &lin.tau0, &lin.fc0, &to_na(lin.jc.as_ref()))?;
    let run_settings = lift::judged(cfg, false);
    let points: Vec<Point> = cfg
        .experiments
        .iter()
        .map(|e| Point {
            experiment: e,
            spec: &cfg.tasks[&e.task],
            model: &loaded.key,
            msr: &cfg.msr,
            run: &run_settings,
            horizon_cap: cfg.limits.horizon,
        })
        .collect();
    let outcomes = run_experiments(ctx, "experiments", &points, &plant, &models)?;
    write_experiments(ctx, cfg, &models, &outcomes, robot)?;
    experiment_claims(ctx, cfg, &models, &outcomes);
    comparison_claims(ctx, cfg, &outcomes)?;
    order_claims(ctx, cfg, &models);
    explain_by_twins(ctx, cfg, &models, &outcomes);
    if lift::sweeps(cfg, false) {
        lift::report(ctx, cfg, &outcomes)?;
    }
    ctx.summary(
        "settings",
        serde_json::json!({"run": cfg.run, "mass_kg": robot.model.mass()}),
    );
    let bounds = match cfg.push_bounds.as_ref().filter(|b| b.enabled) {
        Some(b) => Some(push_bounds(ctx, cfg, b, &plant, &models, &loaded.key)?),
        None => None,
    };
    if let Some(m) = cfg.success_maps.as_ref().filter(|m| m.enabled) {
        success_maps(ctx, cfg, m, &plant, &models, &loaded.key)?;
    }
    if let Some(c) = cfg.integrator_check.as_ref().filter(|c| c.enabled) {
        let study = Studied {
            points: &points,
            outcomes: &outcomes,
            bounds: bounds.as_deref(),
        };
        integrator_check(ctx, cfg, c, (&plant, &models), study)?;
    }
    if let Some(c) = cfg.contact_sweep.as_ref().filter(|c| c.enabled) {
        contact::contact_sweep(ctx, cfg, c, (&plant, &models), &points)?;
    }
    Ok(())
}

/// Runs the experiments of `points` (each at its own horizon, under the quick cap).
fn run_experiments(
    ctx: &StudyContext,
    label: &str,
    points: &[Point],
    plant: &Plant,
    models: &Models,
) -> Result<Vec<Outcome>> {
    ctx.sweep(label, points, |p| {
        let mut settings = p.run.clone();
        if let Some(h) = p.experiment.horizon {
            settings.horizon = h;
        }
        if let Some(cap) = p.horizon_cap {
            settings.horizon = settings.horizon.min(cap);
        }
        Ok(run_experiment(
            plant,
            &models[&p.experiment.model_id()],
            p.experiment.controller,
            &p.experiment.motion,
            &settings,
        )?)
    })
}

/// What the study computed under its own integrator, for [`integrator_check`].
struct Studied<'a> {
    points: &'a [Point<'a>],
    outcomes: &'a [Outcome],
    /// `[push_bounds]`'s setups and bounds, when enabled.
    bounds: Option<&'a [Bounded<'a>]>,
}

/// A `[push_bounds]` setup, its bisected bound, and whether the pushes it survives form an
/// interval on the scan's grid (None without a scan): only then is the bound the largest
/// survived push rather than wherever the bisection landed.
struct Bounded<'a> {
    setup: PushSetup<'a>,
    bound: PushBound,
    interval: Option<bool>,
}

/// The columns of [`compared_cells`]: one run under the study's step beside the same run under
/// a reference step, in both integrator-check tables.
const COMPARED_COLUMNS: [&str; 6] = [
    "outcome",
    "reference_outcome",
    "failure_time_s",
    "reference_failure_time_s",
    "failure",
    "reference_failure",
];

/// Run `a` (the study's step) beside run `b` (the reference): outcomes, failure times, failures.
fn compared_cells(a: &Outcome, b: &Outcome) -> [Cell; 6] {
    [
        Cell::from(outcome_word(a.success)),
        Cell::from(outcome_word(b.success)),
        a.failure_time.map_or(Cell::from(""), Cell::from),
        b.failure_time.map_or(Cell::from(""), Cell::from),
        Cell::from(failure_text(a.failure.as_ref())),
        Cell::from(failure_text(b.failure.as_ref())),
    ]
}

/// A run's integrator and step, as the tables print it.
fn integrator_text(run: &RunSettings) -> String {
    format!("{} {} ms", run.sim.integrator.name(), run.sim.dt * 1e3)
}

/// `[integrator_check]`: the experiments and push bounds again under the reference integrator;
/// `integrator_check_experiments.csv`, `integrator_check_push_bounds.csv` and a claim each.
fn integrator_check(
    ctx: &mut StudyContext,
    cfg: &Config,
    check: &IntegratorCheck,
    (plant, models): (&Plant, &Models),
    study: Studied,
) -> Result<()> {
    let mut reference = lift::judged(cfg, false);
    reference.sim.integrator = check.integrator;
    reference.sim.dt = check.dt;
    let (ours, theirs) = (integrator_text(&cfg.run), integrator_text(&reference));
    let points: Vec<Point> = study
        .points
        .iter()
        .map(|p| Point {
            run: &reference,
            ..*p
        })
        .collect();
    let again = run_experiments(ctx, "integrator_check_experiments", &points, plant, models)?;
    let rule = cfg.run.rules.lift_rule;
    let mut rows = Vec::new();
    let mut differ = Vec::new();
    let (mut dt_max, mut force_max): (f64, f64) = (0.0, 0.0);
    // The lift heights the outcomes turn at, when judged to the horizon: their largest
    // difference (m), and the experiments whose kind of threshold differs.
    let mut lift_max: Option<f64> = None;
    let mut lift_apart: Vec<&str> = Vec::new();
    for ((p, a), b) in study.points.iter().zip(study.outcomes).zip(&again) {
        let e = p.experiment;
        let same = a.success == b.success;
        if !same {
            differ.push(format!(
                "{}: {} with {ours}, {} with {theirs}",
                e.name,
                outcome_word(a.success),
                outcome_word(b.success)
            ));
        }
        if let (Some(ta), Some(tb)) = (a.failure_time, b.failure_time) {
            dt_max = dt_max.max((ta - tb).abs());
        }
        force_max =
            force_max.max((a.peak_foot_force - b.peak_foot_force).abs() / b.peak_foot_force);
        let (la, lb) = (lift::threshold(cfg, a), lift::threshold(cfg, b));
        match (la, lb) {
            (LiftThreshold::From(x), LiftThreshold::From(y)) => {
                lift_max = Some(lift_max.unwrap_or(0.0).max((x - y).abs()));
            }
            _ if la != lb => lift_apart.push(e.name.as_str()),
            _ => {}
        }
        let mut row = vec![Cell::from(e.name.as_str()), Cell::from(rule.name())];
        row.extend(compared_cells(a, b));
        row.extend([
            Cell::from(a.peak_foot_force),
            Cell::from(b.peak_foot_force),
            Cell::from(same),
            Cell::from(lift::threshold_text(la)),
            Cell::from(lift::threshold_text(lb)),
        ]);
        rows.push(row);
    }
    ctx.write_csv(
        "integrator_check_experiments.csv",
        &[
            ["experiment", "rule"].as_slice(),
            &COMPARED_COLUMNS,
            &[
                "peak_foot_force_N",
                "reference_peak_foot_force_N",
                "same_outcome",
                "succeeds_from_lift_height_m",
                "reference_succeeds_from_lift_height_m",
            ],
        ]
        .concat(),
        &rows,
    )?;
    let n = rows.len();
    ctx.claim(
        Claim::new(
            "tmsr_sim_integrator_experiments",
            "TMSR",
            &format!(
                "every experiment ends the same with the study's step ({ours}) as with the \
                 reference ({theirs}) (our check of the simulator, not a claim of the paper)"
            ),
            "-",
            if differ.is_empty() {
                let lift = match (lift_max, lift_apart.is_empty()) {
                    (Some(d), true) => {
                        format!(", the lift heights they turn at within {:.1} mm", d * 1e3)
                    }
                    (_, false) => format!(
                        ", but the lift heights they turn at differ in kind for {}",
                        lift_apart.join(", ")
                    ),
                    (None, true) => String::new(),
                };
                format!(
                    "{n} of {n} agree; failure times within {:.1} ms, peak foot forces within \
                     {:.1} %{lift}",
                    dt_max * 1e3,
                    force_max * 1e2
                )
            } else {
                format!("{} of {n} differ: {}", differ.len(), differ.join("; "))
            },
            Verdict::from_bool(differ.is_empty()),
        )
        .kind(ClaimKind::Check)
        .table("integrator_check_experiments.csv"),
    );
    let mut summary = serde_json::json!({
        "integrator": ours,
        "reference": theirs,
        "experiments_differing": differ,
        "max_failure_time_difference_s": dt_max,
        "max_peak_foot_force_difference": force_max,
    });
    if let (true, Some(bounds), Some(b)) =
        (check.push_bounds, study.bounds, cfg.push_bounds.as_ref())
    {
        let setups: Vec<PushSetup> = bounds
            .iter()
            .map(|s| PushSetup {
                run: &reference,
                ..s.setup
            })
            .collect();
        let again = bisect_pushes(
            ctx,
            "integrator_check_push_bounds",
            &setups,
            b,
            (plant, models),
        )?;
        let mut rows = Vec::new();
        let (mut apart, mut not_interval) = (Vec::new(), Vec::new());
        let mut worst: f64 = 0.0;
        for (ours_b, theirs_b) in bounds.iter().zip(&again) {
            let s = &ours_b.setup;
            let (x, y) = (ours_b.bound.survived(), theirs_b.survived());
            let d = (x - y).abs();
            // Both NaN (fails without a push under both) agree.
            let agree = d <= b.tolerance || (x.is_nan() && y.is_nan());
            let name = format!("{} {}", controller_name(s.controller), cfg.label(s.task));
            if ours_b.interval == Some(false) {
                // Where the survived pushes are no interval, the bisection lands on one of
                // several edges, and rounding-level changes of the gains move it (README,
                // tmsr_sim): comparing two such bounds says nothing about the integrator.
                not_interval.push(format!("{name} ({x:.1} N and {y:.1} N)"));
            } else {
                if d.is_finite() {
                    worst = worst.max(d);
                }
                if !agree {
                    apart.push(format!(
                        "{name}: {x:.1} N with {ours}, {y:.1} N with {theirs}"
                    ));
                }
            }
            rows.push(vec![
                Cell::from(controller_name(s.controller)),
                Cell::from(s.task),
                Cell::from(cfg.label(s.task)),
                Cell::from(x),
                Cell::from(y),
                ours_b.bound.failed().map_or(Cell::from(""), Cell::from),
                theirs_b.failed().map_or(Cell::from(""), Cell::from),
                Cell::from(agree),
                ours_b.interval.map_or(Cell::from(""), Cell::from),
            ]);
        }
        ctx.write_csv(
            "integrator_check_push_bounds.csv",
            &[
                "controller",
                "task",
                "model",
                "largest_survived_push_N",
                "reference_largest_survived_push_N",
                "smallest_failed_push_N",
                "reference_smallest_failed_push_N",
                "within_tolerance",
                "survived_pushes_an_interval",
            ],
            &rows,
        )?;
        let n = rows.len() - not_interval.len();
        let mut ours_text = if apart.is_empty() {
            format!(
                "{n} of {n} compared within {} N (largest difference {worst:.1} N)",
                b.tolerance
            )
        } else {
            format!(
                "{} of {n} compared apart: {}",
                apart.len(),
                apart.join("; ")
            )
        };
        if !not_interval.is_empty() {
            ours_text.push_str(&format!(
                "; not compared, their survived pushes are no interval on the scan: {}",
                not_interval.join(", ")
            ));
        }
        let verdict = if n == 0 {
            Verdict::NotRun
        } else {
            Verdict::from_bool(apart.is_empty())
        };
        ctx.claim(
            Claim::new(
                "tmsr_sim_integrator_push_bounds",
                "TMSR",
                &format!(
                    "the largest survived pushes with the study's step ({ours}) agree with the \
                     reference's ({theirs}) within the bisection tolerance of {} N (our check)",
                    b.tolerance
                ),
                "-",
                ours_text,
                verdict,
            )
            .kind(ClaimKind::Check)
            .table("integrator_check_push_bounds.csv"),
        );
        summary["push_bounds_apart"] = serde_json::json!(apart);
        summary["push_bounds_not_compared"] = serde_json::json!(not_interval);
        summary["max_push_bound_difference_n"] = serde_json::json!(worst);
    }
    ctx.summary("integrator_check", summary);
    Ok(())
}

/// A run's outcome as every table of this study writes it.
fn outcome_word(success: bool) -> &'static str {
    if success { "success" } else { "failure" }
}

/// `[report] snapshot_interval` gives at most [`MAX_SNAPSHOTS`] snapshots per experiment.
fn check_snapshots(cfg: &Config) -> Result<()> {
    let dt = cfg.report.snapshot_interval;
    for e in &cfg.experiments {
        let mut h = e.horizon.unwrap_or(cfg.run.horizon);
        if let Some(cap) = cfg.limits.horizon {
            h = h.min(cap);
        }
        if h / dt > MAX_SNAPSHOTS {
            bail!(
                "[report] snapshot_interval = {dt} s gives {:.0} snapshots of experiment '{}' \
                 ({h} s); at most {MAX_SNAPSHOTS} make a readable strip",
                h / dt,
                e.name
            );
        }
    }
    Ok(())
}

/// Every experiment names a task of the file, and no two share a name (their traces and
/// claims would overwrite each other); the success maps name tasks of the file.
fn check_names(cfg: &Config) -> Result<()> {
    if let Some(m) = &cfg.success_maps {
        let patterns = [
            m.hip_rock.as_ref().map(|h| &h.pattern),
            m.arm_swing.as_ref().map(|a| &a.pattern),
        ];
        let named = patterns
            .iter()
            .flatten()
            .flat_map(|p| p.succeed.iter().chain(&p.fail));
        for t in m.tasks.iter().chain(named) {
            if !cfg.tasks.contains_key(t) {
                bail!("[success_maps] names task '{t}', which is not a [tasks.{t}] table");
            }
        }
        for t in patterns
            .iter()
            .flatten()
            .flat_map(|p| p.succeed.iter().chain(&p.fail))
        {
            if !m.tasks.contains(t) {
                bail!("[success_maps] pattern names task '{t}', which is not in its `tasks`");
            }
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for e in &cfg.experiments {
        if !cfg.tasks.contains_key(&e.task) {
            bail!(
                "experiment '{}' names task '{}', which is not a [tasks.{}] table",
                e.name,
                e.task,
                e.task
            );
        }
        if !seen.insert(e.name.as_str()) {
            bail!(
                "two [[experiments]] are named '{}'; names must be unique",
                e.name
            );
        }
    }
    Ok(())
}

/// MSR's model of every task, and the fixed-order model of every experiment that asks for one.
fn reduced_models<'a>(cfg: &'a Config, loaded: &LoadedModel) -> Result<Models<'a>> {
    let (lin, min) = (&loaded.lin, &loaded.min);
    let mut models = Models::new();
    for (name, spec) in &cfg.tasks {
        models.insert(
            (name.as_str(), None),
            reduced_model(lin, min, name, spec, &cfg.msr, None)?,
        );
    }
    let mut fixed: Vec<(&str, usize)> = cfg
        .experiments
        .iter()
        .filter_map(|e| e.r.map(|r| (e.task.as_str(), r)))
        .collect();
    if let Some(m) = cfg
        .success_maps
        .as_ref()
        .filter(|m| m.enabled && m.paper_orders)
    {
        fixed.extend(
            m.tasks
                .iter()
                .filter_map(|t| cfg.paper_r.get_key_value(t).map(|(t, &r)| (t.as_str(), r))),
        );
    }
    for (task, r) in fixed {
        if let std::collections::btree_map::Entry::Vacant(slot) = models.entry((task, Some(r))) {
            let spec = &cfg.tasks[task];
            slot.insert(reduced_model(lin, min, task, spec, &cfg.msr, Some(r))?);
        }
    }
    Ok(models)
}

/// `experiments.csv`, each experiment's trace and figures, and the summary's list.
fn write_experiments(
    ctx: &mut StudyContext,
    cfg: &Config,
    models: &Models,
    outcomes: &[Outcome],
    robot: &Robot,
) -> Result<()> {
    let outcome = |s: bool| outcome_word(s).to_string();
    let rows: Vec<ExperimentRow> = cfg
        .experiments
        .iter()
        .zip(outcomes)
        .flat_map(|(e, o)| {
            o.by_rule.iter().map(move |ro| ExperimentRow {
                experiment: e.name.clone(),
                rule: ro.rule.name().to_string(),
                task: e.task.clone(),
                model: cfg.label(&e.task),
                r: models[&e.model_id()].r(),
                controller: controller_name(e.controller).to_string(),
                motion: motion_name(&e.motion),
                outcome: outcome(ro.success),
                failure: failure_text(ro.failure.as_ref()),
                failure_time_s: ro.failure_time,
                succeeds_from_lift_height_m: lift::threshold_text(ro.lift_threshold),
                peak_foot_force_n: o.peak_foot_force,
                max_lift_m: o.max_lift,
                max_edge_lift_m: o.max_edge_lift,
                max_com_drop_m: o.max_com_drop,
                final_com_shift_m: o.final_com_shift,
                saturated_s: o.saturated_s,
                paper_outcome: e.paper_success.map(outcome),
            })
        })
        .collect();
    ctx.write_table("experiments.csv", &rows)?;
    // One set of xr columns for every trace of the study, so that the traces stack.
    let xr_columns = cfg
        .experiments
        .iter()
        .map(|e| models[&e.model_id()].r())
        .max()
        .unwrap_or(0);
    let drawing = RobotDrawing::new(robot, &cfg.run.sim)?;
    // Fig. 2a: the simulated robot standing, on the simulator's soles.
    let fig2a = sim_pictures::standing_strip(
        robot,
        &drawing.sole,
        &format!("Fig. 2a: {} in its standing pose", robot.model.name),
    );
    ctx.write_svg("fig2a_model.svg", &fig2a.svg)?;
    ctx.caption(
        "fig2a_model.svg",
        "The simulated robot in the study's standing pose, side and front, on the simulator's \
         sole rectangles, with its CoM and ground point; the paper's Fig. 2a draws its model.",
    );
    let mut tracks = Vec::new();
    for (e, o) in cfg.experiments.iter().zip(outcomes) {
        let r = models[&e.model_id()].r();
        write_trace(ctx, cfg, e, o, robot, xr_columns)?;
        let title = write_experiment_outputs(ctx, cfg, e, o, r, &cfg.label(&e.task))?;
        let strip = sim_pictures::run_strip(
            &drawing,
            o,
            &title,
            cfg.report.snapshot_interval,
            cfg.run.rules.lift_rule.name(),
            cfg.run.rules.lift_height,
        );
        let file = format!("snapshots_{}.svg", e.name);
        ctx.write_svg(&file, &strip.svg)?;
        let (paper_fig, shown) = match e.motion {
            MotionSpec::Push { .. } => ("Figs. 4 and 6 show", "the push"),
            MotionSpec::ArmSwing { .. } => ("Figs. 8 and 9 show", "the arm swing"),
            MotionSpec::HipRock { .. } => ("Figs. 11 and 13 show", "the hip rock-and-roll"),
            MotionSpec::Stand => ("no figure shows", "standing"),
        };
        ctx.caption(
            &file,
            &format!(
                "The robot every {} s of {shown} (side, front, the feet magnified), {}; the \
                 paper's {paper_fig} such snapshots.",
                cfg.report.snapshot_interval,
                match o.failure_time {
                    Some(t) =>
                        format!("the failure at {t:.2} s framed red with the rule that fired"),
                    None => "no rule broken".to_string(),
                }
            ),
        );
        ctx.figure_page(&file, &format!("player.html#track={}", e.name));
        tracks.push(sim_pictures::run_track(
            &drawing,
            o,
            &e.name,
            &title,
            cfg.report.player_interval,
        ));
    }
    let page = player_html(
        ctx.name(),
        &tracks,
        drawing.metres_per_newton,
        Some(cfg.run.rules.lift_height),
    );
    ctx.write_page("player.html", &page)?;
    ctx.summary(
        "experiments",
        serde_json::to_value(
            cfg.experiments
                .iter()
                .zip(outcomes)
                .map(|(e, o)| {
                    serde_json::json!({"name": e.name, "task": e.task, "r": models[&e.model_id()].r(),
                    "controller": controller_name(e.controller), "success": o.success,
                    "failure": o.failure, "failure_time_s": o.failure_time,
                    "peak_foot_force_N": o.peak_foot_force, "saturated_s": o.saturated_s,
                    "by_rule": o.by_rule, "wall_seconds": o.seconds,
                    "snapshots": format!("snapshots_{}.svg", e.name),
                    "player": format!("player.html#track={}", e.name)})
                })
                .collect::<Vec<_>>(),
        )?,
    );
    Ok(())
}

/// Each experiment against the paper's outcome.
fn experiment_claims(ctx: &mut StudyContext, cfg: &Config, models: &Models, outcomes: &[Outcome]) {
    for (e, o) in cfg.experiments.iter().zip(outcomes) {
        let Some(paper) = e.paper_success else {
            continue;
        };
        let what = |s: bool| if s { "succeeds" } else { "fails" };
        let ours = match (&o.failure, o.failure_time) {
            (Some(f), Some(t)) => format!("fails at {t:.2} s: {f}"),
            // The lift the deciding rule measures, so that it reads against `lift_height`.
            _ => {
                let (what, lift) = match cfg.run.rules.lift_rule {
                    LiftRule::Edge => ("edge", o.max_edge_lift),
                    LiftRule::Corner => ("point", o.max_lift),
                };
                format!(
                    "succeeds (peak foot force {:.0} N, max {what} lift {:.1} mm)",
                    o.peak_foot_force,
                    lift * 1e3
                )
            }
        };
        ctx.claim(
            Claim::new(
                &format!("tmsr_sim_{}", e.name),
                "TMSR",
                &format!(
                    "{} control with {} (r = {}), {}: {}",
                    controller_name(e.controller),
                    cfg.label(&e.task),
                    models[&e.model_id()].r(),
                    motion_name(&e.motion),
                    what(paper)
                ),
                if e.paper_note.is_empty() {
                    what(paper).to_string()
                } else {
                    format!("{} ({})", what(paper), e.paper_note)
                },
                ours,
                Verdict::from_bool(o.success == paper),
            )
            .kind(experiment_claim_kind(cfg, e))
            .table("experiments.csv")
            .figure(&format!("states_{}.svg", e.name)),
        );
    }
}

/// An experiment at MSR's order is the paper's claim unless the file also runs it at the
/// paper's order (same task, controller, motion and horizon): then that twin is the paper's
/// experiment and this row is derived, so one claim of the paper is counted once.
fn experiment_claim_kind(cfg: &Config, e: &Experiment) -> ClaimKind {
    let paper_r = cfg.paper_r.get(&e.task).copied();
    let twin = |o: &Experiment| same_run(o, e) && o.r.is_some() && o.r == paper_r;
    if e.r.is_none() && cfg.experiments.iter().any(twin) {
        ClaimKind::Derived
    } else {
        ClaimKind::Paper
    }
}

/// The same run apart from the reduced order: task, controller, motion and horizon.
fn same_run(a: &Experiment, b: &Experiment) -> bool {
    a.task == b.task
        && a.controller == b.controller
        && a.horizon == b.horizon
        && format!("{:?}", a.motion) == format!("{:?}", b.motion)
}

/// The same experiment at another reduced order, if the file runs it: MSR's order beside the
/// paper's.
fn twin_of<'a>(cfg: &'a Config, e: &Experiment) -> Option<(usize, &'a Experiment)> {
    cfg.experiments
        .iter()
        .enumerate()
        .find(|(_, o)| o.r != e.r && same_run(o, e))
}

/// Each experiment claim's `why`: how the same run ends at the other reduced order (so a reader
/// sees whether the order decides the verdict), and each order claim's: the criterion MSR
/// found its order at, and the runs at the paper's order.
fn explain_by_twins(ctx: &mut StudyContext, cfg: &Config, models: &Models, outcomes: &[Outcome]) {
    let order_name = |e: &Experiment| match e.r {
        None => "MSR's order",
        Some(_) => "the paper's order",
    };
    for (e, o) in cfg.experiments.iter().zip(outcomes) {
        let (Some(paper), Some((k, twin))) = (e.paper_success, twin_of(cfg, e)) else {
            continue;
        };
        let word = |s: bool| if s { "succeeds" } else { "fails" };
        let r = models[&twin.model_id()].r();
        let other = outcomes[k].success;
        let text = if other == o.success {
            format!(
                "At {} (r = {r}) it {} too (tmsr_sim_{}), so the reduced order does not decide \
                 this verdict.",
                order_name(twin),
                word(other),
                twin.name
            )
        } else {
            format!(
                "At {} (r = {r}) it {} (tmsr_sim_{}){}: the reduced order decides this verdict.",
                order_name(twin),
                word(other),
                twin.name,
                if other == paper {
                    ", as the paper says"
                } else {
                    ", unlike the paper"
                }
            )
        };
        ctx.explain(&format!("tmsr_sim_{}", e.name), &text);
    }
    for (task, &r_paper) in &cfg.paper_r {
        let Some(m) = models.get(&(task.as_str(), None)) else {
            continue;
        };
        if m.r() == r_paper {
            continue;
        }
        let at_paper: Vec<&str> = cfg
            .experiments
            .iter()
            .filter(|e| &e.task == task && e.r == Some(r_paper))
            .map(|e| e.name.as_str())
            .collect();
        let margin = if cfg.msr.stability_margin > 0.0 {
            format!(", stability_margin = {:e}", cfg.msr.stability_margin)
        } else {
            String::new()
        };
        let mut text = format!(
            "MSR's smallest stable order for this task is {} at the study's criterion ([msr] \
             pole_tol = {:e}{margin}); the paper's {r_paper} is not what MSR finds (Table I's \
             orders are the subject of tmsr_table1).",
            m.r(),
            cfg.msr.pole_tol
        );
        if !at_paper.is_empty() {
            text.push_str(&format!(
                " Run at the paper's r = {r_paper} as well: {}.",
                at_paper.join(", ")
            ));
        }
        ctx.explain(&format!("tmsr_sim_r_{task}"), &text);
    }
}

/// The reduced orders the controllers used against the paper's r.
fn order_claims(ctx: &mut StudyContext, cfg: &Config, models: &Models) {
    for (task, &r_paper) in &cfg.paper_r {
        if let Some(m) = models.get(&(task.as_str(), None)) {
            ctx.claim(
                Claim::new(
                    &format!("tmsr_sim_r_{task}"),
                    "TMSR",
                    &format!(
                        "reduced order of {} used by the controllers",
                        cfg.label(task)
                    ),
                    r_paper,
                    m.r(),
                    Verdict::from_bool(m.r() == r_paper),
                )
                .kind(ClaimKind::Derived)
                .table("experiments.csv"),
            );
        }
    }
}

/// The experiment a comparison names.
fn experiment_index(cfg: &Config, c: &Comparison, name: &str) -> Result<usize> {
    cfg.experiments
        .iter()
        .position(|e| e.name == name)
        .with_context(|| format!("comparison '{}' names unknown experiment '{name}'", c.id))
}

/// A comparison's experiments as (index into `cfg.experiments`, the outcome it wants): those
/// that must succeed, then those that must fail.
fn comparison_wants(cfg: &Config, c: &Comparison) -> Result<Vec<(usize, bool)>> {
    let succeed = c.succeed.iter().map(|n| (n, true));
    let fail = c.fail.iter().map(|n| (n, false));
    succeed
        .chain(fail)
        .map(|(n, want)| Ok((experiment_index(cfg, c, n)?, want)))
        .collect()
}

/// The paper's statements that compare experiments.
fn comparison_claims(ctx: &mut StudyContext, cfg: &Config, outcomes: &[Outcome]) -> Result<()> {
    for c in &cfg.comparisons {
        let mut ours = Vec::new();
        let mut holds = true;
        for (i, want) in comparison_wants(cfg, c)? {
            let ok = outcomes[i].success;
            holds &= ok == want;
            ours.push(format!(
                "{}: {}",
                cfg.experiments[i].name,
                if ok { "succeeds" } else { "fails" }
            ));
        }
        let paper: Vec<String> = c
            .succeed
            .iter()
            .map(|n| format!("{n}: succeeds"))
            .chain(c.fail.iter().map(|n| format!("{n}: fails")))
            .collect();
        ctx.claim(
            Claim::new(
                &c.id,
                "TMSR",
                &c.claim,
                paper.join("; "),
                ours.join("; "),
                Verdict::from_bool(holds),
            )
            .kind(ClaimKind::Derived)
            .table("experiments.csv"),
        );
    }
    Ok(())
}

/// `push_scan.csv`: one push of the scan.
#[derive(Serialize, Deserialize)]
struct ScanRow {
    controller: String,
    task: String,
    model: String,
    #[serde(rename = "push_N")]
    push_n: f64,
    outcome: String,
    failure: String,
    failure_time_s: Option<f64>,
    max_lift_m: f64,
}

/// `experiments.csv`: one row per experiment and lift rule (one simulation judged by both;
/// the extremes are the run's, which goes on until both rules have failed). Wall times are in
/// `summary.json` (`experiments[].wall_seconds`), so the table is the same bytes on every run.
#[derive(Serialize, Deserialize)]
struct ExperimentRow {
    experiment: String,
    rule: String,
    task: String,
    model: String,
    r: usize,
    controller: String,
    motion: String,
    outcome: String,
    failure: String,
    failure_time_s: Option<f64>,
    /// The run succeeds for every lift height at or above this (m), "never" when it fails at
    /// every height, empty when not known (`[lift_sweep]` off).
    succeeds_from_lift_height_m: String,
    #[serde(rename = "peak_foot_force_N")]
    peak_foot_force_n: f64,
    max_lift_m: f64,
    max_edge_lift_m: f64,
    max_com_drop_m: f64,
    final_com_shift_m: f64,
    /// Simulated time with at least one joint at its effort limit.
    saturated_s: f64,
    paper_outcome: Option<String>,
}

/// How a run failed, as the tables print it (empty for a success).
fn failure_text(f: Option<&Failure>) -> String {
    f.map_or(String::new(), Failure::to_string)
}

fn push_bounds<'a>(
    ctx: &mut StudyContext,
    cfg: &'a Config,
    b: &'a PushBounds,
    plant: &Plant,
    models: &Models,
    model_key: &'a ModelKey<'a>,
) -> Result<Vec<Bounded<'a>>> {
    let mut setups: Vec<PushSetup<'a>> = Vec::new();
    for &c in &b.controllers {
        for t in &b.tasks {
            let spec = cfg
                .tasks
                .get(t)
                .with_context(|| format!("push_bounds names task '{t}', not a [tasks] table"))?;
            setups.push(PushSetup {
                controller: c,
                task: t,
                spec,
                model: model_key,
                msr: &cfg.msr,
                run: &cfg.run,
                horizon: b.horizon,
            });
        }
    }
    let results = bisect_pushes(ctx, "push_bounds", &setups, b, (plant, models))?;
    let scans = match b.scan_step {
        Some(step) => Some(push_scan(ctx, cfg, b, &setups, step, (plant, models))?),
        None => None,
    };
    let rows: Vec<Vec<Cell>> = setups
        .iter()
        .zip(&results)
        .enumerate()
        .map(|(i, (p, r))| {
            let mut row = vec![
                Cell::from(controller_name(p.controller)),
                Cell::from(p.task),
                Cell::from(cfg.label(p.task)),
                Cell::from(models[&(p.task, None)].r()),
                Cell::from(r.survived()),
                r.failed().map_or(Cell::from(""), Cell::from),
                Cell::from(r.failure_text()),
            ];
            if let Some((scans, _)) = &scans {
                let sc = &scans[i];
                row.push(Cell::from(
                    sc.first_failure.map_or(String::new(), |f| f.to_string()),
                ));
                row.push(Cell::from(push_list(&sc.succeeded_above)));
            }
            row
        })
        .collect();
    let mut header = vec![
        "controller",
        "task",
        "model",
        "r",
        "largest_survived_push_N",
        "smallest_failed_push_N",
        "failure",
    ];
    if scans.is_some() {
        header.extend(["scan_first_failed_push_N", "scan_survived_above_it_N"]);
    }
    ctx.write_csv("push_bounds.csv", &header, &rows)?;
    if let (Some((scans, grids)), Some(step)) = (&scans, b.scan_step) {
        claim_push_interval(ctx, cfg, &setups, scans, grids, step)?;
    }
    Ok(setups
        .into_iter()
        .zip(results)
        .enumerate()
        .map(|(i, (setup, bound))| Bounded {
            setup,
            bound,
            interval: scans.as_ref().map(|s| s.0[i].succeeded_above.is_empty()),
        })
        .collect())
}

/// The largest push each setup survives, bisected on `[0, max_force]` to `tolerance` in sweep
/// `label`.
fn bisect_pushes(
    ctx: &StudyContext,
    label: &str,
    setups: &[PushSetup],
    b: &PushBounds,
    (plant, models): (&Plant, &Models),
) -> Result<Vec<PushBound>> {
    let points: Vec<BoundPoint> = setups
        .iter()
        .map(|setup| BoundPoint {
            setup,
            max_force: b.max_force,
            tolerance: b.tolerance,
        })
        .collect();
    ctx.sweep(label, &points, |p| {
        let trial = p.setup.trial(plant, models);
        Ok(trial.largest_survived(p.max_force, p.tolerance)?)
    })
}

/// The claim (ours) that the survived pushes form an interval on the scan's grid, as the
/// bisection assumes.
fn claim_push_interval(
    ctx: &mut StudyContext,
    cfg: &Config,
    setups: &[PushSetup],
    scans: &[IntervalBreaks],
    grids: &[ScanGrid],
    step: f64,
) -> Result<()> {
    let broken: Vec<String> = setups
        .iter()
        .zip(scans)
        .filter(|(_, sc)| !sc.succeeded_above.is_empty())
        .map(|(p, sc)| {
            format!(
                "{} {}: fails at {} N, survives {} N",
                controller_name(p.controller),
                cfg.label(p.task),
                sc.first_failure.unwrap_or(f64::NAN),
                sc.succeeded_above
                    .iter()
                    .map(|f| f.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    let mut claim = Claim::new(
        "tmsr_sim_push_interval",
        "TMSR",
        "the pushes each configuration survives form an interval [0, f*] (what the bisection \
         of push_bounds.csv assumes; an assumption of ours, not a claim of the paper)",
        "-",
        if broken.is_empty() {
            format!("an interval on the {} N grid for every configuration", step)
        } else {
            broken.join("; ")
        },
        Verdict::from_bool(broken.is_empty()),
    )
    .kind(ClaimKind::Check)
    .table("push_scan.csv")
    .figure("push_scan.svg");
    if lift::sweeps(cfg, false) {
        let names: Vec<(ControllerKind, &str, String)> = setups
            .iter()
            .map(|p| (p.controller, p.task, cfg.label(p.task)))
            .collect();
        lift::explain_push_scan(ctx, cfg, &mut claim, &names, grids, step)?;
    }
    ctx.claim(claim);
    ctx.summary(
        "push_scan",
        serde_json::json!({
            "step_n": step,
            "interval_everywhere": broken.is_empty(),
            "not_an_interval": broken,
        }),
    );
    Ok(())
}

/// Runs every multiple of `step` up to `max_force` for every push setup, writes
/// `push_scan.csv` and `push_scan.svg` (highest contact point against the push), and says for
/// each whether the survived pushes form an interval as the bisection assumes.
fn push_scan(
    ctx: &mut StudyContext,
    cfg: &Config,
    b: &PushBounds,
    setups: &[PushSetup],
    step: f64,
    (plant, models): (&Plant, &Models),
) -> Result<(Vec<IntervalBreaks>, Vec<ScanGrid>)> {
    // With `[lift_sweep]` each push is judged to its horizon, so that its outcome is known at
    // every lift height; its outcome at the study's height and every column of push_scan.csv
    // are the same either way.
    let judged = lift::judged(cfg, false);
    let setups: Vec<PushSetup> = setups
        .iter()
        .map(|s| PushSetup { run: &judged, ..*s })
        .collect();
    let mut scan_points = Vec::new();
    // Each setup's grid is one contiguous run of `scan_points`.
    let mut spans = Vec::new();
    for setup in &setups {
        let forces = search::grid(step, b.max_force);
        spans.push(scan_points.len()..scan_points.len() + forces.len());
        scan_points.extend(forces.into_iter().map(|force| ScanPoint { setup, force }));
    }
    let results: Vec<ScanResult> = ctx.sweep("push_scan", &scan_points, |sp| {
        let o = sp.setup.trial(plant, models).run(sp.force)?;
        let lift_threshold = lift::threshold(cfg, &o);
        Ok(ScanResult {
            success: o.success,
            failure: o.failure,
            failure_time: o.failure_time,
            max_lift: o.max_lift,
            lift_threshold,
        })
    })?;
    let rows: Vec<ScanRow> = scan_points
        .iter()
        .zip(&results)
        .map(|(sp, r)| ScanRow {
            controller: controller_name(sp.setup.controller).to_string(),
            task: sp.setup.task.to_string(),
            model: cfg.label(sp.setup.task),
            push_n: sp.force,
            outcome: outcome_word(r.success).to_string(),
            failure: failure_text(r.failure.as_ref()),
            failure_time_s: r.failure_time,
            max_lift_m: r.max_lift,
        })
        .collect();
    ctx.write_table("push_scan.csv", &rows)?;
    let owns: Vec<Vec<(f64, &ScanResult)>> = spans
        .iter()
        .map(|span| {
            scan_points[span.clone()]
                .iter()
                .zip(&results[span.clone()])
                .map(|(sp, r)| (sp.force, r))
                .collect()
        })
        .collect();
    let scans: Vec<IntervalBreaks> = owns
        .iter()
        .map(|own| {
            let grid: Vec<(f64, bool)> = own.iter().map(|(f, r)| (*f, r.success)).collect();
            interval_breaks(&grid)
        })
        .collect();
    let grids: Vec<ScanGrid> = owns
        .iter()
        .map(|own| own.iter().map(|(f, r)| (*f, r.lift_threshold)).collect())
        .collect();
    let mut panels = Vec::new();
    let mut controllers: Vec<ControllerKind> = setups.iter().map(|p| p.controller).collect();
    controllers.dedup();
    for c in controllers {
        let mut panel = Panel::new(controller_name(c), "push (N)", "highest contact point (mm)")
            .hline(1e3 * cfg.run.rules.lift_height, "lift limit");
        let (push, label) = paper_push(c);
        panel = panel.paper_vline(push, label);
        for (i, p) in setups.iter().enumerate().filter(|(_, p)| p.controller == c) {
            let pts = owns[i]
                .iter()
                .map(|(f, r)| (*f, 1e3 * r.max_lift))
                .collect();
            // A task keeps its colour across the controllers' panels.
            let colour = b.tasks.iter().position(|t| t == p.task).unwrap_or(i);
            panel = panel.series(Series::line_points(cfg.label(p.task), pts).color(colour));
        }
        panels.push(panel);
    }
    ctx.caption(
        "push_scan.svg",
        "The highest contact point of either foot against the push force on each model, one \
         panel per controller; a run stops at its first broken rule. The paper gives no scan, \
         only single runs: R4 under direct control survives 138 N (Figs. 4-5), R1 with the QP \
         143 N (Figs. 6-7), marked black.",
    );
    ctx.write_figure(
        "push_scan.svg",
        &Figure::grid(
            format!("Highest contact point against the push ({step} N grid)"),
            2,
            panels,
        ),
    )?;
    Ok((scans, grids))
}

/// One cell of a success map: the QP with one task's model (at MSR's or the paper's order)
/// through one motion.
#[derive(Serialize)]
struct MapPoint<'a> {
    motion: MotionSpec,
    task: &'a str,
    order: Option<usize>,
    spec: &'a TaskSpec,
    model: &'a ModelKey<'a>,
    msr: &'a MsrConfig,
    run: &'a RunSettings,
    horizon: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct MapResult {
    by_rule: Vec<RuleOutcome>,
}

/// One motion's grid, as the map code sees it.
struct MapGrid<'a> {
    /// File and claim stem: "hip_rock" or "arm_swing".
    motion: &'static str,
    title: &'static str,
    /// Column names (SI units) of the two parameters: `(y, x)` on the figure.
    columns: [&'static str; 2],
    /// Their axis labels.
    axes: [&'static str; 2],
    /// Each cell's `(y, x)` parameters and motion.
    cells: Vec<([f64; 2], MotionSpec)>,
    horizon: f64,
    marked: [f64; 2],
    pattern: &'a MapPattern,
}

/// The cells of a `ys x xs` grid, `motion(y, x)` at each.
fn grid_cells(
    ys: &[f64],
    xs: &[f64],
    motion: fn(f64, f64) -> MotionSpec,
) -> Vec<([f64; 2], MotionSpec)> {
    ys.iter()
        .flat_map(|&y| xs.iter().map(move |&x| ([y, x], motion(y, x))))
        .collect()
}

fn map_grids(m: &SuccessMaps) -> Vec<MapGrid<'_>> {
    let mut grids = Vec::new();
    if let Some(h) = &m.hip_rock {
        grids.push(MapGrid {
            motion: "hip_rock",
            title: "Hip rock-and-roll",
            columns: ["amplitude_rad", "period_s"],
            axes: ["roll = pitch amplitude (rad)", "period (s)"],
            cells: grid_cells(&h.amplitudes, &h.periods, MotionSpec::hip_rock),
            horizon: h.horizon,
            marked: h.marked,
            pattern: &h.pattern,
        });
    }
    if let Some(arm) = &m.arm_swing {
        grids.push(MapGrid {
            motion: "arm_swing",
            title: "Arm swing",
            columns: ["amplitude_rad", "duration_s"],
            axes: ["shoulder pitch amplitude (rad)", "duration (s)"],
            cells: grid_cells(&arm.amplitudes, &arm.durations, MotionSpec::arm_swing),
            horizon: arm.horizon,
            marked: arm.marked,
            pattern: &arm.pattern,
        });
    }
    grids
}

/// The order sets a map runs at: MSR's r_min, and the paper's r when asked for. Where the two
/// agree (R1: 14) the paper's set names MSR's model, so the sweep runs those cells once.
fn map_orders(
    cfg: &Config,
    m: &SuccessMaps,
    models: &Models,
    task: &str,
) -> Vec<(&'static str, Option<usize>)> {
    let mut orders = vec![("msr", None)];
    if m.paper_orders
        && let Some(&r) = cfg.paper_r.get(task)
    {
        let same = models.get(&(task, None)).is_some_and(|md| md.r() == r);
        orders.push(("paper", if same { None } else { Some(r) }));
    }
    orders
}

/// `[lo, hi]` widened by a tenth of its span on both sides (a point on the border stays
/// visible); a single value gets a unit-relative margin.
fn padded(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let lo = values.clone().fold(f64::INFINITY, f64::min);
    let hi = values.fold(f64::NEG_INFINITY, f64::max);
    let pad = if hi > lo {
        0.1 * (hi - lo)
    } else {
        0.1 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// `success_map_<motion>.csv`, `success_map_<motion>.svg` and, per order set, the claim whether
/// (and on what fraction of the grid) the paper's task-specific pattern holds.
fn success_maps(
    ctx: &mut StudyContext,
    cfg: &Config,
    m: &SuccessMaps,
    plant: &Plant,
    models: &Models,
    model_key: &ModelKey,
) -> Result<()> {
    let map_run = lift::judged(cfg, true);
    for grid in map_grids(m) {
        // (task, order set name, order) of every map series, then every cell of each.
        let mut series = Vec::new();
        for t in &m.tasks {
            for (set, order) in map_orders(cfg, m, models, t) {
                series.push((t.as_str(), set, order));
            }
        }
        let mut points = Vec::new();
        for &(task, _, order) in &series {
            for (_, motion) in &grid.cells {
                points.push(MapPoint {
                    motion: motion.clone(),
                    task,
                    order,
                    spec: &cfg.tasks[task],
                    model: model_key,
                    msr: &cfg.msr,
                    run: &map_run,
                    horizon: grid.horizon,
                });
            }
        }
        let results: Vec<MapResult> =
            ctx.sweep(&format!("success_map_{}", grid.motion), &points, |p| {
                let mut settings = p.run.clone();
                settings.horizon = p.horizon;
                settings.log_dt = p.horizon;
                settings.rules.after_failure = 0.0;
                let o = run_experiment(
                    plant,
                    &models[&(p.task, p.order)],
                    ControllerKind::Qp,
                    &p.motion,
                    &settings,
                )?;
                Ok(MapResult { by_rule: o.by_rule })
            })?;
        let ncell = grid.cells.len();
        // judged[series][cell]: the cell's run under the study's lift rule.
        let main = cfg.run.rules.lift_rule;
        let judged: Vec<Vec<Option<&RuleOutcome>>> = (0..series.len())
            .map(|s| {
                (0..ncell)
                    .map(|c| RuleOutcome::under(&results[s * ncell + c].by_rule, main))
                    .collect()
            })
            .collect();
        let success: Vec<Vec<bool>> = judged
            .iter()
            .map(|cells| cells.iter().map(|r| r.is_some_and(|r| r.success)).collect())
            .collect();
        let thresholds: Vec<Vec<LiftThreshold>> = judged
            .iter()
            .map(|cells| {
                cells
                    .iter()
                    .map(|r| r.map_or(LiftThreshold::Unknown, |r| r.lift_threshold))
                    .collect()
            })
            .collect();
        let mut header = vec![
            "model",
            "task",
            "orders",
            "r",
            grid.columns[0],
            grid.columns[1],
        ];
        header.extend([
            "rule",
            "outcome",
            "failure",
            "failure_time_s",
            "succeeds_from_lift_height_m",
        ]);
        let mut rows = Vec::new();
        for (s, &(task, set, order)) in series.iter().enumerate() {
            for (c, (params, _)) in grid.cells.iter().enumerate() {
                for r in &results[s * ncell + c].by_rule {
                    rows.push(vec![
                        Cell::from(cfg.label(task)),
                        Cell::from(task),
                        Cell::from(set),
                        Cell::from(models[&(task, order)].r()),
                        Cell::from(params[0]),
                        Cell::from(params[1]),
                        Cell::from(r.rule.name()),
                        Cell::from(outcome_word(r.success)),
                        Cell::from(failure_text(r.failure.as_ref())),
                        r.failure_time.map_or(Cell::from(""), Cell::from),
                        Cell::from(lift::threshold_text(r.lift_threshold)),
                    ]);
                }
            }
        }
        ctx.write_csv(&format!("success_map_{}.csv", grid.motion), &header, &rows)?;
        let xs = grid.cells.iter().map(|(p, _)| p[1]).chain([grid.marked[1]]);
        let ys = grid.cells.iter().map(|(p, _)| p[0]).chain([grid.marked[0]]);
        let ((x0, x1), (y0, y1)) = (padded(xs), padded(ys));
        let mut panels = Vec::new();
        for (s, &(task, set, order)) in series.iter().enumerate() {
            let pick = |want: bool| -> Vec<(f64, f64)> {
                grid.cells
                    .iter()
                    .zip(&success[s])
                    .filter(|(_, ok)| **ok == want)
                    .map(|((p, _), _)| (p[1], p[0]))
                    .collect()
            };
            panels.push(
                Panel::new(
                    format!(
                        "{} ({set} r = {})",
                        cfg.label(task),
                        models[&(task, order)].r()
                    ),
                    grid.axes[1],
                    grid.axes[0],
                )
                .x_range(x0, x1)
                .y_range(y0, y1)
                .series(Series::points("success", pick(true)).color(2))
                .series(Series::points("failure", pick(false)).color(3))
                .series(
                    Series::points("study's experiment", vec![(grid.marked[1], grid.marked[0])])
                        .color(0)
                        .marker(Marker::Ring),
                ),
            );
        }
        ctx.caption(
            &format!("success_map_{}.svg", grid.motion),
            &format!(
                "Success (green) or failure (vermillion) of the QP with each model over a grid \
                 of {} motions, the study's own experiment ringed in blue. The paper reports single \
                 runs, not maps: which models succeed and fail at the marked motion.",
                grid.title.to_lowercase()
            ),
        );
        ctx.write_figure(
            &format!("success_map_{}.svg", grid.motion),
            &Figure::grid(
                format!(
                    "{}: QP outcome per model over the grid ({} rule)",
                    grid.title,
                    main.name()
                ),
                series.len().min(4),
                panels,
            ),
        )?;
        let pattern = map_claims(ctx, cfg, &grid, &series, &success, &thresholds)?;
        explain_by_map(ctx, cfg, &grid, &series, &success, &pattern);
    }
    Ok(())
}

/// A map column's parameter in words, without its unit: "amplitude_rad" -> "amplitude".
fn parameter_name(column: &str) -> String {
    match column.rsplit_once('_') {
        Some((name, _unit)) => name.replace('_', " "),
        None => column.to_string(),
    }
}

/// Whether a motion is of a map's kind ("hip_rock" or "arm_swing").
fn motion_is(motion: &MotionSpec, kind: &str) -> bool {
    matches!(
        (motion, kind),
        (MotionSpec::HipRock { .. }, "hip_rock") | (MotionSpec::ArmSwing { .. }, "arm_swing")
    )
}

/// Each QP experiment of the map's motion: how often its model succeeds over the grid of the
/// parameters the paper does not give, and on how many cells the paper's pattern holds.
fn explain_by_map(
    ctx: &mut StudyContext,
    cfg: &Config,
    grid: &MapGrid,
    series: &[(&str, &str, Option<usize>)],
    success: &[Vec<bool>],
    pattern: &[(&str, usize)],
) {
    let ncell = grid.cells.len();
    for e in &cfg.experiments {
        if e.paper_success.is_none()
            || e.controller != ControllerKind::Qp
            || !motion_is(&e.motion, grid.motion)
        {
            continue;
        }
        let set = match e.r {
            None => "msr",
            Some(r) if cfg.paper_r.get(&e.task) == Some(&r) => "paper",
            Some(_) => continue,
        };
        let Some(s) = series.iter().position(|x| x.0 == e.task && x.1 == set) else {
            continue;
        };
        let wins = success[s].iter().filter(|ok| **ok).count();
        let pattern = pattern.iter().find(|p| p.0 == set).map(|p| p.1);
        let mut text = format!(
            "The paper gives no {} and {}: over the success map's {ncell} motions, {} at {} \
             succeeds on {wins}",
            parameter_name(grid.columns[0]),
            parameter_name(grid.columns[1]),
            cfg.label(&e.task),
            if set == "msr" {
                "MSR's order"
            } else {
                "the paper's order"
            }
        );
        if let Some(n) = pattern {
            text.push_str(&format!(
                ", and the paper's pattern holds on {n} (tmsr_sim_map_{}_{set})",
                grid.motion
            ));
        }
        text.push('.');
        ctx.explain(&format!("tmsr_sim_{}", e.name), &text);
    }
}

/// Per order set: the cells where the pattern holds, as a fraction of the grid, and the cell of
/// the study's own experiment. Returns each set's count of such cells.
fn map_claims<'s>(
    ctx: &mut StudyContext,
    cfg: &Config,
    grid: &MapGrid,
    series: &[(&'s str, &'s str, Option<usize>)],
    success: &[Vec<bool>],
    thresholds: &[Vec<LiftThreshold>],
) -> Result<Vec<(&'s str, usize)>> {
    let mut sets: Vec<&str> = Vec::new();
    for s in series {
        if !sets.contains(&s.1) {
            sets.push(s.1);
        }
    }
    let ncell = grid.cells.len();
    let mut counts = Vec::new();
    for set in sets {
        let find = |task: &str| {
            series
                .iter()
                .position(|s| s.0 == task && s.1 == set)
                .with_context(|| format!("success map: task '{task}' has no {set} series"))
        };
        let want: Vec<(usize, bool)> = grid
            .pattern
            .succeed
            .iter()
            .map(|t| find(t).map(|i| (i, true)))
            .chain(
                grid.pattern
                    .fail
                    .iter()
                    .map(|t| find(t).map(|i| (i, false))),
            )
            .collect::<Result<_>>()?;
        let holds: Vec<bool> = (0..ncell)
            .map(|c| want.iter().all(|&(i, ok)| success[i][c] == ok))
            .collect();
        let n = holds.iter().filter(|h| **h).count();
        let region: Vec<String> = grid
            .cells
            .iter()
            .zip(&holds)
            .filter(|(_, h)| **h)
            .map(|((p, _), _)| format!("({}, {})", p[0], p[1]))
            .collect();
        let marked = grid
            .cells
            .iter()
            .position(|(p, _)| p[0] == grid.marked[0] && p[1] == grid.marked[1])
            .map_or("not on the grid".to_string(), |c| {
                if holds[c] { "holds" } else { "does not hold" }.to_string()
            });
        let mut claim = Claim::new(
            &format!("tmsr_sim_map_{}_{set}", grid.motion),
            "TMSR",
            &format!(
                "{} (somewhere on the {} x {} grid, {set} orders)",
                grid.pattern.claim, grid.columns[0], grid.columns[1]
            ),
            "a region where it holds",
            format!(
                "holds on {n} of {ncell} cells ({:.0}%){}; at the study's setting {}",
                100.0 * n as f64 / ncell.max(1) as f64,
                if region.is_empty() {
                    String::new()
                } else {
                    format!(": {}", region.join(" "))
                },
                marked
            ),
            Verdict::from_bool(n > 0),
        )
        .kind(ClaimKind::Derived)
        .table(&format!("success_map_{}.csv", grid.motion))
        .figure(&format!("success_map_{}.svg", grid.motion));
        if n == 0 {
            claim.explain(&format!(
                "No cell of the swept grid shows the pattern: within it, no choice of the {} \
                 and {} (which the paper does not give) reproduces the claim.",
                parameter_name(grid.columns[0]),
                parameter_name(grid.columns[1])
            ));
        }
        if lift::sweeps(cfg, true) {
            let file = format!("success_map_{}_{set}_lift_sweep.csv", grid.motion);
            lift::explain_map(ctx, cfg, &mut claim, &file, &want, thresholds)?;
        }
        ctx.claim(claim);
        counts.push((set, n));
    }
    Ok(counts)
}

/// `trace_<experiment>.csv`: the CoM, the feet, the configuration (root pose and joint
/// angles, SI units) and the reduced state. Its columns depend on the robot and on the largest
/// reduced order of the study (`xr_columns`), not on the run, so every trace of a study has the
/// same header and they stack; states beyond a run's own order are empty.
fn write_trace(
    ctx: &mut StudyContext,
    cfg: &Config,
    e: &Experiment,
    o: &Outcome,
    robot: &Robot,
    xr_columns: usize,
) -> Result<()> {
    let tr = &o.trace;
    let nfeet = cfg.model.feet.len();
    let mut header: Vec<String> = vec![
        "t_s".into(),
        "com_x_m".into(),
        "com_y_m".into(),
        "com_z_m".into(),
    ];
    for f in &cfg.model.feet {
        header.push(format!("{f}_normal_force_N"));
        header.push(format!("{f}_min_point_height_m"));
        header.push(format!("{f}_max_point_height_m"));
    }
    header.push("saturated_joints".into());
    for c in ["x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"] {
        header.push(format!("root_{c}"));
    }
    let joints = &robot.model.joints[1..];
    for j in joints {
        let unit = match j.kind {
            JointKind::Prismatic { .. } => "m",
            _ => "rad",
        };
        header.push(format!("{}_{unit}", j.name));
    }
    for i in 0..xr_columns {
        header.push(format!("xr{}", i + 1));
    }
    let rows: Vec<Vec<Cell>> = (0..tr.t.len())
        .map(|k| {
            let mut row = vec![
                Cell::from(tr.t[k]),
                Cell::from(tr.com[k][0]),
                Cell::from(tr.com[k][1]),
                Cell::from(tr.com[k][2]),
            ];
            for f in 0..nfeet {
                row.push(Cell::from(tr.foot_force[k][f]));
                row.push(Cell::from(tr.foot_min_height[k][f]));
                row.push(Cell::from(tr.foot_max_height[k][f]));
            }
            row.push(Cell::from(tr.saturated[k]));
            let q = &tr.q[k];
            // The free-flyer's quaternion as URDF's roll-pitch-yaw (R = Rz Ry Rx), in rad.
            let quat = UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5]));
            let (roll, pitch, yaw) = quat.euler_angles();
            for v in [q[0], q[1], q[2], roll, pitch, yaw] {
                row.push(Cell::from(v));
            }
            for j in joints {
                row.push(Cell::from(q[j.idx_q]));
            }
            for i in 0..xr_columns {
                row.push(tr.xr[k].get(i).map_or(Cell::from(""), |&x| Cell::from(x)));
            }
            row
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    ctx.write_csv(&format!("trace_{}.csv", e.name), &hdr, &rows)
}

/// The reduced states a run's figure shows: the `shown` of largest RMS over the run.
fn largest_rms_states(xr: &[Vec<f64>], r: usize, shown: usize) -> Vec<usize> {
    let mut rms: Vec<(usize, f64)> = (0..r)
        .map(|i| {
            let s: f64 = xr.iter().map(|x| x[i] * x[i]).sum();
            (i, (s / xr.len().max(1) as f64).sqrt())
        })
        .collect();
    rms.sort_by(|a, b| b.1.total_cmp(&a.1));
    rms.iter().take(shown).map(|x| x.0).collect()
}

/// The states and contact figures of one run; returns the run's title.
fn write_experiment_outputs(
    ctx: &mut StudyContext,
    cfg: &Config,
    e: &Experiment,
    o: &Outcome,
    r: usize,
    label: &str,
) -> Result<String> {
    let tr = &o.trace;
    let shown = largest_rms_states(&tr.xr, r, cfg.report.states_shown);

    let title = format!(
        "{}: {} control, {} (r = {r}), {} - {}",
        e.name,
        controller_name(e.controller),
        label,
        motion_name(&e.motion),
        match (&o.failure, o.failure_time) {
            (Some(_), Some(t)) => format!("fails at {t:.2} s"),
            _ => "succeeds".into(),
        }
    );
    // Every panel carries the motion's window and the failure, so each reads on its own.
    let timed = |p: Panel| -> Panel {
        let p = match motion_window(&e.motion) {
            Some((t0, t1, what)) => p.vband(t0, t1, what),
            None => p,
        };
        match o.failure_time {
            Some(t) => p.vline(t, format!("failure {t:.2} s")),
            None => p,
        }
    };
    // A balanced coordinate mixes the units of x (m, rad and their rates): it has no one unit.
    let mut states = timed(Panel::new(
        "Most relevant reduced states (largest RMS)",
        "t (s)",
        "x_r (balanced coordinates, mixed units)",
    ));
    for &i in &shown {
        states = states.series(Series::line(
            format!("x_r{}", i + 1),
            tr.t.iter().zip(&tr.xr).map(|(&t, x)| (t, x[i])).collect(),
        ));
    }
    ctx.write_figure(
        &format!("states_{}.svg", e.name),
        &Figure::grid(title.clone(), 1, vec![states]).size(1000, 560),
    )?;
    ctx.caption(
        &format!("states_{}.svg", e.name),
        &format!(
            "The {} reduced states with the largest RMS over the run ({}), with the motion's \
             window shaded and the failure time marked. {}",
            shown.len(),
            motion_name(&e.motion),
            if e.paper_note.is_empty() {
                "The paper shows no figure of this run.".to_string()
            } else {
                format!("The paper's run: {}.", e.paper_note)
            }
        ),
    );

    let c0 = tr.com.first().copied().unwrap_or([0.0; 3]);
    let mut com = timed(Panel::new("CoM displacement", "t (s)", "m"));
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        com = com.series(Series::line(
            format!("com {name}"),
            tr.t.iter()
                .zip(&tr.com)
                .map(|(&t, c)| (t, c[a] - c0[a]))
                .collect(),
        ));
    }
    // The force limit is far above the forces; drawing it would flatten them.
    let limit = cfg.run.rules.max_foot_force_weights * o.weight;
    let mut forces = timed(Panel::new(
        format!("Foot normal force (limit {limit:.0} N)"),
        "t (s)",
        "N",
    ));
    let mut lift = timed(
        Panel::new("Highest and lowest contact point per foot", "t (s)", "m")
            .hline(cfg.run.rules.lift_height, "lift limit"),
    );
    // One foot's column of a per-foot trace, against time.
    let foot = |trace: &[Vec<f64>], f: usize| -> Vec<(f64, f64)> {
        tr.t.iter().zip(trace).map(|(&t, x)| (t, x[f])).collect()
    };
    // The feet often carry the same force: the second one dashed keeps both visible.
    let foot_style = |f: usize| if f == 0 { Style::Line } else { Style::Dashed };
    for (f, name) in cfg.model.feet.iter().enumerate() {
        forces = forces
            .series(Series::new(name.clone(), foot(&tr.foot_force, f), foot_style(f)).color(f));
        lift = lift.series(
            Series::new(
                format!("{name} max"),
                foot(&tr.foot_max_height, f),
                foot_style(f),
            )
            .color(f),
        );
        lift = lift.series(
            Series::new(
                format!("{name} min"),
                foot(&tr.foot_min_height, f),
                Style::Dotted,
            )
            .color(f),
        );
    }
    ctx.caption(
        &format!("contact_{}.svg", e.name),
        &format!(
            "CoM displacement, foot normal forces and the highest and lowest contact point of \
             each foot during {} ({}); the paper plots only the reduced states of its runs.",
            motion_name(&e.motion),
            match o.failure_time {
                Some(t) => format!("fails at {t:.2} s"),
                None => "succeeds".into(),
            }
        ),
    );
    ctx.write_figure(
        &format!("contact_{}.svg", e.name),
        &Figure::grid(title.clone(), 3, vec![com, forces, lift]),
    )?;
    Ok(title)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
        [model]
        urdf = "models/humanoid34.urdf"
        feet = ["l_sole", "r_sole"]
        [tasks.com]
        com = true
        [labels]
        com = "R1"
        [[experiments]]
        name = "push"
        task = "com"
        controller = "direct"
        motion = { kind = "push", force = 138.0 }
        [[experiments]]
        name = "push_at_18"
        task = "com"
        r = 18
        controller = "qp"
        motion = { kind = "push", force = 143.0 }
    "#;

    fn config(text: &str) -> Result<Config> {
        Ok(toml::from_str(text)?)
    }

    #[test]
    fn a_small_file_parses_and_a_typo_is_an_error() {
        let cfg = config(FILE).unwrap();
        assert_eq!(cfg.experiments.len(), 2);
        assert_eq!(cfg.report.states_shown, 5);
        assert!(cfg.limits.horizon.is_none());
        let typo = FILE.replace("[labels]", "[lables]");
        let e = config(&typo).unwrap_err().to_string();
        assert!(e.contains("lables"), "{e}");
    }

    #[test]
    fn labels_fall_back_to_the_task_name() {
        let cfg = config(FILE).unwrap();
        assert_eq!(cfg.label("com"), "R1");
        assert_eq!(cfg.label("lower"), "lower");
    }

    #[test]
    fn experiments_name_their_model_by_task_and_order() {
        let cfg = config(FILE).unwrap();
        let ids: Vec<_> = cfg.experiments.iter().map(Experiment::model_id).collect();
        assert_eq!(ids, [("com", None), ("com", Some(18))]);
    }

    #[test]
    fn unknown_tasks_and_repeated_names_are_refused() {
        let cfg = config(FILE).unwrap();
        assert!(check_names(&cfg).is_ok());
        let twice = config(&FILE.replace("name = \"push_at_18\"", "name = \"push\"")).unwrap();
        let e = check_names(&twice).unwrap_err().to_string();
        assert!(e.contains("'push'") && e.contains("unique"), "{e}");
        let unknown = config(&FILE.replace(
            "task = \"com\"\n        r = 18",
            "task = \"arms\"\n        r = 18",
        ))
        .unwrap();
        let e = check_names(&unknown).unwrap_err().to_string();
        assert!(e.contains("'arms'") && e.contains("[tasks.arms]"), "{e}");
    }

    #[test]
    fn motion_names_read_as_the_tables_print_them() {
        assert_eq!(motion_name(&MotionSpec::push(138.0)), "push 138 N");
        assert_eq!(motion_name(&MotionSpec::Stand), "stand");
    }
}
