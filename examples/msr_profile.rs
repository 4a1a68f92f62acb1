//! Runs MSR repeatedly on the humanoid34 Table I tasks (pole_tol 1e-8) and on TALOS `whole`,
//! single-threaded, for a profiler (`perf record -g`) or plain wall-clock figures.
//!
//! `cargo run --release --example msr_profile -- [humanoid|humanoid9|talos|talos0] [reps]`
//! (`humanoid9`: the Table I tasks at the shipped pole_tol 1e-9, where MSR scans undecided
//! orders; `talos0`: TALOS without the rounding check, the algorithm alone). `eig` and `lyap` time the pieces most of MSR is made of on TALOS's LQR closed loop
//! (52 x 52, `Q = I`, `R = I`): the bounded eigenvalue solve and the Schur-based Lyapunov
//! solver. With `reps` 0 it prints the abscissa of every order MSR tried, to compare builds.

use faer::Mat;
use stance::humanoid::{LinearizeOptions, Robot, linearize, minimal_realization, task_output};
use stance::lti::{LyapSolver, MsrOptions, StateSpace, lqr, msr};
use std::path::Path;
use std::time::Instant;

#[path = "../benches/common/humanoid34.rs"]
mod humanoid34;

fn humanoid34() -> Vec<StateSpace> {
    let robot = humanoid34::robot();
    let lin = linearize(&robot, &LinearizeOptions::default()).expect("linearize");
    let min = minimal_realization(&lin).expect("minimal");
    humanoid34::tasks()
        .iter()
        .map(|(name, spec)| {
            let out = task_output(&lin, name, spec).expect("task");
            StateSpace::new(min.a.clone(), min.b.clone(), min.output(&out.c)).expect("system")
        })
        .collect()
}

fn talos() -> Vec<StateSpace> {
    let urdf = Path::new(".models/talos/talos_reduced.urdf");
    let feet = ["left_sole_link".to_string(), "right_sole_link".to_string()];
    let robot = Robot::from_urdf(urdf, &feet, &Default::default()).expect("TALOS loads");
    let lin = linearize(&robot, &LinearizeOptions::default()).expect("TALOS linearises");
    let min = minimal_realization(&lin).expect("minimal realisation");
    let c = min.um.transpose().to_owned();
    vec![StateSpace::new(min.a, min.b, c).expect("consistent shapes")]
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "humanoid".into());
    let reps: usize = args.next().map(|s| s.parse().unwrap()).unwrap_or(50);
    if which == "eig" || which == "lyap" {
        let s = &talos()[0];
        let (q, r) = (Mat::identity(s.n(), s.n()), Mat::identity(s.m(), s.m()));
        let k = lqr(s.a.as_ref(), s.b.as_ref(), q.as_ref(), r.as_ref())
            .expect("lqr")
            .k;
        let a = &s.a - &s.b * &k;
        let mut best = f64::INFINITY;
        for _ in 0..reps {
            let t = Instant::now();
            if which == "eig" {
                std::hint::black_box(stance::lti::eig_bounded(a.as_ref()).expect("eig"));
            } else {
                std::hint::black_box(LyapSolver::new(a.as_ref()).expect("lyap"));
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        eprintln!("{which}: fastest of {reps}: {:.3} ms", best * 1e3);
        return;
    }
    let (systems, opts) = match which.as_str() {
        "talos" => (talos(), MsrOptions::default()),
        "talos0" => (
            talos(),
            MsrOptions {
                rounding_runs: 0,
                ..Default::default()
            },
        ),
        "humanoid9" => (humanoid34(), MsrOptions::default()),
        _ => (
            humanoid34(),
            MsrOptions {
                pole_tol: 1e-8,
                ..Default::default()
            },
        ),
    };
    for s in &systems {
        let r = msr(s, &opts).expect("msr");
        eprintln!(
            "n = {}, m = {}, p = {}: r_min = {}, tried {}, decided {}",
            s.n(),
            s.m(),
            s.p(),
            r.r_min,
            r.abscissa.len(),
            r.decided
        );
        // `reps` 0: every tried order's abscissa in full, for comparing two builds.
        if reps == 0 {
            for (order, x) in &r.abscissa {
                eprintln!("  r = {order}: abscissa {x:e}");
            }
        }
    }
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            for s in &systems {
                std::hint::black_box(msr(s, &opts).expect("msr"));
            }
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let (best, median) = (
        times.first().copied().unwrap_or(f64::INFINITY),
        times.get(reps / 2).copied().unwrap_or(f64::INFINITY),
    );
    eprintln!(
        "{which}: fastest of {reps}: {:.2} ms (median {:.2} ms)",
        best * 1e3,
        median * 1e3
    );
}
