//! Our rigid-body algorithms against pinocchio on the project's humanoid and on TALOS (fixtures
//! written by `tests/fixtures/rbd/make_fixtures.py`; rerun it after changing a URDF). Pinocchio
//! orders the joints of the tree differently, so everything is mapped by joint name.

use nalgebra::{DMatrix, DVector, Vector3};
use serde::Deserialize;
use stance::rbd::{self, Data, RootJoint};
use std::io::Write;
use std::path::Path;

#[derive(Deserialize)]
struct JointRef {
    name: String,
    idx_q: usize,
    idx_v: usize,
    nv: usize,
}

#[derive(Deserialize)]
struct Fixture {
    joints: Vec<JointRef>,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    #[serde(rename = "M")]
    m: Vec<Vec<f64>>,
    g: Vec<f64>,
    h: Vec<f64>,
    tau: Vec<f64>,
    frame: String,
    #[serde(rename = "J_local")]
    j_local: Vec<Vec<f64>>,
    drift_local: Vec<f64>,
    classical_drift_local: Vec<f64>,
    frame_translation: Vec<f64>,
    com: Vec<f64>,
    #[serde(rename = "Jcom")]
    jcom: Vec<Vec<f64>>,
    mass: f64,
}

fn matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn humanoid34_matches_pinocchio() {
    check(
        "humanoid34_pinocchio.json",
        "studies/models/humanoid34.urdf",
    );
}

/// TALOS has rotated joint and inertial origins and mimic tags; its URDF is installed by
/// `make models` (not committed), so the check is skipped without it.
#[test]
fn talos_matches_pinocchio() {
    let urdf = ".models/talos/talos_reduced.urdf";
    if !Path::new(env!("CARGO_MANIFEST_DIR")).join(urdf).exists() {
        // The raw stderr handle: libtest would swallow an `eprintln!` of a passing test.
        let _ = writeln!(
            std::io::stderr(),
            "\n*** SKIPPED talos_matches_pinocchio: {urdf} not installed (make models) ***"
        );
        return;
    }
    check("talos_pinocchio.json", urdf);
}

fn check(fixture: &str, urdf: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("tests/fixtures/rbd").join(fixture))
        .expect("fixture present");
    let fx: Fixture = serde_json::from_str(&text).expect("fixture parses");
    let model = rbd::load_urdf(&root.join(urdf), RootJoint::FreeFlyer).unwrap();
    assert_eq!(model.nv, fx.v.len());
    assert!((model.mass() - fx.mass).abs() < 1e-9);

    // perm_v[ours] = theirs, for velocity indices; q mapped joint by joint.
    let mut perm_v = vec![usize::MAX; model.nv];
    let mut q = DVector::zeros(model.nq);
    for jr in &fx.joints {
        let id = model
            .joint_id(&jr.name)
            .unwrap_or_else(|| panic!("joint {}", jr.name));
        let j = &model.joints[id];
        assert_eq!(j.nv(), jr.nv);
        for k in 0..j.nv() {
            perm_v[j.idx_v + k] = jr.idx_v + k;
        }
        for k in 0..j.nq() {
            q[j.idx_q + k] = fx.q[jr.idx_q + k];
        }
    }
    let to_ours = |x: &[f64]| DVector::from_fn(model.nv, |i, _| x[perm_v[i]]);
    let cols_to_ours =
        |m: &DMatrix<f64>| DMatrix::from_fn(m.nrows(), model.nv, |i, j| m[(i, perm_v[j])]);
    let v = to_ours(&fx.v);
    let a = to_ours(&fx.a);
    let mut data = Data::new(&model);

    let m_ref = matrix(&fx.m);
    let m = rbd::crba(&model, &mut data, &q).clone();
    let m_ref = DMatrix::from_fn(model.nv, model.nv, |i, j| m_ref[(perm_v[i], perm_v[j])]);
    assert!((&m - &m_ref).amax() < 1e-10, "M: {}", (&m - &m_ref).amax());

    let g = rbd::gravity(&model, &mut data, &q);
    assert!((&g - to_ours(&fx.g)).amax() < 1e-9, "g");
    let h = rbd::bias(&model, &mut data, &q, &v);
    assert!((&h - to_ours(&fx.h)).amax() < 1e-9, "h");
    let tau = rbd::rnea(&model, &mut data, &q, &v, &a);
    assert!((&tau - to_ours(&fx.tau)).amax() < 1e-9, "rnea");

    let f = model.frame_id(&fx.frame).unwrap();
    rbd::forward_kinematics(&model, &mut data, &q);
    let place = rbd::frame_placement(&model, &data, f);
    let t_ref = Vector3::from_column_slice(&fx.frame_translation);
    assert!(
        (place.translation - t_ref).amax() < 1e-12,
        "frame placement"
    );
    let mut j = DMatrix::zeros(6, model.nv);
    rbd::frame_jacobian(&model, &data, f, &mut j);
    let j_ref = cols_to_ours(&matrix(&fx.j_local));
    assert!((&j - &j_ref).amax() < 1e-12, "J: {}", (&j - &j_ref).amax());
    let drifts = rbd::frame_drift(&model, &mut data, &q, &v, f);
    let drift = drifts.spatial.to_vector();
    let d_ref = DVector::from_column_slice(&fx.drift_local);
    assert!(
        (DVector::from_column_slice(drift.as_slice()) - d_ref).amax() < 1e-10,
        "Jdot v"
    );

    let classical = drifts.classical;
    let c_ref = DVector::from_column_slice(&fx.classical_drift_local);
    let c_ours = DVector::from_column_slice(classical.to_vector().as_slice());
    assert!((c_ours - c_ref).amax() < 1e-10, "classical Jdot v");

    let com = rbd::center_of_mass(&model, &mut data, &q);
    assert!(
        (com - Vector3::from_column_slice(&fx.com)).amax() < 1e-12,
        "com"
    );
    let jcom = rbd::com_jacobian(&model, &mut data, &q);
    let jcom_ref = cols_to_ours(&matrix(&fx.jcom));
    assert!((&jcom - &jcom_ref).amax() < 1e-12, "Jcom");
}
