//! Pose optimisation and the CLI helpers: the least-effort pose against a brute-force scan of the
//! same constrained problem, the closed-form theta1 completion, settings parsing, and errors.

use std::f64::consts::PI;

use stance::pendulum::cli::{bounds_json, parse_strategies, pose_json};
use stance::pendulum::pose::{complete, effort, effort_pose, max_com_height, violation};
use stance::pendulum::{Model, Settings, Strategy};

fn atlas() -> Model {
    Model::atlas3(9.81).unwrap()
}

#[test]
fn completion_meets_the_height_on_both_branches() {
    let m = atlas();
    for rest in [[0.3, 0.4], [1.2, 1.6], [2.0, 2.5]] {
        for branch in [1.0, -1.0] {
            if let Ok(th) = complete(&m, &rest, 0.7, branch) {
                let c = m.com(&th).unwrap();
                assert!((c.y - 0.7).abs() < 1e-12);
                assert!(
                    c.x * branch >= -1e-12,
                    "branch {branch} puts the CoM on its side"
                );
            }
        }
    }
    assert!(
        complete(&m, &[0.0, 0.0], 1.0, 1.0).is_err(),
        "above the upright height"
    );
}

#[test]
fn least_effort_pose_beats_a_brute_force_scan() {
    let m = atlas();
    let s = Settings::default();
    for y in [0.66, 0.86] {
        let p = effort_pose(&m, y, &s).unwrap();
        assert!((p.y_com - y).abs() < 1e-9);
        assert_eq!(violation(&m, &p.theta, &s), 0.0);
        let mut best = f64::INFINITY;
        let k = 200;
        for i in 0..=k {
            for j in 0..=k {
                let rest = [PI * i as f64 / k as f64, PI * j as f64 / k as f64];
                for b in [1.0, -1.0] {
                    if let Ok(th) = complete(&m, &rest, y, b)
                        && violation(&m, &th, &s) == 0.0
                    {
                        best = best.min(effort(&m, &th).unwrap());
                    }
                }
            }
        }
        assert!(
            p.effort <= best * (1.0 + 1e-9),
            "y = {y}: optimiser {} vs scan {best}",
            p.effort
        );
    }
}

#[test]
fn settings_parse_with_defaults_and_reject_unknown_keys() {
    let s: Settings = toml::from_str("p_tol = 0.5\n[pose]\nrobust_grid = 3\n").unwrap();
    assert_eq!(s.p_tol, 0.5);
    assert_eq!(s.pose.robust_grid, 3);
    assert_eq!(s.rot, [-0.04, 0.18]);
    assert_eq!(s.dt, 1e-3);
    let e = toml::from_str::<Settings>("p_tolerance = 0.5\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("p_tolerance"), "{e}");
    let bad = Settings {
        rot: [0.1, 0.05],
        ..Settings::default()
    };
    assert!(bad.validate().is_err());
}

#[test]
fn cli_helpers_return_json_and_clear_errors() {
    let s = Settings {
        p_tol: 0.5,
        ..Settings::default()
    };
    let pose = [0.35461729079783477, 1.2473321266723278, 1.6095778289890204];
    let v = bounds_json(&pose, &[Strategy::Lqr], "atlas3", &s).unwrap();
    assert_eq!(v.len(), 1);
    assert_eq!(v[0]["strategy"], "lqr");
    assert!(v[0]["p_plus"].as_f64().unwrap() > 10.0 && v[0]["p_minus"].as_f64().unwrap() < -5.0);
    let e = bounds_json(&pose[..2], &[Strategy::Lqr], "atlas3", &s)
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected 3"), "{e}");
    assert!(bounds_json(&pose, &[Strategy::Lqr], "nao", &s).is_err());
    assert!(
        parse_strategies("lqr,foo")
            .unwrap_err()
            .to_string()
            .contains("foo")
    );
    assert_eq!(
        parse_strategies("lqr, ATR,utr").unwrap(),
        Strategy::ALL.to_vec()
    );
    let p = pose_json(0.76, "sse", "atlas3", &s).unwrap();
    assert!((p["y_com"].as_f64().unwrap() - 0.76).abs() < 1e-9);
    assert_eq!(p["theta"].as_array().unwrap().len(), 3);
    let e = pose_json(0.76, "fastest", "atlas3", &s)
        .unwrap_err()
        .to_string();
    assert!(e.contains("fastest") && e.contains("sse"), "{e}");
    let e = pose_json(1.5, "sse", "atlas3", &s).unwrap_err().to_string();
    assert!(
        e.contains("not reachable") && e.contains(&format!("{:.4}", max_com_height(&atlas()))),
        "{e}"
    );
}
