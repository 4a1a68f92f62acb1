//! Sharded and staged runs give the report a plain run gives, byte for byte, whether the shards
//! run here one after another or as Slurm job arrays (`stance slurm`) on a real cluster.
//!
//! What may differ between two runs, and is left out of the comparison of `summary.json`
//! (README, "On a cluster"): wall times (every key `seconds` or `*_seconds`, at any depth, such
//! as `tmsr_table1`'s per-task `seconds` measured where the point was computed), the top-level
//! `generated_utc`, and the top-level `cache` (how many points this run computed rather than
//! read; a report job reads them all). Every other key, every CSV table and every SVG figure
//! must be identical.
//!
//! The Slurm test needs `sbatch` (tools/slurm-local.sh starts a one-node cluster; `.ci/run`
//! calls it) and reports itself SKIPPED, loudly, where there is none.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const QUICK: [&str; 2] = ["studies/atr_poses.toml", "studies/tmsr_table1.toml"];
/// Top-level keys of summary.json that legitimately differ between two runs of the same study
/// (besides the wall times, see [`drop_wall_times`]).
const RUN_DEPENDENT: [&str; 2] = ["generated_utc", "cache"];

/// Removes every wall time: a key `seconds` or ending in `_seconds`, at any depth.
fn drop_wall_times(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| k != "seconds" && !k.ends_with("_seconds"));
            m.values_mut().for_each(drop_wall_times);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_wall_times),
        _ => {}
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder under target/tmp: inside the repository, so not a machine-local /tmp path
/// that `stance slurm` refuses.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("slurm-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `stance ARGS` from the repository root (study paths in summary.json are as given).
fn stance(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stance"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("stance runs")
}

fn ok(o: &Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// summary.json without the run-dependent keys, serialised again.
fn comparable_summary(path: &Path) -> String {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let m = v.as_object_mut().unwrap();
    for k in RUN_DEPENDENT {
        m.remove(k);
    }
    drop_wall_times(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

/// Every CSV, SVG and summary.json of `study` is the same in both output folders.
fn assert_same_report(local: &Path, other: &Path, study: &str) {
    let files = |dir: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir.join(study))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".csv") || n.ends_with(".svg") || n == "summary.json")
            .collect();
        v.sort();
        v
    };
    let (a, b) = (files(local), files(other));
    assert_eq!(a, b, "{study}: the two runs wrote different files");
    assert!(a.iter().any(|f| f.ends_with(".csv")), "{study}: no CSV");
    for f in &a {
        let (pa, pb) = (local.join(study).join(f), other.join(study).join(f));
        if f == "summary.json" {
            let (sa, sb) = (comparable_summary(&pa), comparable_summary(&pb));
            assert!(sa == sb, "{study}/summary.json differs:\n{sa}\n---\n{sb}");
        } else {
            assert!(
                std::fs::read(&pa).unwrap() == std::fs::read(&pb).unwrap(),
                "{study}/{f} differs between {} and {}",
                pa.display(),
                pb.display()
            );
        }
    }
}

/// The report run of `study` computed nothing: every point came from the shards.
fn assert_all_from_cache(out: &Path, study: &str) {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join(study).join("summary.json")).unwrap())
            .unwrap();
    for (label, usage) in v["cache"].as_object().unwrap() {
        assert_eq!(
            usage["computed"], 0,
            "{study}: the report run computed points of sweep {label} the stages should have"
        );
    }
}

fn stages(file: &str) -> Vec<String> {
    let out = ok(
        &stance(&["study", file, "--quick", "--list-stages"]),
        "--list-stages",
    );
    // "   1  poses    sweep `poses`"
    out.lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().nth(1).map(str::to_string))
        .collect()
}

#[test]
fn stages_are_listed_in_the_order_the_study_runs_them() {
    let st = stages("studies/atr_poses.toml");
    assert_eq!(st[..3], ["poses", "family_grid", "robust_poses"]);
    assert!(st.contains(&"utr_feedback/bounds".to_string()), "{st:?}");
    assert_eq!(stages("studies/tmsr_table1.toml"), ["tasks"]);
    assert!(stages("studies/atr_response.toml").is_empty());
}

#[test]
fn a_stage_with_missing_inputs_fails_naming_them_and_computes_nothing() {
    let out = scratch("missing");
    let o = stance(&[
        "study",
        "studies/atr_poses.toml",
        "--quick",
        "--out",
        s(&out),
        "--stage",
        "robust_poses",
        "--shard",
        "0/2",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("stage `poses` is not complete") && err.contains("--stage poses"),
        "{err}"
    );
    // Nothing was computed or written: no cache entry, no table, no summary.
    let written: Vec<_> = walk(&out);
    assert!(written.is_empty(), "{written:?}");
    // An unknown stage and a bad shard name what was expected.
    let o = stance(&["study", "studies/atr_poses.toml", "--stage", "nope"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no stage `nope`") && err.contains("poses"));
    let o = stance(&["study", "studies/tmsr_table1.toml", "--shard", "2/2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("K/N"), "{err}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        if e.path().is_dir() {
            v.extend(walk(&e.path()));
        } else {
            v.push(e.path());
        }
    }
    v
}

/// Every stage of both quick studies, each in two shards run one after another here, then a
/// plain run: the same report as a plain run alone. Needs no Slurm.
#[test]
fn shards_run_in_turn_give_the_local_report() {
    let local = scratch("turn-local");
    ok(
        &stance(&[&["study", "--quick", "--out", s(&local)], &QUICK[..]].concat()),
        "local run",
    );
    let sharded = scratch("turn-sharded");
    for file in QUICK {
        for stage in stages(file) {
            for k in 0..2 {
                let shard = format!("{k}/2");
                let args = [
                    "study",
                    file,
                    "--quick",
                    "--out",
                    s(&sharded),
                    "--stage",
                    &stage,
                    "--shard",
                    &shard,
                ];
                ok(
                    &stance(&args),
                    &format!("{file} --stage {stage} --shard {shard}"),
                );
            }
        }
    }
    // A stage writes nothing of the report.
    assert!(!sharded.join("atr_poses/summary.json").exists());
    ok(
        &stance(&[&["study", "--quick", "--out", s(&sharded)], &QUICK[..]].concat()),
        "report run",
    );
    for file in QUICK {
        let study = Path::new(file).file_stem().unwrap().to_str().unwrap();
        assert_same_report(&local, &sharded, study);
        assert_all_from_cache(&sharded, study);
    }
}

#[test]
fn slurm_dry_run_writes_readable_scripts_and_refuses_tmp() {
    let out = scratch("dry");
    let printed = ok(
        &stance(&[
            "slurm",
            "studies/tmsr_table1.toml",
            "--quick",
            "--array",
            "3",
            "--time",
            "10:00",
            "--dry-run",
            // The build tree may itself be under /tmp (a CI clone), which stance slurm refuses
            // without this; the refusal has its own case below.
            "--allow-local",
            "--out",
            s(&out),
        ]),
        "slurm --dry-run",
    );
    assert!(printed.contains("nothing submitted"), "{printed}");
    let dir = out.join("tmsr_table1/slurm");
    let stage = std::fs::read_to_string(dir.join("01-tasks.sbatch")).unwrap();
    for want in [
        "#!/bin/bash",
        "#SBATCH --array=0-2",
        "#SBATCH --time=10:00",
        "--stage tasks --shard \"${SLURM_ARRAY_TASK_ID}/3\"",
        "--quick",
    ] {
        assert!(stage.contains(want), "missing {want}:\n{stage}");
    }
    let report = std::fs::read_to_string(dir.join("report.sbatch")).unwrap();
    assert!(report.contains("study studies/tmsr_table1.toml") && !report.contains("--stage"));
    let o = stance(&[
        "slurm",
        "studies/tmsr_table1.toml",
        "--dry-run",
        "--out",
        "/tmp/stance-slurm-refused",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--allow-local"),
        "{err}"
    );
}

fn sbatch_present() -> bool {
    Command::new("sbatch")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The quick `atr_poses` and `tmsr_table1` through `stance slurm --array 4` on a real cluster.
#[test]
fn slurm_arrays_give_the_local_report_byte_for_byte() {
    if !sbatch_present() {
        // Straight to the stderr handle, which libtest does not capture: a skip must show.
        let _ = writeln!(
            std::io::stderr(),
            "\n\n*** SKIPPED slurm_arrays_give_the_local_report_byte_for_byte: no `sbatch` on \
             PATH. Start a one-node cluster with `sudo bash tools/slurm-local.sh` (CI does). ***\n"
        );
        return;
    }
    let local = scratch("array-local");
    let t = Instant::now();
    ok(
        &stance(&[&["study", "--quick", "--out", s(&local)], &QUICK[..]].concat()),
        "local run",
    );
    let local_s = t.elapsed().as_secs_f64();
    let cluster = scratch("array-cluster");
    let t = Instant::now();
    let printed = ok(
        &stance(
            &[
                // One node: its /tmp is every node's (the build tree may be under /tmp).
                &[
                    "slurm",
                    "--quick",
                    "--array",
                    "4",
                    "--allow-local",
                    "--out",
                    s(&cluster),
                ],
                &QUICK[..],
            ]
            .concat(),
        ),
        "stance slurm",
    );
    let ids: Vec<String> = printed
        .lines()
        .filter_map(|l| l.strip_prefix("submitted "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect();
    assert!(!ids.is_empty(), "no job ids in:\n{printed}");
    let list = ids.join(",");
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-j", &list, "-o", "%i %T %r"])
            .output()
            .expect("squeue runs");
        let queued = String::from_utf8_lossy(&q.stdout).into_owned();
        if queued.trim().is_empty() {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "jobs still queued after 300 s:\n{queued}\nlogs under {}",
            cluster.display()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let cluster_s = t.elapsed().as_secs_f64();
    for id in &ids {
        let o = Command::new("scontrol")
            .args(["show", "job", id])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        let states: Vec<&str> = text
            .split_whitespace()
            .filter_map(|w| w.strip_prefix("JobState="))
            .collect();
        assert!(
            !states.is_empty() && states.iter().all(|s| *s == "COMPLETED"),
            "job {id}: {states:?}; logs under {}/*/slurm/logs",
            cluster.display()
        );
    }
    for file in QUICK {
        let study = Path::new(file).file_stem().unwrap().to_str().unwrap();
        assert_same_report(&local, &cluster, study);
        assert_all_from_cache(&cluster, study);
    }
    eprintln!(
        "quick atr_poses + tmsr_table1: local {local_s:.1} s, through Slurm --array 4 \
         {cluster_s:.1} s ({:+.1} s)",
        cluster_s - local_s
    );
}
