//! `stance reduce` end to end: a good system gives the JSON line and the reduced matrices; bad
//! input exits non-zero with a message naming the file and writes nothing.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance-reduce-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn reduce(dir: &Path, a: &str, b: &str, c: &str, out: &Path) -> std::process::Output {
    reduce_with(dir, a, b, c, out, &[])
}

fn reduce_with(
    dir: &Path,
    a: &str,
    b: &str,
    c: &str,
    out: &Path,
    extra: &[&str],
) -> std::process::Output {
    let a = write(dir, "A.csv", a);
    let b = write(dir, "B.csv", b);
    let c = write(dir, "C.csv", c);
    Command::new(env!("CARGO_BIN_EXE_stance"))
        .args(["reduce", "--a"])
        .arg(&a)
        .arg("--b")
        .arg(&b)
        .arg("--c")
        .arg(&c)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn the_rounding_check_can_be_turned_off_and_needs_a_perturbation() {
    let dir = scratch("rounding");
    let out = dir.join("out");
    let (a, b, c) = ("0,1\n4,0\n", "0\n1\n", "1,0\n");
    let o = reduce_with(&dir, a, b, c, &out, &["--rounding-runs", "0"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["decided"], true);
    assert_eq!(v["rounding_reruns"].as_array().map(Vec::len), Some(0));
    let bad = dir.join("bad");
    let o = reduce_with(&dir, a, b, c, &bad, &["--rounding-perturbation", "0"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("rounding_perturbation") && err.contains("rounding_runs = 0"),
        "{err}"
    );
    assert!(!bad.exists(), "nothing written on bad input");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn repeated_runs_time_a_warm_process_and_give_the_same_answer() {
    let dir = scratch("repeat");
    let (a, b, c) = (
        "0,1,0,0\n2,0,-1,0\n0,0,0,1\n-1,0,3,0\n",
        "0\n1\n0\n1\n",
        "1,0,0,0\n",
    );
    let once = dir.join("once");
    let o = reduce_with(&dir, a, b, c, &once, &["--rounding-runs", "0"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v1: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v1["msr_seconds_each"].as_array().map(Vec::len), Some(1));
    let thrice = dir.join("thrice");
    let o = reduce_with(
        &dir,
        a,
        b,
        c,
        &thrice,
        &["--rounding-runs", "0", "--repeat", "3"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v3: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let each: Vec<f64> = v3["msr_seconds_each"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(each.len(), 3);
    let fastest = each.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(v3["msr_seconds"].as_f64(), Some(fastest));
    assert_eq!(v3["r_min"], v1["r_min"]);
    for f in ["Ar.csv", "Br.csv", "Cr.csv", "Tr.csv", "hsv.csv"] {
        assert_eq!(
            std::fs::read(once.join(f)).unwrap(),
            std::fs::read(thrice.join(f)).unwrap(),
            "{f}"
        );
    }
    let zero = dir.join("zero");
    let o = reduce_with(&dir, a, b, c, &zero, &["--repeat", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--repeat"));
    assert!(!zero.exists(), "nothing written on bad input");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reduces_an_inverted_pendulum_chain_and_writes_the_matrices() {
    let dir = scratch("good");
    let out = dir.join("out");
    // Two decoupled modes: an unstable one the output sees, a stable one it does not.
    let o = reduce(
        &dir,
        "0,1,0,0\n4,0,0,0\n0,0,0,1\n0,0,-9,-1\n",
        "0\n1\n0\n1\n",
        "1,0,0,0\n",
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8(o.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(v["n"], 4);
    assert_eq!(v["unstable"], 1);
    assert_eq!(v["stable"], 3);
    assert_eq!(v["marginal"], 0);
    let r_min = v["r_min"].as_u64().unwrap() as usize;
    assert!((1..=4).contains(&r_min));
    let (total, msr) = (
        v["seconds"].as_f64().unwrap(),
        v["msr_seconds"].as_f64().unwrap(),
    );
    assert!(0.0 <= msr && msr <= total, "{msr} {total}");
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "r_min",
            "decided",
            "decided_by_bounds",
            "rounding_reruns",
            "rounding_perturbation",
            "abscissa_r_min",
            "abscissa_below",
            "n",
            "unstable",
            "stable",
            "marginal",
            "undecided",
            "unobservable_unstable",
            "warnings",
            "seconds",
            "msr_seconds",
            "msr_seconds_each"
        ]
    );
    // The inverted pendulum chain's answer is decided: proven stable at r_min, and the loop
    // below it (if r_min > 1 was reached) proven unstable.
    assert_eq!(v["decided"], true);
    assert_eq!(v["decided_by_bounds"], true);
    // ... and the eight reruns of the rounding check (the default) reach the same r_min.
    let reruns = v["rounding_reruns"].as_array().unwrap();
    assert_eq!(reruns.len(), 8, "{reruns:?}");
    for k in reruns {
        assert_eq!(k["r_min"].as_u64(), Some(r_min as u64), "{k}");
        assert_eq!(k["decided"], true, "{k}");
    }
    assert_eq!(v["rounding_perturbation"], 1e-14);
    let at = &v["abscissa_r_min"];
    assert!(at["abscissa_per_s"].as_f64().unwrap() + at["bound_per_s"].as_f64().unwrap() <= 1e-9);
    let tr = stance::lti::read_matrix_csv(&out.join("Tr.csv")).unwrap();
    assert_eq!((tr.nrows(), tr.ncols()), (r_min, 4));
    let hsv = stance::lti::read_matrix_csv(&out.join("hsv.csv")).unwrap();
    assert_eq!(hsv.ncols(), 1);
    for f in ["Ar.csv", "Br.csv", "Cr.csv"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unstable_mode_the_output_cannot_see_is_reported() {
    let dir = scratch("hidden");
    // +1 is controllable but C sees only the stable -1 mode.
    let o = reduce(&dir, "1,0\n0,-1\n", "1\n1\n", "0,1\n", &dir.join("out"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8(o.stdout).unwrap().trim()).unwrap();
    let hidden = v["unobservable_unstable"].as_array().unwrap();
    assert_eq!(hidden.len(), 1);
    assert!((hidden[0]["re"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: 1 unstable open-loop pole(s) cannot be seen by C"),
        "{err}"
    );
    // A seen unstable mode gives no warning.
    let o = reduce(&dir, "1,0\n0,-1\n", "1\n1\n", "1,1\n", &dir.join("out2"));
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_names_the_file_and_writes_nothing() {
    let cases = [
        ("ragged", "0,1\n2\n", "0\n1\n", "1,0\n", "A.csv:2"),
        ("nan", "0,1\n2,NaN\n", "0\n1\n", "1,0\n", "finite"),
        ("rows", "0,1\n2,0\n", "0\n1\n1\n", "1,0\n", "B.csv"),
        ("cols", "0,1\n2,0\n", "0\n1\n", "1,0,0\n", "C.csv"),
        (
            "unstabilisable",
            "1,0\n0,1\n",
            "0\n0\n",
            "1,0\n",
            "stabilis",
        ),
    ];
    for (name, a, b, c, needle) in cases {
        let dir = scratch(name);
        let out = dir.join("out");
        let o = reduce(&dir, a, b, c, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: should fail");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(!out.exists(), "{name}: wrote output");
        assert!(!err.contains("panicked"), "{name}: {err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

fn reduce_weighted(dir: &Path, q: &str, r: &str, out: &Path) -> std::process::Output {
    let args = [
        ("--a", write(dir, "A.csv", "0,1\n2,0\n")),
        ("--b", write(dir, "B.csv", "0\n1\n")),
        ("--c", write(dir, "C.csv", "1,0\n")),
        ("--q", write(dir, "Q.csv", q)),
        ("--r", write(dir, "R.csv", r)),
    ];
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_stance"));
    cmd.arg("reduce");
    for (flag, path) in &args {
        cmd.arg(flag).arg(path);
    }
    cmd.arg("--out").arg(out).output().unwrap()
}

#[test]
fn a_bad_weight_is_blamed_on_its_own_file() {
    for (name, q, r, needle) in [
        ("q-indefinite", "1,0\n0,-1\n", "1\n", "Q.csv"),
        ("r-zero", "1,0\n0,1\n", "0\n", "R.csv"),
    ] {
        let dir = scratch(name);
        let out = dir.join("out");
        let o = reduce_weighted(&dir, q, r, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: should fail");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(!err.contains("A.csv"), "{name}: blames A: {err}");
        assert!(!out.exists(), "{name}: wrote output");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn a_failed_write_leaves_none_of_the_matrices() {
    let dir = scratch("blocked");
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("Cr.csv")).unwrap();
    let o = reduce(&dir, "0,1\n2,0\n", "0\n1\n", "1,0\n", &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("Cr.csv"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(left, ["Cr.csv"], "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
