//! The 34-DOF humanoid of TMSR Table I: building its linear model (equilibrium, exact
//! linearisation of the KKT dynamics, null-space minimal realisation; target < 20 ms; central
//! differences beside it for comparison) and running MSR for all four Table-I tasks on it
//! (target < 50 ms), one core.
//!
//! Needs in Cargo.toml:
//! ```toml
//! [[bench]]
//! name = "humanoid"
//! harness = false
//! ```
//! Run with `cargo bench --bench humanoid`.

use criterion::{Criterion, criterion_group, criterion_main};
use stance::humanoid::{
    LinearizeMethod, LinearizeOptions, Robot, TaskSpec, linearize, minimal_realization, task_output,
};
use stance::lti::{MsrOptions, StateSpace, msr};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn robot() -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    let mut pose = BTreeMap::new();
    for s in ["l", "r"] {
        pose.insert(format!("{s}_hip_pitch"), -0.1);
        pose.insert(format!("{s}_knee_pitch"), 0.2);
        pose.insert(format!("{s}_ankle_pitch"), -0.1);
    }
    Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], &pose).expect("humanoid34")
}

fn tasks() -> Vec<(&'static str, TaskSpec)> {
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

fn bench(c: &mut Criterion) {
    // One core, as the targets say (and as `stance study` runs faer).
    faer::set_global_parallelism(faer::Par::Seq);
    let robot = robot();
    let opts = LinearizeOptions::default();
    let mut g = c.benchmark_group("humanoid34");
    g.measurement_time(Duration::from_secs(5)).sample_size(20);
    g.bench_function("linearize_and_minimal", |b| {
        b.iter(|| {
            let lin = linearize(black_box(&robot), &opts).expect("linearize");
            minimal_realization(&lin).expect("minimal")
        })
    });
    // The finite-difference path, for comparison with the exact default.
    let central = LinearizeOptions {
        method: LinearizeMethod::Central,
        ..Default::default()
    };
    g.bench_function("linearize_central_and_minimal", |b| {
        b.iter(|| {
            let lin = linearize(black_box(&robot), &central).expect("linearize");
            minimal_realization(&lin).expect("minimal")
        })
    });
    let lin = linearize(&robot, &opts).expect("linearize");
    let min = minimal_realization(&lin).expect("minimal");
    let tasks = tasks();
    let table1 = |opts: &MsrOptions| {
        tasks
            .iter()
            .map(|(name, spec)| {
                let out = task_output(&lin, name, spec).expect("task");
                let sys = StateSpace::new(min.a.clone(), min.b.clone(), min.output(&out.c))
                    .expect("system");
                msr(black_box(&sys), opts).expect("msr").r_min
            })
            .collect::<Vec<_>>()
    };
    let tol_1e9 = MsrOptions::default();
    g.bench_function("table1_four_tasks", |b| b.iter(|| table1(&tol_1e9)));
    // At pole_tol 1e-9 rounding cannot decide humanoid34's orders 14..26, so MSR scans on to
    // the first proven-stable order; at 1e-8 (the smallest that decides) it stops at 14.
    let tol_1e8 = MsrOptions {
        pole_tol: 1e-8,
        ..MsrOptions::default()
    };
    g.bench_function("table1_four_tasks_pole_tol_1e-8", |b| {
        b.iter(|| table1(&tol_1e8))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
