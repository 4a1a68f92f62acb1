//! Exact linearisation of the welded humanoid: how far finite differences split the double
//! zero poles of modes without gravity stiffness, and the exact derivatives against them.

#[path = "common/rng.rs"]
mod rng;

use nalgebra::{DMatrix, DVector};
use rng::Rng;
use stance::humanoid::*;
use stance::linalg::Mat;
use stance::lti;
use stance::rbd::{self, Data, Model};
use std::collections::BTreeMap;
use std::path::Path;

fn study_pose() -> BTreeMap<String, f64> {
    let mut p = BTreeMap::new();
    for s in ["l", "r"] {
        p.insert(format!("{s}_hip_pitch"), -0.1);
        p.insert(format!("{s}_knee_pitch"), 0.2);
        p.insert(format!("{s}_ankle_pitch"), -0.1);
    }
    p
}

fn humanoid34(pose: &BTreeMap<String, f64>) -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], pose).unwrap()
}

fn talos() -> Option<Robot> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(".models/talos/talos_reduced.urdf");
    path.exists().then(|| {
        let feet = ["left_sole_link".into(), "right_sole_link".into()];
        Robot::from_urdf(&path, &feet, &BTreeMap::new()).unwrap()
    })
}

fn fro(a: &Mat) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * a[(i, j)];
        }
    }
    s.sqrt()
}

/// Raw eigenvalue moduli of the minimal A, ascending.
fn moduli(robot: &Robot, opts: &LinearizeOptions) -> (Vec<f64>, f64) {
    let lin = linearize(robot, opts).unwrap();
    let min = minimal_realization(&lin).unwrap();
    let mut m: Vec<f64> = lti::eigvals_unrefined(min.a.as_ref())
        .unwrap()
        .iter()
        .map(|p| p.norm())
        .collect();
    m.sort_by(f64::total_cmp);
    (m, fro(&min.a))
}

#[test]
#[ignore = "measurement: prints the near-zero eigenvalues of each linearisation"]
fn measure_double_zero_splits() {
    let mut robots = vec![
        ("humanoid34 study", humanoid34(&study_pose())),
        ("humanoid34 zero", humanoid34(&BTreeMap::new())),
    ];
    if let Some(t) = talos() {
        robots.push(("talos zero", t));
    }
    for (name, robot) in &robots {
        let (m, f) = moduli(robot, &LinearizeOptions::default());
        let small: Vec<String> = m.iter().take(12).map(|x| format!("{x:.1e}")).collect();
        println!(
            "{name} exact |A|F={f:.3e} n={} smallest: {}",
            m.len(),
            small.join(" ")
        );
        for richardson in [false, true] {
            for step in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
                let opts = LinearizeOptions {
                    method: LinearizeMethod::Central,
                    step,
                    richardson,
                };
                let (m, f) = moduli(robot, &opts);
                let small: Vec<String> = m.iter().take(12).map(|x| format!("{x:.1e}")).collect();
                println!(
                    "{name} rich={richardson} h={step:e} |A|F={f:.3e} n={} smallest: {}",
                    m.len(),
                    small.join(" ")
                );
            }
        }
    }
}

/// A configuration far from the standing pose: every coordinate moved by up to `scale`.
fn random_q(model: &Model, q0: &DVector<f64>, rng: &mut Rng, scale: f64) -> DVector<f64> {
    let dq = DVector::from_fn(model.nv, |_, _| scale * (2.0 * rng.uniform() - 1.0));
    model.integrate(q0, &dq)
}

/// Richardson-extrapolated central differences (steps `h`, `h/2`) of `f(q (+) dq)` along every
/// tangent coordinate, one column each.
fn richardson<F>(model: &Model, q: &DVector<f64>, h: f64, mut f: F) -> DMatrix<f64>
where
    F: FnMut(&DVector<f64>) -> DVector<f64>,
{
    let mut central = |k: usize, h: f64| {
        let mut e = DVector::zeros(model.nv);
        e[k] = h;
        (f(&model.integrate(q, &e)) - f(&model.integrate(q, &-&e))) / (2.0 * h)
    };
    let cols: Vec<DVector<f64>> = (0..model.nv)
        .map(|k| (central(k, h / 2.0) * 4.0 - central(k, h)) / 3.0)
        .collect();
    DMatrix::from_columns(&cols)
}

/// `|exact - fd|_max / |exact|_max`.
fn rel(exact: &DMatrix<f64>, fd: &DMatrix<f64>) -> f64 {
    (exact - fd).amax() / exact.amax()
}

// Richardson at h = 1e-3 has truncation error ~h^4 |f^(5)| / 30 ~ 3e-14 of the scale of these
// smooth trigonometric functions, and rounding ~u |f| / h ~ 2e-13 of it (more where the KKT
// solve amplifies it). 1e-9 relative leaves room for that and still catches any wrong term,
// whose size would be O(1) relative.
const FD_RTOL: f64 = 1e-9;

#[test]
fn rnea_and_jacobian_derivatives_match_finite_differences_at_random_configurations() {
    let robot = humanoid34(&study_pose());
    let model = &robot.model;
    let mut data = Data::new(model);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..3 {
        let q = random_q(model, &robot.q0, &mut rng, 0.8);
        let a = DVector::from_fn(model.nv, |_, _| 4.0 * (2.0 * rng.uniform() - 1.0));
        let exact = rbd::rnea_derivative_at_rest(model, &mut data, &q, &a);
        let z = DVector::zeros(model.nv);
        let fd = richardson(model, &q, 1e-3, |q| rbd::rnea(model, &mut data, q, &z, &a));
        let e = rel(&exact, &fd);
        println!("d rnea(q, 0, a)/dq: relative error {e:.1e}");
        assert!(e < FD_RTOL, "rnea derivative: {e:e}");
        for &foot in &robot.feet {
            let exact = rbd::frame_jacobian_derivative(model, &mut data, &q, foot);
            // Jacobian columns as one long vector, so that each tangent direction is a column.
            let mut j = DMatrix::zeros(6, model.nv);
            let fd = richardson(model, &q, 1e-3, |q| {
                rbd::forward_kinematics(model, &mut data, q);
                rbd::frame_jacobian(model, &data, foot, &mut j);
                DVector::from_column_slice(j.as_slice())
            });
            let cols: Vec<DVector<f64>> = exact
                .iter()
                .map(|d| DVector::from_column_slice(d.as_slice()))
                .collect();
            let e = rel(&DMatrix::from_columns(&cols), &fd);
            println!("d J_foot/dq: relative error {e:.1e}");
            assert!(e < FD_RTOL, "Jacobian derivative: {e:e}");
        }
    }
}

#[test]
fn constrained_dynamics_derivative_matches_finite_differences_at_random_configurations() {
    let mut robot = humanoid34(&study_pose());
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut data = Data::new(&robot.model);
    for _ in 0..3 {
        robot.q0 = random_q(&robot.model, &robot.q0.clone(), &mut rng, 0.5);
        // Away from equilibrium, so that qdd != 0 and every term of the KKT derivative counts.
        let tau = DVector::from_fn(robot.na(), |_, _| 30.0 * (2.0 * rng.uniform() - 1.0));
        let (rest, exact) =
            constrained_dynamics_derivative_at_rest(&robot, &mut data, &robot.q0, &tau).unwrap();
        assert!(rest.qdd.amax() > 1.0);
        let z = DVector::zeros(robot.nv());
        let fd = richardson(&robot.model, &robot.q0, 1e-3, |q| {
            constrained_forward_dynamics(&robot, &mut data, q, &z, &tau)
                .unwrap()
                .qdd
        });
        let e = rel(&exact, &fd);
        println!(
            "d qdd/dq (KKT, tau random): relative error {e:.1e}, scale {:.1e}",
            exact.amax()
        );
        assert!(e < FD_RTOL, "KKT derivative: {e:e}");
        // And the whole linearisation there, about the equilibrium of that configuration.
        let ex = linearize(&robot, &LinearizeOptions::default()).unwrap();
        let fd = linearize(
            &robot,
            &LinearizeOptions {
                method: LinearizeMethod::Central,
                ..Default::default()
            },
        )
        .unwrap();
        let (ex, fd) = (
            stance::linalg::to_na(ex.a.as_ref()),
            stance::linalg::to_na(fd.a.as_ref()),
        );
        let e = rel(&ex, &fd);
        println!("linearize A: exact vs Richardson relative difference {e:.1e}");
        assert!(e < FD_RTOL, "A: {e:e}");
    }
}

/// `(count, largest |lambda|)` of the raw eigenvalues of the minimal A below `group`.
fn near_zero(robot: &Robot, opts: &LinearizeOptions, group: f64) -> (usize, f64, f64) {
    let (m, f) = moduli(robot, opts);
    let small: Vec<f64> = m.into_iter().filter(|&x| x < group).collect();
    (small.len(), small.iter().copied().fold(0.0, f64::max), f)
}

#[test]
fn exact_double_zeros_stay_at_rounding_level() {
    // The pole group of the zero-stiffness modes: the next poles are above 2 on humanoid34.
    let mut cases = vec![
        (humanoid34(&study_pose()), 4, 1e-3),
        (humanoid34(&BTreeMap::new()), 8, 1e-3),
    ];
    // TALOS also has a genuine soft pair at 5.8e-4 (every method agrees on it): group below it.
    if let Some(t) = talos() {
        cases.push((t, 2, 1e-4));
    }
    for (robot, count, group) in cases {
        let (n, exact, fro) = near_zero(&robot, &LinearizeOptions::default(), group);
        // A double zero perturbed by rounding of size u |A|_F (the eigensolver's own backward
        // error, even for an exact A) opens to +-sqrt(u |A|_F c); with c ~ 1 that is ~5e-7 here.
        let radius = (f64::EPSILON * fro).sqrt();
        let fd = LinearizeOptions {
            method: LinearizeMethod::Central,
            ..Default::default()
        };
        let (nfd, central, _) = near_zero(&robot, &fd, group);
        println!(
            "{count} zeros: exact max |lambda| {exact:.1e}, Richardson 1e-3 {central:.1e}, \
             radius {radius:.1e}"
        );
        assert_eq!((n, nfd), (count, count));
        assert!(exact < radius, "exact: {exact:e} >= {radius:e}");
        assert!(
            exact < central / 10.0,
            "exact {exact:e}, central {central:e}"
        );
    }
}

#[test]
fn every_study_linearize_table_still_parses() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let doc: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        if let Some(t) = doc.get("linearize") {
            let opts: LinearizeOptions = t
                .clone()
                .try_into()
                .unwrap_or_else(|e| panic!("{}: [linearize] does not parse: {e}", path.display()));
            // Files written before the exact path name only FD settings: they now linearise
            // exactly.
            assert_eq!(opts.method, LinearizeMethod::Exact, "{}", path.display());
            seen += 1;
        }
    }
    assert!(seen >= 3, "only {seen} [linearize] tables");
    let central: LinearizeOptions = toml::from_str("method = \"central\"\nstep = 1e-4").unwrap();
    assert_eq!(
        (central.method, central.step),
        (LinearizeMethod::Central, 1e-4)
    );
    assert!(toml::from_str::<LinearizeOptions>("method = \"forward\"").is_err());
    assert!(toml::from_str::<LinearizeOptions>("stepp = 1e-4").is_err());
}
