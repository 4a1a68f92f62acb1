//! Bad settings of the pendulum studies and of `stance pendulum` are refused with a message that
//! names the file, the key and what was expected (issue 12), instead of panicking, hanging or
//! writing a report.

use std::path::{Path, PathBuf};

use stance::pendulum::Strategy;
use stance::pendulum::cli::{bounds_json, parse_strategies, pose_json};
use stance::pendulum::settings::Settings;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance-val-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `studies/<study>.toml` with `edit` applied, written as `<dir>/<study>.toml`.
fn edited(study: &str, dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("studies/{study}.toml"));
    let text = edit(std::fs::read_to_string(src).unwrap());
    let path = dir.join(format!("{study}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn replace(from: &'static str, to: &'static str) -> impl Fn(String) -> String {
    move |t: String| {
        assert!(t.contains(from), "the shipped file has `{from}`");
        t.replacen(from, to, 1)
    }
}

/// The load error of the edited study, which must name the file and every `words`.
fn load_error(name: &str, study: &str, edit: impl Fn(String) -> String, words: &[&str]) {
    let dir = scratch(name);
    let path = edited(study, &dir, edit);
    let err = format!("{:#}", stance::study::load(&path).unwrap_err());
    assert!(err.contains(&path.display().to_string()), "{err}");
    for w in words {
        assert!(err.contains(w), "`{w}` missing from: {err}");
    }
}

/// The error of the one study of a quick run of the edited file (it loads).
fn run_error(name: &str, study: &str, edit: impl Fn(String) -> String) -> String {
    let dir = scratch(name);
    let path = edited(study, &dir, edit);
    let opts = stance::study::RunOptions {
        out: dir.join("out"),
        quick: true,
        jobs: Some(1),
        fresh: true,
        ..Default::default()
    };
    let outcomes = stance::study::run_files(&[path], &opts).expect("the study file loads");
    let e = outcomes[0].error.as_ref().expect("the study fails");
    format!("{e:#}")
}

#[test]
fn infinite_p_max_is_a_load_error() {
    let edit = replace("[settings]\n", "[settings]\np_max = inf\n");
    load_error("pmax", "atr_poses", edit, &["p_max", "line", "finite"]);
}

#[test]
fn p_tol_above_p_max_is_a_load_error() {
    let edit = |t: String| format!("{t}\n[settings]\np_max = 1.0\np_tol = 2.0\n");
    load_error("ptol", "atr_locked", edit, &["p_tol", "p_max", "settings"]);
}

#[test]
fn non_finite_settings_and_response_values_are_load_errors() {
    let edit = replace("y_com = 0.76\n", "y_com = nan\n");
    load_error("ycom", "atr_response", edit, &["y_com", "finite"]);
    let edit = |t: String| format!("{t}\n[settings]\nhorizon = inf\n");
    load_error("horizon", "atr_response", edit, &["horizon", "finite"]);
}

#[test]
fn huge_chain_is_a_load_error_naming_the_limit() {
    let edit = replace("masses = 8\n", "masses = 1000000\n");
    load_error("masses", "hsv_demo", edit, &["masses", "200", "line"]);
}

#[test]
fn empty_sweep_lists_are_load_errors() {
    let edit = replace(
        "regularizations = [1e-12, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2]",
        "regularizations = []",
    );
    load_error("regs", "hsv_demo", edit, &["regularizations", "non-empty"]);
    let edit = replace("stick_heights = [0.66, 0.86]", "stick_heights = []");
    load_error("sticks", "atr_poses", edit, &["stick_heights", "non-empty"]);
    let edit = replace(
        "strategies = [\"atr\", \"utr\", \"lqr\"]\n",
        "strategies = []\n",
    );
    load_error("strats", "atr_response", edit, &["strategies", "non-empty"]);
    let edit = replace("count = 41", "count = 0");
    load_error("count", "atr_locked", edit, &["count", "from 1"]);
}

#[test]
fn huge_interval_check_range_fails_without_panicking() {
    let edit = replace("step = 0.5, range = 2.0", "step = 0.5, range = 1e20");
    let e = run_error("range", "atr_poses", edit);
    assert!(e.contains("interval_check") && e.contains("at most"), "{e}");
}

#[test]
fn unreachable_heights_fail_naming_both_limits() {
    let edit = replace(
        "heights = { from = 0.66, to = 0.86, count = 2 }",
        "heights = { from = 0.2, to = 0.86, count = 2 }",
    );
    let e = run_error("reach", "atr_poses", edit);
    assert!(e.contains("0.2 m") && e.contains("sweep.heights"), "{e}");
    assert!(e.contains("from about") && e.contains("up to"), "{e}");
}

#[test]
fn pendulum_cli_refuses_bad_poses_and_empty_strategy_lists() {
    let s = Settings::default();
    let e = bounds_json(&[3.0, 3.0, 3.0], &[Strategy::Lqr], "atlas3", &s)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--pose") && e.contains("theta1"), "{e}");
    let e = parse_strategies(",").unwrap_err().to_string();
    assert!(e.contains("--strategies"), "{e}");
    let e = pose_json(0.1, "sse", "atlas3", &s).unwrap_err().to_string();
    assert!(e.contains("from about") && e.contains("up to"), "{e}");
}

#[test]
fn settings_with_an_unbounded_bisection_are_refused() {
    for s in [
        Settings {
            p_max: f64::INFINITY,
            ..Settings::default()
        },
        Settings {
            p_tol: 500.0,
            ..Settings::default()
        },
        Settings {
            bracket_step: 0.0,
            ..Settings::default()
        },
    ] {
        assert!(s.validate().is_err(), "{s:?}");
    }
    // Resolutions below p_max x 1e-12: a bisection or bracket that rounding, not the
    // simulation, would end.
    let mut fine = Settings {
        p_tol: 1e-300,
        ..Settings::default()
    };
    let e = fine.validate().unwrap_err().to_string();
    assert!(e.contains("p_tol") && e.contains("p_max x 1e-12"), "{e}");
    fine.p_tol = Settings::default().p_max * 1e-12;
    fine.validate().unwrap();
    fine.bracket_step = 1e-300;
    let e = fine.validate().unwrap_err().to_string();
    assert!(e.contains("bracket_step"), "{e}");
    fine.bracket_step = 1.0;
    fine.pose.grid_p_tol = 1e-300;
    let e = fine.validate().unwrap_err().to_string();
    assert!(e.contains("pose.grid_p_tol"), "{e}");
}

#[test]
fn a_bisection_finer_than_rounding_is_a_load_error() {
    // The fuzzer's case: this ran for over 600 s when the bisection could not end.
    let edit = replace(
        "settings = { p_tol = 1.0, horizon = 2.5 }",
        "settings = { p_tol = 1e-300, horizon = 2.5 }",
    );
    load_error("ptol-fine", "atr_locked", edit, &["p_tol", "p_max x 1e-12"]);
    let edit = replace("tolerance = 2.0\n", "tolerance = 1e-300\n");
    load_error(
        "push-tol",
        "tmsr_sim",
        edit,
        &["push_bounds", "line", "tolerance", "max_force x 1e-12"],
    );
    let edit = replace("tolerance = 2.0\n", "tolerance = 500.0\n");
    load_error(
        "push-tol-big",
        "tmsr_sim",
        edit,
        &["tolerance", "must not exceed"],
    );
    let edit = replace("scan_step = 10.0", "scan_step = 1e-300");
    load_error(
        "push-scan",
        "tmsr_sim",
        edit,
        &["scan_step", "pushes per setup", "at most"],
    );
}

#[test]
fn invalid_msr_weights_and_tolerances_are_load_errors() {
    for (name, from, to, key) in [
        (
            "q-negative",
            "q_weight = 1.0",
            "q_weight = -1.0",
            "q_weight",
        ),
        ("r-zero", "r_weight = 1.0", "r_weight = 0.0", "r_weight"),
        (
            "tol-negative",
            "pole_tol = 1e-9 ",
            "pole_tol = -1.0 ",
            "pole_tol",
        ),
        (
            "margin-nan",
            "stability_margin = 0.0",
            "stability_margin = nan",
            "stability_margin",
        ),
    ] {
        load_error(
            name,
            "tmsr_table1",
            replace(from, to),
            &[key, "expected a finite number"],
        );
    }
    // A weight the Riccati solvers would square into an overflow is refused for its size,
    // not reported as "not positive definite".
    load_error(
        "r-huge",
        "tmsr_table1",
        replace("r_weight = 1.0", "r_weight = 1e308"),
        &["r_weight", "at most 1e150", "scale both down"],
    );
}
