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
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Par};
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

    /// The `u` that [`ReducedObserver::update`] would give for `x_err`, without advancing the
    /// estimate.
    pub fn peek(&self, x_err: &DVector<f64>) -> DVector<f64> {
        let y = self.measure(x_err);
        -(&self.model.kr * (&self.phi * &self.xhat + &self.gamma * y))
    }

    /// `d u / d x_err = -Kr Gamma Tr Um` (na x 2nv) of [`ReducedObserver::update`].
    pub fn input_jacobian(&self) -> DMatrix<f64> {
        -(&self.model.kr * &self.gamma * &self.model.tr_um)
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
    /// `d tau / d v+` (na x nv) when a [`QpSensitivity`] was given: how the torques move with
    /// the targets' dependence on the step's new velocity (implicit integration).
    pub feedback: Option<DMatrix<f64>>,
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

/// The dynamics at one state that the QP needs. A simulator step computes all of them at the
/// state it starts from (`sim::StepStart`), so the QP shares that pass instead of repeating it.
pub struct QpDynamics<'a> {
    /// `h(q, v)`.
    pub bias: &'a DVector<f64>,
    /// `M(q)`.
    pub mass: &'a DMatrix<f64>,
    /// Stacked LOCAL foot Jacobians (6k x nv) and their drift `Jc_dot v` (6k).
    pub jc: &'a DMatrix<f64>,
    pub drift: &'a DVector<f64>,
}

/// How the QP's targets move with a step's new velocity `v+` (the implicit integrator):
/// `d u_cmd / d v+` (na x nv) and `g` in `d qdd_d / d v+ = -g I`.
pub struct QpSensitivity<'a> {
    pub du_cmd: &'a DMatrix<f64>,
    pub dqdd_d: f64,
}

/// Minimises `Z = Z_u + Z_q + Z_c + Z_tau + Z_f` over `[tau; fc]`: `A z = b`, with
/// `Z_f = (fc - fc0)^T W_f (fc - fc0) / 2`. Computes the dynamics at `(q, v)` itself; see
/// [`qp_solve`] to pass them in.
pub fn qp_torques(
    robot: &Robot,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    targets: &QpTargets,
    w: &QpWeights,
) -> Result<QpSolution, HumanoidError> {
    let model = &robot.model;
    let h = rbd::bias(model, data, q, v);
    let drift = contact_drift(robot, data, q, v);
    let jc = contact_jacobian(robot, data, q);
    let m = rbd::crba(model, data, q).clone();
    let dynamics = QpDynamics {
        bias: &h,
        mass: &m,
        jc: &jc,
        drift: &drift,
    };
    qp_solve(robot, &dynamics, targets, w, None)
}

/// [`qp_torques`] on given dynamics, and with `sensitivity` the torques' Jacobian
/// `d tau / d v+`: the solution is linear in the targets, `z = A^-1 b(u_cmd, qdd_d)`.
pub fn qp_solve(
    robot: &Robot,
    dynamics: &QpDynamics,
    targets: &QpTargets,
    w: &QpWeights,
    sensitivity: Option<&QpSensitivity>,
) -> Result<QpSolution, HumanoidError> {
    let QpTargets { qdd_d, u_cmd, fc0 } = *targets;
    let QpDynamics {
        bias: h,
        mass,
        jc,
        drift,
    } = *dynamics;
    let model = &robot.model;
    let (nv, na) = (model.nv, robot.na());
    let nc = jc.nrows();
    let nz = na + nc;
    if fc0.len() != nc {
        return Err(HumanoidError::Numerics(format!(
            "QP: {} equilibrium wrench entries for {nc} contact rows",
            fc0.len()
        )));
    }
    // faer's blocked triangular solves and products: at these sizes (nv = 40, nz = 46)
    // nalgebra's unblocked solves took half the time of a QP step.
    let chol = Mat::from_fn(nv, nv, |i, j| mass[(i, j)])
        .llt(faer::Side::Lower)
        .map_err(|_| HumanoidError::Numerics("mass matrix is not positive definite".into()))?;
    // aq = M^-1 [S^T Jc^T], bq = M^-1 h.
    let mut aq = Mat::zeros(nv, nz + 1);
    for (i, &iv) in robot.actuated.iter().enumerate() {
        aq[(iv, i)] = 1.0;
    }
    for k in 0..nc {
        for i in 0..nv {
            aq[(i, na + k)] = jc[(k, i)];
        }
    }
    for i in 0..nv {
        aq[(i, nz)] = h[i];
    }
    chol.solve_in_place(aq.as_mut());
    let wq: Vec<f64> = (0..nv)
        .map(|i| {
            if robot.actuated.contains(&i) {
                w.w_q_joint
            } else {
                w.w_q_root
            }
        })
        .collect();
    let wq_aq = Mat::from_fn(nv, nz, |i, j| wq[i] * aq[(i, j)]);
    let aqz = aq.as_ref().subcols(0, nz);
    let jcf = Mat::from_fn(nc, nv, |i, j| jc[(i, j)]);
    // jaq = Jc [aq bq]: the contact accelerations per unit of z, and Jc bq.
    let mut jaq = Mat::zeros(nc, nz + 1);
    matmul(
        jaq.as_mut(),
        Accum::Replace,
        jcf.as_ref(),
        aq.as_ref(),
        1.0,
        Par::Seq,
    );
    let jaqz = jaq.as_ref().subcols(0, nz);
    let mut a = Mat::zeros(nz, nz);
    matmul(
        a.as_mut(),
        Accum::Replace,
        aqz.transpose(),
        wq_aq.as_ref(),
        1.0,
        Par::Seq,
    );
    matmul(
        a.as_mut(),
        Accum::Add,
        jaqz.transpose(),
        jaqz,
        w.w_c,
        Par::Seq,
    );
    // b = wq_aq^T (bq + qdd_d) + w_c jaq^T (Jc bq - drift), then the torque and wrench pulls.
    let target_q = Mat::from_fn(nv, 1, |i, _| aq[(i, nz)] + qdd_d[i]);
    let contact = Mat::from_fn(nc, 1, |i, _| jaq[(i, nz)] - drift[i]);
    let mut b = Mat::zeros(nz, 1);
    matmul(
        b.as_mut(),
        Accum::Replace,
        wq_aq.transpose(),
        target_q.as_ref(),
        1.0,
        Par::Seq,
    );
    matmul(
        b.as_mut(),
        Accum::Add,
        jaqz.transpose(),
        contact.as_ref(),
        w.w_c,
        Par::Seq,
    );
    for i in 0..na {
        a[(i, i)] += w.w_u + w.w_tau;
        b[(i, 0)] += w.w_u * u_cmd[i];
    }
    for i in na..nz {
        a[(i, i)] += w.w_f;
        b[(i, 0)] += w.w_f * fc0[i - na];
    }
    let hessian = a.llt(faer::Side::Lower).map_err(|_| {
        HumanoidError::Numerics(
            "QP Hessian is not positive definite (a blown-up state, or all weights zero)".into(),
        )
    })?;
    hessian.solve_in_place(b.as_mut());
    let z = b;
    let feedback = sensitivity.map(|s| {
        // d b / d v+ = [w_u du_cmd; 0] - g wq_aq^T.
        let mut db = Mat::from_fn(nz, nv, |i, j| -s.dqdd_d * wq_aq[(j, i)]);
        for i in 0..na {
            for j in 0..nv {
                db[(i, j)] += w.w_u * s.du_cmd[(i, j)];
            }
        }
        hessian.solve_in_place(db.as_mut());
        DMatrix::from_fn(na, nv, |i, j| db[(i, j)])
    });
    let mut qdd_m = Mat::zeros(nv, 1);
    matmul(
        qdd_m.as_mut(),
        Accum::Replace,
        aqz,
        z.as_ref(),
        1.0,
        Par::Seq,
    );
    let qdd = DVector::from_fn(nv, |i, _| qdd_m[(i, 0)] - aq[(i, nz)]);
    Ok(QpSolution {
        tau: DVector::from_fn(na, |i, _| z[(i, 0)]),
        fc: DVector::from_fn(nc, |i, _| z[(na + i, 0)]),
        qdd,
        feedback,
    })
}
