//! A fuzz harness that stays: mutated study files, CSV matrices and URDFs, each run through
//! the real binary.
//!
//! Every run must end within a bound, never panic, and every non-zero exit must say why (an
//! `error:` line). A NaN or a string put where a study file has a number must never be accepted:
//! no setting of ours is NaN or a string where the shipped file has a number.
//!
//! `make test` runs a fixed-seed sample (`sampled_study_mutations_*`, the CSV and URDF cases).
//! `make fuzz MINUTES=N` runs `fuzz_for_minutes` in release: random seeds, every mutation run in
//! full (`RUN=load`: only loaded and checked), counts printed at the end (the README quotes
//! them).

#[path = "common/rng.rs"]
mod rng;

use rng::Rng;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const STUDIES: [&str; 7] = [
    "atr_locked",
    "atr_poses",
    "atr_response",
    "hsv_demo",
    "tmsr_sim",
    "tmsr_table1",
    "tmsr_urdf_example",
];

/// Studies whose quick run takes more than a few seconds in a debug build: in the `make test`
/// sample, a mutation of these that loads is run in full only as many times as its test of 50
/// allows (every one is still loaded and checked); `make fuzz` runs all of them.
const SLOW: [&str; 2] = ["atr_poses", "tmsr_sim"];

/// Longest a run may take before it counts as a hang (debug builds, a loaded 2-core machine).
const BOUND: Duration = Duration::from_secs(600);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scratch case folder laid out like `studies/`: `models/` beside the study file and
/// `../.models` above it, so relative paths in the shipped files resolve.
fn case_dir(tag: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("stance-fuzz-{}-{tag}", std::process::id()));
    let case = root.join("case");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&case).unwrap();
    std::os::unix::fs::symlink(repo().join("studies/models"), case.join("models")).unwrap();
    let dot_models = repo().join(".models");
    if dot_models.exists() {
        std::os::unix::fs::symlink(dot_models, root.join(".models")).unwrap();
    }
    case
}

/// One mutation of a text, described for the report.
#[derive(Debug, Clone)]
struct Mutation {
    text: String,
    what: String,
    /// A NaN or a string where a number was: never a valid setting.
    surely_invalid: bool,
}

/// Byte ranges of the numbers in a TOML line (outside strings and comments, not part of a
/// name such as `theta2`).
fn numbers(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let (mut i, mut in_str) = (0, false);
    while i < b.len() {
        let c = b[i];
        if in_str {
            in_str = c != b'"';
            i += 1;
            continue;
        }
        match c {
            b'"' => in_str = true,
            b'#' => break,
            _ => {}
        }
        let starts = c.is_ascii_digit()
            || ((c == b'-' || c == b'+' || c == b'.')
                && b.get(i + 1).is_some_and(|n| n.is_ascii_digit()));
        let after_name = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if !in_str && starts && !after_name {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit()
                    || matches!(b[i], b'.' | b'e' | b'E' | b'_')
                    || ((b[i] == b'-' || b[i] == b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((s, i));
            continue;
        }
        i += 1;
    }
    out
}

fn is_setting(line: &str) -> bool {
    let t = line.trim();
    !t.is_empty() && !t.starts_with('#')
}

const REPLACEMENTS: [(&str, bool); 9] = [
    ("-", false), // negation, prefixed
    ("0", false),
    ("1e300", false),
    ("-1e300", false),
    ("1e-300", false),
    ("inf", true),
    ("nan", true),
    ("\"x\"", true),
    ("99999999999", false),
];

fn mutate(text: &str, rng: &mut Rng) -> Mutation {
    let lines: Vec<&str> = text.lines().collect();
    let settings: Vec<usize> = (0..lines.len()).filter(|&i| is_setting(lines[i])).collect();
    let with_numbers: Vec<usize> = settings
        .iter()
        .copied()
        .filter(|&i| !numbers(lines[i]).is_empty())
        .collect();
    let pick = |rng: &mut Rng, v: &[usize]| v[(rng.uniform() * v.len() as f64) as usize % v.len()];
    let join = |ls: Vec<String>| ls.join("\n") + "\n";
    let kind = rng.uniform();
    if kind < 0.15 {
        let i = pick(rng, &settings);
        let mut ls: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        ls.remove(i);
        Mutation {
            text: join(ls),
            what: format!("delete line {}: {}", i + 1, lines[i].trim()),
            surely_invalid: false,
        }
    } else if kind < 0.25 {
        let i = pick(rng, &settings);
        let mut ls: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        ls.insert(i, lines[i].to_string());
        Mutation {
            text: join(ls),
            what: format!("duplicate line {}: {}", i + 1, lines[i].trim()),
            surely_invalid: false,
        }
    } else {
        let i = pick(rng, &with_numbers);
        let nums = numbers(lines[i]);
        let (s, e) = nums[(rng.uniform() * nums.len() as f64) as usize % nums.len()];
        let (rep, invalid) =
            REPLACEMENTS[(rng.uniform() * REPLACEMENTS.len() as f64) as usize % REPLACEMENTS.len()];
        let old = &lines[i][s..e];
        let new = if rep == "-" {
            match old.strip_prefix('-') {
                Some(pos) => pos.to_string(),
                None => format!("-{}", old.trim_start_matches('+')),
            }
        } else {
            rep.to_string()
        };
        let line = format!("{}{}{}", &lines[i][..s], new, &lines[i][e..]);
        let mut ls: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        ls[i] = line.clone();
        Mutation {
            text: join(ls),
            what: format!("line {}: `{}` -> `{}`", i + 1, lines[i].trim(), line.trim()),
            surely_invalid: invalid,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// Exit 0.
    Accepted,
    /// Refused with a message.
    Refused,
    Panic,
    Hang,
    /// Non-zero exit without an `error:` or `FAILED:` line.
    Silent,
}

struct Run {
    outcome: Outcome,
    stderr: String,
    seconds: f64,
}

/// Runs the binary with `args` (strings and paths alike), killed after `bound`.
fn run_bounded(bin: &Path, args: &[&dyn AsRef<std::ffi::OsStr>], bound: Duration) -> Run {
    let start = Instant::now();
    let mut child = Command::new(bin)
        .args(args.iter().map(|a| a.as_ref()))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the stance binary runs");
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).ok();
        s
    });
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st);
        }
        if start.elapsed() > bound {
            child.kill().ok();
            child.wait().ok();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = reader.join().unwrap_or_default();
    let outcome = match status {
        None => Outcome::Hang,
        Some(_) if stderr.contains("panicked at") => Outcome::Panic,
        Some(st) if st.success() => Outcome::Accepted,
        Some(st) if st.code() == Some(101) => Outcome::Panic,
        Some(_) if stderr.contains("error") || stderr.contains("FAILED") => Outcome::Refused,
        Some(_) => Outcome::Silent,
    };
    Run {
        outcome,
        stderr,
        seconds: start.elapsed().as_secs_f64(),
    }
}

#[derive(Default, Debug)]
struct Tally {
    runs: usize,
    accepted: usize,
    refused_at_load: usize,
    refused_running: usize,
    load_only: usize,
    bad: Vec<String>,
    /// `(seconds, what)` of every full run, for finding slow mutations.
    times: Vec<(f64, String)>,
}

impl Tally {
    fn report(&self) -> String {
        format!(
            "{} mutations: {} accepted, {} refused at load, {} refused while running, {} \
             loaded but not run (sample cap), {} bad",
            self.runs,
            self.accepted,
            self.refused_at_load,
            self.refused_running,
            self.load_only,
            self.bad.len()
        )
    }
}

/// One mutated study file: loaded in-process first (a load error must name the file), then run
/// through the binary unless `full_run` is false.
fn check_study(
    bin: &Path,
    stem: &str,
    m: &Mutation,
    case: &Path,
    full_run: &mut dyn FnMut() -> bool,
    bound: Duration,
    tally: &mut Tally,
) {
    tally.runs += 1;
    let file = case.join(format!("{stem}.toml"));
    std::fs::write(&file, &m.text).unwrap();
    let loaded = std::panic::catch_unwind(|| stance::study::load(&file));
    let bad = |why: &str, detail: &str| format!("{stem}: {} : {why}\n{detail}", m.what);
    match loaded {
        Err(_) => {
            tally.bad.push(bad("load panicked", ""));
            return;
        }
        Ok(Err(e)) => {
            let msg = format!("{e:#}");
            if msg.contains(&file.display().to_string()) {
                tally.refused_at_load += 1;
            } else {
                tally
                    .bad
                    .push(bad("load error does not name the file", &msg));
            }
            return;
        }
        Ok(Ok(_)) => {}
    }
    if !full_run() {
        tally.load_only += 1;
        if m.surely_invalid {
            tally.bad.push(bad("accepted at load", ""));
        }
        return;
    }
    let out = case.join("out");
    let _ = std::fs::remove_dir_all(&out);
    let r = run_bounded(
        bin,
        &[
            &"study", &file, &"--quick", &"--fresh", &"--jobs", &"1", &"--out", &out,
        ],
        bound,
    );
    match r.outcome {
        Outcome::Accepted if m.surely_invalid => tally
            .bad
            .push(bad("a NaN or a string was accepted", &r.stderr)),
        Outcome::Accepted => tally.accepted += 1,
        Outcome::Refused => tally.refused_running += 1,
        Outcome::Panic => tally.bad.push(bad("panic", &r.stderr)),
        Outcome::Hang => tally
            .bad
            .push(bad(&format!("ran past {bound:?}"), &r.stderr)),
        Outcome::Silent => tally
            .bad
            .push(bad("non-zero exit without a message", &r.stderr)),
    }
    tally.times.push((r.seconds, format!("{stem}: {}", m.what)));
}

fn shipped(stem: &str) -> String {
    std::fs::read_to_string(repo().join(format!("studies/{stem}.toml"))).unwrap()
}

/// The fixed-seed sample of `make test`: `count` mutations spread over the shipped files.
fn sample(first: usize, count: usize, tag: &str, slow_full_runs: &[(&str, usize)]) {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_stance"));
    let case = case_dir(tag);
    let mut tally = Tally::default();
    let mut full_left: Vec<(&str, usize)> = SLOW
        .iter()
        .map(|s| {
            (
                *s,
                slow_full_runs.iter().find(|c| c.0 == *s).map_or(0, |c| c.1),
            )
        })
        .collect();
    for k in first..first + count {
        let stem = STUDIES[k % STUDIES.len()];
        let mut rng =
            Rng(0x9E37_79B9_7F4A_7C15 ^ (k as u64 + 1).wrapping_mul(0xBF58_476D_1CE4_E5B9));
        let m = mutate(&shipped(stem), &mut rng);
        let mut full = || match full_left.iter_mut().find(|(s, _)| *s == stem) {
            Some((_, left)) if *left > 0 => {
                *left -= 1;
                true
            }
            Some(_) => false,
            None => true,
        };
        check_study(&bin, stem, &m, &case, &mut full, BOUND, &mut tally);
    }
    eprintln!("{tag}: {}", tally.report());
    tally.times.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (t, what) in tally.times.iter().take(5) {
        eprintln!("{tag}: {t:.1} s  {what}");
    }
    let _ = std::fs::remove_dir_all(case.parent().unwrap());
    assert!(
        tally.bad.is_empty(),
        "{}\n{}",
        tally.report(),
        tally.bad.join("\n\n")
    );
}

// Four tests of 50 so the sample runs on both cores; one quick tmsr_sim run in the first.
#[test]
fn sampled_study_mutations_1() {
    sample(0, 50, "s1", &[("tmsr_sim", 1)]);
}

#[test]
fn sampled_study_mutations_2() {
    sample(50, 50, "s2", &[]);
}

#[test]
fn sampled_study_mutations_3() {
    sample(100, 50, "s3", &[]);
}

#[test]
fn sampled_study_mutations_4() {
    sample(150, 50, "s4", &[]);
}

/// A small stabilisable system for the CSV cases: an inverted pendulum beside a stable mode.
const A: &str = "0,1,0,0\n4,0,0,0\n0,0,0,1\n0,0,-9,-1\n";
const B: &str = "0\n1\n0\n1\n";
const C: &str = "1,0,0,0\n";

fn csv_mutations(text: &str) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), Vec::new()),
        (
            "truncated".into(),
            text.as_bytes()[..text.len() / 2].to_vec(),
        ),
        ("garbage".into(), b"\x00\x01%%,,\n;;\n".to_vec()),
        ("not utf-8".into(), vec![0xff, 0xfe, b'1', b'\n']),
        (
            "an extra column".into(),
            text.replacen('\n', ",1\n", 1).into_bytes(),
        ),
        (
            "a line dropped".into(),
            text.lines()
                .skip(1)
                .collect::<Vec<_>>()
                .join("\n")
                .into_bytes(),
        ),
        ("a header".into(), format!("a,b,c,d\n{text}").into_bytes()),
    ];
    for rep in ["nan", "inf", "-inf", "1e308", "x", "", "1e-320"] {
        out.push((
            format!("first number -> `{rep}`"),
            text.replacen(['0', '1'], rep, 1).into_bytes(),
        ));
    }
    out
}

#[test]
fn mutated_csv_matrices_are_refused_with_a_message_and_write_nothing() {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_stance"));
    let case = case_dir("csv");
    let mut bad = Vec::new();
    let mut refused = 0;
    for (which, base) in [("A", A), ("B", B), ("C", C)] {
        for (what, text) in csv_mutations(base) {
            let files = [("A", A), ("B", B), ("C", C)].map(|(n, t)| {
                let p = case.join(format!("{n}.csv"));
                std::fs::write(&p, if n == which { &text[..] } else { t.as_bytes() }).unwrap();
                p
            });
            let out = case.join("out");
            let _ = std::fs::remove_dir_all(&out);
            let r = run_bounded(
                &bin,
                &[
                    &"reduce", &"--a", &files[0], &"--b", &files[1], &"--c", &files[2], &"--out",
                    &out,
                ],
                Duration::from_secs(120),
            );
            let label = format!("{which}.csv, {what}");
            match r.outcome {
                Outcome::Refused => {
                    refused += 1;
                    if out.join("Ar.csv").exists() {
                        bad.push(format!("{label}: refused but wrote Ar.csv"));
                    }
                }
                Outcome::Accepted => {
                    // Some edits leave a valid system (1e-320 is a number); it must be whole.
                    if !out.join("Tr.csv").exists() {
                        bad.push(format!("{label}: exit 0 without Tr.csv"));
                    }
                }
                other => bad.push(format!("{label}: {other:?}\n{}", r.stderr)),
            }
        }
    }
    let _ = std::fs::remove_dir_all(case.parent().unwrap());
    assert!(refused > 20, "{refused} refused");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// `text` with every value of attribute `attr` (e.g. `xyz="`) rewritten by `f`, or only the
/// first when `first` is set.
fn edit_attr(text: &str, attr: &str, first: bool, f: impl Fn(&str) -> String) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find(attr) {
        let v0 = i + attr.len();
        let v1 = v0 + rest[v0..].find('"').unwrap_or(0);
        out.push_str(&rest[..v0]);
        out.push_str(&f(&rest[v0..v1]));
        rest = &rest[v1..];
        if first {
            break;
        }
    }
    out.push_str(rest);
    out
}

fn scaled(v: &str, k: f64) -> String {
    v.split_whitespace()
        .map(|x| {
            x.parse::<f64>()
                .map_or(x.to_string(), |x| format!("{}", x * k))
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Edits of the humanoid URDF, and whether each must be refused (a change of units may run
/// or be refused, but never panic or hang).
fn urdf_mutations(urdf: &str) -> Vec<(&'static str, String, bool)> {
    let value_of = |attr: &str, from_end: bool| {
        let at = if from_end {
            urdf.rfind(attr)
        } else {
            urdf.find(attr)
        }
        .unwrap()
            + attr.len();
        (at, at + urdf[at..].find('"').unwrap())
    };
    let (p0, p1) = value_of("<parent link=\"", false);
    let (r0, r1) = value_of("<link name=\"", false);
    let (c0, c1) = value_of("<child link=\"", true);
    let mut missing = urdf.to_string();
    missing.replace_range(p0..p1, "nowhere");
    let mut looped = urdf.to_string();
    looped.replace_range(c0..c1, &urdf[r0..r1]);
    vec![
        ("empty", String::new(), true),
        ("truncated", urdf[..urdf.len() / 2].to_string(), true),
        (
            "garbage",
            "<robot name=\"x\"><<>>&&</robot".to_string(),
            true,
        ),
        ("no links", "<robot name=\"x\"></robot>".to_string(), true),
        ("a missing parent", missing, true),
        ("a loop (the last joint's child is the root)", looped, true),
        (
            "a NaN mass",
            edit_attr(urdf, "<mass value=\"", true, |_| "nan".into()),
            true,
        ),
        (
            "a negative mass",
            edit_attr(urdf, "<mass value=\"", true, |v| format!("-{v}")),
            true,
        ),
        (
            "an inertia that breaks the triangle inequality",
            edit_attr(urdf, "ixx=\"", true, |_| "1e3".into()),
            true,
        ),
        (
            "millimetres instead of metres (every origin x 1000)",
            edit_attr(urdf, "xyz=\"", false, |v| scaled(v, 1000.0)),
            false,
        ),
        (
            "grams instead of kilograms (every mass x 1000)",
            edit_attr(urdf, "<mass value=\"", false, |v| scaled(v, 1000.0)),
            false,
        ),
    ]
}

#[test]
fn mutated_urdfs_are_refused_with_a_message() {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_stance"));
    let case = case_dir("urdf");
    let urdf = std::fs::read_to_string(repo().join("studies/models/humanoid34.urdf")).unwrap();
    let study = shipped("tmsr_table1").replace("models/humanoid34.urdf", "mutated.urdf");
    let file = case.join("tmsr_table1.toml");
    std::fs::write(&file, study).unwrap();
    let mut bad = Vec::new();
    for (what, text, must_refuse) in urdf_mutations(&urdf) {
        std::fs::write(case.join("mutated.urdf"), &text).unwrap();
        let out = case.join("out");
        let _ = std::fs::remove_dir_all(&out);
        let r = run_bounded(
            &bin,
            &[&"study", &file, &"--quick", &"--fresh", &"--out", &out],
            BOUND,
        );
        match r.outcome {
            Outcome::Refused if !r.stderr.contains("mutated.urdf") => bad.push(format!(
                "{what}: the message does not name the URDF\n{}",
                r.stderr
            )),
            Outcome::Refused => {}
            Outcome::Accepted if !must_refuse => {}
            other => bad.push(format!("{what}: {other:?}\n{}", r.stderr)),
        }
    }
    let _ = std::fs::remove_dir_all(case.parent().unwrap());
    assert!(bad.is_empty(), "{}", bad.join("\n\n"));
}

/// `make fuzz MINUTES=N`: random mutations of every shipped file, each run in full, until the
/// time is up; prints the counts.
#[test]
#[ignore = "long: run with `make fuzz`"]
fn fuzz_for_minutes() {
    let minutes: f64 = std::env::var("STANCE_FUZZ_MINUTES")
        .ok()
        .and_then(|m| m.parse().ok())
        .unwrap_or(5.0);
    let seed: u64 = std::env::var("STANCE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        });
    // `load`: every mutation is only loaded and checked (thousands a minute); `full`: run too.
    let full = std::env::var("STANCE_FUZZ_RUN").map_or(true, |r| r != "load");
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_stance"));
    let case = case_dir("fuzz");
    let texts: Vec<String> = STUDIES.iter().map(|s| shipped(s)).collect();
    let mut rng = Rng(seed | 1);
    let mut tally = Tally::default();
    let start = Instant::now();
    let mut per_study = vec![0usize; STUDIES.len()];
    while start.elapsed().as_secs_f64() < minutes * 60.0 {
        let k = (rng.uniform() * STUDIES.len() as f64) as usize % STUDIES.len();
        let m = mutate(&texts[k], &mut rng);
        per_study[k] += 1;
        check_study(&bin, STUDIES[k], &m, &case, &mut || full, BOUND, &mut tally);
    }
    let _ = std::fs::remove_dir_all(case.parent().unwrap());
    let mode = if full { "full runs" } else { "load only" };
    println!("seed {seed}, {minutes} min, {mode}: {}", tally.report());
    for (s, n) in STUDIES.iter().zip(&per_study) {
        println!("  {s}: {n}");
    }
    assert!(tally.bad.is_empty(), "{}", tally.bad.join("\n\n"));
}

#[test]
fn the_number_scanner_skips_names_strings_and_comments() {
    let line = r#"theta2 = [0.1, -2e-3, 3] # 4"#;
    let got: Vec<&str> = numbers(line).iter().map(|&(s, e)| &line[s..e]).collect();
    assert_eq!(got, ["0.1", "-2e-3", "3"]);
    let line = r#"urdf = "models/h34.urdf"  x = 1_000"#;
    let got: Vec<&str> = numbers(line).iter().map(|&(s, e)| &line[s..e]).collect();
    assert_eq!(got, ["1_000"]);
}
