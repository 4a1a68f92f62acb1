//! One closed-loop experiment: the simulator, a controller (direct reduced LQR or the QP), a
//! motion, and the failure rules of the study file, with a trace for the figures.

use super::HumanoidError;
use super::control::{ObserverSettings, QpWeights, ReducedModel, ReducedObserver, qp_torques};
use super::motions::{Motion, MotionSpec};
use super::robot::Robot;
use super::sim::{SimSettings, Simulator, tangent_difference};
use crate::rbd::Data;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// `tau = tau0 + u`, `u` from the reduced LQR + observer (Eq. 10).
    Direct,
    /// The analytic QP of Eqs. 11-24 around the same `u`.
    Qp,
}

/// The same rules judge every experiment (CONVENTIONS.md).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FailureRules {
    /// A contact point that has touched the ground rises above this height (m).
    pub lift_height: f64,
    /// The CoM drops more than this below its initial height (m).
    pub com_drop: f64,
    /// A foot's total normal force exceeds this multiple of the robot's weight.
    pub max_foot_force_weights: f64,
    /// Simulated time kept after a failure, for the figures (s).
    pub after_failure: f64,
}

impl Default for FailureRules {
    fn default() -> Self {
        FailureRules {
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
    pub horizon: f64,
    /// Controller period (s, a multiple of the simulator step; torques held in between).
    pub control_dt: f64,
    /// Trace sampling period (s).
    pub log_dt: f64,
    /// Time (s) the robot stands on `tau0` alone before the clock starts, so that the feet's
    /// contact springs settle from the uniform initial sink to the equilibrium distribution.
    /// Then the observer starts at the measured reduced state.
    pub settle: f64,
    pub sim: SimSettings,
    pub observer: ObserverSettings,
    pub qp: QpWeights,
    pub rules: FailureRules,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            horizon: 3.0,
            control_dt: 1e-4,
            log_dt: 5e-3,
            settle: 0.05,
            sim: SimSettings::default(),
            observer: ObserverSettings::default(),
            qp: QpWeights::default(),
            rules: FailureRules::default(),
        }
    }
}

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
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Outcome {
    pub success: bool,
    /// First rule broken, and when.
    pub failure: Option<String>,
    pub failure_time: Option<f64>,
    /// Largest total normal force on one foot (N).
    pub peak_foot_force: f64,
    /// Largest height reached by a contact point that had touched down (m).
    pub max_lift: f64,
    /// Largest CoM drop (m) and final CoM horizontal displacement (m).
    pub max_com_drop: f64,
    pub final_com_shift: f64,
    /// Robot weight (N), for the force limit.
    pub weight: f64,
    pub trace: Trace,
    /// Wall-clock time of the run (s).
    pub seconds: f64,
}

/// What a controller needs besides the reduced model.
pub struct Plant<'a> {
    pub robot: &'a Robot,
    /// Equilibrium torques at the standing pose.
    pub tau0: &'a DVector<f64>,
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
            root_from_joints: -(pinv * jj),
        })
    }
}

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
    let steps_per_control = (settings.control_dt / dt).round().max(1.0) as usize;
    let steps_per_log = (settings.log_dt / dt).round().max(1.0) as usize;
    let steps = (settings.horizon / dt).round() as usize;
    let motion = Motion::new(robot, motion)?;
    let mut sim = Simulator::new(robot, &settings.sim)?;
    let mut observer = ReducedObserver::new(
        reduced.clone(),
        &settings.observer,
        dt * steps_per_control as f64,
    )?;
    let (nv, na) = (robot.nv(), robot.na());
    let weight = robot.model.mass() * robot.model.gravity.norm();
    let force_limit = settings.rules.max_foot_force_weights * weight;
    let settle_steps = (settings.settle / dt).round() as usize;
    for _ in 0..settle_steps {
        sim.step(plant.tau0, &[])?;
    }
    sim.t = 0.0;
    let com0 = sim.com();
    let mut data = Data::new(&robot.model);
    let mut tau = plant.tau0.clone();
    let mut touched = vec![true; sim.points.len()];
    let mut trace = Trace::default();
    let mut out = Outcome {
        success: true,
        failure: None,
        failure_time: None,
        peak_foot_force: 0.0,
        max_lift: 0.0,
        max_com_drop: 0.0,
        final_com_shift: 0.0,
        weight,
        trace: Trace::default(),
        seconds: 0.0,
    };
    let mut x_err = DVector::zeros(2 * nv);
    let mut stop_at = steps;
    let q0 = &robot.q0;
    let mut k = 0;
    let mut first = true;
    while k < stop_at {
        let t = sim.t;
        if k % steps_per_control == 0 {
            let (qr, qdr, qddr) = motion.reference(t);
            // x - x_d with x_d = [0 (+) q_ref offsets; q_ref rates] on the actuated joints.
            let dq = tangent_difference(robot, q0, &sim.q);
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
            if first {
                observer.xhat = observer.measure(&x_err);
                first = false;
            }
            let u = observer.update(&x_err);
            let u_cmd = plant.tau0 + &u;
            tau = match controller {
                ControllerKind::Direct => u_cmd,
                ControllerKind::Qp => {
                    let w = &settings.qp;
                    let mut qdd_d = DVector::zeros(nv);
                    for i in 0..nv {
                        qdd_d[i] = -w.kp * x_err[i] - w.kd * x_err[nv + i];
                    }
                    for (i, &iv) in robot.actuated.iter().enumerate() {
                        qdd_d[iv] += qddr[i];
                    }
                    qp_torques(robot, &mut data, &sim.q, &sim.v, &qdd_d, &u_cmd, w)?.tau
                }
            };
            debug_assert_eq!(tau.len(), na);
        }
        let ext = motion.external(t);
        if let Err(e) = sim.step(&tau, &ext) {
            if out.failure.is_none() {
                out.success = false;
                out.failure = Some(format!("diverged: {e}"));
                out.failure_time = Some(sim.t);
            }
            break;
        }
        k += 1;
        // Rules, on the contact state the step just used.
        let forces = sim.foot_normal_forces();
        let peak = forces.iter().cloned().fold(0.0, f64::max);
        out.peak_foot_force = out.peak_foot_force.max(peak);
        let mut broken: Option<String> = None;
        for (p, was) in sim.points.iter().zip(touched.iter_mut()) {
            let z = p.position.z;
            if z < 0.0 {
                *was = true;
            } else if *was {
                out.max_lift = out.max_lift.max(z);
                if z > settings.rules.lift_height && broken.is_none() {
                    broken = Some(format!(
                        "{} contact point at ({:.2}, {:.2}) lifted {:.1} mm",
                        robot.foot_names[p.foot],
                        p.offset.x,
                        p.offset.y,
                        z * 1e3
                    ));
                }
            }
        }
        if peak > force_limit && broken.is_none() {
            broken = Some(format!(
                "foot normal force {peak:.0} N exceeds the limit {force_limit:.0} N"
            ));
        }
        let log_now = k % steps_per_log == 0;
        let check_com = k % steps_per_control == 0 || log_now;
        let mut com = None;
        if check_com {
            let c = sim.com();
            let drop = com0.z - c.z;
            out.max_com_drop = out.max_com_drop.max(drop);
            if drop > settings.rules.com_drop && broken.is_none() {
                broken = Some(format!("CoM dropped {:.2} m", drop));
            }
            com = Some(c);
        }
        if let Some(msg) = broken
            && out.failure.is_none()
        {
            out.success = false;
            out.failure = Some(msg);
            out.failure_time = Some(sim.t);
            let extra = (settings.rules.after_failure / dt).round() as usize;
            stop_at = stop_at.min(k + extra);
        }
        if log_now {
            let c = com.unwrap_or_else(|| sim.com());
            trace.t.push(sim.t);
            trace.com.push([c.x, c.y, c.z]);
            trace.foot_force.push(forces);
            trace.foot_min_height.push(sim.foot_min_heights());
            let mut hi = vec![f64::NEG_INFINITY; robot.feet.len()];
            for p in &sim.points {
                hi[p.foot] = hi[p.foot].max(p.position.z);
            }
            trace.foot_max_height.push(hi);
            trace
                .xr
                .push(observer.measure(&x_err).iter().cloned().collect());
        }
    }
    let c = sim.com();
    out.final_com_shift = ((c.x - com0.x).powi(2) + (c.y - com0.y).powi(2)).sqrt();
    out.trace = trace;
    out.seconds = start.elapsed().as_secs_f64();
    Ok(out)
}
