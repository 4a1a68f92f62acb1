//! `tmsr_sim`'s `[lift_sweep]` end to end: each experiment's reported lift threshold predicts
//! its outcome at another `lift_height`, and the study rerun at that height agrees, run by run;
//! so does the push scan's table over lift heights, push by push.

use stance::humanoid::closed_loop::LiftThreshold;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[path = "common/tmsr_sim_quick.rs"]
mod tmsr_sim_quick;

/// The positions of the named columns in a CSV file's header.
fn columns<R: std::io::Read, const N: usize>(
    r: &mut csv::Reader<R>,
    names: [&str; N],
) -> [usize; N] {
    let h = r.headers().unwrap().clone();
    names.map(|name| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
    })
}

/// The shipped study file with `lift_height` replaced when given and `edit` applied, run quick
/// into `dir/out`; returns the study's output folder.
fn quick_study(
    dir: &Path,
    lift_height: Option<f64>,
    edit: impl FnOnce(String) -> String,
) -> PathBuf {
    tmsr_sim_quick::quick_study(dir, |mut text| {
        assert!(
            text.contains("lift_height = 0.005 "),
            "the study's lift height moved"
        );
        if let Some(h) = lift_height {
            text = text.replace("lift_height = 0.005 ", &format!("lift_height = {h:e} "));
        }
        edit(text)
    })
}

/// The quick study at `lift_height` (the file's when None) into `dir/out`; returns
/// experiments.csv's edge-rule rows by experiment: (outcome, threshold).
fn run(dir: &Path, lift_height: Option<f64>) -> BTreeMap<String, (bool, LiftThreshold)> {
    let sim = quick_study(dir, lift_height, |t| t);
    let mut rows = BTreeMap::new();
    let mut r = csv::Reader::from_path(sim.join("experiments.csv")).unwrap();
    let [name, rule, outcome, from] = columns(
        &mut r,
        [
            "experiment",
            "rule",
            "outcome",
            "succeeds_from_lift_height_m",
        ],
    );
    for rec in r.records().map(|x| x.unwrap()) {
        if &rec[rule] != "edge" {
            continue;
        }
        let t = match &rec[from] {
            "never" => LiftThreshold::Never,
            "" => LiftThreshold::Unknown,
            v => LiftThreshold::From(v.parse().unwrap()),
        };
        rows.insert(rec[name].to_string(), (&rec[outcome] == "success", t));
    }
    // lift_sweep.csv says at the study's height what experiments.csv shows.
    let mut r = csv::Reader::from_path(sim.join("lift_sweep.csv")).unwrap();
    let [claim, paper, here] = columns(&mut r, ["claim", "paper", "holds_at_study_lift_height"]);
    let mut checked = 0;
    for rec in r.records().map(|x| x.unwrap()) {
        let Some(e) = rec[claim].strip_prefix("tmsr_sim_") else {
            continue;
        };
        let Some(&(success, _)) = rows.get(e) else {
            continue;
        };
        let paper = &rec[paper] == "succeeds";
        assert_eq!(&rec[here] == "true", success == paper, "{e}: {rec:?}");
        checked += 1;
    }
    assert!(checked > 5, "lift_sweep.csv lists the experiments");
    rows
}

#[test]
fn the_reported_thresholds_predict_the_outcomes_at_another_lift_height() {
    let tmp = std::env::temp_dir().join(format!("stance-lift-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let first = run(&tmp.join("a"), None);
    // Just below the highest lift under 5 mm: that run, which succeeded, must now fail.
    let below = first
        .values()
        .filter_map(|(_, t)| match t {
            LiftThreshold::From(h) if *h > 0.0 && *h < 0.005 => Some(*h),
            _ => None,
        })
        .fold(0.0, f64::max);
    assert!(
        below > 0.0,
        "some quick run lifts an edge but less than 5 mm: {first:?}"
    );
    let h1 = below * (1.0 - 1e-9);
    let second = run(&tmp.join("b"), Some(h1));
    let mut flipped = 0;
    for (name, (success, t)) in &first {
        assert_ne!(
            *t,
            LiftThreshold::Unknown,
            "{name} was judged to its horizon"
        );
        let (again, t2) = second[name];
        assert_eq!(Some(again), t.success_at(h1), "{name} at {h1} m");
        assert_eq!(
            t2, *t,
            "{name}: the threshold does not depend on lift_height"
        );
        flipped += usize::from(again != *success);
    }
    assert!(flipped > 0, "the new height changes some outcome");
    let _ = std::fs::remove_dir_all(&tmp);
}

/// The quick study with a push scan that lifts (20 N steps to 100 N, judged for 1 s), its
/// `lift_height` replaced, run into `dir/out`; returns push_scan.csv's outcomes by push and
/// push_scan_lift_sweep.csv's text.
fn run_push_scan(dir: &Path, lift_height: Option<f64>) -> (BTreeMap<String, bool>, String) {
    let sim = quick_study(dir, lift_height, |text| {
        let quick_scan = "max_force = 100.0, tolerance = 50.0, horizon = 0.3, scan_step = 50.0";
        assert!(text.contains(quick_scan), "the quick push scan moved");
        text.replace(
            quick_scan,
            "max_force = 100.0, tolerance = 50.0, horizon = 1.0, scan_step = 20.0",
        )
    });
    let mut r = csv::Reader::from_path(sim.join("push_scan.csv")).unwrap();
    let [push, outcome] = columns(&mut r, ["push_N", "outcome"]);
    let pushes = r
        .records()
        .map(|x| x.unwrap())
        .map(|rec| (rec[push].to_string(), &rec[outcome] == "success"))
        .collect();
    let table = std::fs::read_to_string(sim.join("push_scan_lift_sweep.csv")).unwrap();
    (pushes, table)
}

/// One row of push_scan_lift_sweep.csv: the heights it covers and whether it says push `f`
/// (N) is survived there.
struct Segment {
    from: f64,
    below: f64,
    first_failed: Option<f64>,
    survived_above: Vec<f64>,
}

impl Segment {
    fn survives(&self, f: f64) -> bool {
        self.first_failed.is_none_or(|x| f < x) || self.survived_above.contains(&f)
    }
}

fn segments(table: &str) -> Vec<Segment> {
    let mut r = csv::Reader::from_reader(table.as_bytes());
    let [from, below, failed, above] = columns(
        &mut r,
        [
            "lift_height_from_m",
            "lift_height_below_m",
            "first_failed_push_N",
            "survived_above_it_N",
        ],
    );
    r.records()
        .map(|x| x.unwrap())
        .map(|rec| Segment {
            from: rec[from].parse().unwrap(),
            below: match &rec[below] {
                "" => f64::INFINITY,
                v => v.parse().unwrap(),
            },
            first_failed: (!rec[failed].is_empty()).then(|| rec[failed].parse().unwrap()),
            survived_above: rec[above]
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect(),
        })
        .collect()
}

#[test]
fn the_push_scan_over_lift_heights_predicts_the_scan_at_another_height() {
    let tmp = std::env::temp_dir().join(format!("stance-lift-push-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let (at_study, table) = run_push_scan(&tmp.join("a"), None);
    let segs = segments(&table);
    // The table covers [0, inf) without gaps, and says at 5 mm what push_scan.csv shows.
    assert_eq!(segs[0].from, 0.0);
    assert!(segs.windows(2).all(|w| w[0].below == w[1].from));
    assert_eq!(segs.last().unwrap().below, f64::INFINITY);
    let seg_at = |h: f64| segs.iter().find(|s| s.from <= h && h < s.below).unwrap();
    for (f, ok) in &at_study {
        assert_eq!(
            seg_at(0.005).survives(f.parse().unwrap()),
            *ok,
            "{f} N at 5 mm"
        );
    }
    // Just below the highest segment boundary under 5 mm: some push flips.
    let boundary = segs
        .iter()
        .map(|s| s.from)
        .filter(|&h| h > 0.0 && h < 0.005)
        .fold(0.0, f64::max);
    assert!(
        boundary > 0.0,
        "some push lifts an edge, less than 5 mm: {table}"
    );
    let h1 = boundary * (1.0 - 1e-9);
    let (again, table_again) = run_push_scan(&tmp.join("b"), Some(h1));
    assert_eq!(
        table_again, table,
        "the thresholds do not depend on lift_height"
    );
    let mut flipped = 0;
    for (f, ok) in &again {
        assert_eq!(
            seg_at(h1).survives(f.parse().unwrap()),
            *ok,
            "{f} N at {h1} m"
        );
        flipped += usize::from(*ok != at_study[f]);
    }
    assert!(flipped > 0, "the new height changes some push's outcome");
    let _ = std::fs::remove_dir_all(&tmp);
}
