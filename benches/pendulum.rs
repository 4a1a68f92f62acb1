//! One bisected impulse bound, one full robust-pose cost evaluation (LQR design + both
//! bisections), on the Atlas three-link model at the least-effort pose for y_com = 0.76 m; and
//! the robust search's two stages at that height (the shared family grid, one local search).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use stance::pendulum::robust::{family_grid, robust_pose};
use stance::pendulum::{Controller, Model, Settings, Strategy, bound, bounds_of};

const POSE: [f64; 3] = [0.35461729079783477, 1.2473321266723278, 1.6095778289890204];

fn benches(c: &mut Criterion) {
    let m = Model::atlas3(9.81).unwrap();
    let s = Settings::default();
    let mut g = c.benchmark_group("pendulum");
    g.sample_size(20);
    for st in Strategy::ALL {
        let ctrl = Controller::design(&m, &POSE, st, &s).unwrap();
        g.bench_function(format!("bound_plus_{st}"), |b| {
            b.iter(|| bound(&m, black_box(&ctrl), &s, 1.0).unwrap())
        });
    }
    // Single-threaded pool: the cost of one evaluation on one core.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("pose_cost_atr", |b| {
        b.iter(|| {
            pool.install(|| {
                let ctrl = Controller::design(&m, black_box(&POSE), Strategy::Atr, &s).unwrap();
                bounds_of(&m, &ctrl, &s).unwrap().asymmetry_cost()
            })
        })
    });
    g.finish();
    let mut g = c.benchmark_group("pendulum_robust");
    g.sample_size(10);
    let ps = &s.pose;
    let grid = pool.install(|| {
        family_grid(&m, 0.76, &Strategy::ALL, &s, ps.robust_grid, ps.grid_p_tol).unwrap()
    });
    g.bench_function("family_grid_three_strategies", |b| {
        b.iter(|| {
            pool.install(|| {
                family_grid(
                    &m,
                    black_box(0.76),
                    &Strategy::ALL,
                    &s,
                    ps.robust_grid,
                    ps.grid_p_tol,
                )
                .unwrap()
                .cells
                .len()
            })
        })
    });
    g.bench_function("robust_search_atr", |b| {
        b.iter(|| {
            pool.install(|| {
                robust_pose(&m, 0.76, Strategy::Atr, &s, black_box(&grid), &[])
                    .unwrap()
                    .score
            })
        })
    });
    g.finish();
}

criterion_group!(pendulum, benches);
criterion_main!(pendulum);
