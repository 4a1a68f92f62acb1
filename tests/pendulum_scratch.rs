//! Manual runner for timing the ATR/UTR studies in release:
//! `STUDIES=atr_poses,atr_locked cargo test --release --test pendulum_scratch -- --ignored --nocapture`
//! (QUICK=1 for the quick profile, FRESH=1 to ignore the cache, OUT=dir for the output folder).

#[test]
#[ignore = "manual timing run of the full ATR/UTR studies"]
fn run_atr_studies() {
    let quick = std::env::var("QUICK").is_ok();
    let names =
        std::env::var("STUDIES").unwrap_or_else(|_| "atr_poses,atr_response,atr_locked".into());
    let files: Vec<std::path::PathBuf> = names
        .split(',')
        .map(|n| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("studies")
                .join(format!("{n}.toml"))
        })
        .collect();
    let out = std::env::var("OUT").unwrap_or_else(|_| "/tmp/pend_out".into());
    let opts = stance::study::RunOptions {
        out: out.into(),
        quick,
        jobs: Some(2),
        fresh: std::env::var("FRESH").is_ok(),
        progress: false,
    };
    let t = std::time::Instant::now();
    for o in stance::study::run_files(&files, &opts).unwrap() {
        println!("{} {:.1}s {:?}", o.name, o.seconds, o.error);
    }
    println!("total {:?}", t.elapsed());
}

#[test]
#[ignore = "manual probe of the robust pose search"]
fn probe_robust() {
    use stance::pendulum::*;
    let s = Settings::default();
    let m = Model::atlas3(9.81).unwrap();
    for y in [0.58, 0.61, 0.67, 0.76, 0.9] {
        for st in Strategy::ALL {
            let t = std::time::Instant::now();
            let r = pose::robust_pose(&m, y, st, &s).unwrap();
            println!(
                "{y} {st}: x {:.4} e {:.0} {:?} evals {} {:?}",
                r.pose.x_com,
                r.pose.effort,
                r.bounds,
                r.evaluations,
                t.elapsed()
            );
        }
    }
}

#[test]
#[ignore = "manual timing of one bound and one pose-cost evaluation on one core"]
fn time_one_bound() {
    use stance::pendulum::*;
    let s = Settings::default();
    let m = Model::atlas3(9.81).unwrap();
    let pose = [0.35461729079783477, 1.2473321266723278, 1.6095778289890204];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        for st in Strategy::ALL {
            let c = Controller::design(&m, &pose, st, &s).unwrap();
            let t = std::time::Instant::now();
            for _ in 0..5 {
                std::hint::black_box(bound(&m, &c, &s, 1.0).unwrap());
            }
            let t1 = t.elapsed() / 5;
            let t = std::time::Instant::now();
            for _ in 0..5 {
                let c = Controller::design(&m, &pose, st, &s).unwrap();
                std::hint::black_box(bounds_of(&m, &c, &s).unwrap());
            }
            println!("{st}: one bound {t1:?}, pose cost {:?}", t.elapsed() / 5);
        }
    });
}
