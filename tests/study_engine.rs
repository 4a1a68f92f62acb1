//! The sweep engine's promises, on the real `hsv_demo` study: results do not depend on the
//! number of threads, cached points are reused and only changed points are recomputed.

use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance-engine-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(file: &Path, out: &Path, jobs: usize, fresh: bool) {
    let opts = stance::study::RunOptions {
        out: out.to_path_buf(),
        quick: true,
        jobs: Some(jobs),
        fresh,
        ..Default::default()
    };
    let outcomes = stance::study::run_files(&[file.to_path_buf()], &opts).unwrap();
    assert!(outcomes.iter().all(|o| o.error.is_none()), "{outcomes:?}");
}

fn demo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/hsv_demo.toml")
}

fn cache_files(dir: &Path) -> Vec<(PathBuf, std::time::SystemTime)> {
    let mut v: Vec<_> = std::fs::read_dir(
        dir.join("hsv_demo/cache")
            .join(stance::study::cache::build_dir())
            .join("msr"),
    )
    .unwrap()
    .map(|e| {
        let e = e.unwrap();
        (e.path(), e.metadata().unwrap().modified().unwrap())
    })
    .collect();
    v.sort();
    v
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let dir = scratch("threads");
    run(&demo(), &dir.join("one"), 1, true);
    run(&demo(), &dir.join("two"), 2, true);
    for f in ["msr.csv", "hsv.csv", "hsv.svg"] {
        let a = std::fs::read(dir.join("one/hsv_demo").join(f)).unwrap();
        let b = std::fs::read(dir.join("two/hsv_demo").join(f)).unwrap();
        assert!(a == b, "{f} differs between 1 and 2 threads");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cached_points_are_reused_and_edits_recompute_only_what_changed() {
    let dir = scratch("cache");
    let file = dir.join("hsv_demo.toml");
    let text = std::fs::read_to_string(demo()).unwrap();
    std::fs::write(&file, &text).unwrap();
    let out = dir.join("out");
    run(&file, &out, 2, false);
    let first = cache_files(&out);
    assert!(!first.is_empty());
    let csv = std::fs::read(out.join("hsv_demo/msr.csv")).unwrap();

    // Same file again: every point comes from the cache (no file is rewritten).
    std::thread::sleep(std::time::Duration::from_millis(20));
    run(&file, &out, 2, false);
    assert_eq!(cache_files(&out), first);
    // Cached floats must come back bit for bit (serde_json needs `float_roundtrip` for that).
    assert!(std::fs::read(out.join("hsv_demo/msr.csv")).unwrap() == csv);

    // One more margin in the quick sweep: the old points stay, new ones are added.
    let edited = text.replace(
        "stability_margins = [0.0, 0.008] }",
        "stability_margins = [0.0, 0.008, 0.003] }",
    );
    assert_ne!(
        edited, text,
        "the quick sweep line changed; update this test"
    );
    std::fs::write(&file, edited).unwrap();
    run(&file, &out, 2, false);
    let after = cache_files(&out);
    for f in &first {
        assert!(after.contains(f), "cached point {:?} was recomputed", f.0);
    }
    assert!(after.len() > first.len());
    std::fs::remove_dir_all(&dir).unwrap();
}
