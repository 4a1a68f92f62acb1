//! URDF loading: fixed-joint merging, inertial origins, and the errors a bad file must give.

use nalgebra::DVector;
use stance::rbd::{self, Data, RootJoint, load_urdf_str};

fn link(name: &str, mass: f64, xyz: &str, rpy: &str, diag: [f64; 3]) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>
        <inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial></link>"#,
        diag[0], diag[1], diag[2]
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, xyz: &str, axis: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
        <origin xyz="{xyz}" rpy="0.1 -0.2 0.3"/><axis xyz="{axis}"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn robot(body: &str) -> String {
    format!(r#"<robot name="t">{body}</robot>"#)
}

fn err_of(text: &str) -> String {
    load_urdf_str(text, "bad.urdf", RootJoint::FreeFlyer)
        .expect_err("must fail")
        .to_string()
}

#[test]
fn a_fixed_joint_merges_into_the_same_dynamics_as_one_body() {
    // Two links welded by a fixed joint, the second with a rotated inertial frame, versus the
    // same arm built from one link carrying the combined inertia (computed by hand below).
    let split = robot(&format!(
        "{}{}{}{}{}",
        link("base", 2.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1]),
        link("arm", 1.0, "0 0 -0.2", "0 0 0", [0.02, 0.02, 0.001]),
        link(
            "tip",
            0.5,
            "0.1 0 0",
            "0 1.5707963267948966 0",
            [0.003, 0.001, 0.002]
        ),
        joint("shoulder", "revolute", "base", "arm", "0 0.2 0", "0 1 0"),
        r#"<joint name="weld" type="fixed"><parent link="arm"/><child link="tip"/>
           <origin xyz="0 0 -0.4"/></joint>"#,
    ));
    // tip: com at (0.1, 0, -0.4) in arm frame; rpy pitch 90 deg swaps x and z moments.
    // Combined: m = 1.5, c = (1.0*(0,0,-0.2) + 0.5*(0.1,0,-0.4))/1.5.
    let c = [0.05 / 1.5, 0.0, -0.4 / 1.5];
    let d1 = [0.0 - c[0], 0.0, -0.2 - c[2]];
    let d2 = [0.1 - c[0], 0.0, -0.4 - c[2]];
    let pa = |d: [f64; 3], m: f64| {
        [
            m * (d[1] * d[1] + d[2] * d[2]),
            m * (d[0] * d[0] + d[2] * d[2]),
            m * (d[0] * d[0] + d[1] * d[1]),
            -m * d[0] * d[2],
        ]
    };
    let (p1, p2) = (pa(d1, 1.0), pa(d2, 0.5));
    let ixx = 0.02 + 0.002 + p1[0] + p2[0];
    let iyy = 0.02 + 0.001 + p1[1] + p2[1];
    let izz = 0.001 + 0.003 + p1[2] + p2[2];
    let ixz = p1[3] + p2[3];
    let merged = robot(&format!(
        r#"{}<link name="arm"><inertial><origin xyz="{} 0 {}"/><mass value="1.5"/>
        <inertia ixx="{ixx}" ixy="0" ixz="{ixz}" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
        </link>{}"#,
        link("base", 2.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1]),
        c[0],
        c[2],
        joint("shoulder", "revolute", "base", "arm", "0 0.2 0", "0 1 0"),
    ));
    let a = load_urdf_str(&split, "split", RootJoint::FreeFlyer).unwrap();
    let b = load_urdf_str(&merged, "merged", RootJoint::FreeFlyer).unwrap();
    assert_eq!(a.nv, 7);
    assert!(a.frame_id("tip").is_some(), "merged links keep their frame");
    let mut q = a.integrate(
        &a.neutral(),
        &DVector::from_fn(7, |i, _| 0.1 * i as f64 - 0.2),
    );
    q[7] = 0.7;
    let (mut da, mut db) = (Data::new(&a), Data::new(&b));
    let ma = rbd::crba(&a, &mut da, &q).clone();
    let mb = rbd::crba(&b, &mut db, &q).clone();
    assert!((&ma - &mb).amax() < 1e-12, "{}", (&ma - &mb).amax());
    let ga = rbd::gravity(&a, &mut da, &q);
    let gb = rbd::gravity(&b, &mut db, &q);
    assert!((ga - gb).amax() < 1e-12);
}

#[test]
fn fixed_root_has_no_free_flyer() {
    let text = robot(&format!(
        "{}{}{}",
        link("base", 2.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1]),
        link("arm", 1.0, "0 0 -0.2", "0 0 0", [0.02, 0.02, 0.001]),
        r#"<joint name="shoulder" type="continuous"><parent link="base"/><child link="arm"/>
           <axis xyz="0 1 0"/></joint>"#,
    ));
    let m = load_urdf_str(&text, "t", RootJoint::Fixed).unwrap();
    assert_eq!((m.nq, m.nv), (1, 1));
    // A pendulum hanging straight down: no gravity torque; at 90 deg it is m g l.
    let mut d = Data::new(&m);
    let g = rbd::gravity(
        &m,
        &mut d,
        &DVector::from_element(1, std::f64::consts::FRAC_PI_2),
    );
    assert!((g[0].abs() - 1.0 * 9.81 * 0.2).abs() < 1e-12);
}

#[test]
fn world_link_with_a_floating_joint_becomes_the_free_flyer() {
    let text = robot(&format!(
        r#"<link name="world"/>{}{}<joint name="float" type="floating"><parent link="world"/>
        <child link="base"/></joint>{}"#,
        link("base", 2.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1]),
        link("arm", 1.0, "0 0 -0.2", "0 0 0", [0.02, 0.02, 0.001]),
        joint("shoulder", "revolute", "base", "arm", "0 0 0", "0 1 0"),
    ));
    let m = load_urdf_str(&text, "t", RootJoint::FreeFlyer).unwrap();
    assert_eq!(m.nv, 7);
    assert_eq!(m.joints[0].name, "float");
    assert_eq!(m.frames[0].parent_joint, None);
}

#[test]
fn bad_files_give_errors_naming_file_and_element() {
    let base = link("base", 1.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1]);
    let arm = link("arm", 1.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1]);
    let e = err_of(&robot(&format!(
        "{base}{arm}{}",
        joint("j", "revolute", "nobody", "arm", "0 0 0", "0 1 0")
    )));
    assert!(
        e.contains("bad.urdf") && e.contains("unknown parent link 'nobody'"),
        "{e}"
    );

    let e = err_of(&robot(&format!(
        "{base}{arm}{}{}",
        joint("j1", "revolute", "base", "arm", "0 0 0", "0 1 0"),
        joint("j2", "revolute", "arm", "base", "0 0 0", "0 1 0")
    )));
    assert!(e.contains("loop"), "{e}");

    let e = err_of(&robot(&format!(
        "{base}{arm}{}",
        link("stray", 1.0, "0 0 0", "0 0 0", [0.1, 0.1, 0.1])
    )));
    assert!(e.contains("root links") && e.contains("stray"), "{e}");

    let e = err_of(&robot(&link(
        "base",
        -1.0,
        "0 0 0",
        "0 0 0",
        [0.1, 0.1, 0.1],
    )));
    assert!(
        e.contains("<link name=\"base\">") && e.contains("mass"),
        "{e}"
    );

    let e = err_of(&robot(&link(
        "base",
        1.0,
        "0 0 0",
        "0 0 0",
        [0.1, -0.1, 0.1],
    )));
    assert!(e.contains("not a physical inertia"), "{e}");
    let e = err_of(&robot(&link(
        "base",
        1.0,
        "0 0 0",
        "0 0 0",
        [0.1, 0.1, 0.5],
    )));
    assert!(e.contains("not a physical inertia"), "{e}");

    let e = err_of(&robot(&format!(
        "{base}{arm}{}",
        joint("j", "revolute", "base", "arm", "0 0 0", "0 0 0")
    )));
    assert!(
        e.contains("<joint name=\"j\">") && e.contains("axis"),
        "{e}"
    );

    let e = err_of("<robot name='x'><link name='a'>");
    assert!(e.contains("bad.urdf"), "{e}");
}
