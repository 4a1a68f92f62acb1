//! Every study under `studies/` runs with its `[quick]` settings and writes what the report
//! promises: a summary with computed verdicts, complete CSV tables and SVG figures, an index.

use std::path::{Path, PathBuf};

fn study_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("studies/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_study_runs_quick_and_writes_its_outputs() {
    let out = std::env::temp_dir().join(format!("stance-quick-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let files = study_files();
    assert!(!files.is_empty());
    let opts = stance::study::RunOptions {
        out: out.clone(),
        quick: true,
        jobs: Some(2),
        fresh: true,
        progress: false,
    };
    let outcomes = stance::study::run_files(&files, &opts).expect("study files load");
    for o in &outcomes {
        assert!(
            o.error.is_none(),
            "{} failed: {:#}",
            o.name,
            o.error.as_ref().unwrap()
        );
        let dir = out.join(&o.name);
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["study"], o.name.as_str());
        assert_eq!(summary["quick"], true);
        for c in summary["claims"].as_array().unwrap() {
            let v = c["verdict"].as_str().unwrap();
            assert!(
                ["reproduced", "differs", "not_run", "undecided"].contains(&v),
                "{v}"
            );
            for k in ["id", "paper", "claim", "paper_value", "ours"] {
                assert!(c[k].is_string(), "claim field {k} in {}", o.name);
            }
        }
        for t in summary["tables"].as_array().unwrap() {
            let mut r = csv::Reader::from_path(dir.join(t.as_str().unwrap())).unwrap();
            let width = r.headers().unwrap().len();
            for rec in r.records() {
                assert_eq!(rec.unwrap().len(), width, "ragged CSV {t} in {}", o.name);
            }
        }
        for f in summary["figures"].as_array().unwrap() {
            let svg = std::fs::read_to_string(dir.join(f.as_str().unwrap())).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{f}"
            );
        }
        // No temporary files are left behind.
        for e in std::fs::read_dir(&dir).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            assert!(!name.ends_with(".tmp"), "left {name} behind");
        }
    }
    // tmsr_sim's quick profile bisects one push bound and scans 50 N and 100 N: the scan's
    // rows agree with its summary.
    let sim = out.join("tmsr_sim");
    let mut scan = csv::Reader::from_path(sim.join("push_scan.csv")).unwrap();
    let pushes: Vec<f64> = scan
        .records()
        .map(|r| r.unwrap()[3].parse().unwrap())
        .collect();
    assert_eq!(pushes, [50.0, 100.0]);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["push_scan"]["step_n"], 50.0);
    assert!(summary["push_scan"]["interval_everywhere"].is_boolean());
    // Table I's numbers against stored references: the paper's pole split 14 / 14 / 16 with
    // nothing undecided, and every task's r_min decided at pole_tol = 1e-8 (the smallest that
    // decides them all on humanoid34) equal to the 14 unstable poles.
    let t1 = out.join("tmsr_table1");
    let mut table = csv::Reader::from_path(t1.join("table1.csv")).unwrap();
    let head = table.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    for rec in table.records() {
        let rec = rec.unwrap();
        let split: Vec<&str> = ["unstable", "stable", "marginal", "undecided"]
            .iter()
            .map(|c| &rec[col(c)])
            .collect();
        assert_eq!(split, ["14", "14", "16", "0"], "{rec:?}");
    }
    let mut tols = csv::Reader::from_path(t1.join("r_min_vs_pole_tol.csv")).unwrap();
    let at_1e8: Vec<(String, String, String)> = tols
        .records()
        .map(|r| r.unwrap())
        .filter(|r| r[1].parse::<f64>().unwrap() == 1e-8)
        .map(|r| (r[0].to_string(), r[2].to_string(), r[3].to_string()))
        .collect();
    assert_eq!(at_1e8.len(), 4, "{at_1e8:?}");
    for (task, r_min, decided) in &at_1e8 {
        assert_eq!((r_min.as_str(), decided.as_str()), ("14", "true"), "{task}");
    }
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    for o in &outcomes {
        assert!(index.contains(&format!("id=\"{}\"", o.name)));
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_bad_study_file_fails_before_anything_is_written() {
    let dir = std::env::temp_dir().join(format!("stance-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[study]\nkind = \"hsv_demo\"\n\n[sweep]\nregularisations = [1e-8]\n",
    )
    .unwrap();
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, "[study]\nkind = \"no_such_kind\"\n").unwrap();
    let out = dir.join("out");
    let opts = stance::study::RunOptions {
        out: out.clone(),
        quick: false,
        jobs: Some(1),
        fresh: true,
        progress: false,
    };
    let mut files = study_files();
    files.push(bad.clone());
    let err = stance::study::run_files(&files, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("line 5") && err.contains("regularisations"),
        "{err}"
    );
    let err = stance::study::run_files(&[unknown], &opts)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown study kind `no_such_kind`") && err.contains("hsv_demo"),
        "{err}"
    );
    assert!(!out.exists(), "nothing may be written for a bad study file");
    std::fs::remove_dir_all(&dir).unwrap();
}
