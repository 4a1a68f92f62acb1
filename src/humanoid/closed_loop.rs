//! One closed-loop experiment: the simulator, a controller (direct reduced LQR or the QP), a
//! motion, and the failure rules of the study file, with a trace for the figures.

use super::HumanoidError;
use super::control::{
    ObserverSettings, QpDynamics, QpSensitivity, QpSolution, QpTargets, QpWeights, ReducedModel,
    ReducedObserver, qp_solve,
};
pub use super::lift_sweep::LiftThreshold;
use super::motions::{Motion, MotionSpec};
use super::robot::Robot;
use super::sim::{Edge, Integrator, SimSettings, Simulator, tangent_difference};
use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// `tau = tau0 + u`, `u` from the reduced LQR + observer (Eq. 10).
    Direct,
    /// The analytic QP of Eqs. 11-24 around the same `u`.
    Qp,
}

/// When a lifting foot fails a run.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum LiftRule {
    /// The paper's words ("loses heel contact"): every contact point of one edge of a sole
    /// (heel, toe, inner or outer side), all of which had touched the ground, is above
    /// `lift_height`. The foot is rolling onto the opposite edge.
    Edge,
    /// Stricter: any single contact point that had touched the ground is above `lift_height`.
    Corner,
}

impl LiftRule {
    /// Every rule, in the order the tables list them.
    pub const ALL: [LiftRule; 2] = [LiftRule::Edge, LiftRule::Corner];

    pub fn name(self) -> &'static str {
        match self {
            LiftRule::Edge => "edge",
            LiftRule::Corner => "corner",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The same rules judge every experiment (docs/conventions.md).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FailureRules {
    /// The lift rule that decides a run's outcome (claims, push bounds); both rules are
    /// evaluated on every run and reported beside each other.
    pub lift_rule: LiftRule,
    /// Lift threshold (m) of both lift rules.
    #[serde(deserialize_with = "positive")]
    pub lift_height: f64,
    /// The CoM drops more than this below its initial height (m).
    #[serde(deserialize_with = "positive")]
    pub com_drop: f64,
    /// A foot's total normal force exceeds this multiple of the robot's weight.
    #[serde(deserialize_with = "positive")]
    pub max_foot_force_weights: f64,
    /// Simulated time kept after a failure, for the figures (s).
    #[serde(deserialize_with = "seconds")]
    pub after_failure: f64,
}

impl Default for FailureRules {
    fn default() -> Self {
        FailureRules {
            lift_rule: LiftRule::Edge,
            lift_height: 0.005,
            com_drop: 0.2,
            max_foot_force_weights: 1.5,
            after_failure: 0.2,
        }
    }
}

/// Everything besides the model, controller and motion that fixes a run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RunSettings {
    /// Simulated time (s).
    #[serde(deserialize_with = "seconds")]
    pub horizon: f64,
    /// Controller period (s, a multiple of the simulator step; torques held in between), for
    /// the explicit integrator. The implicit one runs the controller at every step, its
    /// feedback taken at the step's end, and does not use this or `qp_control_dt`.
    #[serde(deserialize_with = "positive")]
    pub control_dt: f64,
    /// The QP's controller period (s; default `control_dt`; explicit integrator only). The QP
    /// tracks with gentler gains than the reduced LQR alone, so it may run slower than direct
    /// control (README).
    #[serde(deserialize_with = "duration_opt")]
    pub qp_control_dt: Option<f64>,
    /// Trace sampling period (s).
    #[serde(deserialize_with = "positive")]
    pub log_dt: f64,
    /// Time (s) the robot stands on `tau0` alone before the clock starts, so that the feet's
    /// contact springs settle from the uniform initial sink to the equilibrium distribution.
    /// Then the observer starts at the measured reduced state.
    #[serde(deserialize_with = "seconds")]
    pub settle: f64,
    pub sim: SimSettings,
    pub observer: ObserverSettings,
    pub qp: QpWeights,
    pub rules: FailureRules,
    /// A run that a lift failed goes on to the horizon, or until a rule that does not depend on
    /// `lift_height` breaks, so that every run reports the lift height its outcome turns at
    /// ([`RuleOutcome::lift_threshold`]). The outcome, trace and extremes are those of the run
    /// without it: only the judging goes on. Set by the study (`tmsr_sim`'s `[lift_sweep]`),
    /// not read from `[run]`; serialised, so that it is part of a cached run's key.
    #[serde(skip_deserializing)]
    pub lift_sweep: bool,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            horizon: 3.0,
            control_dt: 1e-4,
            qp_control_dt: None,
            log_dt: 5e-3,
            settle: 0.05,
            sim: SimSettings::default(),
            observer: ObserverSettings::default(),
            qp: QpWeights::default(),
            rules: FailureRules::default(),
            lift_sweep: false,
        }
    }
}

pub use crate::serde_checks::MAX_SIMULATED_S;

/// Most simulator steps one run may take (about 3 minutes of one core at the explicit step's
/// 14 us): a mistyped step fails at once instead of running for hours.
pub const MAX_STEPS: usize = 10_000_000;
use crate::serde_checks::{duration_opt, positive, seconds};

/// Sampled signals of a run.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Trace {
    pub t: Vec<f64>,
    /// World CoM (m).
    pub com: Vec<[f64; 3]>,
    /// Total normal force per foot (N).
    pub foot_force: Vec<Vec<f64>>,
    /// Lowest contact point per foot (m).
    pub foot_min_height: Vec<Vec<f64>>,
    /// Highest contact point per foot (m): a lifting heel or toe.
    pub foot_max_height: Vec<Vec<f64>>,
    /// Reduced measured state `Tr Um (x - x_d)`.
    pub xr: Vec<Vec<f64>>,
    /// Most joints saturated at their effort limit in one step since the previous sample.
    pub saturated: Vec<usize>,
    /// Configuration `q` (rbd layout: root position, root quaternion, joint angles), so that
    /// the report can draw the robot at every sample.
    pub q: Vec<Vec<f64>>,
    /// Force (N, world) on every contact point (`Simulator::points` order) at the sample.
    pub point_force: Vec<Vec<[f64; 3]>>,
}

/// The first rule a run broke. Written and cached as the sentence [`Display`] gives (tables,
/// claims and `summary.json` show that text), and read back from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Failure {
    /// The simulator could not take a step.
    Diverged(String),
    /// Every point of a sole's edge, all of which had touched down, rose above the lift
    /// height: the foot, the edge and the edge's lowest point's height (m).
    EdgeLift {
        foot: String,
        edge: Edge,
        height: f64,
    },
    /// A contact point that had touched down rose above the lift height: the foot, the point's
    /// offset in the sole (m) and its height (m).
    Lift {
        foot: String,
        x: f64,
        y: f64,
        height: f64,
    },
    /// A foot's total normal force (N) exceeded the limit (N).
    FootForce { force: f64, limit: f64 },
    /// The CoM fell this far (m) below its initial height.
    ComDrop { drop: f64 },
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Diverged(e) => write!(f, "diverged: {e}"),
            Failure::EdgeLift { foot, edge, height } => write!(
                f,
                "{foot} {} edge lifted {:.1} mm",
                edge.name(),
                height * 1e3
            ),
            Failure::Lift { foot, x, y, height } => write!(
                f,
                "{foot} contact point at ({x:.2}, {y:.2}) lifted {:.1} mm",
                height * 1e3
            ),
            Failure::FootForce { force, limit } => write!(
                f,
                "foot normal force {force:.0} N exceeds the limit {limit:.0} N"
            ),
            Failure::ComDrop { drop } => write!(f, "CoM dropped {drop:.2} m"),
        }
    }
}

impl From<Failure> for String {
    fn from(f: Failure) -> String {
        f.to_string()
    }
}

impl TryFrom<String> for Failure {
    type Error = String;

    /// The inverse of [`Display`], to the printed precision.
    fn try_from(s: String) -> Result<Self, String> {
        let bad = || format!("not a failure sentence: {s:?}");
        let num = |t: &str| t.trim().parse::<f64>().map_err(|_| bad());
        if let Some(e) = s.strip_prefix("diverged: ") {
            return Ok(Failure::Diverged(e.to_string()));
        }
        if let Some(d) = s
            .strip_prefix("CoM dropped ")
            .and_then(|t| t.strip_suffix(" m"))
        {
            return Ok(Failure::ComDrop { drop: num(d)? });
        }
        if let Some(rest) = s.strip_prefix("foot normal force ") {
            let (force, limit) = rest
                .strip_suffix(" N")
                .and_then(|t| t.split_once(" N exceeds the limit "))
                .ok_or_else(bad)?;
            return Ok(Failure::FootForce {
                force: num(force)?,
                limit: num(limit)?,
            });
        }
        if let Some((head, mm)) = s
            .strip_suffix(" mm")
            .and_then(|t| t.split_once(" edge lifted "))
        {
            let (foot, edge) = head.rsplit_once(' ').ok_or_else(bad)?;
            return Ok(Failure::EdgeLift {
                foot: foot.to_string(),
                edge: Edge::from_name(edge).ok_or_else(bad)?,
                height: num(mm)? * 1e-3,
            });
        }
        let (foot, rest) = s.split_once(" contact point at (").ok_or_else(bad)?;
        let (xy, mm) = rest
            .strip_suffix(" mm")
            .and_then(|t| t.split_once(") lifted "))
            .ok_or_else(bad)?;
        let (x, y) = xy.split_once(", ").ok_or_else(bad)?;
        Ok(Failure::Lift {
            foot: foot.to_string(),
            x: num(x)?,
            y: num(y)?,
            height: num(mm)? * 1e-3,
        })
    }
}

/// A run judged under one lift rule.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RuleOutcome {
    pub rule: LiftRule,
    pub success: bool,
    /// First rule broken, and when.
    pub failure: Option<Failure>,
    pub failure_time: Option<f64>,
    /// How this outcome depends on `lift_height`, the one number of the rules the papers do
    /// not give.
    #[serde(default)]
    pub lift_threshold: LiftThreshold,
}

impl RuleOutcome {
    /// The outcome under `rule` in a list kept in `LiftRule::ALL` order (`None` if the list is
    /// not: an outcome read from elsewhere).
    pub fn under(by_rule: &[RuleOutcome], rule: LiftRule) -> Option<&RuleOutcome> {
        by_rule.get(rule.index()).filter(|r| r.rule == rule)
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Outcome {
    /// Under the study's `lift_rule`.
    pub success: bool,
    /// First rule broken, and when, under the study's `lift_rule`.
    pub failure: Option<Failure>,
    pub failure_time: Option<f64>,
    /// The same run under every lift rule (`LiftRule::ALL` order).
    pub by_rule: Vec<RuleOutcome>,
    /// Largest total normal force on one foot (N).
    pub peak_foot_force: f64,
    /// Largest height reached by a contact point that had touched down (m).
    pub max_lift: f64,
    /// Largest height of a sole edge's lowest point (m), edges whose points had all touched.
    pub max_edge_lift: f64,
    /// Simulated time (s) during which at least one joint was saturated at its effort limit.
    pub saturated_s: f64,
    /// Largest CoM drop (m) and final CoM horizontal displacement (m).
    pub max_com_drop: f64,
    pub final_com_shift: f64,
    /// Robot weight (N), for the force limit.
    pub weight: f64,
    /// The first failure of a rule that does not depend on `lift_height` (foot force, CoM
    /// drop, divergence) and its time, when the run was judged that far: what makes a
    /// [`LiftThreshold::Never`].
    #[serde(default)]
    pub lift_independent_failure: Option<(Failure, f64)>,
    pub trace: Trace,
    /// Wall-clock time of the run (s).
    pub seconds: f64,
}

impl Outcome {
    /// The same run judged under `rule`.
    pub fn under(&self, rule: LiftRule) -> Option<&RuleOutcome> {
        RuleOutcome::under(&self.by_rule, rule)
    }
}

/// What a controller needs besides the reduced model.
pub struct Plant<'a> {
    pub robot: &'a Robot,
    /// Equilibrium torques at the standing pose.
    pub tau0: &'a DVector<f64>,
    /// Equilibrium foot wrenches (LOCAL frames), the QP's `fc0`.
    pub fc0: &'a DVector<f64>,
    /// `G` (6 x na): the root displacement that keeps the feet in place when the joints move by
    /// `dq_j`, `dq_root = G dq_j` with `G = -Jc_root^+ Jc_joints` (first order). The desired
    /// state of a joint motion moves the root with it (a hip sway moves the pelvis); without it
    /// `x_d` would ask the pelvis to stay while the legs move it.
    pub root_from_joints: DMatrix<f64>,
}

impl<'a> Plant<'a> {
    /// `jc`: the contact Jacobian at the standing pose (6k x nv, root columns first).
    pub fn new(
        robot: &'a Robot,
        tau0: &'a DVector<f64>,
        fc0: &'a DVector<f64>,
        jc: &DMatrix<f64>,
    ) -> Result<Self, HumanoidError> {
        let root: Vec<usize> = (0..robot.nv())
            .filter(|i| !robot.actuated.contains(i))
            .collect();
        let jr = DMatrix::from_fn(jc.nrows(), root.len(), |i, j| jc[(i, root[j])]);
        let jj = DMatrix::from_fn(jc.nrows(), robot.na(), |i, j| jc[(i, robot.actuated[j])]);
        let pinv = jr
            .pseudo_inverse(1e-10)
            .map_err(|e| HumanoidError::Numerics(format!("pseudo-inverse of Jc_root: {e}")))?;
        Ok(Plant {
            robot,
            tau0,
            fc0,
            root_from_joints: -(pinv * jj),
        })
    }
}

/// Simulates one experiment: the robot settles on `tau0`, then the controller tracks the motion
/// in closed loop until the horizon, or shortly after the first broken failure rule.
pub fn run_experiment(
    plant: &Plant,
    reduced: &ReducedModel,
    controller: ControllerKind,
    motion: &MotionSpec,
    settings: &RunSettings,
) -> Result<Outcome, HumanoidError> {
    let start = std::time::Instant::now();
    let robot = plant.robot;
    let dt = settings.sim.dt;
    let control_dt = match controller {
        ControllerKind::Qp => settings.qp_control_dt.unwrap_or(settings.control_dt),
        ControllerKind::Direct => settings.control_dt,
    };
    if !(control_dt > 0.0 && control_dt.is_finite() && settings.log_dt > 0.0) {
        return Err(HumanoidError::Numerics(format!(
            "run settings: control period {control_dt} s and log_dt {} s must be > 0",
            settings.log_dt
        )));
    }
    let implicit = settings.sim.integrator == Integrator::Implicit;
    let steps_per_control = if implicit {
        1
    } else {
        (control_dt / dt).round().max(1.0) as usize
    };
    let steps_per_log = (settings.log_dt / dt).round().max(1.0) as usize;
    let steps = (settings.horizon / dt).round();
    if steps + (settings.settle / dt).round() > MAX_STEPS as f64 {
        return Err(HumanoidError::Numerics(format!(
            "run settings: {} s (and {} s of settling) at a step of {dt:e} s ([run.sim] dt, or \
             the dt or confirm_dt of an integrator check's reference step) is {:.1e} steps, \
             above {MAX_STEPS:e}: raise that step or shorten the horizon",
            settings.horizon, settings.settle, steps
        )));
    }
    let steps = steps as usize;
    let motion = Motion::new(robot, motion)?;
    let mut sim = Simulator::new(robot, &settings.sim)?;
    let observer = ReducedObserver::new(
        reduced.clone(),
        &settings.observer,
        dt * steps_per_control as f64,
    )?;
    let weight = robot.model.mass() * robot.model.gravity.norm();
    settle(&mut sim, plant.tau0, settings)?;
    let mut judge = Judge::new(robot, &mut sim, &settings.rules, weight);
    let mut ctl = Feedback::new(plant, observer, controller, implicit.then_some(dt));
    let mut trace = Trace::default();
    let mut out = Outcome {
        success: true,
        failure: None,
        failure_time: None,
        by_rule: LiftRule::ALL
            .iter()
            .map(|&rule| RuleOutcome {
                rule,
                success: true,
                failure: None,
                failure_time: None,
                lift_threshold: LiftThreshold::Unknown,
            })
            .collect(),
        peak_foot_force: 0.0,
        max_lift: 0.0,
        max_edge_lift: 0.0,
        saturated_s: 0.0,
        max_com_drop: 0.0,
        final_com_shift: 0.0,
        weight,
        lift_independent_failure: None,
        trace: Trace::default(),
        seconds: 0.0,
    };
    // The run without the lift sweep stops `after_failure` after every lift rule has failed
    // (the corner rule, the stricter, fails first), so one simulation judges both; its trace
    // and extremes end there, with or without the sweep.
    let mut trace_stop = steps;
    let extra = (settings.rules.after_failure / dt).round() as usize;
    // The first step at which a rule that does not depend on `lift_height` broke.
    let mut shared_at: Option<usize> = None;
    // The highest lift each rule measured, over every step judged.
    let mut highest = [0.0f64; 2];
    let mut final_com = None;
    let mut k = 0;
    let mut saturated_since_sample = 0;
    let end = |trace_stop: usize, shared_at: Option<usize>| match (settings.lift_sweep, shared_at) {
        (false, _) => trace_stop,
        (true, None) => steps,
        (true, Some(s)) => s.max(trace_stop),
    };
    while k < end(trace_stop, shared_at) {
        let t = sim.t;
        // The implicit step runs the controller at every step, at the step's start, with its
        // feedback linearised to the step's end (`ctl.jacobian()`, None when explicit).
        let control_now = implicit || k % steps_per_control == 0;
        let mut stepped = if control_now { sim.prepare() } else { Ok(()) };
        if stepped.is_ok() {
            // A controller that cannot compute its torques (a QP Hessian whose Cholesky
            // factorisation fails on a state the simulation has already blown up) ends the run
            // as the simulator's own failure does: the run diverged.
            stepped = if implicit {
                ctl.update_implicit(&motion, &sim, t + dt, dt, &settings.qp)
            } else if control_now {
                ctl.update(&motion, &sim, t, &settings.qp)
            } else {
                Ok(())
            };
        }
        if stepped.is_ok() {
            stepped = sim.advance(&ctl.tau, ctl.jacobian(), &motion.external(t));
            if implicit && stepped.is_ok() {
                ctl.commit(&motion, &sim, sim.t);
            }
        }
        if let Err(e) = stepped {
            for r in &mut out.by_rule {
                if r.success {
                    r.success = false;
                    r.failure = Some(Failure::Diverged(e.to_string()));
                    r.failure_time = Some(sim.t);
                }
            }
            shared_at.get_or_insert(k);
            out.lift_independent_failure
                .get_or_insert((Failure::Diverged(e.to_string()), sim.t));
            break;
        }
        k += 1;
        let recorded = k <= trace_stop;
        if recorded && sim.saturated > 0 {
            out.saturated_s += dt;
        }
        saturated_since_sample = saturated_since_sample.max(sim.saturated);
        // Rules, on the contact state the step just used.
        let forces = sim.foot_normal_forces();
        let log_now = k % steps_per_log == 0;
        let check_com = k % steps_per_control == 0 || log_now;
        let judged = judge.rules(&mut sim, &forces, check_com);
        highest[LiftRule::Edge.index()] = highest[LiftRule::Edge.index()].max(judged.edge_lift);
        highest[LiftRule::Corner.index()] =
            highest[LiftRule::Corner.index()].max(judged.corner_lift);
        if let Some(f) = &judged.shared
            && shared_at.is_none()
        {
            shared_at = Some(k);
            out.lift_independent_failure = Some((f.clone(), sim.t));
        }
        if recorded {
            out.peak_foot_force = out.peak_foot_force.max(judged.peak_force);
            out.max_lift = out.max_lift.max(judged.corner_lift);
            out.max_edge_lift = out.max_edge_lift.max(judged.edge_lift);
            if let Some(drop) = judged.com_drop {
                out.max_com_drop = out.max_com_drop.max(drop);
            }
        }
        let mut newly = false;
        for rule in LiftRule::ALL {
            let r = &mut out.by_rule[rule.index()];
            let lift = match rule {
                LiftRule::Edge => &judged.edge,
                LiftRule::Corner => &judged.corner,
            };
            if let Some(f) = lift.as_ref().or(judged.shared.as_ref())
                && r.success
            {
                r.success = false;
                r.failure = Some(f.clone());
                r.failure_time = Some(sim.t);
                newly = true;
            }
        }
        if newly && out.by_rule.iter().all(|r| !r.success) {
            trace_stop = trace_stop.min(k + extra);
        }
        if recorded && log_now {
            trace.sample(&mut sim, forces, judged.com, &ctl, saturated_since_sample);
            saturated_since_sample = 0;
        }
        if k == trace_stop {
            final_com = Some(sim.com());
        }
    }
    let reached_horizon = k == steps;
    for r in &mut out.by_rule {
        r.lift_threshold = match (shared_at, reached_horizon) {
            (Some(_), _) => LiftThreshold::Never,
            (None, true) => LiftThreshold::From(highest[r.rule.index()]),
            (None, false) => LiftThreshold::Unknown,
        };
    }
    let main = &out.by_rule[settings.rules.lift_rule.index()];
    out.success = main.success;
    out.failure = main.failure.clone();
    out.failure_time = main.failure_time;
    let c = final_com.unwrap_or_else(|| sim.com());
    let com0 = judge.com0;
    out.final_com_shift = ((c.x - com0.x).powi(2) + (c.y - com0.y).powi(2)).sqrt();
    out.trace = trace;
    out.seconds = start.elapsed().as_secs_f64();
    Ok(out)
}

/// Lets the contact springs settle on `tau0` alone, then restarts the clock.
fn settle(
    sim: &mut Simulator,
    tau0: &DVector<f64>,
    settings: &RunSettings,
) -> Result<(), HumanoidError> {
    let settle_steps = (settings.settle / settings.sim.dt).round() as usize;
    for _ in 0..settle_steps {
        sim.step(tau0, &[])?;
    }
    sim.t = 0.0;
    Ok(())
}

/// The output feedback: the state error against the motion's reference, the observer, and the
/// control law that turns its `u` into joint torques (held between control updates).
struct Feedback<'p, 'r> {
    plant: &'p Plant<'r>,
    observer: ReducedObserver,
    controller: ControllerKind,
    /// `x - x_d` at the last control update.
    x_err: DVector<f64>,
    /// Torques applied until the next control update.
    tau: DVector<f64>,
    /// The QP's `d tau / d v+` (na x nv) at the last implicit update.
    feedback: Option<DMatrix<f64>>,
    /// `d u / d v+ = -Kr Gamma Tr Um [dt I; I]` (na x nv) of the implicit integrator, whose
    /// step `dt` moves the error by `[dt dv; dv]` (the tangent map taken as the identity).
    du: Option<DMatrix<f64>>,
    started: bool,
}

impl<'p, 'r> Feedback<'p, 'r> {
    fn new(
        plant: &'p Plant<'r>,
        observer: ReducedObserver,
        controller: ControllerKind,
        implicit_dt: Option<f64>,
    ) -> Self {
        let robot = plant.robot;
        let nv = robot.nv();
        let du = implicit_dt.map(|dt| {
            let d = observer.input_jacobian();
            d.columns(0, nv) * dt + d.columns(nv, nv)
        });
        Feedback {
            plant,
            observer,
            controller,
            x_err: DVector::zeros(2 * nv),
            tau: plant.tau0.clone(),
            feedback: None,
            du,
            started: false,
        }
    }

    /// The dynamics the simulator prepared for its step at the current state.
    fn dynamics(sim: &Simulator) -> Result<QpDynamics<'_>, HumanoidError> {
        let start = sim.start().ok_or_else(|| {
            HumanoidError::Numerics("the QP needs the step prepared at the current state".into())
        })?;
        Ok(QpDynamics {
            bias: &start.bias,
            mass: sim.mass_matrix(),
            jc: &start.jc,
            drift: &start.drift,
        })
    }

    /// Eq. 13's desired accelerations from the state error: PD on it plus the reference's own.
    fn desired_accelerations(&self, qddr: &DVector<f64>, w: &QpWeights) -> DVector<f64> {
        let robot = self.plant.robot;
        let nv = robot.nv();
        let x_err = &self.x_err;
        let mut qdd_d = DVector::zeros(nv);
        for i in 0..nv {
            qdd_d[i] = -w.kp * x_err[i] - w.kd * x_err[nv + i];
        }
        for (i, &iv) in robot.actuated.iter().enumerate() {
            qdd_d[iv] += qddr[i];
        }
        qdd_d
    }

    /// One control update at time `t` (explicit integrator), after `sim.prepare()`.
    fn update(
        &mut self,
        motion: &Motion,
        sim: &Simulator,
        t: f64,
        w: &QpWeights,
    ) -> Result<(), HumanoidError> {
        let qddr = self.state_error(motion, sim, t);
        self.start_observer();
        let u = self.observer.update(&self.x_err);
        let u_cmd = self.plant.tau0 + &u;
        self.tau = match self.controller {
            ControllerKind::Direct => u_cmd,
            ControllerKind::Qp => self.qp(sim, &qddr, &u_cmd, w, None)?.tau,
        };
        debug_assert_eq!(self.tau.len(), self.plant.robot.na());
        Ok(())
    }

    /// The implicit integrator's update for the step from the current state to `t_next`: the
    /// law at the error predicted for `v+ = v` (`q+ = q (+) dt v`, the reference at `t_next`)
    /// and its Jacobian with respect to `v+`. The estimate advances in [`Feedback::commit`].
    fn update_implicit(
        &mut self,
        motion: &Motion,
        sim: &Simulator,
        t_next: f64,
        dt: f64,
        w: &QpWeights,
    ) -> Result<(), HumanoidError> {
        let nv = self.plant.robot.nv();
        let qddr = self.state_error(motion, sim, t_next);
        for i in 0..nv {
            self.x_err[i] += dt * sim.v[i];
        }
        self.start_observer();
        let du = self
            .du
            .as_ref()
            .expect("the implicit integrator's feedback");
        let u_cmd = self.plant.tau0 + self.observer.peek(&self.x_err);
        match self.controller {
            ControllerKind::Direct => self.tau = u_cmd,
            ControllerKind::Qp => {
                let sensitivity = QpSensitivity {
                    du_cmd: du,
                    dqdd_d: w.kp * dt + w.kd,
                };
                let sol = self.qp(sim, &qddr, &u_cmd, w, Some(&sensitivity))?;
                self.tau = sol.tau;
                self.feedback = sol.feedback;
            }
        }
        Ok(())
    }

    /// The observer starts at the first measured reduced state.
    fn start_observer(&mut self) {
        if !self.started {
            self.observer.xhat = self.observer.measure(&self.x_err);
            self.started = true;
        }
    }

    /// The QP around `u_cmd`, tracking Eq. 13's accelerations of the current state error, on
    /// the dynamics the simulator prepared.
    fn qp(
        &self,
        sim: &Simulator,
        qddr: &DVector<f64>,
        u_cmd: &DVector<f64>,
        w: &QpWeights,
        sensitivity: Option<&QpSensitivity>,
    ) -> Result<QpSolution, HumanoidError> {
        let qdd_d = self.desired_accelerations(qddr, w);
        let targets = QpTargets {
            qdd_d: &qdd_d,
            u_cmd,
            fc0: self.plant.fc0,
        };
        qp_solve(
            self.plant.robot,
            &Self::dynamics(sim)?,
            &targets,
            w,
            sensitivity,
        )
    }

    /// The implicit integrator's `d tau / d v+` of the last update (None when explicit).
    fn jacobian(&self) -> Option<&DMatrix<f64>> {
        match self.controller {
            ControllerKind::Direct => self.du.as_ref(),
            ControllerKind::Qp => self.feedback.as_ref(),
        }
    }

    /// After an implicit step: the estimate advances with the measurement at the new state.
    fn commit(&mut self, motion: &Motion, sim: &Simulator, t: f64) {
        self.state_error(motion, sim, t);
        self.observer.update(&self.x_err);
    }

    /// Sets `x - x_d` with `x_d = [0 (+) q_ref offsets; q_ref rates]` on the actuated joints
    /// (and the root displacement that keeps the feet in place); returns the reference's
    /// joint accelerations.
    fn state_error(&mut self, motion: &Motion, sim: &Simulator, t: f64) -> DVector<f64> {
        let (plant, x_err) = (self.plant, &mut self.x_err);
        let robot = plant.robot;
        let nv = robot.nv();
        let (qr, qdr, qddr) = motion.reference(t);
        let dq = tangent_difference(robot, &robot.q0, &sim.q);
        x_err.rows_mut(0, nv).copy_from(&dq);
        x_err.rows_mut(nv, nv).copy_from(&sim.v);
        for (i, &iv) in robot.actuated.iter().enumerate() {
            x_err[iv] -= qr[i];
            x_err[nv + iv] -= qdr[i];
        }
        if motion.moves_joints() {
            let (root_q, root_v) = (
                &plant.root_from_joints * &qr,
                &plant.root_from_joints * &qdr,
            );
            let mut k_root = 0;
            for i in 0..nv {
                if !robot.actuated.contains(&i) {
                    x_err[i] -= root_q[k_root];
                    x_err[nv + i] -= root_v[k_root];
                    k_root += 1;
                }
            }
        }
        qddr
    }
}

/// The failure rules of the study file, applied after every simulator step.
struct Judge<'s> {
    rules: &'s FailureRules,
    foot_names: &'s [String],
    /// Whether each contact point has touched the ground (all start in contact).
    touched: Vec<bool>,
    com0: Vector3<f64>,
    force_limit: f64,
}

impl<'s> Judge<'s> {
    fn new(robot: &'s Robot, sim: &mut Simulator, rules: &'s FailureRules, weight: f64) -> Self {
        Judge {
            rules,
            foot_names: &robot.foot_names,
            touched: vec![true; sim.points.len()],
            com0: sim.com(),
            force_limit: rules.max_foot_force_weights * weight,
        }
    }

    /// What the last step broke and measured. A run fails under a lift rule on the rule's
    /// lift, else on the shared rules: the foot force, then the CoM drop when `check_com`.
    fn rules(&mut self, sim: &mut Simulator, forces: &[f64], check_com: bool) -> Judged {
        let peak_force = forces.iter().cloned().fold(0.0, f64::max);
        let h = self.rules.lift_height;
        let mut corner = None;
        let mut corner_lift: f64 = 0.0;
        for (p, was) in sim.points.iter().zip(self.touched.iter_mut()) {
            let z = p.position.z;
            if z < 0.0 {
                *was = true;
            } else if *was {
                corner_lift = corner_lift.max(z);
                if z > h && corner.is_none() {
                    corner = Some(Failure::Lift {
                        foot: self.foot_names[p.foot].clone(),
                        x: p.offset.x,
                        y: p.offset.y,
                        height: z,
                    });
                }
            }
        }
        let mut edge = None;
        let mut edge_lift: f64 = 0.0;
        for e in &sim.edges {
            if e.points.is_empty() || !e.points.iter().all(|&i| self.touched[i]) {
                continue;
            }
            let low = e
                .points
                .iter()
                .map(|&i| sim.points[i].position.z)
                .fold(f64::INFINITY, f64::min);
            edge_lift = edge_lift.max(low);
            if low > h && edge.is_none() {
                edge = Some(Failure::EdgeLift {
                    foot: self.foot_names[e.foot].clone(),
                    edge: e.edge,
                    height: low,
                });
            }
        }
        let mut shared = None;
        if peak_force > self.force_limit {
            shared = Some(Failure::FootForce {
                force: peak_force,
                limit: self.force_limit,
            });
        }
        let (mut com, mut com_drop) = (None, None);
        if check_com {
            let c = sim.com();
            let drop = self.com0.z - c.z;
            if drop > self.rules.com_drop && shared.is_none() {
                shared = Some(Failure::ComDrop { drop });
            }
            com = Some(c);
            com_drop = Some(drop);
        }
        Judged {
            edge,
            corner,
            shared,
            peak_force,
            corner_lift,
            edge_lift,
            com_drop,
            com,
        }
    }
}

/// What the failure rules read off one step.
struct Judged {
    /// The lift rules' failures at `lift_height`.
    edge: Option<Failure>,
    corner: Option<Failure>,
    /// A rule that does not depend on `lift_height` (foot force, CoM drop).
    shared: Option<Failure>,
    /// The largest foot normal force (N), the highest touched-down point and the highest
    /// lowest point of a touched-down edge (m, at least 0), and the CoM drop (m) and CoM when
    /// they were checked.
    peak_force: f64,
    corner_lift: f64,
    edge_lift: f64,
    com_drop: Option<f64>,
    com: Option<Vector3<f64>>,
}

impl Trace {
    /// One sample: the CoM (`com` if already computed this step), the feet and the measured
    /// reduced state at the last control update.
    fn sample(
        &mut self,
        sim: &mut Simulator,
        forces: Vec<f64>,
        com: Option<Vector3<f64>>,
        ctl: &Feedback,
        saturated: usize,
    ) {
        let c = com.unwrap_or_else(|| sim.com());
        self.t.push(sim.t);
        self.com.push([c.x, c.y, c.z]);
        self.foot_force.push(forces);
        self.foot_min_height.push(sim.foot_min_heights());
        let mut hi = vec![f64::NEG_INFINITY; ctl.plant.robot.feet.len()];
        for p in &sim.points {
            hi[p.foot] = hi[p.foot].max(p.position.z);
        }
        self.foot_max_height.push(hi);
        self.xr
            .push(ctl.observer.measure(&ctl.x_err).iter().cloned().collect());
        self.saturated.push(saturated);
        self.q.push(sim.q.iter().copied().collect());
        self.point_force
            .push(sim.points.iter().map(|p| p.force.into()).collect());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_outcome_is_read_under_its_rule_and_not_from_a_list_out_of_order() {
        let of = |rule: LiftRule, success: bool| RuleOutcome {
            rule,
            success,
            failure: None,
            failure_time: None,
            lift_threshold: Default::default(),
        };
        let list = [of(LiftRule::Edge, true), of(LiftRule::Corner, false)];
        assert!(RuleOutcome::under(&list, LiftRule::Edge).unwrap().success);
        assert!(!RuleOutcome::under(&list, LiftRule::Corner).unwrap().success);
        let swapped = [of(LiftRule::Corner, false), of(LiftRule::Edge, true)];
        assert!(RuleOutcome::under(&swapped, LiftRule::Edge).is_none());
        assert!(RuleOutcome::under(&list[..1], LiftRule::Corner).is_none());
    }

    #[test]
    fn a_failure_is_written_and_read_back_as_its_sentence() {
        let cases = [
            (
                Failure::Lift {
                    foot: "l_sole".into(),
                    x: 0.16,
                    y: -0.05,
                    height: 0.0051234,
                },
                "l_sole contact point at (0.16, -0.05) lifted 5.1 mm",
            ),
            (
                Failure::FootForce {
                    force: 1234.4,
                    limit: 1100.0,
                },
                "foot normal force 1234 N exceeds the limit 1100 N",
            ),
            (Failure::ComDrop { drop: 0.2049 }, "CoM dropped 0.20 m"),
            (
                Failure::EdgeLift {
                    foot: "r_sole".into(),
                    edge: Edge::Heel,
                    height: 0.00612,
                },
                "r_sole heel edge lifted 6.1 mm",
            ),
            (
                Failure::Diverged("numerics: x".into()),
                "diverged: numerics: x",
            ),
        ];
        for (f, text) in cases {
            assert_eq!(f.to_string(), text);
            let json = serde_json::to_string(&f).unwrap();
            assert_eq!(json, serde_json::to_string(text).unwrap());
            let back: Failure = serde_json::from_str(&json).unwrap();
            assert_eq!(back.to_string(), text);
        }
        assert!(serde_json::from_str::<Failure>("\"fell over\"").is_err());
    }
}
