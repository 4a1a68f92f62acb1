//! Balance strategies: the default LQR about the reference pose, Ankle Torque Reduction (ATR),
//! Uniform Torque Reduction (UTR), and the CoP-based switching of the paper's Fig. 3.
//!
//! Both adaptations have closed forms because the vertical GRF is affine in the torques at a
//! given state, `fy = f0 + c . tau` (see `model::Dynamics`), and the CoP condition
//! `xi fy = -tau1` is then linear in the one unknown:
//! - ATR (`tau2..n` kept):   `tau1 = -xi (f0 + c_2..n . tau_2..n) / (1 + xi c_1)` (our Eq. 14);
//! - UTR (`tau = alpha tau_lqr`): `alpha = -xi f0 / (tau1_lqr + xi c . tau_lqr)`.

// Index loops mirror the textbook formulas over links and stages.
#![allow(clippy::needless_range_loop)]

use std::fmt;
use std::str::FromStr;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::model::{Dynamics, Model};
use super::settings::{LiftOff, Settings, UtrScale};
use super::{PendulumError, Result};
use crate::linalg::{from_na, to_na};

/// Which torque law runs when the default controller's CoP leaves the RoT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// Default LQR only; a CoP outside the RoT is a failure.
    Lqr,
    /// Ankle Torque Reduction.
    Atr,
    /// Uniform Joint Torque Reduction.
    Utr,
}

impl Strategy {
    pub const ALL: [Strategy; 3] = [Strategy::Lqr, Strategy::Atr, Strategy::Utr];
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Lqr => "lqr",
            Strategy::Atr => "atr",
            Strategy::Utr => "utr",
        }
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Strategy {
    type Err = PendulumError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "lqr" => Ok(Strategy::Lqr),
            "atr" => Ok(Strategy::Atr),
            "utr" => Ok(Strategy::Utr),
            other => Err(PendulumError::UnknownStrategy(other.to_string())),
        }
    }
}

/// Which law produced the applied torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Default,
    Adapted,
}

/// Why a control evaluation cannot continue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlFault {
    /// `fy <= 0`: the foot would lift.
    GroundContactLost,
    /// LQR strategy: the CoP left the RoT.
    CopOutsideRot,
    /// UTR: `alpha` outside `[0, 1]` (or undefined).
    AlphaOutOfRange,
    /// ATR: the CoP condition has no finite solution.
    Singular,
}

/// What a control evaluation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInfo {
    pub mode: Mode,
    /// Vertical GRF with the applied torque (N).
    pub fy: f64,
    /// CoP with the applied torque (m).
    pub cop: f64,
    /// CoP the default controller would produce (m; NaN if its `fy <= 0`).
    pub cop_default: f64,
    /// UTR scale (1 when not adapting).
    pub alpha: f64,
    pub fault: Option<ControlFault>,
}

/// The LQR gain about a pose plus the strategy's switching law.
#[derive(Debug, Clone)]
pub struct Controller {
    pub strategy: Strategy,
    pub theta_star: Vec<f64>,
    /// `Phi(theta*)`: the steady-state torque.
    pub tau_star: Vec<f64>,
    /// `K` (n x 2n, row-major) on `x = [theta - theta*, thetadot]`.
    pub k: Vec<f64>,
    pub rot: [f64; 2],
    /// What UTR scales.
    pub utr_scale: UtrScale,
    /// Whether `fy <= 0` is a fault.
    pub lift_off: LiftOff,
    /// Closed-loop poles of the linearisation (for reports and tests).
    pub poles: Vec<crate::linalg::C64>,
}

/// Linearisation about the rest pose: `xdot = A x + B (tau - Phi(theta*))`.
pub fn linearize(model: &Model, theta_star: &[f64]) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let n = model.n();
    let m = model.mass_matrix(theta_star)?;
    let minv = m
        .try_inverse()
        .ok_or_else(|| PendulumError::Lqr("singular mass matrix".into()))?;
    let gj = model.gravity_jacobian(theta_star)?;
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut b = DMatrix::zeros(2 * n, n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    let mg = -&minv * gj;
    a.view_mut((n, 0), (n, n)).copy_from(&mg);
    b.view_mut((n, 0), (n, n)).copy_from(&minv);
    Ok((a, b))
}

impl Controller {
    /// Designs the default LQR (`Q = diag(q_angle.., q_rate..)`, `R = r I`) about `theta_star`.
    pub fn design(
        model: &Model,
        theta_star: &[f64],
        strategy: Strategy,
        settings: &Settings,
    ) -> Result<Self> {
        let n = model.n();
        let (a, b) = linearize(model, theta_star)?;
        let mut q = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            q[(i, i)] = settings.q_angle;
            q[(n + i, n + i)] = settings.q_rate;
        }
        let r = DMatrix::identity(n, n) * settings.r;
        let (fa, fb, fq, fr) = (from_na(&a), from_na(&b), from_na(&q), from_na(&r));
        let sol = crate::lti::lqr(fa.as_ref(), fb.as_ref(), fq.as_ref(), fr.as_ref())
            .map_err(|e| PendulumError::Lqr(e.to_string()))?;
        let k = to_na(sol.k.as_ref());
        if k.nrows() != n || k.ncols() != 2 * n || k.iter().any(|v| !v.is_finite()) {
            return Err(PendulumError::Lqr(format!(
                "gain has shape {}x{} or is not finite",
                k.nrows(),
                k.ncols()
            )));
        }
        let tau_star = model.gravity(theta_star)?.as_slice().to_vec();
        let mut kflat = vec![0.0; n * 2 * n];
        for i in 0..n {
            for j in 0..2 * n {
                kflat[i * 2 * n + j] = k[(i, j)];
            }
        }
        Ok(Self {
            strategy,
            theta_star: theta_star.to_vec(),
            tau_star,
            k: kflat,
            rot: settings.rot,
            utr_scale: settings.utr_scale,
            lift_off: settings.lift_off,
            poles: sol.poles,
        })
    }

    /// The same gain with another switching strategy.
    pub fn with_strategy(&self, strategy: Strategy) -> Self {
        Self {
            strategy,
            ..self.clone()
        }
    }

    /// Default LQR torque `Phi(theta*) - K x`.
    pub fn lqr_torque(&self, theta: &[f64], thetadot: &[f64], tau: &mut [f64]) {
        super::model::with_const_n!(theta.len(), |n| self.lqr_torque_n(theta, thetadot, tau, n))
    }

    #[inline(always)]
    fn lqr_torque_n(&self, theta: &[f64], thetadot: &[f64], tau: &mut [f64], n: usize) {
        for i in 0..n {
            let row = &self.k[i * 2 * n..(i + 1) * 2 * n];
            let mut u = self.tau_star[i];
            for j in 0..n {
                u -= row[j] * (theta[j] - self.theta_star[j]) + row[n + j] * thetadot[j];
            }
            tau[i] = u;
        }
    }

    /// The switching law of Fig. 3 at one state: `dy` must be evaluated at this state.
    /// Writes the applied torque to `tau`.
    pub fn control(
        &self,
        dy: &Dynamics,
        theta: &[f64],
        thetadot: &[f64],
        tau: &mut [f64],
    ) -> ControlInfo {
        self.lqr_torque(theta, thetadot, tau);
        let fy_d = dy.fy(tau);
        let pressed = fy_d > 0.0;
        // A foot that holds (the paper's assumption) keeps the switching law, whose CoP
        // estimate needs `fy > 0`, and drops only the lost-contact failure.
        let holds = self.lift_off == LiftOff::Ignored;
        let cop_d = if pressed { -tau[0] / fy_d } else { f64::NAN };
        let inside = pressed && cop_d >= self.rot[0] && cop_d <= self.rot[1];
        let mut info = ControlInfo {
            mode: Mode::Default,
            fy: fy_d,
            cop: cop_d,
            cop_default: cop_d,
            alpha: 1.0,
            fault: None,
        };
        if inside {
            return info;
        }
        if self.strategy == Strategy::Lqr {
            info.fault = Some(if pressed || holds {
                ControlFault::CopOutsideRot
            } else {
                ControlFault::GroundContactLost
            });
            return info;
        }
        // The nearer edge to where the default CoP went; if the default `fy <= 0` the CoP is
        // undefined and the side is the one the default ankle torque pushes it to.
        let front = if pressed {
            cop_d > self.rot[1]
        } else {
            -tau[0] >= 0.0
        };
        let xi = if front { self.rot[1] } else { self.rot[0] };
        info.mode = Mode::Adapted;
        match self.strategy {
            Strategy::Atr => match atr_tau1(dy, tau, xi) {
                Some(t1) => tau[0] = t1,
                None => info.fault = Some(ControlFault::Singular),
            },
            Strategy::Utr => {
                let fixed: &[f64] = match self.utr_scale {
                    UtrScale::All => &[],
                    UtrScale::Feedback => &self.tau_star,
                };
                let alpha = utr_alpha_about(dy, tau, fixed, xi);
                info.alpha = alpha;
                if !(0.0..=1.0).contains(&alpha) {
                    info.fault = Some(ControlFault::AlphaOutOfRange);
                }
                if alpha.is_finite() {
                    if fixed.is_empty() {
                        tau.iter_mut().for_each(|t| *t *= alpha);
                    } else {
                        for (t, f) in tau.iter_mut().zip(fixed) {
                            *t = f + alpha * (*t - f);
                        }
                    }
                }
            }
            Strategy::Lqr => unreachable!("handled above"),
        }
        info.fy = dy.fy(tau);
        info.cop = -tau[0] / info.fy;
        if info.fault.is_none() && (info.fy.is_nan() || (info.fy <= 0.0 && !holds)) {
            info.fault = Some(ControlFault::GroundContactLost);
        }
        info
    }
}

/// ATR closed form: the ankle torque putting the CoP at `xi` with `tau2..n` kept.
pub fn atr_tau1(dy: &Dynamics, tau: &[f64], xi: f64) -> Option<f64> {
    let rest: f64 = dy.c[1..].iter().zip(&tau[1..]).map(|(c, t)| c * t).sum();
    let den = 1.0 + xi * dy.c[0];
    let t1 = -xi * (dy.f0 + rest) / den;
    (den.abs() > 1e-12 && t1.is_finite()).then_some(t1)
}

/// UTR closed form: the factor `alpha` with CoP(`alpha tau`) = `xi` (NaN if none exists).
pub fn utr_alpha(dy: &Dynamics, tau: &[f64], xi: f64) -> f64 {
    utr_alpha_about(dy, tau, &[], xi)
}

/// UTR about a fixed part: the `alpha` with CoP(`f + alpha (tau - f)`) = `xi`, where `f` is
/// `fixed` (empty: zero, the literal `alpha tau`). The CoP condition `-tau1 = xi fy(tau)` with
/// `fy` affine in `tau` is linear in `alpha`. NaN if no solution exists.
pub fn utr_alpha_about(dy: &Dynamics, tau: &[f64], fixed: &[f64], xi: f64) -> f64 {
    let f = |i: usize| fixed.get(i).copied().unwrap_or(0.0);
    let (mut cf, mut cd) = (0.0, 0.0);
    for (i, (c, t)) in dy.c.iter().zip(tau).enumerate() {
        cf += c * f(i);
        cd += c * (t - f(i));
    }
    let den = (tau[0] - f(0)) + xi * cd;
    if den.abs() < 1e-12 {
        f64::NAN
    } else {
        -(f(0) + xi * (dy.f0 + cf)) / den
    }
}
