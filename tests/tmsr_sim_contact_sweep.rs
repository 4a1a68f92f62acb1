//! `tmsr_sim`'s `[contact_sweep]` end to end: at the study's own contact it repeats the
//! experiments run for run; at another setting it gives what the study gives with those springs
//! and dampers written into `[run.sim.contact]`; its tally agrees with the claims; its
//! integrator check reruns the study's reference runs at the study's contact; and a bad grid is
//! an error that names the key before anything is written.

use std::collections::BTreeMap;
use std::path::Path;

#[path = "common/tmsr_sim_quick.rs"]
mod tmsr_sim_quick;
use tmsr_sim_quick::quick_study;

/// A CSV file's rows as column -> value maps.
fn rows(file: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(file).unwrap();
    let h = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            h.iter()
                .zip(rec.iter())
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// What a run is compared by: outcome, failure, its time, peak foot force, lift threshold.
fn run_key(row: &BTreeMap<String, String>) -> [String; 5] {
    [
        "outcome",
        "failure",
        "failure_time_s",
        "peak_foot_force_N",
        "succeeds_from_lift_height_m",
    ]
    .map(|k| row[k].clone())
}

/// Whether two rows (of any of the sweep's tables) are the same run: setting and experiment.
fn same_run(a: &BTreeMap<String, String>, b: &BTreeMap<String, String>) -> bool {
    [
        "sole_scale",
        "stiffness_scale",
        "damping_scale",
        "friction",
        "experiment",
    ]
    .iter()
    .all(|k| a[*k] == b[*k])
}

/// The rows of contact_sweep_integrator_steps.csv for one checked run (a row of
/// contact_sweep_integrator_check.csv).
fn steps_of<'a>(
    steps: &'a [BTreeMap<String, String>],
    run: &BTreeMap<String, String>,
) -> Vec<&'a BTreeMap<String, String>> {
    steps.iter().filter(|s| same_run(s, run)).collect()
}

/// experiments.csv's rows under the study's (edge) rule, by experiment.
fn experiments(sim: &Path) -> BTreeMap<String, [String; 5]> {
    rows(&sim.join("experiments.csv"))
        .into_iter()
        .filter(|r| r["rule"] == "edge")
        .map(|r| (r["experiment"].clone(), run_key(&r)))
        .collect()
}

/// contact_sweep.csv's rows at one sole and stiffness scale (damping x1, friction 0.8), by
/// experiment.
fn swept(sim: &Path, sole_scale: &str, stiffness_scale: &str) -> BTreeMap<String, [String; 5]> {
    rows(&sim.join("contact_sweep.csv"))
        .into_iter()
        .filter(|r| {
            r["sole_scale"] == sole_scale
                && r["stiffness_scale"] == stiffness_scale
                && r["damping_scale"] == "1.0"
                && r["friction"] == "0.8"
        })
        .map(|r| (r["experiment"].clone(), run_key(&r)))
        .collect()
}

#[test]
fn the_sweep_repeats_the_study_at_its_contact_and_matches_a_rerun_elsewhere() {
    let tmp = std::env::temp_dir().join(format!("stance-contact-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    // The shipped quick grid: sole x1 and x1.5, stiffness x0.3, x1 and x3, damping x1,
    // friction 0.8.
    let sim = quick_study(&tmp.join("a"), |t| t);
    let ours = experiments(&sim);
    assert_eq!(ours.len(), 15, "{ours:?}");
    assert_eq!(swept(&sim, "1.0", "1.0"), ours, "the study's own contact");
    let at3 = swept(&sim, "1.5", "3.0");
    assert_eq!(at3.len(), 15);
    assert_ne!(
        at3, ours,
        "a larger sole on stiffer springs changes some run"
    );

    // The tally at the study's contact counts the paper claims that reproduce.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("summary.json")).unwrap()).unwrap();
    let claims = summary["claims"].as_array().unwrap();
    let names: Vec<String> = rows(&sim.join("contact_sweep.csv"))
        .into_iter()
        .filter(|r| {
            r["sole_scale"] == "1.0" && r["stiffness_scale"] == "1.0" && r["claim_kind"] == "paper"
        })
        .map(|r| r["experiment"].clone())
        .collect();
    let reproduced = names
        .iter()
        .filter(|n| {
            claims.iter().any(|c| {
                c["id"] == format!("tmsr_sim_{n}").as_str() && c["verdict"] == "reproduced"
            })
        })
        .count();
    let settings = rows(&sim.join("contact_sweep_settings.csv"));
    let own = settings
        .iter()
        .find(|r| r["sole_scale"] == "1.0" && r["stiffness_scale"] == "1.0")
        .unwrap();
    assert_eq!(own["paper_outcomes"], names.len().to_string());
    assert_eq!(own["paper_outcomes_holding"], reproduced.to_string());
    let claim = claims
        .iter()
        .find(|c| c["id"] == "tmsr_sim_contact_sweep")
        .expect("the sweep's claim");
    assert!(
        claim["ours"].as_str().unwrap().ends_with(&format!(
            "; {reproduced} of {} at the study's own contact",
            names.len()
        )),
        "{claim}"
    );

    // A run that fails before its motion starts (every motion starts at 0.1 s) is flagged, and
    // the claim says so exactly when some run is.
    let all = rows(&sim.join("contact_sweep.csv"));
    let mut standing = 0;
    for r in &all {
        let early = r["failure_time_s"]
            .parse::<f64>()
            .is_ok_and(|t| t < 0.1 && r["outcome"] == "failure");
        assert_eq!(r["fails_before_motion"] == "true", early, "{r:?}");
        standing += usize::from(early);
    }
    let why = claim["why"].as_str().unwrap();
    assert_eq!(
        why.contains("fail before their motion starts"),
        standing > 0,
        "{standing} runs fail standing: {why}"
    );

    // The integrator check reruns each sole and stiffness once (damping x1, friction 0.8) under
    // the explicit 0.1 ms step. At the study's own contact those are [integrator_check]'s
    // reference runs, run for run, and its study-step columns are the sweep's own runs.
    let check = rows(&sim.join("contact_sweep_integrator_check.csv"));
    assert_eq!(
        check.len(),
        6 * 15,
        "two soles x three stiffnesses x 15 experiments"
    );
    let under_reference = |r: &BTreeMap<String, String>| {
        let key = ["reference_outcome", "reference_failure_time_s"].map(|k| r[k].clone());
        (r["experiment"].clone(), key)
    };
    let reference: BTreeMap<String, [String; 2]> =
        rows(&sim.join("integrator_check_experiments.csv"))
            .iter()
            .filter(|r| r["rule"] == "edge")
            .map(under_reference)
            .collect();
    let at_own: BTreeMap<String, [String; 2]> = check
        .iter()
        .filter(|r| r["sole_scale"] == "1.0" && r["stiffness_scale"] == "1.0")
        .map(under_reference)
        .collect();
    assert_eq!(
        at_own, reference,
        "the study's contact under the reference step"
    );
    for r in &check {
        let swept_run = all
            .iter()
            .find(|a| same_run(a, r))
            .expect("every checked run is a run of the sweep");
        assert_eq!(r["outcome"], swept_run["outcome"], "{r:?}");
        assert_eq!(r["fails_before_motion"], swept_run["fails_before_motion"]);
        assert_eq!(
            r["same_outcome"] == "true",
            r["outcome"] == r["reference_outcome"]
        );
    }
    let differ = check
        .iter()
        .filter(|r| r["same_outcome"] == "false")
        .count();
    // The shipped check's finer step (confirm_dt) reruns exactly the runs the two steps end
    // differently; a disagreement it settles for the study's step is the reference's.
    let mut reference_wrong = 0;
    for r in &check {
        assert_eq!(
            r["finer_outcome"].is_empty(),
            r["same_outcome"] == "true",
            "{r:?}"
        );
        reference_wrong +=
            usize::from(r["same_outcome"] == "false" && r["finer_outcome"] == r["outcome"]);
    }
    // Every step each disagreement ran at: the study's, the study's integrator at the shipped
    // fractions of its step, the reference's and the finer one, each as the check saw it.
    let steps = rows(&sim.join("contact_sweep_integrator_steps.csv"));
    assert_eq!(steps.len(), differ * 7, "{steps:?}");
    for r in check.iter().filter(|r| r["same_outcome"] == "false") {
        let at = steps_of(&steps, r);
        let by_step = |step: &str| {
            at.iter()
                .filter(|s| s["step"] == step)
                .map(|s| (s["dt_s"].parse::<f64>().unwrap(), s["outcome"].clone()))
                .collect::<Vec<_>>()
        };
        assert_eq!(by_step("study"), [(1e-3, r["outcome"].clone())]);
        assert_eq!(
            by_step("reference"),
            [(1e-4, r["reference_outcome"].clone())]
        );
        assert_eq!(by_step("finer"), [(5e-5, r["finer_outcome"].clone())]);
        let smaller: Vec<f64> = by_step("study, smaller step").iter().map(|s| s.0).collect();
        assert_eq!(smaller.len(), 4);
        for (dt, want) in smaller.iter().zip([5e-4, 2.5e-4, 1e-4, 5e-5]) {
            assert!((dt - want).abs() < 1e-15, "{smaller:?}");
        }
    }
    let check_claim = claims
        .iter()
        .find(|c| c["id"] == "tmsr_sim_contact_sweep_integrator")
        .expect("the check's claim");
    let check_why = check_claim["why"].as_str().unwrap_or("");
    assert_eq!(
        check_why.contains("The disagreements the study's integrator (implicit) ends as"),
        differ > 0,
        "{check_claim}"
    );
    assert_eq!(
        check_claim["verdict"] == "reproduced",
        differ == reference_wrong,
        "{check_claim}"
    );
    // The figure rings the soles and stiffnesses where the reference, confirmed by the finer
    // step, ends runs otherwise, and only there.
    let svg = std::fs::read_to_string(sim.join("contact_sweep.svg")).unwrap();
    assert_eq!(
        svg.contains("integrator check: the reference ends runs otherwise"),
        differ > reference_wrong,
        "{differ} checked runs differ, {reference_wrong} of them the reference's error"
    );
    if differ > 0 {
        assert!(
            check_claim["ours"]
                .as_str()
                .unwrap()
                .starts_with(&format!("{differ} of 90 differ")),
            "{check_claim}"
        );
        assert!(
            check_claim["ours"].as_str().unwrap().contains(&format!(
                "at explicit 0.05 ms, {reference_wrong} of the {differ} end as under the \
                 study's step"
            )),
            "{check_claim}"
        );
        assert!(why.contains("an outcome is the integrator's"), "{why}");
    }

    // The (sole x1.5, stiffness x3) setting is the study with that sole, those springs and
    // those dampers in [run.sim.contact].
    let damping = 400.0 * 3.0f64.sqrt();
    let sim3 = quick_study(&tmp.join("b"), |t| {
        let t = t
            .replace(
                "sole_front = 0.16 ",
                &format!("sole_front = {:?} ", 0.16 * 1.5),
            )
            .replace(
                "sole_back = -0.06 ",
                &format!("sole_back = {:?} ", -0.06 * 1.5),
            )
            .replace(
                "sole_half_width = 0.05\n",
                &format!("sole_half_width = {:?}\n", 0.05 * 1.5),
            )
            .replace("normal_stiffness = 1.0e5 ", "normal_stiffness = 3.0e5 ")
            .replace(
                "tangential_stiffness = 1.0e5",
                "tangential_stiffness = 3.0e5",
            )
            .replace(
                "normal_damping = 400.0 ",
                &format!("normal_damping = {damping:?} "),
            )
            .replace(
                "tangential_damping = 400.0",
                &format!("tangential_damping = {damping:?}"),
            )
            .replace(
                "[contact_sweep]\nenabled = true",
                "[contact_sweep]\nenabled = false",
            );
        assert_eq!(t.matches("3.0e5").count(), 2, "the contact keys moved");
        assert!(!t.contains("sole_front = 0.16 ") && !t.contains("sole_half_width = 0.05\n"));
        t
    });
    assert!(!sim3.join("contact_sweep.csv").exists());
    assert_eq!(experiments(&sim3), at3);
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn each_disagreement_runs_at_every_step_and_the_finer_step_decides_it() {
    let tmp = std::env::temp_dir().join(format!("stance-contact-steps-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    // A reference too coarse to agree everywhere, and as its finer step the study's own
    // (implicit 1 ms): each disagreement's finer run is then the study's run again, so it must
    // end exactly as the study's step does, and every disagreement is the reference's where
    // the finer step has converged. Its half step is the study's half step again, so whether
    // it has converged can be read off the study's two rows.
    let shipped = "integrator_check = { integrator = \"explicit\", dt = 1e-4, confirm_dt = 5e-5, \
                   confirm_dt_fractions = [0.5], study_dt_fractions = [0.5, 0.25, 0.1, 0.05] }";
    // Checked at two dampings: each sole and stiffness counts the runs of both.
    let quick_grid = "damping_scales = [1.0], friction = [0.8] }";
    let sim = quick_study(&tmp, |t| {
        assert!(t.contains(shipped), "the shipped check moved");
        assert_eq!(t.matches(quick_grid).count(), 1, "the quick grid moved");
        t.replace(
            shipped,
            "integrator_check = { integrator = \"implicit\", dt = 1e-2, confirm_dt = 1e-3, \
             confirm_dt_fractions = [0.5], study_dt_fractions = [0.5], damping_scales = \"all\" }",
        )
        .replace(
            quick_grid,
            "damping_scales = [1.0, 2.0], friction = [0.8] }",
        )
    });
    let check = rows(&sim.join("contact_sweep_integrator_check.csv"));
    let differ: Vec<&BTreeMap<String, String>> = check
        .iter()
        .filter(|r| r["same_outcome"] == "false")
        .collect();
    assert!(
        !differ.is_empty(),
        "the 10 ms reference agrees with the 1 ms step on all {} quick runs: this test needs a \
         coarser one",
        check.len()
    );
    // Every run of the sweep is checked: both dampings, every sole and stiffness.
    let swept = rows(&sim.join("contact_sweep.csv"));
    assert_eq!(check.len(), swept.len());
    for d in ["1.0", "2.0"] {
        let at =
            |t: &[BTreeMap<String, String>]| t.iter().filter(|r| r["damping_scale"] == d).count();
        assert_eq!(at(&check), swept.len() / 2, "damping x{d}");
    }
    let steps = rows(&sim.join("contact_sweep_integrator_steps.csv"));
    assert_eq!(steps.len(), differ.len() * 5, "{steps:?}");
    let mut unconverged = 0;
    for r in &differ {
        assert_eq!(r["finer_outcome"], r["outcome"], "{r:?}");
        assert_eq!(r["finer_failure_time_s"], r["failure_time_s"], "{r:?}");
        let at = steps_of(&steps, r);
        let step = |name: &str| {
            let s: Vec<&&BTreeMap<String, String>> =
                at.iter().filter(|s| s["step"] == name).collect();
            assert_eq!(s.len(), 1, "{name}: {at:?}");
            s[0]
        };
        let (study, finer) = (step("study"), step("finer"));
        // The same run twice: every field that describes it agrees.
        let same = |a: &BTreeMap<String, String>, b: &BTreeMap<String, String>| {
            for k in [
                "integrator",
                "dt_s",
                "outcome",
                "failure",
                "peak_foot_force_N",
            ] {
                assert_eq!(a[k], b[k], "{k}: {at:?}");
            }
        };
        same(study, finer);
        let reference = step("reference");
        assert_eq!(
            (reference["integrator"].as_str(), reference["dt_s"].as_str()),
            ("implicit", "0.01")
        );
        assert_eq!(reference["outcome"], r["reference_outcome"]);
        let smaller = step("study, smaller step");
        assert_eq!(
            (smaller["integrator"].as_str(), smaller["dt_s"].as_str()),
            ("implicit", "0.0005")
        );
        let finest = step("finer, smaller step");
        same(smaller, finest);
        // Converged: at 1 and 0.5 ms both survive with peak foot forces within 2 %, or both
        // fail by the same kind of rule at failure times within 2 % (or one 1 ms step).
        let num = |s: &BTreeMap<String, String>, k: &str| s[k].parse::<f64>().unwrap();
        let converged = finer["outcome"] == finest["outcome"]
            && if finer["outcome"] == "success" {
                let (a, b) = (
                    num(finer, "peak_foot_force_N"),
                    num(finest, "peak_foot_force_N"),
                );
                (a - b).abs() <= 0.02 * a.max(b)
            } else {
                let (a, b) = (num(finer, "failure_time_s"), num(finest, "failure_time_s"));
                failure_kind(&finer["failure"]) == failure_kind(&finest["failure"])
                    && (a - b).abs() <= (0.02 * a.max(b)).max(1e-3)
            };
        assert_eq!(r["finer_converged"], converged.to_string(), "{at:?}");
        unconverged += usize::from(!converged);
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("summary.json")).unwrap()).unwrap();
    let claim = summary["claims"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "tmsr_sim_contact_sweep_integrator")
        .unwrap();
    // Every disagreement sides with the study's step; it is proven only where the finer step
    // has converged.
    let verdict = if unconverged == 0 {
        "reproduced"
    } else {
        "undecided"
    };
    assert_eq!(claim["verdict"], verdict, "{claim}");
    assert_eq!(
        summary["contact_sweep_integrator_check"]["finer_unconverged"],
        unconverged
    );
    let n = differ.len();
    let (said, ours) = (
        claim["claim"].as_str().unwrap(),
        claim["ours"].as_str().unwrap(),
    );
    assert!(said.contains("(damping x1/x2, friction 0.8;"), "{said}");
    assert!(
        ours.starts_with(&format!("{n} of {} differ, at ", check.len())),
        "{ours}"
    );
    assert_eq!(
        summary["contact_sweep_integrator_check"]["damping_scales"],
        serde_json::json!([1.0, 2.0])
    );
    let why = claim["why"].as_str().unwrap();
    // The quick runs fail by a toe lift at both steps (their peaks 2-4 % apart): whether
    // their failure times are within 2 % may move with the build, so the Why is checked
    // either way.
    let decided = n - unconverged;
    let rerun = "Rerun under the reference integrator at 0.5 ms, ";
    if decided == 0 {
        assert!(
            why.starts_with(&format!(
                "{rerun}none of the {n} disagreements ends as at the next larger step"
            )) && why.ends_with("so the finer step decides none of them."),
            "{why}"
        );
    } else {
        assert!(
            why.starts_with(&format!(
                "{rerun}{decided} of the {n} disagreements end as at the next larger step"
            )) && why.contains(&format!(
                "The finer step (implicit 1 ms) ends {decided} of the {decided} disagreements \
                 as the study's step does"
            )) && why.contains("there the reference (implicit 10 ms) had not converged")
                && why.contains("at smaller steps: 0.5 ms: "),
            "{why}"
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn a_bad_grid_names_its_key_and_writes_nothing() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("studies/tmsr_sim.toml")).unwrap();
    let tmp = std::env::temp_dir().join(format!("stance-contact-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    for (bad, expected) in [
        ("stiffness_scales = []", "non-empty list"),
        ("stiffness_scales = [1.0, 0.0]", "finite numbers > 0"),
        ("damping_scales = [-1.0]", "finite numbers >= 0"),
        ("friction = [0.8, -0.1]", "finite numbers >= 0"),
        ("sole_scales = [0.0]", "finite numbers > 0"),
        (
            "integrator_check = { integrator = \"explicit\", dt = 0.0 }",
            "expected a finite number > 0",
        ),
        (
            "integrator_check = { integrator = \"explicit\" }",
            "missing field `dt`",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, confirm_dt = 1e-4 }",
            "must be below dt",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, confirm_dt = -1e-5 }",
            "expected a finite number > 0",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, confirm_dt = 5e-5, \
             study_dt_fractions = [0.5, 1.0] }",
            "strictly between 0 and 1",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, study_dt_fractions = \
             [0.5] }",
            "needs confirm_dt",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, confirm_dt = 5e-5, \
             confirm_dt_fractions = [0.0] }",
            "0 is not a fraction of confirm_dt",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, confirm_dt_fractions = \
             [0.5] }",
            "confirm_dt_fractions needs confirm_dt",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, damping_scales = \
             [1.0, 3.0] }",
            "damping_scales has 3, which is not on the grid",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, damping_scales = \
             \"each\" }",
            "expected \"all\" or a list",
        ),
        (
            "integrator_check = { integrator = \"explicit\", dt = 1e-4, friction = [0.9] }",
            "friction has 0.9, which is not on the grid",
        ),
    ] {
        let key = bad.split(' ').next().unwrap();
        // The key inside [contact_sweep] (`friction` is a [run.sim.contact] key too).
        let at = text.find("\n[contact_sweep]\n").unwrap();
        let line = text[at..]
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("the shipped [contact_sweep] sets {key}"));
        let edited = format!("{}{}", &text[..at], text[at..].replacen(line, bad, 1));
        let file = tmp.join("tmsr_sim.toml");
        std::fs::write(&file, edited).unwrap();
        let out = tmp.join("out");
        let opts = stance::study::RunOptions {
            out: out.clone(),
            jobs: Some(1),
            fresh: true,
            ..Default::default()
        };
        let err = format!(
            "{:#}",
            stance::study::run_files(&[file], &opts).unwrap_err()
        );
        assert!(
            err.contains("tmsr_sim.toml")
                && err.contains("line")
                && err.contains(key)
                && err.contains(expected),
            "{bad}: {err}"
        );
        assert!(!out.exists(), "{bad}: nothing may be written");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// A failure's text without its foot and numbers: "l_sole toe edge lifted 5.0 mm" is "toe
/// edge", "foot normal force 1082 N exceeds the limit 1074 N" is "foot normal force N exceeds
/// the limit N".
fn failure_kind(failure: &str) -> String {
    let words: Vec<&str> = failure.split_whitespace().collect();
    match words.iter().position(|&w| w == "edge") {
        Some(i) if i > 0 => format!("{} edge", words[i - 1]),
        _ => words
            .iter()
            .filter(|w| !w.chars().any(|c| c.is_ascii_digit()))
            .copied()
            .collect::<Vec<_>>()
            .join(" "),
    }
}
