//! The 34-DOF humanoid of TMSR Table I: building its linear model (equilibrium, exact
//! linearisation of the KKT dynamics, null-space minimal realisation; target < 20 ms; central
//! differences beside it for comparison) and running MSR for all four Table-I tasks on it
//! (target < 50 ms), one core; the rounding check's reruns on one thread and on every core; and
//! what `studies/tmsr_table1.toml` runs per task (eleven criteria) through one `MsrSweep` and
//! as separate MSR runs. Then the nonlinear simulation of TMSR Sec. V: one simulated
//! second of standing under direct control (R4, target < 0.03 s) and under the QP (R1, target
//! < 0.1 s) with the settings of `studies/tmsr_sim.toml`, and one bare simulator step.
//!
//! Needs in Cargo.toml:
//! ```toml
//! [[bench]]
//! name = "humanoid"
//! harness = false
//! ```
//! Run with `cargo bench --bench humanoid`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DVector;
use stance::humanoid::closed_loop::{ControllerKind, Plant, RunSettings, run_experiment};
use stance::humanoid::control::ReducedModel;
use stance::humanoid::motions::MotionSpec;
use stance::humanoid::sim::{Integrator, Simulator};
use stance::humanoid::{
    LinearizeMethod, LinearizeOptions, linearize, minimal_realization, task_output,
};
use stance::linalg::to_na;
use stance::lti::{MsrOptions, MsrSweep, StateSpace, msr};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

#[path = "common/humanoid34.rs"]
mod humanoid34;
use humanoid34::{robot, tasks};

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
    // The four task systems, built once: the benches time MSR alone.
    let systems: Vec<StateSpace> = tasks
        .iter()
        .map(|(name, spec)| {
            let out = task_output(&lin, name, spec).expect("task");
            StateSpace::new(min.a.clone(), min.b.clone(), min.output(&out.c)).expect("system")
        })
        .collect();
    let table1 = |opts: &MsrOptions| {
        systems
            .iter()
            .map(|sys| msr(black_box(sys), opts).expect("msr").r_min)
            .collect::<Vec<_>>()
    };
    // The shipped settings, rounding check included; it reruns nothing here, since at 1e-9 no
    // task's answer is decided by its bounds.
    let tol_1e9 = MsrOptions::default();
    // MSR runs independent pieces (orders, reruns, the FBR beside the open-loop spectrum) side
    // by side on rayon's threads: one thread for the one-core targets, every core for the
    // `_all_cores` figures.
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    g.bench_function("table1_four_tasks", |b| {
        b.iter(|| one_thread.install(|| table1(&tol_1e9)))
    });
    g.bench_function("table1_four_tasks_all_cores", |b| {
        b.iter(|| table1(&tol_1e9))
    });
    // At pole_tol 1e-9 rounding cannot decide humanoid34's orders 14..26, so MSR scans on to
    // the first proven-stable order; at 1e-8 (the smallest that decides) it stops at 14.
    // Without the rounding check (as in the README's earlier entries), then with it: at 1e-8
    // every answer is decided by its bounds, so each task is rerun eight times.
    let tol_1e8 = MsrOptions {
        pole_tol: 1e-8,
        rounding_runs: 0,
        ..MsrOptions::default()
    };
    g.bench_function("table1_four_tasks_pole_tol_1e-8", |b| {
        b.iter(|| one_thread.install(|| table1(&tol_1e8)))
    });
    let tol_1e8_checked = MsrOptions {
        pole_tol: 1e-8,
        ..MsrOptions::default()
    };
    g.bench_function("table1_four_tasks_pole_tol_1e-8_rounding_check", |b| {
        b.iter(|| one_thread.install(|| table1(&tol_1e8_checked)))
    });
    g.bench_function(
        "table1_four_tasks_pole_tol_1e-8_rounding_check_all_cores",
        |b| b.iter(|| table1(&tol_1e8_checked)),
    );
    g.finish();
    // What `stance study studies/tmsr_table1.toml` computes per task: the main answer with
    // scan_all, then four stability margins and six pole tolerances, each with the rounding
    // check. Through one MsrSweep (as the study does), then as eleven separate MSR runs.
    let margins = [0.0, 1e-6, 1e-3, 1e-2];
    let tols = [1e-9, 3e-9, 1e-8, 3e-8, 1e-7, 1e-6];
    let criteria: Vec<(f64, f64, bool)> = std::iter::once((1e-9, 0.0, true))
        .chain(margins.iter().map(|&m| (1e-9, m, false)))
        .chain(tols.iter().map(|&t| (t, 0.0, false)))
        .collect();
    let mut g = c.benchmark_group("humanoid34_table1_study");
    g.measurement_time(Duration::from_secs(8)).sample_size(10);
    g.bench_function("eleven_criteria_one_sweep", |b| {
        b.iter(|| {
            one_thread.install(|| {
                for sys in &systems {
                    let sweep = MsrSweep::new(black_box(sys), &tol_1e9).expect("sweep");
                    for &(tol, margin, all) in &criteria {
                        black_box(sweep.run(tol, margin, all).map(|r| r.r_min).ok());
                    }
                }
            })
        })
    });
    g.bench_function("eleven_criteria_separate_msr_runs", |b| {
        b.iter(|| {
            one_thread.install(|| {
                for sys in &systems {
                    for &(tol, margin, all) in &criteria {
                        let opts = MsrOptions {
                            pole_tol: tol,
                            stability_margin: margin,
                            scan_all: all,
                            ..MsrOptions::default()
                        };
                        black_box(msr(black_box(sys), &opts).map(|r| r.r_min).ok());
                    }
                }
            })
        })
    });
    g.finish();

    let reduced = |name: &str| {
        let k = tasks.iter().position(|(n, _)| *n == name).expect("task");
        ReducedModel::from_msr(&msr(&systems[k], &tol_1e8).expect("msr"), &min.um)
    };
    let (whole, com) = (reduced("whole"), reduced("com"));
    let plant = Plant::new(&robot, &lin.tau0, &lin.fc0, &to_na(lin.jc.as_ref())).expect("plant");
    let toml_text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/tmsr_sim.toml"),
    )
    .expect("studies/tmsr_sim.toml");
    let file: toml::Value = toml::from_str(&toml_text).expect("tmsr_sim.toml");
    let mut run: RunSettings = file["run"].clone().try_into().expect("[run]");
    run.horizon = 1.0;
    run.settle = 0.0;
    run.log_dt = 5e-3;
    let mut g = c.benchmark_group("humanoid34_sim");
    g.measurement_time(Duration::from_secs(10)).sample_size(10);
    // The study file's integrator (implicit, 1 ms) and the explicit 0.1 ms reference that it
    // is checked against (`[integrator_check]`).
    let mut reference = run.clone();
    reference.sim.integrator = Integrator::Explicit;
    reference.sim.dt = 1e-4;
    for (label, run) in [("", &run), ("_explicit_0.1ms", &reference)] {
        let mut sim = Simulator::new(&robot, &run.sim).expect("simulator");
        let tau0: DVector<f64> = lin.tau0.clone();
        let (q0, v0) = (sim.q.clone(), sim.v.clone());
        // 100 steps from the same state each time: on tau0 alone the robot would fall over the
        // thousands of steps criterion takes.
        g.bench_function(format!("bare_100_steps{label}"), |b| {
            b.iter(|| {
                sim.set_state(q0.clone(), v0.clone()).expect("state");
                for _ in 0..100 {
                    sim.step(black_box(&tau0), &[]).expect("step");
                }
            })
        });
        for (name, model, controller) in [
            ("one_second_direct_r4", &whole, ControllerKind::Direct),
            ("one_second_qp_r1", &com, ControllerKind::Qp),
        ] {
            g.bench_function(format!("{name}{label}"), |b| {
                b.iter(|| {
                    let o = run_experiment(&plant, model, controller, &MotionSpec::Stand, run)
                        .expect("run");
                    assert!(o.success, "{name}{label}: the robot should stand");
                    o
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
