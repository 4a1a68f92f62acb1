//! RK4 simulation of the closed loop after an impulse, with the success rules of docs/conventions.md.
//!
//! The control law (including the Fig. 3 switch) runs at every RK4 stage, and so do the
//! GRF / CoP / alpha rules: a stage is where a torque is actually commanded. The link-angle rule
//! is checked on the step states. The inner loop allocates nothing.

// Index loops mirror the textbook formulas over links and stages.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

use super::model::{Dynamics, Model};
use super::settings::Settings;
use super::strategy::{ControlFault, Controller, Mode};

/// Why a run failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    GroundContactLost,
    CopOutsideRot,
    AlphaOutOfRange,
    Singular,
    LinkAngle,
    BodyOnGround,
    NotConverged,
    NonFinite,
}

impl Failure {
    /// The snake_case name the CSV tables use.
    pub fn name(self) -> &'static str {
        match self {
            Failure::GroundContactLost => "ground_contact_lost",
            Failure::CopOutsideRot => "cop_outside_rot",
            Failure::AlphaOutOfRange => "alpha_out_of_range",
            Failure::Singular => "singular",
            Failure::LinkAngle => "link_angle",
            Failure::BodyOnGround => "body_on_ground",
            Failure::NotConverged => "not_converged",
            Failure::NonFinite => "non_finite",
        }
    }
}

impl From<ControlFault> for Failure {
    fn from(f: ControlFault) -> Self {
        match f {
            ControlFault::GroundContactLost => Failure::GroundContactLost,
            ControlFault::CopOutsideRot => Failure::CopOutsideRot,
            ControlFault::AlphaOutOfRange => Failure::AlphaOutOfRange,
            ControlFault::Singular => Failure::Singular,
        }
    }
}

/// What to record.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimOptions {
    /// Record the trajectory (for figures); costs allocation, off for bisection.
    pub record: bool,
    /// Keep every `record_every`-th step (>= 1).
    pub record_every: usize,
}

/// Time series at the step states (torque, CoP and mode of the first RK4 stage).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub theta: Vec<Vec<f64>>,
    pub thetadot: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
    pub cop: Vec<f64>,
    pub x_com: Vec<f64>,
    pub adapted: Vec<bool>,
}

/// Outcome of one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimResult {
    pub failure: Option<Failure>,
    /// Time of failure, or the horizon.
    pub t_end: f64,
    /// `int_0^t_end |tau|^2 dt` (N^2 m^2 s).
    pub effort_total: f64,
    /// Last time the state was outside the convergence box (s): the recovery time.
    pub recovery_time: f64,
    /// `int_0^recovery_time |tau|^2 dt`.
    pub effort_recovery: f64,
    /// Largest |ankle torque| seen (N m).
    pub max_abs_tau1: f64,
    pub trajectory: Option<Trajectory>,
}

impl SimResult {
    pub fn success(&self) -> bool {
        self.failure.is_none()
    }
}

/// Preallocated buffers of one simulation (reuse across runs of the same model).
#[derive(Debug, Clone)]
pub struct Workspace {
    dy: Dynamics,
    y: Vec<f64>,
    ys: Vec<f64>,
    k: [Vec<f64>; 4],
    tau: Vec<f64>,
    qdd: Vec<f64>,
}

impl Workspace {
    pub fn new(n: usize) -> Self {
        Self {
            dy: Dynamics::new(n),
            y: vec![0.0; 2 * n],
            ys: vec![0.0; 2 * n],
            k: std::array::from_fn(|_| vec![0.0; 2 * n]),
            tau: vec![0.0; n],
            qdd: vec![0.0; n],
        }
    }
}

/// Evaluates `ydot` at `y`; returns the fault, the squared torque norm and the control info.
fn rhs(
    ws_dy: &mut Dynamics,
    model: &Model,
    ctrl: &Controller,
    y: &[f64],
    ydot: &mut [f64],
    tau: &mut [f64],
    qdd: &mut [f64],
) -> (Option<Failure>, f64, super::strategy::ControlInfo) {
    let n = model.n();
    let (theta, thetadot) = y.split_at(n);
    if !ws_dy.eval(model, theta, thetadot) {
        let info = super::strategy::ControlInfo {
            mode: Mode::Default,
            fy: f64::NAN,
            cop: f64::NAN,
            cop_default: f64::NAN,
            alpha: f64::NAN,
            fault: None,
        };
        return (Some(Failure::NonFinite), 0.0, info);
    }
    let info = ctrl.control(ws_dy, theta, thetadot, tau);
    ws_dy.accel(model, tau, qdd);
    ydot[..n].copy_from_slice(thetadot);
    ydot[n..].copy_from_slice(qdd);
    let tau2 = tau.iter().map(|t| t * t).sum();
    (info.fault.map(Failure::from), tau2, info)
}

/// Simulates from `(theta0, thetadot0)` over the horizon in the buffers of `ws` (make one with
/// [`Workspace::new`] per model and reuse it: the inner loop then allocates nothing).
pub fn simulate_in(
    ws: &mut Workspace,
    model: &Model,
    ctrl: &Controller,
    settings: &Settings,
    theta0: &[f64],
    thetadot0: &[f64],
    opts: SimOptions,
) -> SimResult {
    let n = model.n();
    let dt = settings.dt;
    let steps = (settings.horizon / dt).round().max(1.0) as usize;
    let every = opts.record_every.max(1);
    let mut traj = opts.record.then(Trajectory::default);
    ws.y[..n].copy_from_slice(theta0);
    ws.y[n..].copy_from_slice(thetadot0);
    let mut effort = 0.0;
    let mut rec_time = 0.0;
    let mut rec_effort = 0.0;
    let mut max_tau1: f64 = 0.0;
    let outside = |y: &[f64]| {
        (0..n).any(|i| {
            (y[i] - ctrl.theta_star[i]).abs() > settings.theta_tol
                || y[n + i].abs() > settings.thetadot_tol
        })
    };
    if outside(&ws.y) {
        rec_time = 0.0;
    }
    let mut failure = None;
    let mut t_end = steps as f64 * dt;
    'steps: for step in 0..steps {
        let t = step as f64 * dt;
        let mut tau2 = [0.0; 4];
        for stage in 0..4 {
            let (h, prev) = match stage {
                0 => (0.0, None),
                1 | 2 => (0.5 * dt, Some(stage - 1)),
                _ => (dt, Some(2)),
            };
            match prev {
                None => ws.ys.copy_from_slice(&ws.y),
                Some(p) => {
                    for i in 0..2 * n {
                        ws.ys[i] = ws.y[i] + h * ws.k[p][i];
                    }
                }
            }
            let (fault, t2, info) = rhs(
                &mut ws.dy,
                model,
                ctrl,
                &ws.ys,
                &mut ws.k[stage],
                &mut ws.tau,
                &mut ws.qdd,
            );
            tau2[stage] = t2;
            max_tau1 = max_tau1.max(ws.tau[0].abs());
            if stage == 0
                && let Some(tr) = traj.as_mut().filter(|_| step % every == 0)
            {
                tr.t.push(t);
                tr.theta.push(ws.y[..n].to_vec());
                tr.thetadot.push(ws.y[n..].to_vec());
                tr.tau.push(ws.tau.clone());
                tr.cop.push(info.cop);
                tr.x_com.push(model.com_phi(&ws.dy.phi).x);
                tr.adapted.push(info.mode == Mode::Adapted);
            }
            if fault.is_some() {
                failure = fault;
                t_end = t;
                break 'steps;
            }
        }
        for i in 0..2 * n {
            ws.y[i] += dt / 6.0 * (ws.k[0][i] + 2.0 * ws.k[1][i] + 2.0 * ws.k[2][i] + ws.k[3][i]);
        }
        effort += dt / 6.0 * (tau2[0] + 2.0 * tau2[1] + 2.0 * tau2[2] + tau2[3]);
        if ws.y.iter().any(|v| !v.is_finite()) {
            failure = Some(Failure::NonFinite);
            t_end = t + dt;
            break;
        }
        let mut acc = 0.0;
        let mut height = 0.0;
        for j in 0..n {
            acc += model.signs()[j] * ws.y[j];
            if settings.link_angle_fails && acc.abs() > settings.max_link_angle {
                failure = Some(Failure::LinkAngle);
                t_end = t + dt;
                break 'steps;
            }
            if settings.ground_fails {
                height += model.links()[j].length * acc.cos();
                if height <= 0.0 {
                    failure = Some(Failure::BodyOnGround);
                    t_end = t + dt;
                    break 'steps;
                }
            }
        }
        if outside(&ws.y) {
            rec_time = t + dt;
            rec_effort = effort;
        }
    }
    if failure.is_none() && outside(&ws.y) {
        failure = Some(Failure::NotConverged);
    }
    SimResult {
        failure,
        t_end,
        effort_total: effort,
        recovery_time: rec_time,
        effort_recovery: rec_effort,
        max_abs_tau1: max_tau1,
        trajectory: traj,
    }
}
