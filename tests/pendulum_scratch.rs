#[test]
#[ignore]
fn run_poses() {
    let quick = std::env::var("QUICK").is_ok();
    let files = vec![std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/atr_poses.toml"
    ))];
    let opts = stance::study::RunOptions {
        out: "/tmp/pend_out".into(),
        quick,
        jobs: Some(2),
        fresh: std::env::var("FRESH").is_ok(),
        progress: false,
    };
    let t = std::time::Instant::now();
    let o = stance::study::run_files(&files, &opts).unwrap();
    for x in o {
        println!("{} {:.1}s {:?}", x.name, x.seconds, x.error);
    }
    println!("total {:?}", t.elapsed());
}
