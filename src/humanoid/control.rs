//! Controllers of TMSR Sec. V on the full nonlinear robot: the reduced LQR with a
//! pole-placement observer (Eq. 10) and the analytic QP of Eqs. 11-24.
//!
//! Sign convention (derived, the paper's text is ambiguous): MSR's gain stabilises the full
//! linear system with `u = -Kr Tr x_m`, `x_m = Um x`, `x = [q (-) q0; v]` the linearisation's
//! state. With the paper's measurement `x_r^meas = Tr Um (x_d - x^meas)` and `u = -Kr x_r`, the
//! loop would be `u = +Kr Tr Um x`: positive feedback. We therefore measure the reduced state
//! as `x_r^meas = Tr Um (x^meas - x_d)` (the error of the robot from the desired state), keep
//! `u = -Kr x_hat_r` and apply `tau = tau0 + u`. This is the paper's law with its `u` read as
//! the torque correction subtracted from `tau0`; both readings give the same torques.

use super::HumanoidError;
use super::constraints::{contact_drift, contact_jacobian};
use super::robot::Robot;
use crate::linalg::{C64, Mat, from_na, to_na};
use crate::lti::{self, MsrResult};
use crate::rbd::{self, Data};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A task's reduced model and gain in the full state coordinates.
#[derive(Clone, Debug)]
pub struct ReducedModel {
    /// r x r, r x na.
    pub ar: DMatrix<f64>,
    pub br: DMatrix<f64>,
    /// `Tr Um` (r x 2nv): the reduced state of a full state error.
    pub tr_um: DMatrix<f64>,
    /// na x r LQR gain of the reduced model.
    pub kr: DMatrix<f64>,
}

impl ReducedModel {
    /// The controller model of an MSR result on the minimal system, whose states are
    /// `x_min = Um x`: the reduced state of a full state error is `Tr Um x`.
    pub fn from_msr(msr: &MsrResult, um: &Mat) -> Self {
        let tr_um = &msr.tr * um;
        ReducedModel {
            ar: to_na(msr.ar.as_ref()),
            br: to_na(msr.br.as_ref()),
            tr_um: to_na(tr_um.as_ref()),
            kr: to_na(msr.kr.as_ref()),
        }
    }

    pub fn r(&self) -> usize {
        self.ar.nrows()
    }
}

/// Observer design of Eq. 10.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverSettings {
    /// Observer poles = `pole_factor` x the reduced closed-loop poles `eig(Ar - Br Kr)`.
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub pole_factor: f64,
    /// Every observer pole has `Re <= -min_rate` (rad/s): the closed loop has near-marginal
    /// poles (the regularised FBR) that a factor alone would leave far too slow.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub min_rate: f64,
    /// Poles faster than `max_rate` (|p|, rad/s) are scaled down onto that circle (caps the
    /// observer's bandwidth).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub max_rate: f64,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        ObserverSettings {
            pole_factor: 3.0,
            min_rate: 20.0,
            max_rate: 1.0e4,
        }
    }
}

/// The reduced LQR + observer of Eq. 10, discretised exactly (zero-order hold on the
/// measurement) at the control period.
#[derive(Clone, Debug)]
pub struct ReducedObserver {
    pub model: ReducedModel,
    /// Observer gain `L_r` (r x r) and the observer poles placed.
    pub lr: DMatrix<f64>,
    pub observer_poles: Vec<C64>,
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    pub xhat: DVector<f64>,
}

impl ReducedObserver {
    pub fn new(
        model: ReducedModel,
        settings: &ObserverSettings,
        control_dt: f64,
    ) -> Result<Self, HumanoidError> {
        let r = model.r();
        if !(settings.pole_factor > 0.0 && settings.min_rate >= 0.0 && control_dt > 0.0) {
            return Err(HumanoidError::Numerics(
                "observer: pole_factor and control_dt must be > 0, min_rate >= 0".into(),
            ));
        }
        let acl = &model.ar - &model.br * &model.kr;
        let cl = lti::eigvals(from_na(&acl).as_ref())?;
        // Distinct poles keep the placement well posed when several are clipped to min_rate.
        let mut poles: Vec<C64> = cl
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let mut re = p.re * settings.pole_factor;
                if re > -settings.min_rate {
                    re = -settings.min_rate * (1.0 + 0.01 * k as f64);
                }
                let z = C64::new(re, p.im * settings.pole_factor);
                if z.norm() > settings.max_rate {
                    z * (settings.max_rate / z.norm())
                } else {
                    z
                }
            })
            .collect();
        // Conjugate pairs must stay exact conjugates after clipping.
        for k in 0..poles.len() {
            if poles[k].im < 0.0
                && let Some(j) = (0..poles.len()).find(|&j| {
                    j != k && (cl[j] - cl[k].conj()).norm() < 1e-9 * (1.0 + cl[k].norm())
                })
            {
                poles[k] = poles[j].conj();
            }
        }
        // The reduced measurement is the whole reduced state (C = I), so any spectrum is
        // reachable with `Lr = Ar - P`, `P` the real block-diagonal matrix of the poles: the
        // closed form of pole placement for an identity input matrix. (`lti::place` with B = I
        // fails on the nearly repeated poles that the clipping above produces.)
        let p = real_block_diagonal(&poles)?;
        let lr = &model.ar - p;
        // x_hat' = (Ar - Br Kr - Lr) x_hat + Lr y, exact ZOH via the augmented exponential.
        let f = &acl - &lr;
        let mut aug = DMatrix::zeros(2 * r, 2 * r);
        aug.view_mut((0, 0), (r, r)).copy_from(&(f * control_dt));
        aug.view_mut((0, r), (r, r)).copy_from(&(&lr * control_dt));
        let e = aug.exp();
        let phi = e.view((0, 0), (r, r)).into_owned();
        let gamma = e.view((0, r), (r, r)).into_owned();
        if !phi.iter().chain(gamma.iter()).all(|x| x.is_finite()) {
            return Err(HumanoidError::Numerics(
                "observer discretisation is not finite".into(),
            ));
        }
        Ok(ReducedObserver {
            model,
            lr,
            observer_poles: poles,
            phi,
            gamma,
            xhat: DVector::zeros(r),
        })
    }

    /// Reduced measurement of a full state error `x^meas - x_d`.
    pub fn measure(&self, x_err: &DVector<f64>) -> DVector<f64> {
        &self.model.tr_um * x_err
    }

    /// The estimate advances one control period with the new measurement (held over the
    /// period), and `u = -Kr x_hat` of the advanced estimate: the torque applied over the
    /// period uses the newest measurement instead of lagging one period behind.
    pub fn update(&mut self, x_err: &DVector<f64>) -> DVector<f64> {
        let y = self.measure(x_err);
        self.xhat = &self.phi * &self.xhat + &self.gamma * y;
        -(&self.model.kr * &self.xhat)
    }
}

/// A real matrix with exactly the eigenvalues `poles` (conjugate pairs as 2 x 2 rotation-scaling
/// blocks).
fn real_block_diagonal(poles: &[C64]) -> Result<DMatrix<f64>, HumanoidError> {
    let n = poles.len();
    let mut p = DMatrix::zeros(n, n);
    let mut used = vec![false; n];
    let mut k = 0;
    for i in 0..n {
        if used[i] {
            continue;
        }
        used[i] = true;
        let z = poles[i];
        if z.im.abs() <= 1e-12 * (1.0 + z.norm()) {
            p[(k, k)] = z.re;
            k += 1;
            continue;
        }
        let j = (0..n)
            .find(|&j| !used[j] && (poles[j] - z.conj()).norm() <= 1e-9 * (1.0 + z.norm()))
            .ok_or_else(|| {
                HumanoidError::Numerics(format!("observer pole {z} has no conjugate partner"))
            })?;
        used[j] = true;
        p[(k, k)] = z.re;
        p[(k + 1, k + 1)] = z.re;
        p[(k, k + 1)] = z.im;
        p[(k + 1, k)] = -z.im;
        k += 2;
    }
    Ok(p)
}

/// The one set of QP weights and tracking gains used for every experiment (Eqs. 12-19). All
/// matrices are multiples of the identity on their block.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct QpWeights {
    /// `W_u`: torques stay near the reduced LQR's `tau0 + u` (1 / (N m)^2).
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub w_u: f64,
    /// `W_q` on the actuated joints' accelerations (1 / (rad/s^2)^2).
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub w_q_joint: f64,
    /// `W_q` on the root's 6 accelerations. 0: the root has no reference of its own; balance
    /// is the LQR's job.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub w_q_root: f64,
    /// `W_c` on the feet's spatial accelerations.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub w_c: f64,
    /// `W_tau` on the torques themselves.
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub w_tau: f64,
    /// `W_f` on the foot wrenches' deviation from the equilibrium wrenches `fc - fc0` (Eq. 19
    /// on the linearised model of Eqs. 4 and 15, whose `fc` is that deviation).
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub w_f: f64,
    /// Eq. 13 gains (1/s^2, 1/s).
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub kp: f64,
    #[serde(deserialize_with = "crate::serde_checks::finite_nonneg")]
    pub kd: f64,
}

impl Default for QpWeights {
    fn default() -> Self {
        QpWeights {
            w_u: 1.0,
            w_q_joint: 1.0,
            w_q_root: 0.0,
            w_c: 1.0e3,
            w_tau: 1.0e-4,
            w_f: 1.0,
            kp: 100.0,
            kd: 20.0,
        }
    }
}

/// The analytic QP of Eqs. 20-24 at one state.
pub struct QpSolution {
    pub tau: DVector<f64>,
    /// Foot wrenches (LOCAL frames) the QP expects.
    pub fc: DVector<f64>,
    /// Accelerations the QP expects.
    pub qdd: DVector<f64>,
}

/// What the QP tracks at one state.
pub struct QpTargets<'a> {
    /// The Eq. 13 accelerations (nv).
    pub qdd_d: &'a DVector<f64>,
    /// The torque the LQR asks for, `tau0 + u` (na).
    pub u_cmd: &'a DVector<f64>,
    /// The equilibrium foot wrenches (LOCAL frames, 6 per foot), which `W_f` pulls towards.
    pub fc0: &'a DVector<f64>,
}

/// Minimises `Z = Z_u + Z_q + Z_c + Z_tau + Z_f` over `[tau; fc]`: `A z = b`, with
/// `Z_f = (fc - fc0)^T W_f (fc - fc0) / 2`.
pub fn qp_torques(
    robot: &Robot,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    targets: &QpTargets,
    w: &QpWeights,
) -> Result<QpSolution, HumanoidError> {
    let QpTargets { qdd_d, u_cmd, fc0 } = *targets;
    let model = &robot.model;
    let (nv, na) = (model.nv, robot.na());
    let h = rbd::bias(model, data, q, v);
    let drift = contact_drift(robot, data, q, v);
    let jc = contact_jacobian(robot, data, q);
    let nc = jc.nrows();
    let nz = na + nc;
    let m = rbd::crba(model, data, q).clone();
    let chol = m
        .cholesky()
        .ok_or_else(|| HumanoidError::Numerics("mass matrix is not positive definite".into()))?;
    let mut g = DMatrix::zeros(nv, nz);
    for (i, &iv) in robot.actuated.iter().enumerate() {
        g[(iv, i)] = 1.0;
    }
    g.view_mut((0, na), (nv, nc)).copy_from(&jc.transpose());
    let aq = chol.solve(&g);
    let bq = chol.solve(&h);
    let mut wq = DVector::from_element(nv, w.w_q_joint);
    for i in 0..nv {
        if !robot.actuated.contains(&i) {
            wq[i] = w.w_q_root;
        }
    }
    let wq_aq = DMatrix::from_fn(nv, nz, |i, j| wq[i] * aq[(i, j)]);
    let jaq = &jc * &aq;
    let mut a = aq.transpose() * &wq_aq + jaq.transpose() * &jaq * w.w_c;
    let target_q = &bq + qdd_d;
    let mut b = wq_aq.transpose() * target_q + jaq.transpose() * ((&jc * &bq - &drift) * w.w_c);
    for i in 0..na {
        a[(i, i)] += w.w_u + w.w_tau;
        b[i] += w.w_u * u_cmd[i];
    }
    if fc0.len() != nc {
        return Err(HumanoidError::Numerics(format!(
            "QP: {} equilibrium wrench entries for {nc} contact rows",
            fc0.len()
        )));
    }
    for i in na..nz {
        a[(i, i)] += w.w_f;
        b[i] += w.w_f * fc0[i - na];
    }
    let z = a.clone().cholesky().map(|c| c.solve(&b)).ok_or_else(|| {
        HumanoidError::Numerics("QP Hessian is not positive definite (all weights zero?)".into())
    })?;
    let qdd = &aq * &z - &bq;
    Ok(QpSolution {
        tau: z.rows(0, na).into_owned(),
        fc: z.rows(na, nc).into_owned(),
        qdd,
    })
}
