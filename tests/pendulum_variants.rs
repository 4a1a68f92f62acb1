//! The readings the paper leaves open (UTR's scaling, the impulse model), the horizon check of
//! a bound, and the global optimality of the robust-pose search.

use stance::pendulum::bounds::{bounds_detail, horizon_limited};
use stance::pendulum::grf::{cop, grf};
use stance::pendulum::impulse::{velocity_jump, velocity_jump_as};
use stance::pendulum::model::Dynamics;
use stance::pendulum::pose::effort_pose;
use stance::pendulum::robust::{family_grid, grid_optimum, robust_pose};
use stance::pendulum::settings::{ImpulseModel, UtrScale};
use stance::pendulum::strategy::Mode;
use stance::pendulum::{Controller, Failure, Model, Settings, Strategy};

fn atlas() -> Model {
    Model::atlas3(9.81).unwrap()
}

const POSE: [f64; 3] = [0.35, 1.25, 1.61];

#[test]
fn utr_on_the_feedback_keeps_gravity_compensation_and_puts_the_cop_on_the_edge() {
    let m = atlas();
    let s = Settings {
        utr_scale: UtrScale::Feedback,
        ..Settings::default()
    };
    let ctrl = Controller::design(&m, &POSE, Strategy::Utr, &s).unwrap();
    let (th, thd) = (POSE, [1.0, 0.0, 0.0]);
    let mut dy = Dynamics::new(3);
    assert!(dy.eval(&m, &th, &thd));
    let mut lqr = [0.0; 3];
    ctrl.lqr_torque(&th, &thd, &mut lqr);
    let mut tau = [0.0; 3];
    let info = ctrl.control(&dy, &th, &thd, &mut tau);
    assert_eq!(info.mode, Mode::Adapted);
    assert!(info.fault.is_none(), "{info:?}");
    // tau = Phi + alpha (tau_LQR - Phi), with one alpha for every joint.
    for i in 0..3 {
        let want = ctrl.tau_star[i] + info.alpha * (lqr[i] - ctrl.tau_star[i]);
        assert!(
            (tau[i] - want).abs() < 1e-9,
            "joint {i}: {} vs {want}",
            tau[i]
        );
    }
    // The CoP from the Eq. 2 GRF, independently of the closed form, is on the front edge.
    let fy = grf(&m, &th, &thd, &tau).unwrap().y;
    assert!((cop(tau[0], fy) - s.rot[1]).abs() < 1e-10);
    // The literal reading scales Phi too, so the two alphas differ.
    let literal = Controller::design(&m, &POSE, Strategy::Utr, &Settings::default()).unwrap();
    let info_l = literal.control(&dy, &th, &thd, &mut tau);
    assert!(
        (info_l.alpha - info.alpha).abs() > 1e-3,
        "{} {}",
        info_l.alpha,
        info.alpha
    );
}

#[test]
fn the_com_momentum_impulse_moves_the_com_by_exactly_p_over_m() {
    let m = atlas();
    let p = 30.0;
    let shared = velocity_jump(&m, &POSE, p).unwrap();
    let exact = velocity_jump_as(&m, &POSE, p, ImpulseModel::ComMomentum).unwrap();
    let jx = m.com_jacobian_x(&POSE).unwrap();
    let v = jx.dot(&exact);
    assert!(
        (m.total_mass() * v - p).abs() < 1e-9 * p,
        "m v = {}",
        m.total_mass() * v
    );
    // Same direction; the mass-shared jump moves the CoM less (the links are coupled).
    let ratio = exact[0] / shared[0];
    assert!(ratio > 1.0);
    for i in 0..3 {
        assert!((exact[i] - ratio * shared[i]).abs() < 1e-9 * exact[i].abs().max(1.0));
    }
}

#[test]
fn a_bound_set_by_the_horizon_is_flagged_and_a_fall_is_not() {
    let m = atlas();
    // A short horizon: slow recoveries are cut off by the convergence rule.
    let s = Settings {
        horizon: 2.5,
        p_tol: 0.25,
        ..Settings::default()
    };
    let pose = effort_pose(&m, 0.66, &s).unwrap();
    let atr = Controller::design(&m, &pose.theta, Strategy::Atr, &s).unwrap();
    let d = bounds_detail(&m, &atr, &s, None).unwrap();
    assert_eq!(d.limit_plus, Some(Failure::NotConverged), "{d:?}");
    assert!(horizon_limited(&m, &atr, &s, &d).unwrap());
    // With twice the horizon the forward bound is larger than the flag's 2 p_tol.
    let long = Settings {
        horizon: 5.0,
        ..s.clone()
    };
    let d5 = bounds_detail(&m, &atr, &long, None).unwrap();
    assert!(
        d5.bounds.p_plus > d.bounds.p_plus + 2.0 * s.p_tol,
        "{d:?} {d5:?}"
    );
    // LQR's bounds end where its CoP leaves the RoT: a fall, never horizon-limited.
    let lqr = Controller::design(&m, &pose.theta, Strategy::Lqr, &s).unwrap();
    let d = bounds_detail(&m, &lqr, &s, None).unwrap();
    assert_eq!(d.limit_plus, Some(Failure::CopOutsideRot), "{d:?}");
    assert!(!horizon_limited(&m, &lqr, &s, &d).unwrap());
}

/// The flag re-bisects only the convergence-limited directions; the definition re-bisects both
/// with twice the horizon and compares each convergence-limited bound. They must agree, here on
/// a family grid's cells (some limited by a fall, some by the horizon) of every strategy.
#[test]
fn the_one_sided_horizon_check_agrees_with_both_bounds_rebisected() {
    let m = atlas();
    let nc = Some(Failure::NotConverged);
    let (mut flagged, mut limited, mut checked) = (0, 0, 0);
    // Short horizons, so that slow recoveries meet the convergence rule; at 3.5 s some of those
    // bounds no longer move with twice the horizon.
    for horizon in [2.5, 3.5] {
        let s = Settings {
            horizon,
            p_tol: 0.25,
            ..Settings::default()
        };
        let long = Settings {
            horizon: 2.0 * horizon,
            ..s.clone()
        };
        for y in [0.62, 0.76] {
            let grid = family_grid(&m, y, &Strategy::ALL, &s, 4, s.p_tol).unwrap();
            for cell in grid.cells.iter().step_by(2) {
                let theta = stance::pendulum::robust::family_pose(&m, y, cell).unwrap();
                for st in Strategy::ALL {
                    let Ok(ctrl) = Controller::design(&m, &theta, st, &s) else {
                        continue;
                    };
                    let d = bounds_detail(&m, &ctrl, &s, None).unwrap();
                    let again = bounds_detail(&m, &ctrl, &long, Some(d.bounds)).unwrap();
                    let moved = |a: f64, b: f64| (a - b).abs() > 2.0 * s.p_tol;
                    let definition = (d.limit_plus == nc
                        && moved(d.bounds.p_plus, again.bounds.p_plus))
                        || (d.limit_minus == nc && moved(d.bounds.p_minus, again.bounds.p_minus));
                    let flag = horizon_limited(&m, &ctrl, &s, &d).unwrap();
                    assert_eq!(
                        flag, definition,
                        "{horizon} s, {y} m, {st} {theta:?}: {d:?} {again:?}"
                    );
                    checked += 1;
                    limited += usize::from(d.convergence_limited());
                    flagged += usize::from(flag);
                }
            }
        }
    }
    // The cases must include both answers of the flag, or the comparison proves little.
    eprintln!("{checked} checked, {limited} convergence-limited, {flagged} flagged");
    assert!(
        flagged > 0 && limited > flagged,
        "{checked} {limited} {flagged}"
    );
}

/// The search's answer against a dense `dense x dense` grid over the whole family at three
/// heights, judged by the same rule. A coarse bisection tolerance (0.5 kg m/s) and the given
/// horizon; the search uses a 6 x 6 grid.
fn robust_search_against_a_dense_grid(dense: usize, horizon: f64) {
    let m = atlas();
    let mut s = Settings {
        horizon,
        p_tol: 0.5,
        ..Settings::default()
    };
    s.pose.robust_grid = 6;
    s.pose.grid_p_tol = 1.0;
    s.pose.robust_iters = 6;
    let mut worse = Vec::new();
    for (y, st) in [
        (0.66, Strategy::Lqr),
        (0.76, Strategy::Atr),
        (0.86, Strategy::Utr),
    ] {
        let grid = family_grid(&m, y, &[st], &s, 6, 1.0).unwrap();
        let found = robust_pose(&m, y, st, &s, &grid, &[]).unwrap();
        let reference = family_grid(&m, y, &[st], &s, dense, s.p_tol).unwrap();
        let (_, best_e, best) = grid_optimum(&m, &reference, st, &s).unwrap();
        assert!(!found.evaluation.horizon_limited, "{y} {st}: {found:?}");
        // Scores are excess^2 + tie_weight * effort: allow 1% of the effort term.
        let slack = 0.01 * s.pose.tie_weight * found.pose.effort;
        eprintln!(
            "{y} m, {st}: search {:.6e} ({:?}) vs {dense} x {dense} grid {best:.6e} ({:?}, {} cells)",
            found.score,
            found.bounds(),
            best_e.bounds(),
            reference.cells.len()
        );
        if found.score > best + slack {
            worse.push(format!(
                "{y} m, {st}: search {} ({:?}, effort {}) vs dense grid {best} ({:?})",
                found.score,
                found.bounds(),
                found.pose.effort,
                best_e.bounds()
            ));
        }
    }
    // Every height is checked before failing, so one run shows them all.
    assert!(worse.is_empty(), "{}", worse.join("\n"));
}

/// 30 x 30 with a 2.5 s horizon: about a minute, in every `make test`.
#[test]
fn the_robust_search_is_no_worse_than_a_dense_grid_over_the_family() {
    robust_search_against_a_dense_grid(30, 2.5);
}

/// Issue 13's 100 x 100 grid with the study's 5 s horizon: about 10 minutes on 2 cores even
/// in release, so `make optimality` runs it (`cargo test --release --test pendulum_variants
/// -- --ignored`). With a 2.5 s horizon the same grid beats the search at 0.76 m for ATR
/// (asymmetry 1.73 against 2.74 kg m/s: with that horizon no admissible pose there is
/// symmetric within the 1 kg m/s resolution, and the search stops short of the least
/// asymmetric one); see the README.
#[test]
#[ignore]
fn the_robust_search_is_no_worse_than_a_100_by_100_grid_over_the_family() {
    robust_search_against_a_dense_grid(100, 5.0);
}
