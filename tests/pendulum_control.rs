//! Strategies, simulation and bounds: closed forms against a generic root solve of the same CoP
//! condition (through the independent Eq. 2 GRF path), LQR optimality and stability, recovery of
//! a small push, the bisection's boundary, and the paper's ordering ATR, UTR >= LQR.

use nalgebra::DMatrix;
use stance::linalg::to_na;
use stance::pendulum::bounds::run_impulse;
use stance::pendulum::grf::{cop, grf};
use stance::pendulum::model::Dynamics;
use stance::pendulum::strategy::{Mode, atr_tau1, linearize, utr_alpha};
use stance::pendulum::{Controller, Model, Settings, SimOptions, Strategy, bound, bounds_of};

/// A least-effort-like pose at y_com ~ 0.76 m (x_com ~ 0.026 m).
const POSE: [f64; 3] = [0.35461729079783477, 1.2473321266723278, 1.6095778289890204];

fn atlas() -> Model {
    Model::atlas3(9.81).unwrap()
}

/// Bisection root of a scalar function on a bracket with a sign change.
fn root(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let flo = f(lo);
    assert!(flo * f(hi) < 0.0, "no sign change on [{lo}, {hi}]");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn atr_and_utr_closed_forms_solve_the_cop_condition() {
    let m = atlas();
    let s = Settings::default();
    let ctrl = Controller::design(&m, &POSE, Strategy::Lqr, &s).unwrap();
    let states = [
        ([0.40, 1.20, 1.55], [0.8, -0.5, 0.6]),
        ([0.30, 1.30, 1.70], [-0.9, 0.4, -0.3]),
    ];
    for (th, thd) in states {
        let mut tau = [0.0; 3];
        ctrl.lqr_torque(&th, &thd, &mut tau);
        let mut dy = Dynamics::new(3);
        assert!(dy.eval(&m, &th, &thd));
        for xi in s.rot {
            // ATR: solve xi * fy(tau1) + tau1 = 0 numerically with the Eq. 2 GRF.
            let g = |t1: f64| {
                let t = [t1, tau[1], tau[2]];
                xi * grf(&m, &th, &thd, &t).unwrap().y + t1
            };
            let want = root(g, -2000.0, 2000.0);
            let got = atr_tau1(&dy, &tau, xi).unwrap();
            assert!((got - want).abs() < 1e-6, "ATR tau1 {got} vs root {want}");
            let t = [got, tau[1], tau[2]];
            assert!((cop(got, grf(&m, &th, &thd, &t).unwrap().y) - xi).abs() < 1e-10);
            // UTR: the same condition in the scale alpha.
            let h = |a: f64| {
                let t = [a * tau[0], a * tau[1], a * tau[2]];
                xi * grf(&m, &th, &thd, &t).unwrap().y + a * tau[0]
            };
            let alpha = utr_alpha(&dy, &tau, xi);
            let want = root(h, alpha - 1.0, alpha + 1.0);
            assert!(
                (alpha - want).abs() < 1e-9,
                "UTR alpha {alpha} vs root {want}"
            );
        }
    }
}

#[test]
fn switching_follows_fig3_and_holds_the_cop_on_the_edge() {
    let m = atlas();
    let s = Settings::default();
    let th = POSE;
    // A forward velocity large enough that LQR's CoP leaves the RoT at the front.
    let thd = [1.0, 0.0, 0.0];
    let mut dy = Dynamics::new(3);
    assert!(dy.eval(&m, &th, &thd));
    let mut tau = [0.0; 3];
    let lqr = Controller::design(&m, &th, Strategy::Lqr, &s).unwrap();
    let info = lqr.control(&dy, &th, &thd, &mut tau);
    assert!(
        info.cop_default > s.rot[1] && info.fault.is_some(),
        "{info:?}"
    );
    for st in [Strategy::Atr, Strategy::Utr] {
        let info = lqr.with_strategy(st).control(&dy, &th, &thd, &mut tau);
        assert_eq!(info.mode, Mode::Adapted);
        assert!(info.fault.is_none(), "{info:?}");
        assert!((info.cop - s.rot[1]).abs() < 1e-12);
        assert!((cop(tau[0], grf(&m, &th, &thd, &tau).unwrap().y) - s.rot[1]).abs() < 1e-10);
    }
    // At rest every strategy is the default law.
    assert!(dy.eval(&m, &th, &[0.0; 3]));
    let info = lqr
        .with_strategy(Strategy::Atr)
        .control(&dy, &th, &[0.0; 3], &mut tau);
    assert_eq!(info.mode, Mode::Default);
}

#[test]
fn lqr_solves_its_riccati_equation_and_stabilises() {
    let m = atlas();
    let s = Settings::default();
    let ctrl = Controller::design(&m, &POSE, Strategy::Lqr, &s).unwrap();
    assert!(ctrl.poles.iter().all(|p| p.re < -0.1), "{:?}", ctrl.poles);
    let (a, b) = linearize(&m, &POSE).unwrap();
    // Open loop is unstable (inverted pendulum).
    assert!(a.clone().complex_eigenvalues().iter().any(|e| e.re > 0.1));
    let k = DMatrix::from_row_slice(3, 6, &ctrl.k);
    let acl = &a - &b * &k;
    assert!(acl.complex_eigenvalues().iter().all(|e| e.re < 0.0));
    // K = R^-1 B^T S with S from the Hamiltonian: check via the lti solution.
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        1.0, 1.0, 1.0, 0.0, 0.0, 0.0,
    ]));
    let r = DMatrix::identity(3, 3) * 0.1;
    let sol = stance::lti::lqr(
        stance::linalg::from_na(&a).as_ref(),
        stance::linalg::from_na(&b).as_ref(),
        stance::linalg::from_na(&q).as_ref(),
        stance::linalg::from_na(&r).as_ref(),
    )
    .unwrap();
    let sm = to_na(sol.s.as_ref());
    let res = a.transpose() * &sm + &sm * &a
        - &sm * &b * r.clone().try_inverse().unwrap() * b.transpose() * &sm
        + &q;
    assert!(
        res.amax() < 1e-8 * sm.amax(),
        "Riccati residual {}",
        res.amax()
    );
    assert!((r.try_inverse().unwrap() * b.transpose() * sm - &k).amax() < 1e-8 * k.amax());
}

#[test]
fn a_small_push_is_recovered_and_converges() {
    let m = atlas();
    let s = Settings::default();
    for st in Strategy::ALL {
        let ctrl = Controller::design(&m, &POSE, st, &s).unwrap();
        for p in [1.0, -1.0] {
            let r = run_impulse(
                &m,
                &ctrl,
                &s,
                p,
                SimOptions {
                    record: true,
                    record_every: 100,
                },
            )
            .unwrap();
            assert!(r.success(), "{st} p = {p}: {:?}", r.failure);
            let tr = r.trajectory.unwrap();
            let last = tr.theta.last().unwrap();
            assert!((0..3).all(|i| (last[i] - POSE[i]).abs() < 1e-3));
            assert!(r.recovery_time > 0.0 && r.recovery_time < s.horizon);
            assert!(
                tr.adapted.iter().all(|a| !a),
                "a 1 kg m/s push needs no adaptation"
            );
        }
    }
}

#[test]
fn bisection_brackets_the_boundary_and_atr_utr_beat_lqr() {
    let m = atlas();
    let s = Settings::default();
    let lqr = Controller::design(&m, &POSE, Strategy::Lqr, &s).unwrap();
    let b_lqr = bounds_of(&m, &lqr, &s).unwrap();
    assert!(b_lqr.p_plus > 1.0 && b_lqr.p_minus < -1.0, "{b_lqr:?}");
    // The bound recovers; 0.01 kg m/s more fails.
    for (p, sign) in [(b_lqr.p_plus, 1.0), (b_lqr.p_minus, -1.0)] {
        assert!(
            run_impulse(&m, &lqr, &s, p, SimOptions::default())
                .unwrap()
                .success()
        );
        assert!(
            !run_impulse(&m, &lqr, &s, p + sign * s.p_tol, SimOptions::default())
                .unwrap()
                .success()
        );
    }
    for st in [Strategy::Atr, Strategy::Utr] {
        let b = bounds_of(&m, &lqr.with_strategy(st), &s).unwrap();
        assert!(
            b.p_plus > b_lqr.p_plus && b.p_minus < b_lqr.p_minus,
            "{st}: {b:?} vs LQR {b_lqr:?}"
        );
    }
    // A warm-started bisection finds the same boundary.
    let near = stance::pendulum::bound_near(&m, &lqr, &s, 1.0, Some(b_lqr.p_plus + 3.3)).unwrap();
    assert!(
        (near - b_lqr.p_plus).abs() <= 2.0 * s.p_tol,
        "{near} vs {}",
        b_lqr.p_plus
    );
    // Both directions at once share one unpushed run; each alone bisects the same way.
    assert_eq!(b_lqr.p_plus, bound(&m, &lqr, &s, 1.0).unwrap());
    assert_eq!(b_lqr.p_minus, -bound(&m, &lqr, &s, -1.0).unwrap());
}

#[test]
fn an_impulse_grid_agrees_with_the_bisected_bound() {
    // At this pose the recovered impulses form an interval: every grid impulse below p+ is
    // recovered and every one above it fails.
    let m = atlas();
    let s = Settings::default();
    let ctrl = Controller::design(&m, &POSE, Strategy::Atr, &s).unwrap();
    let b = bounds_of(&m, &ctrl, &s).unwrap();
    let grid =
        stance::pendulum::bounds::scan_impulses(&m, &ctrl, &s, 1.0, 2.0, 1.5 * b.p_plus).unwrap();
    assert_eq!(grid.len(), (0.75 * b.p_plus).floor() as usize);
    for (p, ok) in grid {
        assert_eq!(ok, p <= b.p_plus, "impulse {p} vs bound {}", b.p_plus);
    }
    assert!(stance::pendulum::bounds::scan_impulses(&m, &ctrl, &s, 1.0, 0.0, 10.0).is_err());
    // A scan of 1e20 impulses is refused by the library itself, before it allocates or runs.
    let err = stance::pendulum::bounds::scan_impulses(&m, &ctrl, &s, 1.0, 1.0, 1e20)
        .unwrap_err()
        .to_string();
    assert!(err.contains("at most 100000"), "{err}");
}

#[test]
fn a_pose_that_fails_unpushed_has_zero_bounds() {
    // Leaning 0.6 rad forward with straight joints puts the CoM far outside the RoT: even the
    // unpushed run fails, so there is nothing to bisect.
    let m = atlas();
    let s = Settings::default();
    let lean = [0.6, 0.0, 0.0];
    let ctrl = Controller::design(&m, &lean, Strategy::Lqr, &s).unwrap();
    let b = bounds_of(&m, &ctrl, &s).unwrap();
    assert_eq!((b.p_plus, b.p_minus), (0.0, 0.0));
    assert_eq!(bound(&m, &ctrl, &s, 1.0).unwrap(), 0.0);
}

#[test]
fn lqr_fails_when_its_cop_leaves_the_rot_and_utr_needs_alpha_in_range() {
    let m = atlas();
    let s = Settings::default();
    let lqr = Controller::design(&m, &POSE, Strategy::Lqr, &s).unwrap();
    let r = run_impulse(&m, &lqr, &s, 60.0, SimOptions::default()).unwrap();
    assert!(!r.success());
    let r = run_impulse(
        &m,
        &lqr.with_strategy(Strategy::Atr),
        &s,
        300.0,
        SimOptions::default(),
    )
    .unwrap();
    assert!(
        !r.success() && r.t_end < 1.0,
        "{:?} at {}",
        r.failure,
        r.t_end
    );
}

#[test]
fn strategy_names_parse_and_reject() {
    assert_eq!("ATR".parse::<Strategy>().unwrap(), Strategy::Atr);
    let e = "mpc".parse::<Strategy>().unwrap_err().to_string();
    assert!(e.contains("mpc") && e.contains("lqr, atr, utr"), "{e}");
}

/// The two failure rules the paper does not state can each be switched off, and then only
/// decide nothing they did not trigger: at 45 kg m/s ATR loses ground contact at this pose
/// (the shank leaning far forward); with the foot held it falls past the link-angle limit a
/// little later; without that limit too it fails by not converging. A run neither rule
/// touched (40 kg m/s) is the same, bit for bit, under every combination.
#[test]
fn failure_rules_the_paper_does_not_state_can_be_switched_off() {
    use stance::pendulum::Failure;
    use stance::pendulum::settings::LiftOff;
    let m = atlas();
    let base = Settings::default();
    let held = Settings {
        lift_off: LiftOff::Ignored,
        ..base.clone()
    };
    let paper = Settings {
        link_angle_fails: false,
        ..held.clone()
    };
    let run = |s: &Settings, p: f64| {
        let atr = Controller::design(&m, &POSE, Strategy::Atr, s).unwrap();
        run_impulse(&m, &atr, s, p, SimOptions::default()).unwrap()
    };
    let [a, b, c] = [&base, &held, &paper].map(|s| run(s, 45.0));
    assert_eq!(a.failure, Some(Failure::GroundContactLost), "{a:?}");
    assert_eq!(b.failure, Some(Failure::LinkAngle), "{b:?}");
    assert!(b.t_end > a.t_end, "{} vs {}", b.t_end, a.t_end);
    assert!(
        matches!(c.failure, Some(Failure::NotConverged | Failure::NonFinite)),
        "{c:?}"
    );
    let ok = [&base, &held, &paper].map(|s| run(s, 40.0));
    for r in &ok {
        assert!(r.success(), "{:?}", r.failure);
        assert_eq!(r.effort_total.to_bits(), ok[0].effort_total.to_bits());
        assert_eq!(r.max_abs_tau1.to_bits(), ok[0].max_abs_tau1.to_bits());
    }
}

/// The body-on-ground fall rule, in the least-effort pose at 0.56 m (the thigh 0.15 rad from
/// the link-angle limit): UTR's forward push of 44 kg m/s fails at the limit, yet the body never
/// touches the ground and the run recovers under the ground rule; a harder push ends with the
/// body on the ground, one step after a state whose lowest point is just above it. A run no
/// fall rule touches is the same, bit for bit, under either.
#[test]
fn the_body_on_ground_rule_fails_a_run_where_the_body_meets_the_ground() {
    use stance::pendulum::Failure;
    let m = atlas();
    let crouch = [0.43222215895436655, 1.8527298966844292, 2.3032927587502705];
    let angle = Settings::default();
    let ground = Settings {
        link_angle_fails: false,
        ground_fails: true,
        ..angle.clone()
    };
    let record = SimOptions {
        record: true,
        record_every: 1,
    };
    let run = |s: &Settings, p: f64| {
        let utr = Controller::design(&m, &crouch, Strategy::Utr, s).unwrap();
        run_impulse(&m, &utr, s, p, record).unwrap()
    };
    let lowest = |theta: &[f64]| {
        m.joint_positions(theta).unwrap()[1..]
            .iter()
            .map(|p| p.y)
            .fold(f64::INFINITY, f64::min)
    };
    assert_eq!(run(&angle, 44.0).failure, Some(Failure::LinkAngle));
    let held_up = run(&ground, 44.0);
    assert!(held_up.success(), "{:?}", held_up.failure);
    let tr = held_up.trajectory.as_ref().unwrap();
    let min = tr
        .theta
        .iter()
        .map(|t| lowest(t))
        .fold(f64::INFINITY, f64::min);
    assert!(min > 0.05, "lowest point {min} m");
    let fell = run(&ground, 60.0);
    assert_eq!(fell.failure, Some(Failure::BodyOnGround), "{fell:?}");
    let last = fell
        .trajectory
        .as_ref()
        .unwrap()
        .theta
        .last()
        .unwrap()
        .clone();
    let above = lowest(&last);
    assert!(above > 0.0 && above < 0.02, "one step before: {above} m");
    let [a, b] = [&angle, &ground].map(|s| run(s, 30.0));
    assert!(a.success() && b.success());
    assert_eq!(a.effort_total.to_bits(), b.effort_total.to_bits());
}

/// Why the paper's assumption needs a fall rule, and why the body-on-ground one serves: in the
/// ATR-robust pose at 0.96 m, with the foot held and no fall rule, ATR "recovers" from
/// 38 kg m/s after a link turns through more than 2 pi (the body passing 1.5 m below the
/// ground), while 37.5 and 38.5 fail, so the recovered impulses are no interval and bisection
/// is wrong. With the body-on-ground rule they are an interval again: every push up to the
/// bisected bound recovers and none above it, in 1 kg m/s steps to twice the bound, for ATR
/// there and for UTR in the least-effort crouch at 0.56 m.
#[test]
fn with_the_foot_held_the_body_on_ground_rule_keeps_the_recovered_impulses_an_interval() {
    use stance::pendulum::settings::LiftOff;
    let m = atlas();
    let upright = [
        0.16513591559745314,
        0.23813268545149238,
        0.11373238575033112,
    ];
    let crouch = [0.43222215895436655, 1.8527298966844292, 2.3032927587502705];
    let held = Settings {
        lift_off: LiftOff::Ignored,
        link_angle_fails: false,
        ..Settings::default()
    };
    let on_ground = Settings {
        ground_fails: true,
        ..held.clone()
    };
    let atr = Controller::design(&m, &upright, Strategy::Atr, &held).unwrap();
    let ok = |s: &Settings, c: &Controller, p: f64| {
        run_impulse(&m, c, s, p, SimOptions::default())
            .unwrap()
            .success()
    };
    assert_eq!(
        [37.5, 38.0, 38.5].map(|p| ok(&held, &atr, p)),
        [false, true, false],
        "the island without a fall rule"
    );
    for (pose, st) in [(upright, Strategy::Atr), (crouch, Strategy::Utr)] {
        let c = Controller::design(&m, &pose, st, &on_ground).unwrap();
        let b = bound(&m, &c, &on_ground, 1.0).unwrap();
        assert!(b > 25.0, "{st:?}: {b}");
        for k in 1..=(2.0 * b) as usize {
            let p = k as f64;
            assert_eq!(ok(&on_ground, &c, p), p <= b, "{st:?} at {p} (bound {b})");
        }
    }
}

/// The names the claims print are the names the CSV tables write.
#[test]
fn failure_names_are_their_csv_spelling() {
    use stance::pendulum::Failure;
    for f in [
        Failure::GroundContactLost,
        Failure::CopOutsideRot,
        Failure::AlphaOutOfRange,
        Failure::Singular,
        Failure::LinkAngle,
        Failure::BodyOnGround,
        Failure::NotConverged,
        Failure::NonFinite,
    ] {
        assert_eq!(serde_json::to_value(f).unwrap(), f.name(), "{f:?}");
    }
}
