//! Linearisation of the welded robot's constrained forward dynamics about the standing
//! equilibrium `(q0, 0, tau0)`: `x = [dq; v]` with `q = q0 (+) dq` (the configuration perturbed
//! through its tangent space, the free-flyer by its body twist), `u = tau - tau0`,
//! `xdot = A x + B u`.
//!
//! The `dq` columns carry the geometric stiffness of the contact wrenches, the role of the
//! paper's `G q`. By default they are exact ([`LinearizeMethod::Exact`]): modes without gravity
//! stiffness (a shoulder turning about the hanging arm) are double zero poles, and any error
//! `eps` in `A` splits them into a real pair `+-sqrt(eps c)` that no eigenvalue solver can tell
//! from a saddle, so `A` must be right to rounding. Central differences (optionally Richardson
//! extrapolated) leave `1e-10..1e-13` there and split humanoid34's zeros to `8e-7..1.3e-4` over
//! steps `1e-2..1e-6` (TALOS: `5e-6..2.5e-3`), where the exact `A` leaves them at `~1e-7`, the
//! eigensolver's own rounding, inside `sqrt(u |A|_F) ~ 5e-7` (`tests/humanoid_exact.rs`).
//! Central differences stay as a setting and as the independent check of the exact path.
//!
//! The exact derivatives are analytic (`rbd::derivatives`, the `v = 0` case of Carpentier and
//! Mansard) rather than forward-mode automatic differentiation through an `rbd` made generic over
//! its scalar: at rest only `d(M a + g)/dq` and `dJc/dq` are needed, and each is a one-line rigid
//! transport rule in world coordinates, reusing the `f64` kinematics; making all of `rbd` generic
//! (spatial algebra, placements, CRBA, RNEA, Jacobians, `Data`) with a dual type satisfying
//! nalgebra's scalar traits would touch every file of it, and its one-direction-per-pass cost is
//! `nv` full dynamics evaluations, where the analytic form costs about one.
//!
//! `B` is exact: the accelerations are linear in `tau`, `qdd_tau = N2 S^T`. The velocity block
//! is zero: the bias and the drift are quadratic in `v`. The top block row is `[0 I]` because
//! `d/dt dq = v + O(|dq| |v|)`.

use super::HumanoidError;
use super::constraints::contact_jacobian;
use super::equilibrium::equilibrium;
use super::kkt::{constrained_dynamics_derivative_at_rest, constrained_forward_dynamics};
use super::robot::Robot;
use crate::linalg::{Mat, from_na};
use crate::rbd::{self, Data};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// How [`linearize`] obtains the configuration columns of `A`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum LinearizeMethod {
    /// Analytic derivatives of the KKT dynamics, exact to rounding.
    #[default]
    Exact,
    /// Central differences with [`LinearizeOptions::step`] (and optionally Richardson).
    Central,
}

/// Settings of [`linearize`]. `step` and `richardson` only matter for
/// `method = "central"`; study files written before the exact path keep parsing, and then
/// linearise exactly unless they ask for `central`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LinearizeOptions {
    /// `"exact"` (default) or `"central"`.
    pub method: LinearizeMethod,
    /// Central-difference step in the tangent space (rad, m). Two errors compete: truncation
    /// (~h^2, or ~h^4 with Richardson) leaks the linear model out of the constraint null space
    /// (`Jc A_qq != 0`), and rounding (~u/h) splits the double zero poles of modes without
    /// gravity stiffness into pairs ~sqrt(u/h). Richardson at 1e-3 keeps the leak ~1e-12 on
    /// humanoid34 but splits those zeros to ~5e-6, 50 times the exact method's (module doc).
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    pub step: f64,
    /// Combine steps `h` and `h/2` by Richardson extrapolation (error O(h^4) instead of O(h^2)).
    pub richardson: bool,
}

impl Default for LinearizeOptions {
    fn default() -> Self {
        LinearizeOptions {
            method: LinearizeMethod::Exact,
            step: 1e-3,
            richardson: true,
        }
    }
}

/// The linear model of the foot-constrained robot (full coordinates, `2 nv` states).
#[derive(Clone, Debug)]
pub struct LinearModel {
    /// 2nv x 2nv.
    pub a: Mat,
    /// 2nv x na.
    pub b: Mat,
    pub nv: usize,
    pub na: usize,
    pub q0: DVector<f64>,
    pub tau0: DVector<f64>,
    pub fc0: DVector<f64>,
    /// Contact Jacobian at `q0` (6k x nv).
    pub jc: Mat,
    /// CoM Jacobian at `q0` (3 x nv) and the CoM.
    pub jcom: Mat,
    pub com: [f64; 3],
    /// Actuated joint names (the columns of `B`) and their velocity indices.
    pub joint_names: Vec<String>,
    pub actuated: Vec<usize>,
    /// `|S^T tau0 + Jc^T fc0 - g|_inf` and `|qdd(q0, 0, tau0)|_inf` (both ~0 at equilibrium).
    pub equilibrium_residual: f64,
    pub rest_acceleration: f64,
}

/// Builds `A`, `B` of the welded robot standing at `robot.q0`.
pub fn linearize(robot: &Robot, opts: &LinearizeOptions) -> Result<LinearModel, HumanoidError> {
    let central = opts.method == LinearizeMethod::Central;
    if central && (opts.step.is_nan() || opts.step <= 0.0 || !opts.step.is_finite()) {
        return Err(HumanoidError::Numerics(format!(
            "linearisation step must be a positive number, got {}",
            opts.step
        )));
    }
    let model = &robot.model;
    let (nv, na) = (model.nv, robot.na());
    let mut data = Data::new(model);
    let eq = equilibrium(robot, &mut data)?;
    let q0 = &robot.q0;
    let (rest, a_qq) = if central {
        let rest =
            constrained_forward_dynamics(robot, &mut data, q0, &DVector::zeros(nv), &eq.tau0)?;
        (rest, central_differences(robot, &mut data, &eq.tau0, opts)?)
    } else {
        constrained_dynamics_derivative_at_rest(robot, &mut data, q0, &eq.tau0)?
    };
    let mut a = DMatrix::zeros(2 * nv, 2 * nv);
    for i in 0..nv {
        a[(i, nv + i)] = 1.0;
    }
    a.view_mut((nv, 0), (nv, nv)).copy_from(&a_qq);

    // B = [0; N2 S^T] with N2 S^T = (I - M^-1 Jc^T (Jc M^-1 Jc^T)^-1 Jc) M^-1 S^T.
    let mut d2 = Data::new(model);
    let jc = contact_jacobian(robot, &mut d2, q0);
    let m = rbd::crba(model, &mut d2, q0).clone();
    let chol = m
        .cholesky()
        .ok_or_else(|| HumanoidError::Numerics("mass matrix is not positive definite".into()))?;
    let st = robot.selection().transpose();
    let minv_st = chol.solve(&st);
    let minv_jct = chol.solve(&jc.transpose());
    let schur = (&jc * &minv_jct)
        .cholesky()
        .ok_or_else(|| HumanoidError::Numerics("Jc M^-1 Jc^T is singular".into()))?;
    let qdd_tau = &minv_st - &minv_jct * schur.solve(&(&jc * &minv_st));
    let mut b = DMatrix::zeros(2 * nv, na);
    b.view_mut((nv, 0), (nv, na)).copy_from(&qdd_tau);

    let com = rbd::center_of_mass(model, &mut d2, q0);
    let jcom = rbd::com_jacobian(model, &mut d2, q0);
    Ok(LinearModel {
        a: from_na(&a),
        b: from_na(&b),
        nv,
        na,
        q0: q0.clone(),
        tau0: eq.tau0,
        fc0: eq.fc0,
        jc: from_na(&jc),
        jcom: from_na(&jcom),
        com: [com.x, com.y, com.z],
        joint_names: robot.actuated_names.clone(),
        actuated: robot.actuated.clone(),
        equilibrium_residual: eq.residual,
        rest_acceleration: rest.qdd.amax(),
    })
}

/// `d qdd / d dq` at rest by central differences (optionally Richardson extrapolated).
fn central_differences(
    robot: &Robot,
    data: &mut Data,
    tau0: &DVector<f64>,
    opts: &LinearizeOptions,
) -> Result<DMatrix<f64>, HumanoidError> {
    let model = &robot.model;
    let nv = model.nv;
    let zero_v = DVector::zeros(nv);
    let mut eval = |dq: &DVector<f64>| -> Result<DVector<f64>, HumanoidError> {
        let q = model.integrate(&robot.q0, dq);
        Ok(constrained_forward_dynamics(robot, data, &q, &zero_v, tau0)?.qdd)
    };
    let mut central = |k: usize, h: f64| -> Result<DVector<f64>, HumanoidError> {
        let mut e = DVector::zeros(nv);
        e[k] = h;
        Ok((eval(&e)? - eval(&-&e)?) / (2.0 * h))
    };
    let mut a_qq = DMatrix::zeros(nv, nv);
    for k in 0..nv {
        let col = if opts.richardson {
            let d1 = central(k, opts.step)?;
            let d2 = central(k, opts.step / 2.0)?;
            (d2 * 4.0 - d1) / 3.0
        } else {
            central(k, opts.step)?
        };
        a_qq.set_column(k, &col);
    }
    Ok(a_qq)
}
