//! The compliant-contact simulator of the humanoid (src/humanoid/sim.rs).

use nalgebra::{DVector, Vector3};
use stance::humanoid::sim::{SimSettings, Simulator};
use stance::humanoid::{Robot, equilibrium};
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
        Path::new("studies/models/humanoid34.urdf"),
        &["l_sole".to_string(), "r_sole".to_string()],
        &pose,
    )
    .unwrap()
}

fn tau0(robot: &Robot) -> DVector<f64> {
    let mut data = Data::new(&robot.model);
    equilibrium(robot, &mut data).unwrap().tau0
}

#[test]
fn equilibrium_torques_hold_the_robot_for_one_second() {
    let robot = robot();
    let tau = tau0(&robot);
    let mut sim = Simulator::new(&robot, &SimSettings::default()).unwrap();
    let com0 = sim.com();
    let n = (1.0 / sim.settings.dt).round() as usize;
    let mut max_pen: f64 = 0.0;
    for _ in 0..n {
        sim.step(&tau, &[]).map_err(|e| format!("t={} {e}", sim.t)).unwrap();
        for p in &sim.points {
            max_pen = max_pen.max(-p.position.z);
        }
    }
    let com = sim.com();
    let drift = (com - com0).norm();
    eprintln!("drift {drift:e}, max penetration {max_pen:e}, |v| {}", sim.v.amax());
    assert!(drift < 2e-3, "CoM drifted {drift} m in 1 s");
    assert!(max_pen < 2e-3, "penetration {max_pen} m");
    let total: f64 = sim.foot_normal_forces().iter().sum();
    let weight = robot.model.mass() * 9.81;
    assert!((total - weight).abs() < 0.02 * weight, "feet carry {total} N of {weight} N");
}

#[test]
#[ignore]
fn explore_standing() {
    let robot = robot();
    let tau = tau0(&robot);
    let mut sim = Simulator::new(&robot, &SimSettings::default()).unwrap();
    let com0 = sim.com();
    for k in 0..4000 {
        if sim.step(&tau, &[]).is_err() { eprintln!("fail {}", sim.t); break; }
        if k % 100 == 0 {
            let c = sim.com();
            let iv = sim.v.iamax();
            eprintln!("t {:.3} dcom {:?} vmax {:.3e} at {} forces {:?} minz {:?}", sim.t, (c-com0).as_slice(), sim.v[iv], iv, sim.foot_normal_forces(), sim.foot_min_heights());
        }
    }
    let _ = Vector3::<f64>::zeros();
}
