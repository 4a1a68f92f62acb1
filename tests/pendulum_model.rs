//! The n-link chain against independent references: a sympy Lagrangian fixture
//! (`tests/fixtures/pendulum/lagrangian.py`), the textbook double pendulum, energy conservation,
//! finite differences of the potential and of the CoM, and angular momentum about the ankle.

use nalgebra::DVector;
use stance::pendulum::grf::{cop, grf, joint_accelerations};
use stance::pendulum::impulse::velocity_jump;
use stance::pendulum::model::Dynamics;
use stance::pendulum::{Link, Model};

fn atlas() -> Model {
    Model::atlas3(9.81).unwrap()
}

/// A deterministic pseudo-random chain of n links.
fn chain(n: usize, seed: u64) -> Model {
    let mut x = seed;
    let mut r = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let links = (0..n)
        .map(|_| {
            let length = 0.2 + 0.6 * r();
            Link {
                mass: 1.0 + 20.0 * r(),
                inertia: 0.01 + 0.5 * r(),
                length,
                lc: length * (0.2 + 0.6 * r()),
            }
        })
        .collect();
    Model::new(links, 9.81).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn matches_the_sympy_lagrangian_fixture() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/pendulum/lagrangian.json"
    ))
    .unwrap();
    let fx: serde_json::Value = serde_json::from_str(&text).unwrap();
    let m = atlas();
    let v = |x: &serde_json::Value| {
        x.as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_f64().unwrap())
            .collect::<Vec<f64>>()
    };
    for st in fx["states"].as_array().unwrap() {
        let (th, thd, tau) = (v(&st["theta"]), v(&st["thetadot"]), v(&st["tau"]));
        let mm = m.mass_matrix(&th).unwrap();
        for i in 0..3 {
            let row = v(&st["M"][i]);
            for k in 0..3 {
                assert!(
                    close(mm[(i, k)], row[k], 1e-12),
                    "M[{i}][{k}] {} vs {}",
                    mm[(i, k)],
                    row[k]
                );
            }
        }
        let h = m.coriolis(&th, &thd).unwrap();
        let phi = m.gravity(&th).unwrap();
        for i in 0..3 {
            assert!(close(h[i], v(&st["H"])[i], 1e-12), "H[{i}]");
            assert!(close(phi[i], v(&st["Phi"])[i], 1e-12), "Phi[{i}]");
        }
        let c = m.com(&th).unwrap();
        assert!(close(c.x, v(&st["com"])[0], 1e-12) && close(c.y, v(&st["com"])[1], 1e-12));
        let qdd = joint_accelerations(&m, &th, &thd, &tau).unwrap();
        for i in 0..3 {
            assert!(close(qdd[i], v(&st["thetadd"])[i], 1e-10), "thetadd[{i}]");
        }
        let f = grf(&m, &th, &thd, &tau).unwrap();
        assert!(
            close(f.x, v(&st["grf"])[0], 1e-10) && close(f.y, v(&st["grf"])[1], 1e-10),
            "GRF {f:?}"
        );
    }
}

#[test]
fn l_matrix_is_the_conventions_one_and_alternates_for_n_links() {
    let l = atlas().l_matrix();
    let want = [[1.0, 0.0, 0.0], [1.0, -1.0, 0.0], [1.0, -1.0, 1.0]];
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(l[(i, j)], want[i][j]);
        }
    }
    let l5 = chain(5, 1).l_matrix();
    assert_eq!(
        l5.row(4).iter().copied().collect::<Vec<_>>(),
        vec![1.0, -1.0, 1.0, -1.0, 1.0]
    );
}

#[test]
fn double_pendulum_matches_the_textbook_acrobot() {
    // Spong's acrobot uses the relative angle q2 = phi2 - phi1 = -theta2.
    let (m1, i1, l1, c1) = (3.0, 0.2, 0.7, 0.3);
    let (m2, i2, l2, c2) = (2.0, 0.1, 0.5, 0.25);
    let m = Model::new(
        vec![
            Link {
                mass: m1,
                inertia: i1,
                length: l1,
                lc: c1,
            },
            Link {
                mass: m2,
                inertia: i2,
                length: l2,
                lc: c2,
            },
        ],
        9.81,
    )
    .unwrap();
    let th = [0.3, -0.8];
    let q2 = -th[1];
    let mm = m.mass_matrix(&th).unwrap();
    let m11 = i1 + i2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * q2.cos());
    let m12 = i2 + m2 * (c2 * c2 + l1 * c2 * q2.cos());
    let m22 = i2 + m2 * c2 * c2;
    assert!(
        close(mm[(0, 0)], m11, 1e-14)
            && close(mm[(0, 1)], -m12, 1e-14)
            && close(mm[(1, 1)], m22, 1e-14)
    );
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_for_any_chain() {
    for n in 1..=6 {
        let m = chain(n, n as u64);
        for k in 0..5 {
            let th: Vec<f64> = (0..n)
                .map(|i| ((i * 7 + k * 3) as f64).sin() * 1.5)
                .collect();
            let mm = m.mass_matrix(&th).unwrap();
            assert!((&mm - mm.transpose()).amax() <= 1e-12 * mm.amax());
            let eig = mm.symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "n = {n}: eigenvalues {eig}");
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential() {
    for n in [1, 3, 5] {
        let m = chain(n, 10 + n as u64);
        let th: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * i as f64).collect();
        let phi = m.gravity(&th).unwrap();
        let gj = m.gravity_jacobian(&th).unwrap();
        let h = 1e-6;
        for j in 0..n {
            let (mut a, mut b) = (th.clone(), th.clone());
            a[j] += h;
            b[j] -= h;
            let d = (m.potential_energy(&a).unwrap() - m.potential_energy(&b).unwrap()) / (2.0 * h);
            assert!(close(phi[j], d, 1e-8), "dV/dtheta_{j}: {} vs {d}", phi[j]);
            let dphi = (m.gravity(&a).unwrap() - m.gravity(&b).unwrap()) / (2.0 * h);
            for i in 0..n {
                assert!(close(gj[(i, j)], dphi[i], 1e-7), "dPhi_{i}/dtheta_{j}");
            }
        }
    }
}

#[test]
fn passive_rk4_conserves_energy() {
    // tau = 0 through the allocation-free path the simulator uses; 1 s at 0.1 ms.
    for n in [1, 3, 4] {
        let m = if n == 3 {
            atlas()
        } else {
            chain(n, 40 + n as u64)
        };
        let mut dy = Dynamics::new(n);
        let mut y: Vec<f64> = (0..n)
            .map(|i| 0.1 + 0.05 * i as f64)
            .chain((0..n).map(|i| 0.3 - 0.2 * i as f64))
            .collect();
        let energy = |y: &[f64]| {
            m.kinetic_energy(&y[..n], &y[n..]).unwrap() + m.potential_energy(&y[..n]).unwrap()
        };
        let e0 = energy(&y);
        let zero = vec![0.0; n];
        let mut f = |y: &[f64]| -> Vec<f64> {
            assert!(dy.eval(&m, &y[..n], &y[n..]));
            let mut qdd = vec![0.0; n];
            dy.accel(&m, &zero, &mut qdd);
            y[n..].iter().copied().chain(qdd).collect()
        };
        let dt = 1e-4;
        for _ in 0..10_000 {
            let k1 = f(&y);
            let k2 = f(&y
                .iter()
                .zip(&k1)
                .map(|(a, b)| a + 0.5 * dt * b)
                .collect::<Vec<_>>());
            let k3 = f(&y
                .iter()
                .zip(&k2)
                .map(|(a, b)| a + 0.5 * dt * b)
                .collect::<Vec<_>>());
            let k4 = f(&y
                .iter()
                .zip(&k3)
                .map(|(a, b)| a + dt * b)
                .collect::<Vec<_>>());
            for i in 0..2 * n {
                y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let scale = m.total_mass() * m.g() * m.mass_moments().iter().sum::<f64>() / m.total_mass();
        let drift = (energy(&y) - e0).abs() / scale;
        assert!(drift < 1e-6, "n = {n}: relative energy drift {drift:e}");
        // It did move: this is a fall, not a rest state.
        assert!(y[n..].iter().any(|v| v.abs() > 0.5));
    }
}

#[test]
fn fast_grf_form_matches_eq2_and_com_finite_differences() {
    let m = atlas();
    let (th, thd, tau) = ([0.4, 1.1, 1.3], [0.5, -1.2, 0.8], [-20.0, 40.0, 90.0]);
    let mut dy = Dynamics::new(3);
    assert!(dy.eval(&m, &th, &thd));
    let f = grf(&m, &th, &thd, &tau).unwrap();
    assert!(close(dy.fy(&tau), f.y, 1e-12), "{} vs {}", dy.fy(&tau), f.y);
    // m * d/dt (J(q) qdot) by central differences along (qdot, qdd).
    let qdd = joint_accelerations(&m, &th, &thd, &tau).unwrap();
    let h = 1e-6;
    let vel = |s: f64| {
        let q: Vec<f64> = (0..3).map(|i| th[i] + s * h * thd[i]).collect();
        let qd = DVector::from_iterator(3, (0..3).map(|i| thd[i] + s * h * qdd[i]));
        m.com_jacobian(&q).unwrap() * qd
    };
    let acc = (vel(1.0) - vel(-1.0)) / (2.0 * h);
    let mt = m.total_mass();
    assert!(
        close(f.x, mt * acc[0], 1e-7) && close(f.y, mt * (acc[1] + m.g()), 1e-7),
        "{f:?} vs {acc:?}"
    );
}

#[test]
fn at_rest_the_grf_is_the_weight_and_the_cop_is_under_the_com() {
    let m = atlas();
    let th = [0.3, 0.2, 0.3];
    let tau = m.gravity(&th).unwrap();
    let f = grf(&m, &th, &[0.0; 3], tau.as_slice()).unwrap();
    let w = m.total_mass() * m.g();
    assert!(f.x.abs() < 1e-9 && (f.y - w).abs() < 1e-9 * w, "{f:?}");
    let c = m.com(&th).unwrap();
    assert!(c.x > 0.05, "a forward-leaning test pose");
    assert!((cop(tau[0], f.y) - c.x).abs() < 1e-12);
}

#[test]
fn impulse_gives_the_angular_momentum_of_its_moment_about_the_ankle() {
    // The ankle's impulsive reaction has no moment about the ankle, so the chain's angular
    // momentum about it (z, counter-clockwise) after the push equals r_com x p = -y_com p.
    let m = atlas();
    let th = [0.3, 0.9, 0.8];
    let p = 7.5;
    let qd = velocity_jump(&m, &th, p).unwrap();
    let phid = m.absolute_angles(qd.as_slice()).unwrap();
    let h = 1e-7;
    let coms = |s: f64| {
        let q: Vec<f64> = (0..3).map(|i| th[i] + s * h * qd[i]).collect();
        m.link_coms(&q).unwrap()
    };
    let (cp, cm, c0) = (coms(1.0), coms(-1.0), m.link_coms(&th).unwrap());
    let mut lz = 0.0;
    for (i, link) in m.links().iter().enumerate() {
        let v = (cp[i] - cm[i]) / (2.0 * h);
        lz += link.mass * (c0[i].x * v.y - c0[i].y * v.x) - link.inertia * phid[i];
    }
    let want = -m.com(&th).unwrap().y * p;
    assert!(close(lz, want, 1e-7), "{lz} vs {want}");
}

#[test]
fn locked_model_keeps_com_static_torque_and_inertia() {
    let m = atlas();
    let th = [0.35, 1.25, 1.61];
    let (l, a) = m.locked(&th).unwrap();
    assert_eq!(l.n(), 1);
    let (c, cl) = (m.com(&th).unwrap(), l.com(&[a]).unwrap());
    assert!((c - cl).norm() < 1e-12);
    assert!((m.gravity(&th).unwrap()[0] - l.gravity(&[a]).unwrap()[0]).abs() < 1e-9);
    assert!(
        (l.mass_matrix(&[a]).unwrap()[(0, 0)] - m.inertia_about_ankle(&th).unwrap()).abs() < 1e-9
    );
}

#[test]
fn bad_links_and_lengths_are_errors() {
    assert!(Model::new(vec![], 9.81).is_err());
    assert!(
        Model::new(
            vec![Link {
                mass: -1.0,
                inertia: 0.1,
                length: 1.0,
                lc: 0.5
            }],
            9.81
        )
        .is_err()
    );
    let e = atlas().mass_matrix(&[0.1, 0.2]).unwrap_err().to_string();
    assert!(e.contains("expected 3") && e.contains("got 2"), "{e}");
    assert!(
        Model::from_name("atlas4", 9.81)
            .unwrap_err()
            .to_string()
            .contains("atlas3")
    );
}
