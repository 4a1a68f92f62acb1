//! The humanoid34 robot of TMSR Table I in its bent-knee standing pose, and the four Table I
//! tasks: shared by `benches/humanoid.rs` and `examples/msr_profile.rs` (each includes it with
//! `#[path]`).

use stance::humanoid::{Robot, TaskSpec};
use std::collections::BTreeMap;
use std::path::Path;

pub fn robot() -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    let mut pose = BTreeMap::new();
    for s in ["l", "r"] {
        pose.insert(format!("{s}_hip_pitch"), -0.1);
        pose.insert(format!("{s}_knee_pitch"), 0.2);
        pose.insert(format!("{s}_ankle_pitch"), -0.1);
    }
    Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], &pose).expect("humanoid34")
}

pub fn tasks() -> Vec<(&'static str, TaskSpec)> {
    let legs: Vec<String> = ["*hip*", "*knee*", "*ankle*"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    vec![
        (
            "com",
            TaskSpec {
                com: true,
                ..Default::default()
            },
        ),
        (
            "lower",
            TaskSpec {
                com: true,
                joints: legs.clone(),
                ..Default::default()
            },
        ),
        (
            "upper",
            TaskSpec {
                com: true,
                joints: vec!["*".into()],
                exclude: legs,
                ..Default::default()
            },
        ),
        (
            "whole",
            TaskSpec {
                all_states: true,
                ..Default::default()
            },
        ),
    ]
}
