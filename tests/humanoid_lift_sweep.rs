//! A run judged to its horizon (`RunSettings::lift_sweep`) tells its outcome at every
//! `lift_height`: rerun at the reported threshold it succeeds, just below it it fails, and the
//! sweep leaves the run's own outcome, trace and extremes as they were.

use stance::humanoid::closed_loop::{
    ControllerKind, LiftRule, LiftThreshold, Outcome, Plant, RunSettings, run_experiment,
};
use stance::humanoid::control::ReducedModel;
use stance::humanoid::motions::MotionSpec;

#[path = "../benches/common/humanoid34.rs"]
mod humanoid34;
#[path = "common/humanoid34_control.rs"]
mod humanoid34_control;
use humanoid34_control::Setup;

fn run(plant: &Plant, model: &ReducedModel, force: f64, lift_height: f64, sweep: bool) -> Outcome {
    let mut s = RunSettings {
        horizon: 1.0,
        lift_sweep: sweep,
        ..RunSettings::default()
    };
    // The study's observer cap (studies/tmsr_sim.toml).
    s.observer.max_rate = 150.0;
    s.rules.lift_height = lift_height;
    // The run without the sweep stops at its failure: everything after is the sweep's.
    s.rules.after_failure = 0.0;
    run_experiment(
        plant,
        model,
        ControllerKind::Direct,
        &MotionSpec::push(force),
        &s,
    )
    .unwrap()
}

#[test]
fn a_run_judged_to_its_horizon_knows_its_outcome_at_every_lift_height() {
    let setup = Setup::new();
    let model = setup.reduced("com");
    let plant = setup.plant();
    let h0 = 0.005;
    // 138 N: R1's direct control lifts a toe past 5 mm and recovers; 400 N: it falls.
    let mut thresholds = Vec::new();
    for force in [138.0, 400.0] {
        let plain = run(&plant, &model, force, h0, false);
        let swept = run(&plant, &model, force, h0, true);
        // The sweep only judges on: the run's own outcome, trace and extremes are the same bits.
        assert_eq!(swept.by_rule.len(), plain.by_rule.len());
        for (a, b) in swept.by_rule.iter().zip(&plain.by_rule) {
            assert_eq!(
                (a.rule, a.success, &a.failure, a.failure_time),
                (b.rule, b.success, &b.failure, b.failure_time)
            );
        }
        assert_eq!(swept.trace.t, plain.trace.t, "{force} N: the same samples");
        assert_eq!(swept.trace.com, plain.trace.com);
        assert_eq!(swept.trace.q, plain.trace.q);
        for (a, b) in [
            (swept.peak_foot_force, plain.peak_foot_force),
            (swept.max_lift, plain.max_lift),
            (swept.max_edge_lift, plain.max_edge_lift),
            (swept.max_com_drop, plain.max_com_drop),
            (swept.final_com_shift, plain.final_com_shift),
            (swept.saturated_s, plain.saturated_s),
        ] {
            assert_eq!(a.to_bits(), b.to_bits(), "{force} N: an extreme moved");
        }
        for r in &swept.by_rule {
            assert!(
                !r.success,
                "{force} N fails at 5 mm under the {:?} rule",
                r.rule
            );
            let index = LiftRule::ALL.iter().position(|&x| x == r.rule).unwrap();
            match r.lift_threshold {
                LiftThreshold::From(m) => {
                    assert!(
                        m > h0,
                        "{force} N: it failed at 5 mm, so it lifted more ({m})"
                    );
                    // The outcome at the threshold, and at the next height below it.
                    let at = run(&plant, &model, force, m, false);
                    let below = run(&plant, &model, force, m - m * f64::EPSILON, false);
                    assert!(at.by_rule[index].success, "{force} N at {m} m");
                    assert!(!below.by_rule[index].success, "{force} N just below {m} m");
                    assert_eq!(at.by_rule[index].lift_threshold, LiftThreshold::From(m));
                }
                LiftThreshold::Never => {
                    // (judged on, since a toppling robot lifts its feet past any height first)
                    let high = run(&plant, &model, force, 0.5, true);
                    assert!(!high.by_rule[index].success, "{force} N fails at 0.5 m too");
                    assert_eq!(high.by_rule[index].lift_threshold, LiftThreshold::Never);
                }
                LiftThreshold::Unknown => panic!("{force} N: a swept run knows its threshold"),
            }
            // Without the sweep the run stopped after its lift failure and cannot tell.
            let p = &plain.by_rule[index];
            assert!(
                p.lift_threshold == LiftThreshold::Unknown || p.lift_threshold == r.lift_threshold,
                "{force} N: {:?} without the sweep",
                p.lift_threshold
            );
            thresholds.push(r.lift_threshold);
        }
    }
    // Both kinds of answer were exercised.
    assert!(
        thresholds
            .iter()
            .any(|t| matches!(t, LiftThreshold::From(_))),
        "{thresholds:?}"
    );
    assert!(thresholds.contains(&LiftThreshold::Never), "{thresholds:?}");
}
