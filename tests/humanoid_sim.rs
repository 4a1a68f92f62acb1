//! The compliant-contact simulator and the controllers of the humanoid (src/humanoid/sim.rs,
//! control.rs): physical properties that could fail.

use nalgebra::{DMatrix, DVector, Vector3};
use stance::humanoid::control::{ObserverSettings, ReducedModel, ReducedObserver};
use stance::humanoid::sim::{Integrator, SimSettings, Simulator, tangent_difference};
use stance::humanoid::{Robot, equilibrium};
use stance::linalg::from_na;
use stance::rbd::Data;
use std::collections::BTreeMap;
use std::path::Path;

fn robot() -> Robot {
    let mut pose = BTreeMap::new();
    for side in ["l", "r"] {
        pose.insert(format!("{side}_hip_pitch"), -0.1);
        pose.insert(format!("{side}_knee_pitch"), 0.2);
        pose.insert(format!("{side}_ankle_pitch"), -0.1);
    }
    Robot::from_urdf(
        Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/studies/models/humanoid34.urdf"
        )),
        &["l_sole".to_string(), "r_sole".to_string()],
        &pose,
    )
    .unwrap()
}

fn tau0(robot: &Robot) -> DVector<f64> {
    let mut data = Data::new(&robot.model);
    equilibrium(robot, &mut data).unwrap().tau0
}

/// `tau0` plus a stiff joint PD about the standing pose: the robot is then a rigid body on its
/// feet, so any motion comes from the contact model.
fn hold(robot: &Robot, tau0: &DVector<f64>, sim: &Simulator) -> DVector<f64> {
    let mut tau = tau0.clone();
    for (i, &iv) in robot.actuated.iter().enumerate() {
        let iq = iv + 1; // one extra q coordinate (the quaternion) before the joints
        tau[i] -= 3000.0 * (sim.q[iq] - robot.q0[iq]) + 20.0 * sim.v[iv];
    }
    tau
}

#[test]
fn without_torques_the_robot_collapses() {
    let robot = robot();
    let zero = DVector::zeros(robot.na());
    let mut sim = Simulator::new(&robot, &SimSettings::default()).unwrap();
    let z0 = sim.com().z;
    for _ in 0..(0.6 / sim.settings.dt) as usize {
        sim.step(&zero, &[]).unwrap();
    }
    let drop = z0 - sim.com().z;
    assert!(drop > 0.1, "a limp robot should fall, CoM dropped {drop} m");
}

#[test]
fn held_robot_stands_still_for_one_second_without_deep_penetration() {
    let robot = robot();
    let tau_eq = tau0(&robot);
    let mut sim = Simulator::new(&robot, &SimSettings::default()).unwrap();
    let com0 = sim.com();
    let mut max_pen: f64 = 0.0;
    for _ in 0..(1.0 / sim.settings.dt) as usize {
        let tau = hold(&robot, &tau_eq, &sim);
        sim.step(&tau, &[]).unwrap();
        for p in &sim.points {
            max_pen = max_pen.max(-p.position.z);
        }
    }
    sim.observe_contacts();
    let drift = (sim.com() - com0).norm();
    assert!(drift < 2e-3, "CoM drifted {drift} m in 1 s");
    // Static sink of a quarter of a foot's load on one spring: about 0.9 mm.
    assert!(max_pen < 2.5e-3, "penetration {max_pen} m");
    let total: f64 = sim.foot_normal_forces().iter().sum();
    let weight = robot.model.mass() * 9.81;
    assert!(
        (total - weight).abs() < 0.02 * weight,
        "feet carry {total} N of {weight} N"
    );
    for f in sim.foot_normal_forces() {
        assert!(f > 0.3 * weight, "each foot carries its share, got {f} N");
    }
}

#[test]
fn free_flight_conserves_energy() {
    let robot = robot();
    let mut sim = Simulator::new(&robot, &SimSettings::default()).unwrap();
    sim.clear_contacts();
    let nv = robot.nv();
    let v = DVector::from_fn(nv, |i, _| 0.5 * ((i as f64) * 0.7).sin());
    let q = sim.q.clone();
    sim.set_state(q, v).unwrap();
    let e0 = sim.energy();
    let ke0 =
        e0 - stance::rbd::potential_energy(&robot.model, &mut Data::new(&robot.model), &sim.q);
    let zero = DVector::zeros(robot.na());
    let mut worst: f64 = 0.0;
    for _ in 0..(0.3 / sim.settings.dt) as usize {
        sim.step(&zero, &[]).unwrap();
        worst = worst.max((sim.energy() - e0).abs());
    }
    // Symplectic Euler: bounded O(dt) energy error, here well under 1 % of the kinetic energy.
    assert!(
        worst < 1e-2 * ke0,
        "energy error {worst} J of {ke0} J kinetic"
    );
}

fn slide_on_slope(friction: f64, slope: f64) -> f64 {
    let mut robot = robot();
    let g = 9.81;
    robot.model.gravity = Vector3::new(g * slope.sin(), 0.0, -g * slope.cos());
    let tau_eq = tau0(&robot);
    let mut settings = SimSettings::default();
    settings.contact.friction = friction;
    let mut sim = Simulator::new(&robot, &settings).unwrap();
    for _ in 0..(0.1 / sim.settings.dt) as usize {
        let tau = hold(&robot, &tau_eq, &sim);
        sim.step(&tau, &[]).unwrap();
    }
    let start: Vec<Vector3<f64>> = sim.points.iter().map(|p| p.position).collect();
    for _ in 0..(0.4 / sim.settings.dt) as usize {
        let tau = hold(&robot, &tau_eq, &sim);
        sim.step(&tau, &[]).unwrap();
    }
    sim.points
        .iter()
        .zip(&start)
        .map(|(p, s)| ((p.position - s).xy()).norm())
        .fold(0.0, f64::max)
}

#[test]
fn friction_holds_inside_the_cone_and_slides_outside() {
    // A ground tilted by 0.1 rad (gravity tilted instead): tan = 0.100.
    let stick = slide_on_slope(0.8, 0.1);
    assert!(
        stick < 1e-4,
        "mu = 0.8 > tan(slope) must not slip, moved {stick} m"
    );
    let slip = slide_on_slope(0.05, 0.1);
    // Sliding with a = g (sin - mu cos) = 0.49 m/s^2 for 0.4 s: about 4 cm.
    assert!(
        slip > 0.02,
        "mu = 0.05 < tan(slope) must slide, moved {slip} m"
    );
}

#[test]
fn tangent_difference_inverts_integrate() {
    let robot = robot();
    let dq = DVector::from_fn(robot.nv(), |i, _| 0.05 * ((i as f64) * 1.3).cos());
    let q = robot.model.integrate(&robot.q0, &dq);
    let back = tangent_difference(&robot, &robot.q0, &q);
    assert!((back - dq).amax() < 1e-12);
}

#[test]
fn observer_error_dynamics_have_the_placed_poles() {
    // Two decoupled double integrators, LQR-like gain.
    let ar = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0, 1.0, 0.0, 0.0, //
            0.0, 0.0, 0.0, 0.0, //
            0.0, 0.0, 0.0, 1.0, //
            0.0, 0.0, 0.0, 0.0,
        ],
    );
    let br = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let kr = DMatrix::from_row_slice(2, 4, &[1.0, 1.7320508, 0.0, 0.0, 0.0, 0.0, 4.0, 3.0]);
    let model = ReducedModel {
        ar: ar.clone(),
        br,
        tr_um: DMatrix::identity(4, 4),
        kr,
    };
    let settings = ObserverSettings {
        pole_factor: 3.0,
        min_rate: 0.0,
        max_rate: 1e4,
    };
    let obs = ReducedObserver::new(model, &settings, 1e-3).unwrap();
    let err = &ar - &obs.lr;
    let mut got: Vec<f64> = stance::lti::eigvals(from_na(&err).as_ref())
        .unwrap()
        .iter()
        .map(|p| p.norm())
        .collect();
    got.sort_by(f64::total_cmp);
    // Closed-loop poles: |p| = 1 (pair), and 1, 3 (s^2 + 3 s + 4 -> |p| = 2, pair); x 3.
    let mut want: Vec<f64> = obs.observer_poles.iter().map(|p| p.norm()).collect();
    want.sort_by(f64::total_cmp);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-8 * w, "observer pole {g} vs placed {w}");
    }
    assert!((want[0] - 3.0).abs() < 1e-6 && (want[3] - 6.0).abs() < 1e-6);
}

#[test]
fn qp_limits_reproduce_the_constrained_dynamics_and_the_lqr_torque() {
    use stance::humanoid::constrained_forward_dynamics;
    use stance::humanoid::control::{QpTargets, QpWeights, qp_torques};
    let robot = robot();
    let tau_eq = tau0(&robot);
    let mut data = Data::new(&robot.model);
    let nv = robot.nv();
    let q = robot.model.integrate(
        &robot.q0,
        &DVector::from_fn(nv, |i, _| 0.01 * (i as f64).sin()),
    );
    let v = DVector::from_fn(nv, |i, _| 0.1 * (i as f64).cos());
    let u_cmd = &tau_eq + DVector::from_fn(robot.na(), |i, _| (i as f64 * 0.3).sin());
    // Only Z_u and Z_c matter: tau = u_cmd and fc = the weld's wrench for that tau.
    let w = QpWeights {
        w_u: 1.0,
        w_q_joint: 0.0,
        w_q_root: 0.0,
        w_c: 1e4,
        w_tau: 0.0,
        w_f: 1e-8,
        kp: 0.0,
        kd: 0.0,
    };
    let zero = DVector::zeros(nv);
    let fc0 = DVector::zeros(6 * robot.feet.len());
    let targets = QpTargets {
        qdd_d: &zero,
        u_cmd: &u_cmd,
        fc0: &fc0,
    };
    let sol = qp_torques(&robot, &mut data, &q, &v, &targets, &w).unwrap();
    let dtau = (&sol.tau - &u_cmd).amax();
    assert!(dtau < 1e-3, "tau follows the LQR torque, off by {dtau} N m");
    let exact = constrained_forward_dynamics(&robot, &mut data, &q, &v, &u_cmd).unwrap();
    let rel = (&sol.qdd - &exact.qdd).amax() / exact.qdd.amax();
    assert!(
        rel < 1e-4,
        "QP accelerations vs the KKT solve: relative error {rel}"
    );
    let relf = (&sol.fc - &exact.fc).amax() / exact.fc.amax();
    assert!(
        relf < 1e-4,
        "QP foot wrenches vs the KKT solve: relative error {relf}"
    );
}

#[test]
fn sole_edges_are_heel_toe_and_the_sides_facing_towards_and_away_from_the_other_foot() {
    use stance::humanoid::sim::Edge;
    let robot = robot();
    let settings = SimSettings::default();
    let c = &settings.contact;
    let sim = Simulator::new(&robot, &settings).unwrap();
    assert_eq!(sim.edges.len(), 4 * robot.feet.len());
    for e in &sim.edges {
        assert_eq!(e.points.len(), 2, "{e:?}");
        let offsets: Vec<_> = e.points.iter().map(|&i| sim.points[i].offset).collect();
        assert!(e.points.iter().all(|&i| sim.points[i].foot == e.foot));
        // The inner side faces the other foot: y < 0 on the left sole, y > 0 on the right.
        let left = robot.foot_names[e.foot] == "l_sole";
        let inner_y = if left {
            -c.sole_half_width
        } else {
            c.sole_half_width
        };
        let want = |p: &Vector3<f64>| match e.edge {
            Edge::Heel => p.x == c.sole_back,
            Edge::Toe => p.x == c.sole_front,
            Edge::Inner => p.y == inner_y,
            Edge::Outer => p.y == -inner_y,
        };
        assert!(offsets.iter().all(want), "{e:?}: {offsets:?}");
    }
}

#[test]
fn actuators_deliver_at_most_their_urdf_effort_limit() {
    let robot = robot();
    // humanoid34 states effort="300.0" on every joint.
    assert!(robot.effort_limits.iter().all(|&l| l == 300.0));
    let settings = SimSettings::default();
    let mut at_limit = Simulator::new(&robot, &settings).unwrap();
    let mut beyond = Simulator::new(&robot, &settings).unwrap();
    let na = robot.na();
    let sign = |i: usize| if i.is_multiple_of(2) { 1.0 } else { -1.0 };
    let tau_limit = DVector::from_fn(na, |i, _| 300.0 * sign(i));
    let tau_big = DVector::from_fn(na, |i, _| 5000.0 * sign(i));
    for _ in 0..20 {
        at_limit.step(&tau_limit, &[]).unwrap();
        beyond.step(&tau_big, &[]).unwrap();
    }
    assert_eq!(at_limit.saturated, 0);
    assert_eq!(beyond.saturated, na);
    assert_eq!(
        at_limit.v, beyond.v,
        "a command beyond the limit acts as the limit"
    );
}

#[test]
fn a_large_contact_force_weight_holds_the_qp_wrenches_at_the_equilibrium() {
    use stance::humanoid::control::{QpTargets, QpWeights, qp_torques};
    let robot = robot();
    let mut data = Data::new(&robot.model);
    let eq = equilibrium(&robot, &mut data).unwrap();
    let nv = robot.nv();
    let q = robot.model.integrate(
        &robot.q0,
        &DVector::from_fn(nv, |i, _| 0.01 * (i as f64).sin()),
    );
    let v = DVector::from_fn(nv, |i, _| 0.1 * (i as f64).cos());
    let u_cmd = &eq.tau0 + DVector::from_fn(robot.na(), |i, _| 20.0 * (i as f64 * 0.3).sin());
    let zero = DVector::zeros(nv);
    let targets = QpTargets {
        qdd_d: &zero,
        u_cmd: &u_cmd,
        fc0: &eq.fc0,
    };
    let mut dev = |w_f: f64| {
        let w = QpWeights {
            w_f,
            ..QpWeights::default()
        };
        let sol = qp_torques(&robot, &mut data, &q, &v, &targets, &w).unwrap();
        (&sol.fc - &eq.fc0).amax()
    };
    let (small, large) = (dev(1e-6), dev(1e6));
    assert!(
        large < 1e-2 * small && large < 1.0,
        "|fc - fc0| = {large} N with W_f = 1e6, {small} N with 1e-6"
    );
}

fn with_integrator(integrator: Integrator, dt: f64) -> SimSettings {
    SimSettings {
        dt,
        integrator,
        ..SimSettings::default()
    }
}

/// The hold PD's Jacobian with respect to the step's new velocity: `-(Kp dt + Kd)` on each
/// actuated joint (the stable-PD form of [`hold`]).
fn hold_jacobian(robot: &Robot, dt: f64) -> DMatrix<f64> {
    let mut x = DMatrix::zeros(robot.na(), robot.nv());
    for (i, &iv) in robot.actuated.iter().enumerate() {
        x[(i, iv)] = -(3000.0 * dt + 20.0);
    }
    x
}

#[test]
fn without_contacts_damping_or_feedback_the_implicit_step_is_the_explicit_one() {
    let robot = robot();
    let nv = robot.nv();
    let v = DVector::from_fn(nv, |i, _| 0.5 * ((i as f64) * 0.7).sin());
    let tau = DVector::from_fn(robot.na(), |i, _| 10.0 * (i as f64).cos());
    let mut states = Vec::new();
    for integrator in [Integrator::Explicit, Integrator::Implicit] {
        let mut sim = Simulator::new(&robot, &with_integrator(integrator, 1e-3)).unwrap();
        sim.clear_contacts();
        let q = sim.q.clone();
        sim.set_state(q, v.clone()).unwrap();
        for _ in 0..50 {
            sim.step(&tau, &[]).unwrap();
        }
        states.push((sim.q.clone(), sim.v.clone()));
    }
    let dq = (&states[0].0 - &states[1].0).amax();
    let dv = (&states[0].1 - &states[1].1).amax() / states[0].1.amax();
    // Cholesky against LU of the same mass matrix: rounding only.
    assert!(dq < 1e-12 && dv < 1e-10, "dq {dq:e}, relative dv {dv:e}");
}

#[test]
fn at_1_ms_the_implicit_step_holds_the_robot_where_the_explicit_step_does_not() {
    let robot = robot();
    let tau_eq = tau0(&robot);
    let dt = 1e-3;
    let x = hold_jacobian(&robot, dt);
    let run = |integrator: Integrator| -> Result<(f64, f64), String> {
        let mut sim = Simulator::new(&robot, &with_integrator(integrator, dt)).unwrap();
        let com0 = sim.com();
        let mut max_pen: f64 = 0.0;
        for _ in 0..1000 {
            let tau = hold(&robot, &tau_eq, &sim);
            sim.prepare().map_err(|e| e.to_string())?;
            sim.advance(&tau, Some(&x), &[])
                .map_err(|e| e.to_string())?;
            for p in &sim.points {
                max_pen = max_pen.max(-p.position.z);
            }
        }
        Ok(((sim.com() - com0).norm(), max_pen))
    };
    let (drift, pen) = run(Integrator::Implicit).expect("the implicit step stays finite");
    assert!(drift < 2e-3, "implicit: CoM drifted {drift} m in 1 s");
    assert!(pen < 2.5e-3, "implicit: penetration {pen} m");
    // The same PD and contacts explicitly at 1 ms: the feet's dampers and the PD's gains are
    // beyond the explicit step's stability limit.
    match run(Integrator::Explicit) {
        Err(e) => assert!(e.contains("diverged"), "{e}"),
        Ok((drift, pen)) => assert!(
            drift > 0.05 || pen > 0.01,
            "explicit at 1 ms unexpectedly stable: drift {drift} m, penetration {pen} m"
        ),
    }
}

#[test]
fn the_implicit_step_holds_a_saturating_joint_at_its_limit() {
    let robot = robot();
    let dt = 1e-3;
    let mut sim = Simulator::new(&robot, &with_integrator(Integrator::Implicit, dt)).unwrap();
    // Positive feedback that drives every joint's torque past its 300 N m limit.
    let mut x = DMatrix::zeros(robot.na(), robot.nv());
    for (i, &iv) in robot.actuated.iter().enumerate() {
        x[(i, iv)] = 2000.0;
    }
    let tau = DVector::from_fn(robot.na(), |i, _| if i % 2 == 0 { 290.0 } else { -290.0 });
    let mut saturated = 0;
    for _ in 0..20 {
        sim.prepare().unwrap();
        sim.advance(&tau, Some(&x), &[]).unwrap();
        saturated = saturated.max(sim.saturated);
        for (a, l) in sim.applied.iter().zip(&robot.effort_limits) {
            assert!(a.abs() <= *l, "applied {a} N m beyond the limit {l}");
        }
    }
    assert!(saturated > 0, "no joint reached its limit");
}

#[test]
fn the_qp_feedback_is_the_derivative_of_its_torques() {
    use stance::humanoid::control::{QpDynamics, QpSensitivity, QpTargets, QpWeights, qp_solve};
    let robot = robot();
    let mut data = Data::new(&robot.model);
    let eq = equilibrium(&robot, &mut data).unwrap();
    let (nv, na) = (robot.nv(), robot.na());
    let q = robot.model.integrate(
        &robot.q0,
        &DVector::from_fn(nv, |i, _| 0.01 * (i as f64).sin()),
    );
    let v = DVector::from_fn(nv, |i, _| 0.1 * (i as f64).cos());
    let mut sim = Simulator::new(&robot, &SimSettings::default()).unwrap();
    sim.set_state(q, v).unwrap();
    sim.prepare().unwrap();
    let start = sim.start().unwrap();
    let dynamics = QpDynamics {
        bias: &start.bias,
        mass: sim.mass_matrix(),
        jc: &start.jc,
        drift: &start.drift,
    };
    let w = QpWeights::default();
    let du_cmd = DMatrix::from_fn(na, nv, |i, j| 50.0 * ((i * 7 + j * 3) as f64).sin());
    let g = w.kp * 1e-3 + w.kd;
    let sens = QpSensitivity {
        du_cmd: &du_cmd,
        dqdd_d: g,
    };
    let u0 = &eq.tau0 + DVector::from_fn(na, |i, _| (i as f64 * 0.3).sin());
    let qdd0 = DVector::from_fn(nv, |i, _| (i as f64 * 0.2).cos());
    let solve = |u: &DVector<f64>, qdd: &DVector<f64>| {
        let targets = QpTargets {
            qdd_d: qdd,
            u_cmd: u,
            fc0: &eq.fc0,
        };
        qp_solve(&robot, &dynamics, &targets, &w, Some(&sens)).unwrap()
    };
    let base = solve(&u0, &qdd0);
    let x = base.feedback.clone().expect("feedback with a sensitivity");
    let dv = DVector::from_fn(nv, |i, _| 1e-2 * (i as f64 * 1.3).sin());
    let moved = solve(&(&u0 + &du_cmd * &dv), &(&qdd0 - &dv * g));
    // The QP is linear in its targets: the Jacobian is exact, not a finite-difference slope.
    let predicted = &base.tau + &x * &dv;
    let err = (&moved.tau - &predicted).amax() / (&moved.tau - &base.tau).amax();
    assert!(err < 1e-8, "relative error of the QP's feedback {err:e}");
}

/// The implicit 1 ms step at the state the explicit default step reaches in 0.5 s of the stiff
/// hold (the hold's explicit gains want the explicit step's 0.1 ms).
fn settled_implicit(robot: &Robot) -> Simulator {
    let tau_eq = tau0(robot);
    let mut settle = Simulator::new(robot, &SimSettings::default()).unwrap();
    for _ in 0..(0.5 / settle.settings.dt) as usize {
        let tau = hold(robot, &tau_eq, &settle);
        settle.step(&tau, &[]).unwrap();
    }
    let settings = SimSettings {
        integrator: Integrator::Implicit,
        dt: 1e-3,
        ..SimSettings::default()
    };
    let mut sim = Simulator::new(robot, &settings).unwrap();
    sim.set_state(settle.q.clone(), settle.v.clone()).unwrap();
    sim
}

#[test]
fn the_implicit_step_holds_a_joint_at_its_limit_only_where_its_end_torque_passes_it() {
    // Commands far beyond the 300 N m limit, with a stiff damping feedback on every joint: at
    // the step's end the feedback has taken most of each command back, so a joint held at its
    // limit for the whole step (decided by the command at the step's start) would be wrong.
    let robot = robot();
    let (na, nv) = (robot.na(), robot.nv());
    let mut sim = settled_implicit(&robot);
    let kd = 1e5;
    let mut x = DMatrix::zeros(na, nv);
    for (i, &iv) in robot.actuated.iter().enumerate() {
        x[(i, iv)] = -kd;
    }
    let tau = DVector::from_fn(na, |i, _| 2000.0 * (i as f64 * 0.7).sin());
    let v0 = sim.v.clone();
    sim.advance(&tau, Some(&x), &[]).unwrap();
    let dv = &sim.v - &v0;
    let end = &tau + &x * &dv;
    let mut held = 0;
    for i in 0..na {
        let limit = robot.effort_limits[i];
        let want = end[i].clamp(-limit, limit);
        held += usize::from(end[i].abs() > limit);
        assert!(
            (sim.applied[i] - want).abs() < 1e-6 * limit,
            "joint {i}: delivered {} N m, the step's end asks clamp({}) = {want}",
            sim.applied[i],
            end[i]
        );
    }
    assert_eq!(sim.saturated, held, "held joints are those past a limit");
    // Not vacuous: the commands pass the limits, and the feedback takes them back inside.
    assert!(tau.iter().filter(|t| t.abs() > 300.0).count() > na / 2);
    assert!(
        held < na / 2,
        "{held} of {na} joints still held at the step's end"
    );
}

#[test]
fn the_implicit_step_never_pulls_a_foot_that_leaves_the_ground() {
    // The standing robot is lifted and tilted so that every contact point rises at 225 times
    // its sink d: it still presses at the step's start (k d > c zdot, k / c = 250 1/s), but
    // its spring-damper at the step's end, k d - (dt k + c) zdot+, pulls (k / (dt k + c) =
    // 200 1/s). The ground never pulls, so over the step the contacts' total vertical force
    // is >= 0: the robot rises at least as a body in free fall would.
    let robot = robot();
    let mut sim = settled_implicit(&robot);
    let weight = robot.model.mass() * 9.81;
    sim.observe_contacts();
    let q = sim.q.clone();
    let placement = stance::rbd::JointKind::FreeFlyer.transform(&q.as_slice()[..7]);
    let (rot, root) = (placement.rotation, placement.translation);
    // Rigid-body rates (world) with zdot(p) = u + wx ry - wy rx = 225 d(p), least squares.
    let n = sim.points.len();
    let a = DMatrix::from_fn(n, 3, |k, j| {
        let r = sim.points[k].position - root;
        [1.0, r.y, -r.x][j]
    });
    let b = DVector::from_fn(n, |k, _| -225.0 * sim.points[k].position.z);
    let rates = a.svd(true, true).solve(&b, 1e-12).unwrap();
    let mut v = DVector::zeros(robot.nv());
    let lin = rot.transpose() * Vector3::new(0.0, 0.0, rates[0]);
    let ang = rot.transpose() * Vector3::new(rates[1], rates[2], 0.0);
    v.rows_mut(0, 3).copy_from(&lin);
    v.rows_mut(3, 3).copy_from(&ang);
    sim.set_state(q, v.clone()).unwrap();
    sim.observe_contacts();
    let (c, dt) = (&sim.settings.contact, sim.settings.dt);
    for p in &sim.points {
        let d = -p.position.z;
        assert!(
            d > 0.0
                && c.normal_stiffness * d > c.normal_damping * p.velocity.z
                && c.normal_stiffness * d
                    < (dt * c.normal_stiffness + c.normal_damping) * p.velocity.z,
            "a point sunk {d} m rising at {} m/s presses at the start and pulls at the end",
            p.velocity.z
        );
    }
    sim.prepare().unwrap();
    let m = sim.mass_matrix().clone();
    let bias = sim.start().unwrap().bias.clone();
    let tau = tau0(&robot);
    sim.advance(&tau, None, &[]).unwrap();
    // Root rows of M dv = dt (J^T f - h): the contacts' wrench on the root, LOCAL.
    let wrench = (m * (&sim.v - &v) / dt + bias).rows(0, 3).into_owned();
    let fz = (rot * Vector3::new(wrench[0], wrench[1], wrench[2])).z;
    assert!(
        fz > -1e-6 * weight,
        "the contacts pulled the robot down with {fz} N over the step"
    );
}
