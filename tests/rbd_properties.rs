//! Properties of the rigid-body algorithms on the project's humanoid: each check could fail
//! independently of the others (symmetry, definiteness, closed-form gravity, finite differences
//! of kinematics, energy conservation).

use nalgebra::{DMatrix, DVector, Vector3};
use stance::rbd::spatial::log6;
use stance::rbd::{self, Data, Model, RootJoint};
use std::path::Path;

fn humanoid() -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    rbd::load_urdf(&path, RootJoint::FreeFlyer).expect("humanoid34.urdf loads")
}

/// Deterministic pseudo-random numbers in [-1, 1] (no rand dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vector(&mut self, n: usize, scale: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| scale * self.next())
    }
}

fn random_q(model: &Model, rng: &mut Lcg) -> DVector<f64> {
    let v = rng.vector(model.nv, 0.8);
    model.integrate(&model.neutral(), &v)
}

#[test]
fn humanoid_has_the_paper_layout() {
    let m = humanoid();
    assert_eq!(m.nv, 34);
    assert_eq!(m.nq, 35);
    assert_eq!(m.joints.len(), 29);
    assert!((m.mass() - 73.0).abs() < 1e-3, "mass {}", m.mass());
    for f in ["l_sole", "r_sole", "l_hand", "pelvis", "head"] {
        assert!(m.frame_id(f).is_some(), "frame {f}");
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(7);
    for _ in 0..5 {
        let q = random_q(&model, &mut rng);
        let m = rbd::crba(&model, &mut data, &q).clone();
        assert!((&m - m.transpose()).amax() < 1e-12);
        let eig = m.symmetric_eigenvalues();
        assert!(eig.min() > 1e-6, "min eigenvalue {}", eig.min());
        // The free-flyer block's linear part is the total mass.
        for k in 0..3 {
            assert!((m[(k, k)] - model.mass()).abs() < 1e-9);
        }
    }
}

#[test]
fn rnea_at_rest_is_gravity_from_the_com_jacobian() {
    // g(q) = -Jcom^T m_total g_vec: the generalised force of gravity on the whole mass.
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(11);
    let q = random_q(&model, &mut rng);
    let g = rbd::gravity(&model, &mut data, &q);
    let jc = rbd::com_jacobian(&model, &mut data, &q);
    let expected = -(jc.transpose() * model.gravity) * model.mass();
    assert!(
        (&g - &expected).amax() < 1e-10,
        "{}",
        (&g - &expected).amax()
    );
}

#[test]
fn rnea_equals_mass_matrix_times_acceleration_plus_bias() {
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(3);
    let q = random_q(&model, &mut rng);
    let v = rng.vector(model.nv, 1.5);
    let a = rng.vector(model.nv, 2.0);
    let tau = rbd::rnea(&model, &mut data, &q, &v, &a);
    let h = rbd::bias(&model, &mut data, &q, &v);
    let m = rbd::crba(&model, &mut data, &q).clone();
    let err = (&tau - (&m * &a + &h)).amax();
    assert!(err < 1e-10, "{err}");
    // The simulator's shortcut: CRBA on the placements the bias pass left is the same matrix.
    let _ = rbd::bias(&model, &mut data, &q, &v);
    assert_eq!(rbd::crba_at_placements(&model, &mut data), &m);
    // And forward dynamics inverts it.
    let a2 = rbd::forward_dynamics(&model, &mut data, &q, &v, &tau).unwrap();
    assert!((&a2 - &a).amax() < 1e-9);
}

#[test]
fn frame_jacobian_matches_finite_differences_of_placements() {
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(5);
    let q = random_q(&model, &mut rng);
    for name in ["l_sole", "r_hand", "head"] {
        let f = model.frame_id(name).unwrap();
        rbd::forward_kinematics(&model, &mut data, &q);
        let o_m_f = rbd::frame_placement(&model, &data, f);
        let mut j = DMatrix::zeros(6, model.nv);
        rbd::frame_jacobian(&model, &data, f, &mut j);
        let h = 1e-6;
        for k in 0..model.nv {
            let mut dv = DVector::zeros(model.nv);
            dv[k] = h;
            let mut place = |v: &DVector<f64>| {
                rbd::forward_kinematics(&model, &mut data, &model.integrate(&q, v));
                log6(
                    &o_m_f
                        .inverse()
                        .compose(&rbd::frame_placement(&model, &data, f)),
                )
                .to_vector()
            };
            let fd = (place(&dv) - place(&-&dv)) / (2.0 * h);
            let err = (fd - j.column(k)).amax();
            assert!(
                err < 1e-7,
                "{name} column {k}: {err} fd {} j {}",
                fd.transpose(),
                j.column(k).transpose()
            );
        }
    }
}

#[test]
fn jdot_qdot_matches_finite_differences_of_the_jacobian() {
    // d/dt (J v) at zero joint acceleration, along the flow q(t) = q (+) t v.
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(9);
    let q = random_q(&model, &mut rng);
    let v = rng.vector(model.nv, 1.0);
    let f = model.frame_id("r_sole").unwrap();
    let drift = rbd::frame_drift(&model, &mut data, &q, &v, f)
        .spatial
        .to_vector();
    let h = 1e-6;
    let mut jv = |t: f64| {
        rbd::forward_kinematics(&model, &mut data, &model.integrate(&q, &(&v * t)));
        let mut j = DMatrix::zeros(6, model.nv);
        rbd::frame_jacobian(&model, &data, f, &mut j);
        // On the flow q (+) t v the free-flyer velocity is constant in its own frame, so the
        // generalised velocity stays `v`.
        j * &v
    };
    let fd = (jv(h) - jv(-h)) / (2.0 * h);
    let err = (fd - drift).amax();
    assert!(err < 1e-6, "{err}");
}

#[test]
fn com_jacobian_matches_finite_differences() {
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(13);
    let q = random_q(&model, &mut rng);
    let jc = rbd::com_jacobian(&model, &mut data, &q);
    let h = 1e-6;
    for k in 0..model.nv {
        let mut dv = DVector::zeros(model.nv);
        dv[k] = h;
        let cp = rbd::center_of_mass(&model, &mut data, &model.integrate(&q, &dv));
        let cm = rbd::center_of_mass(&model, &mut data, &model.integrate(&q, &-&dv));
        let fd: Vector3<f64> = (cp - cm) / (2.0 * h);
        assert!((fd - jc.column(k)).amax() < 1e-8, "column {k}");
    }
}

#[test]
fn unactuated_flight_conserves_energy() {
    // RK4 on (q, v) with q advanced on the manifold coordinates; 1 s at 1 ms.
    let model = humanoid();
    let mut data = Data::new(&model);
    let mut rng = Lcg(17);
    let mut q = random_q(&model, &mut rng);
    let mut v = rng.vector(model.nv, 1.0);
    let tau = DVector::zeros(model.nv);
    let energy = |data: &mut Data, q: &DVector<f64>, v: &DVector<f64>| {
        rbd::kinetic_energy(&model, data, q, v) + rbd::potential_energy(&model, data, q)
    };
    let e0 = energy(&mut data, &q, &v);
    let mut ke_max: f64 = 0.0;
    let mut drift: f64 = 0.0;
    let dt = 1e-3;
    for _ in 0..1000 {
        let mut deriv = |q: &DVector<f64>, v: &DVector<f64>| {
            let a = rbd::forward_dynamics(&model, &mut data, q, v, &tau).unwrap();
            (model.q_dot(q, v), a)
        };
        let (k1q, k1v) = deriv(&q, &v);
        let (k2q, k2v) = deriv(&(&q + &k1q * (dt / 2.0)), &(&v + &k1v * (dt / 2.0)));
        let (k3q, k3v) = deriv(&(&q + &k2q * (dt / 2.0)), &(&v + &k2v * (dt / 2.0)));
        let (k4q, k4v) = deriv(&(&q + &k3q * dt), &(&v + &k3v * dt));
        q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
        v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        model.normalize(&mut q);
        let e = energy(&mut data, &q, &v);
        ke_max = ke_max.max(rbd::kinetic_energy(&model, &mut data, &q, &v));
        drift = drift.max((e - e0).abs());
    }
    // Relative to the largest kinetic energy: the energy actually exchanged in the flight.
    let rel = drift / ke_max;
    assert!(
        rel < 1e-6,
        "relative energy drift {rel:e} (KE max {ke_max})"
    );
}
