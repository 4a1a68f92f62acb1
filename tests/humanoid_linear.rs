//! The foot-constrained humanoid: equilibrium, KKT dynamics, linearisation, minimal realisation,
//! pole split and task outputs on the project's 34-DOF robot in its study pose.

use nalgebra::DVector;
use stance::humanoid::*;
use stance::linalg::{Mat, max_abs, to_na};
use stance::lti::{self, StateSpace};
use stance::rbd::{self, Data};
use std::collections::BTreeMap;
use std::path::Path;

fn pose() -> BTreeMap<String, f64> {
    let mut p = BTreeMap::new();
    for s in ["l", "r"] {
        p.insert(format!("{s}_hip_pitch"), -0.1);
        p.insert(format!("{s}_knee_pitch"), 0.2);
        p.insert(format!("{s}_ankle_pitch"), -0.1);
    }
    p
}

fn robot() -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], &pose()).unwrap()
}

fn block(m: &Mat, r: usize, c: usize, nr: usize, nc: usize) -> Mat {
    Mat::from_fn(nr, nc, |i, j| m[(r + i, c + j)])
}

#[test]
fn standing_pose_puts_the_lower_sole_on_the_ground() {
    let r = robot();
    let mut d = Data::new(&r.model);
    rbd::forward_kinematics(&r.model, &mut d, &r.q0);
    for &f in &r.feet {
        let z = rbd::frame_placement(&r.model, &d, f).translation.z;
        assert!(z.abs() < 1e-12, "sole height {z}");
    }
    assert_eq!(r.na(), 28);
}

#[test]
fn unknown_names_list_close_candidates() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    let e = Robot::from_urdf(&path, &["l_soel".into(), "r_sole".into()], &BTreeMap::new())
        .unwrap_err()
        .to_string();
    assert!(e.contains("l_soel") && e.contains("l_sole"), "{e}");
    let mut p = BTreeMap::new();
    p.insert("l_knee".to_string(), 0.2);
    let e = Robot::from_urdf(&path, &["l_sole".into()], &p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pose joint 'l_knee'") && e.contains("l_knee_pitch"),
        "{e}"
    );
}

#[test]
fn equilibrium_torques_hold_the_robot_still() {
    let r = robot();
    let mut d = Data::new(&r.model);
    let eq = equilibrium(&r, &mut d).unwrap();
    assert!(eq.residual < 1e-10, "{}", eq.residual);
    // The vertical contact forces carry the weight (LOCAL sole frames are upright here).
    let weight = r.model.mass() * 9.81;
    assert!((eq.fc0[2] + eq.fc0[8] - weight).abs() < 1e-8);
    let z = DVector::zeros(r.nv());
    let acc = constrained_forward_dynamics(&r, &mut d, &r.q0, &z, &eq.tau0).unwrap();
    assert!(acc.qdd.amax() < 1e-10, "{}", acc.qdd.amax());
}

#[test]
fn constrained_dynamics_keep_the_feet_still() {
    let r = robot();
    let mut d = Data::new(&r.model);
    let dq = DVector::from_fn(r.nv(), |i, _| 0.05 * ((i * 7 % 11) as f64 - 5.0) / 5.0);
    let q = r.model.integrate(&r.q0, &dq);
    let v = DVector::from_fn(r.nv(), |i, _| ((i * 5 % 13) as f64 - 6.0) / 6.0);
    let tau = DVector::from_fn(r.na(), |i, _| 20.0 * ((i * 3 % 7) as f64 - 3.0));
    let acc = constrained_forward_dynamics(&r, &mut d, &q, &v, &tau).unwrap();
    let jc = contact_jacobian(&r, &mut d, &q);
    let drift = contact_drift(&r, &mut d, &q, &v);
    let res = (&jc * &acc.qdd + drift).amax();
    assert!(res < 1e-9, "Jc qdd + Jcdot v = {res}");
    // And the equations of motion hold with the returned wrenches.
    let m = rbd::crba(&r.model, &mut d, &q).clone();
    let h = rbd::bias(&r.model, &mut d, &q, &v);
    let lhs = &m * &acc.qdd + h - jc.transpose() * &acc.fc;
    let st_tau = r.selection().transpose() * &tau;
    assert!((lhs - st_tau).amax() < 1e-8);
}

#[test]
fn linear_model_structure_and_accuracy() {
    let r = robot();
    let lin = linearize(&r, &LinearizeOptions::default()).unwrap();
    let nv = lin.nv;
    assert_eq!((lin.a.nrows(), lin.a.ncols(), lin.b.ncols()), (68, 68, 28));
    assert_eq!(max_abs(block(&lin.a, 0, 0, nv, nv).as_ref()), 0.0);
    let top_right = block(&lin.a, 0, nv, nv, nv) - Mat::identity(nv, nv);
    assert_eq!(max_abs(top_right.as_ref()), 0.0);
    // The model sets dqdd/dv = 0 at rest (velocity terms are quadratic): check that claim on
    // the nonlinear dynamics by central differences along random velocity directions.
    let a_qq = block(&lin.a, nv, 0, nv, nv);
    assert_eq!(max_abs(block(&lin.a, nv, nv, nv, nv).as_ref()), 0.0);
    let mut d = Data::new(&r.model);
    for seed in 0..3 {
        let dir = DVector::from_fn(nv, |i, _| (((i + 3 * seed) * 7 % 11) as f64 - 5.0) / 5.0);
        let h = 1e-3;
        let p = constrained_forward_dynamics(&r, &mut d, &r.q0, &(&dir * h), &lin.tau0).unwrap();
        let m = constrained_forward_dynamics(&r, &mut d, &r.q0, &(&dir * -h), &lin.tau0).unwrap();
        let slope = ((p.qdd - m.qdd) / (2.0 * h)).amax();
        assert!(slope < 1e-8, "dqdd/dv = {slope}");
    }
    assert_eq!(max_abs(block(&lin.b, 0, 0, nv, 28).as_ref()), 0.0);
    // Constrained accelerations never move the feet: Jc A_qq = 0 and Jc B_v = 0.
    let scale = max_abs(a_qq.as_ref());
    assert!(max_abs((&lin.jc * &a_qq).as_ref()) < 1e-6 * scale);
    assert!(max_abs((&lin.jc * block(&lin.b, nv, 0, nv, 28)).as_ref()) < 1e-12);
    // The default (exact derivatives) against plain central differences at two steps.
    for step in [1e-4, 1e-5] {
        let plain = linearize(
            &r,
            &LinearizeOptions {
                method: LinearizeMethod::Central,
                step,
                richardson: false,
            },
        )
        .unwrap();
        let diff = max_abs((&lin.a - &plain.a).as_ref()) / scale;
        assert!(diff < 1e-7, "step {step}: relative difference {diff:e}");
    }
}

#[test]
fn minimal_realisation_has_44_states_and_the_papers_pole_split() {
    let r = robot();
    let lin = linearize(&r, &LinearizeOptions::default()).unwrap();
    let min = minimal_realization(&lin).unwrap();
    assert_eq!(min.n(), 44);
    assert_eq!(min.constraint_rank, 12);
    let orth = &min.um * min.um.transpose() - Mat::identity(44, 44);
    assert!(max_abs(orth.as_ref()) < 1e-12);
    let poles = lti::eigvals(min.a.as_ref()).unwrap();
    let counts = lti::pole_counts(&lti::eig_bounded(min.a.as_ref()).unwrap(), 1e-6);
    assert_eq!(
        (
            counts.unstable,
            counts.stable,
            counts.marginal,
            counts.undecided
        ),
        (14, 14, 16, 0)
    );
    // The full constrained A has the same eigenvalues plus 24 trivial zeros.
    let full = lti::eigvals(lin.a.as_ref()).unwrap();
    let scale = max_abs(lin.a.as_ref());
    let mut used = vec![false; full.len()];
    for p in &poles {
        let k = (0..full.len())
            .filter(|&k| !used[k])
            .min_by(|&i, &j| (full[i] - p).norm().total_cmp(&(full[j] - p).norm()))
            .unwrap();
        assert!(
            (full[k] - p).norm() < 1e-6 * scale,
            "pole {p} not in full A"
        );
        used[k] = true;
    }
    let rest: Vec<_> = (0..full.len())
        .filter(|&k| !used[k])
        .map(|k| full[k])
        .collect();
    assert_eq!(rest.len(), 24);
    // Trivial: zero up to the ring that rounding opens in a 28-fold defective zero.
    assert!(rest.iter().all(|p| p.norm() < 1e-2), "{rest:?}");
    // A general Kalman minimal realisation of {A, B, I} finds the same order.
    let sys = StateSpace::new(lin.a.clone(), lin.b.clone(), Mat::identity(68, 68)).unwrap();
    let (mr, _) = lti::minreal(&sys, 1e-9).unwrap();
    assert_eq!(mr.n(), 44);
}

#[test]
fn task_outputs_select_the_right_rows() {
    let r = robot();
    let lin = linearize(&r, &LinearizeOptions::default()).unwrap();
    let com = TaskSpec {
        com: true,
        ..Default::default()
    };
    let legs: Vec<String> = ["*hip*", "*knee*", "*ankle*"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let lower = TaskSpec {
        com: true,
        joints: legs.clone(),
        ..Default::default()
    };
    let upper = TaskSpec {
        com: true,
        joints: vec!["*".into()],
        exclude: legs,
        ..Default::default()
    };
    assert_eq!(task_output(&lin, "com", &com).unwrap().c.nrows(), 6);
    let lo = task_output(&lin, "lower", &lower).unwrap();
    assert_eq!(lo.c.nrows(), 6 + 2 * 14);
    let up = task_output(&lin, "upper", &upper).unwrap();
    assert_eq!(up.c.nrows(), 6 + 2 * 14);
    assert!(up.joints.iter().all(|j| !j.contains("knee")));
    // The CoM rows are the CoM Jacobian: a pure root translation moves the CoM one to one.
    let c = task_output(&lin, "com", &com).unwrap().c;
    let jc = to_na(c.as_ref());
    assert!((jc[(0, 0)] - 1.0).abs() < 1e-12 && (jc[(3, lin.nv)] - 1.0).abs() < 1e-12);
    let bad = TaskSpec {
        joints: vec!["*wrist*".into()],
        ..Default::default()
    };
    let e = task_output(&lin, "bad", &bad).unwrap_err().to_string();
    assert!(e.contains("'*wrist*' matches no actuated joint"), "{e}");
}
