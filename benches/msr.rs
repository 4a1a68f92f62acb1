//! MSR (TMSR Algorithm 3) on random systems with C = I: n = 25, 46 (the humanoid's minimal
//! order, 29 inputs), 50, 100, 200, single-threaded faer. Targets: n = 46 < 20 ms, n = 200 < 2 s.
//! Also TMSR on TALOS (`talos_whole_n52_m32`: minimal system at the zero pose, task `whole`,
//! the system of `examples/talos_system.rs` and `tools/msr_scipy.py`) when `make models` has
//! installed its URDF; the matrices are built here rather than committed.
//!
//! MSR runs without its rounding check (`rounding_runs = 0`): the algorithm itself, as scipy
//! runs it and as the earlier entries of the README's Speed section measured it. One bench,
//! `talos_whole_n52_m32_rounding_check`, adds the default check (eight reruns).
//!
//! Needs in Cargo.toml:
//! ```toml
//! [[bench]]
//! name = "msr"
//! harness = false
//! ```
//! Run with `cargo bench --bench msr`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use stance::humanoid::{LinearizeOptions, Robot, linearize, minimal_realization};
use stance::linalg::Mat;
use stance::lti::{MsrOptions, StateSpace, msr};
use std::hint::black_box;
use std::time::Duration;

#[path = "../tests/common/rng.rs"]
mod rng;
use rng::Rng;

/// Random A with spectrum in the unit disc (about half of it unstable), B with m columns.
fn system(n: usize, m: usize, seed: u64) -> StateSpace {
    let mut rng = Rng(seed);
    let s = 1.0 / (n as f64).sqrt();
    let a = Mat::from_fn(n, n, |_, _| s * rng.normal());
    let b = Mat::from_fn(n, m, |_, _| rng.normal());
    StateSpace::new(a, b, Mat::identity(n, n)).expect("consistent shapes")
}

/// Humanoid-like `qdd = -G q + F u` with the paper's pole structure for 22 net DOF: 14
/// negative-stiffness directions (14 unstable + 14 stable poles) and 8 unstiffened ones
/// (16 marginal poles in double-zero Jordan blocks), 22 inputs, C = I (44 states).
fn humanoid_like(seed: u64) -> StateSpace {
    let mut rng = Rng(seed);
    let (neg, zero, m) = (14, 8, 22);
    let d = neg + zero;
    let g = Mat::from_fn(d, d, |i, j| {
        if i != j {
            0.0
        } else if i < neg {
            -(1.0 + 20.0 * rng.uniform())
        } else {
            0.0
        }
    });
    let v = Mat::from_fn(d, d, |_, _| rng.normal()).qr().compute_Q();
    let g = &v * &g * v.transpose();
    let n = 2 * d;
    let a = Mat::from_fn(n, n, |i, j| {
        if i < d {
            if j == d + i { 1.0 } else { 0.0 }
        } else if j < d {
            -g[(i - d, j)]
        } else {
            0.0
        }
    });
    let f = Mat::from_fn(d, m, |_, _| rng.normal());
    let b = Mat::from_fn(n, m, |i, j| if i < d { 0.0 } else { f[(i - d, j)] });
    StateSpace::new(a, b, Mat::identity(n, n)).expect("consistent shapes")
}

/// TALOS standing on both soles at the zero pose, all 2 nv full states as outputs mapped to
/// the minimal states (`C = Um^T`); None when the URDF is not installed.
fn talos_whole() -> Option<StateSpace> {
    let urdf = std::path::Path::new(".models/talos/talos_reduced.urdf");
    if !urdf.exists() {
        eprintln!(
            "{} not installed (make models): TALOS bench skipped",
            urdf.display()
        );
        return None;
    }
    let feet = ["left_sole_link".to_string(), "right_sole_link".to_string()];
    let robot = Robot::from_urdf(urdf, &feet, &Default::default()).expect("TALOS loads");
    let lin = linearize(&robot, &LinearizeOptions::default()).expect("TALOS linearises");
    let min = minimal_realization(&lin).expect("minimal realisation");
    let c = min.um.transpose().to_owned();
    Some(StateSpace::new(min.a, min.b, c).expect("consistent shapes"))
}

/// The default settings without the rounding check.
fn algorithm_only() -> MsrOptions {
    MsrOptions {
        rounding_runs: 0,
        ..MsrOptions::default()
    }
}

fn bench_msr(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    // MSR runs independent pieces side by side on rayon's threads; one thread for the one-core
    // figures, every core for the `_all_cores` ones.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    let mut group = c.benchmark_group("msr");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for &(n, m) in &[(25, 16), (46, 29), (50, 32), (100, 63), (200, 126)] {
        let sys = system(n, m, 42 + n as u64);
        let opts = algorithm_only();
        let res = msr(&sys, &opts).expect("random systems are stabilisable");
        eprintln!(
            "n = {n}, m = {m}: {} unstable open-loop poles, r_min = {}, {} orders tried",
            res.open_loop.unstable,
            res.r_min,
            res.abscissa.len()
        );
        group.bench_with_input(
            BenchmarkId::new(format!("n{n}_m{m}"), n),
            &sys,
            |bch, sys| {
                bch.iter(|| one.install(|| msr(black_box(sys), &opts).expect("stabilisable")))
            },
        );
    }
    let sys = humanoid_like(7);
    let opts = algorithm_only();
    let res = msr(&sys, &opts).expect("stabilisable");
    eprintln!(
        "humanoid-like n = 44: open loop {:?}, r_min = {}, {} orders tried",
        res.open_loop,
        res.r_min,
        res.abscissa.len()
    );
    group.bench_function("humanoid_like_n44_m22", |bch| {
        bch.iter(|| one.install(|| msr(black_box(&sys), &opts).expect("stabilisable")))
    });
    // TMSR: the same system with a 6-row task output (like the CoM task): many orders tried.
    let mut rng = Rng(99);
    let c_task = Mat::from_fn(6, 44, |_, _| rng.normal());
    let task = sys.with_output(c_task).expect("44 columns");
    let res = msr(&task, &opts).expect("stabilisable");
    eprintln!(
        "humanoid-like n = 44, 6 task outputs: r_min = {}, {} orders tried",
        res.r_min,
        res.abscissa.len()
    );
    group.bench_function("tmsr_humanoid_like_n44_p6", |bch| {
        bch.iter(|| one.install(|| msr(black_box(&task), &opts).expect("stabilisable")))
    });
    if let Some(talos) = talos_whole() {
        let res = msr(&talos, &opts).expect("TALOS is stabilisable");
        eprintln!(
            "TALOS n = {}, m = {}, p = {}: open loop {:?}, r_min = {}",
            talos.n(),
            talos.m(),
            talos.p(),
            res.open_loop,
            res.r_min
        );
        let name = format!("talos_whole_n{}_m{}", talos.n(), talos.m());
        group.bench_function(&name, |bch| {
            bch.iter(|| one.install(|| msr(black_box(&talos), &opts).expect("stabilisable")))
        });
        group.bench_function(format!("{name}_all_cores"), |bch| {
            bch.iter(|| msr(black_box(&talos), &opts).expect("stabilisable"))
        });
        let checked = MsrOptions::default();
        group.bench_function(format!("{name}_rounding_check"), |bch| {
            bch.iter(|| one.install(|| msr(black_box(&talos), &checked).expect("stabilisable")))
        });
        group.bench_function(format!("{name}_rounding_check_all_cores"), |bch| {
            bch.iter(|| msr(black_box(&talos), &checked).expect("stabilisable"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_msr);
criterion_main!(benches);
