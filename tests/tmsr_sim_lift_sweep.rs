//! `tmsr_sim`'s `[lift_sweep]` end to end: each experiment's reported lift threshold predicts
//! its outcome at another `lift_height`, and the study rerun at that height agrees, run by run.

use stance::humanoid::closed_loop::LiftThreshold;
use std::collections::BTreeMap;
use std::path::Path;

/// The study file with its URDF made absolute and `lift_height` replaced, run quick into
/// `dir/out`; returns experiments.csv's edge-rule rows by experiment: (outcome, threshold).
fn run(dir: &Path, lift_height: Option<f64>) -> BTreeMap<String, (bool, LiftThreshold)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(root.join("studies/tmsr_sim.toml")).unwrap();
    let urdf = root.join("studies/models/humanoid34.urdf");
    text = text.replace(
        "urdf = \"models/humanoid34.urdf\"",
        &format!("urdf = {:?}", urdf.to_str().unwrap()),
    );
    assert!(
        text.contains("lift_height = 0.005 "),
        "the study's lift height moved"
    );
    if let Some(h) = lift_height {
        text = text.replace("lift_height = 0.005 ", &format!("lift_height = {h:e} "));
    }
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("tmsr_sim.toml");
    std::fs::write(&file, text).unwrap();
    let opts = stance::study::RunOptions {
        out: dir.join("out"),
        quick: true,
        jobs: Some(2),
        fresh: true,
        progress: false,
    };
    let outcomes = stance::study::run_files(&[file], &opts).unwrap();
    assert!(outcomes[0].error.is_none(), "{:?}", outcomes[0].error);
    let sim = dir.join("out/tmsr_sim");
    let mut rows = BTreeMap::new();
    let mut r = csv::Reader::from_path(sim.join("experiments.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (name, rule, outcome, from) = (
        col("experiment"),
        col("rule"),
        col("outcome"),
        col("succeeds_from_lift_height_m"),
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
    let mut checked = 0;
    for rec in r.records().map(|x| x.unwrap()) {
        let Some(e) = rec[0].strip_prefix("tmsr_sim_") else {
            continue;
        };
        let Some(&(success, _)) = rows.get(e) else {
            continue;
        };
        let paper = &rec[2] == "succeeds";
        assert_eq!(&rec[6] == "true", success == paper, "{e}: {rec:?}");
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
