//! How a study run treats its cache and its failures: a point is recomputed exactly when
//! something that determines it changed, and a study that fails leaves a FAILED entry in the
//! index instead of an earlier run's verdicts.

use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance-runs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `studies/<name>.toml` with its relative URDF path made absolute, written into `dir`.
fn copy_study(name: &str, dir: &Path) -> (PathBuf, String) {
    let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let text = std::fs::read_to_string(studies.join(format!("{name}.toml")))
        .unwrap()
        .replace(
            "urdf = \"models/",
            &format!("urdf = \"{}/models/", studies.display()),
        );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, &text).unwrap();
    (path, text)
}

fn run(file: &Path, out: &Path) -> Vec<stance::study::Outcome> {
    let opts = stance::study::RunOptions {
        out: out.to_path_buf(),
        quick: true,
        jobs: Some(2),
        ..Default::default()
    };
    stance::study::run_files(&[file.to_path_buf()], &opts).expect("the study file loads")
}

fn summary(out: &Path, study: &str) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join(study).join("summary.json")).unwrap()).unwrap()
}

/// This build's cache folder of one sweep.
fn cache_dir(out: &Path, study: &str, sweep: &str) -> PathBuf {
    out.join(study)
        .join("cache")
        .join(stance::study::cache::build_dir())
        .join(sweep)
}

/// (points, computed) of one sweep in the last run.
fn cache_use(out: &Path, study: &str, sweep: &str) -> (u64, u64) {
    let c = &summary(out, study)["cache"][sweep];
    (
        c["points"].as_u64().unwrap(),
        c["computed"].as_u64().unwrap(),
    )
}

#[test]
fn an_edit_recomputes_exactly_the_points_it_determines() {
    let dir = scratch("cache");
    let out = dir.join("out");
    let (file, text) = copy_study("tmsr_table1", &dir);
    assert!(run(&file, &out).iter().all(|o| o.error.is_none()));
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 4));
    let table = std::fs::read(out.join("tmsr_table1/r_min_vs_pole_tol.csv")).unwrap();

    // Nothing changed: nothing is recomputed, and the tables are the same bytes.
    run(&file, &out);
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 0));
    assert_eq!(
        std::fs::read(out.join("tmsr_table1/r_min_vs_pole_tol.csv")).unwrap(),
        table
    );

    // A report-only setting (how the report counts poles) determines no point.
    let edited = text.replace(
        "pole_tol = 1e-6            #",
        "pole_tol = 1e-7            #",
    );
    assert_ne!(edited, text, "the study file changed its [report] line");
    std::fs::write(&file, &edited).unwrap();
    run(&file, &out);
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 0));

    // The swept pole tolerances determine every task's point.
    let edited = edited.replace("pole_tols = [1e-9, 1e-8]", "pole_tols = [1e-8]");
    std::fs::write(&file, &edited).unwrap();
    run(&file, &out);
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 4));

    // A tampered cache entry is not trusted: it is recomputed (with a warning), and the table
    // comes out as before.
    for e in std::fs::read_dir(cache_dir(&out, "tmsr_table1", "tasks")).unwrap() {
        let p = e.unwrap().path();
        let t = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, t.replacen("\"r_min\":", "\"r_min\": ", 1)).unwrap();
    }
    run(&file, &out);
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 4));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_removes_other_builds_entries_and_keeps_its_own() {
    let dir = scratch("prune");
    let out = dir.join("out");
    let (file, _) = copy_study("tmsr_table1", &dir);
    let root = out.join("tmsr_table1/cache");
    let planted = |at: &str| {
        let d = root.join(at);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(format!("{}.json", "0".repeat(64))), b"{}\n1").unwrap();
    };
    // An earlier build's folder, the layout before per-build folders, and a user's file.
    planted("0123456789abcdef/tasks");
    planted("tasks");
    std::fs::create_dir_all(root.join("mine")).unwrap();
    std::fs::write(root.join("mine/notes.txt"), b"keep me").unwrap();

    let keep = stance::study::RunOptions {
        out: out.clone(),
        quick: true,
        jobs: Some(2),
        keep_other_builds: true,
        ..Default::default()
    };
    let outcomes = stance::study::run_files(std::slice::from_ref(&file), &keep).unwrap();
    assert!(outcomes.iter().all(|o| o.error.is_none()));
    assert!(root.join("0123456789abcdef/tasks").is_dir() && root.join("tasks").is_dir());
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 4));

    assert!(run(&file, &out).iter().all(|o| o.error.is_none()));
    assert!(!root.join("0123456789abcdef").exists() && !root.join("tasks").exists());
    assert!(root.join("mine/notes.txt").is_file());
    // This build's entries were kept and read back.
    assert_eq!(cache_use(&out, "tmsr_table1", "tasks"), (4, 0));
    assert_eq!(
        std::fs::read_dir(cache_dir(&out, "tmsr_table1", "tasks"))
            .unwrap()
            .count(),
        4
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_rerun_replaces_the_old_verdicts_by_failed() {
    let dir = scratch("failed");
    let out = dir.join("out");
    let (file, text) = copy_study("tmsr_table1", &dir);
    assert!(run(&file, &out).iter().all(|o| o.error.is_none()));
    assert!(
        !summary(&out, "tmsr_table1")["claims"]
            .as_array()
            .unwrap()
            .is_empty()
    );

    // The same study, now naming a URDF that is not there: it fails when it runs.
    std::fs::write(&file, text.replace("humanoid34.urdf", "no_such_robot.urdf")).unwrap();
    let outcomes = run(&file, &out);
    let err = format!("{:#}", outcomes[0].error.as_ref().expect("the study fails"));
    assert!(err.contains("no_such_robot.urdf"), "{err}");
    let s = summary(&out, "tmsr_table1");
    assert!(s["claims"].as_array().unwrap().is_empty());
    assert!(s["error"].as_str().unwrap().contains("no_such_robot.urdf"));
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(index.contains("FAILED"), "the index does not say FAILED");
    assert!(!index.contains("<td class=\"ok\">reproduced</td>"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_index_is_one_more_failure_after_the_studies_own() {
    let dir = scratch("index");
    let out = dir.join("out-is-a-file");
    std::fs::write(&out, b"not a folder").unwrap();
    let (file, _) = copy_study("tmsr_table1", &dir);
    let outcomes = run(&file, &out);
    assert_eq!(outcomes.len(), 2);
    assert_eq!(outcomes[0].name, "tmsr_table1");
    assert!(outcomes[0].error.is_some());
    assert_eq!(outcomes[1].name, "index.html");
    assert!(outcomes[1].error.is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every CSV under `dir` (not the cache), by its path relative to `dir`.
fn tables(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() && p.file_name().is_some_and(|n| n != "cache") {
            v.extend(
                tables(&p)
                    .into_iter()
                    .map(|(q, b)| (Path::new(p.file_name().unwrap()).join(q), b)),
            );
        } else if p.extension().is_some_and(|x| x == "csv") {
            v.push((
                PathBuf::from(p.file_name().unwrap()),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    v.sort();
    v
}

#[test]
fn a_run_killed_midway_resumes_to_the_same_bytes() {
    let dir = scratch("kill");
    let (file, _) = copy_study("atr_locked", &dir);
    let stance = |out: &Path| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_stance"));
        c.arg("study")
            .arg(&file)
            .arg("--quick")
            .arg("--out")
            .arg(out);
        c.stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        c
    };
    let whole = dir.join("whole");
    assert!(stance(&whole).status().unwrap().success());
    let resumed = dir.join("resumed");
    // Killed at several moments (before, during and after the sweep), then run to the end.
    for wait_ms in [50, 300, 1000] {
        let mut child = stance(&resumed).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(wait_ms));
        let _ = child.kill();
        let _ = child.wait();
        assert!(stance(&resumed).status().unwrap().success());
        assert_eq!(
            tables(&resumed),
            tables(&whole),
            "killed after {wait_ms} ms"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
