//! The implicit integrator against the explicit 0.1 ms step it replaced in `tmsr_sim`, in
//! closed loop: the reduced LQR (direct) and the QP through a push. The study's
//! `[integrator_check]` does the same on every experiment and push bound at full length.

use stance::humanoid::closed_loop::{ControllerKind, Outcome, Plant, RunSettings, run_experiment};
use stance::humanoid::control::ReducedModel;
use stance::humanoid::motions::MotionSpec;
use stance::humanoid::sim::Integrator;

#[path = "../benches/common/humanoid34.rs"]
mod humanoid34;
#[path = "common/humanoid34_control.rs"]
mod humanoid34_control;
use humanoid34_control::Setup;

fn run(
    plant: &Plant,
    model: &ReducedModel,
    controller: ControllerKind,
    integrator: Integrator,
    dt: f64,
) -> Outcome {
    let mut settings = RunSettings::default();
    settings.sim.integrator = integrator;
    settings.sim.dt = dt;
    settings.qp_control_dt = Some(2e-4);
    settings.horizon = 0.4;
    settings.log_dt = 5e-3;
    // The study's observer cap (studies/tmsr_sim.toml).
    settings.observer.max_rate = 150.0;
    run_experiment(
        plant,
        model,
        controller,
        &MotionSpec::push(120.0),
        &settings,
    )
    .unwrap()
}

#[test]
fn the_implicit_1_ms_step_follows_the_explicit_0_1_ms_step_through_a_push() {
    let setup = Setup::new();
    let reduced = |task: &str| setup.reduced(task);
    let plant = setup.plant();
    // A mistyped step fails at once, naming the key, instead of running for hours.
    let mut tiny = RunSettings::default();
    tiny.sim.dt = 1e-9;
    let err = run_experiment(
        &plant,
        &reduced("com"),
        ControllerKind::Direct,
        &MotionSpec::Stand,
        &tiny,
    )
    .expect_err("3e9 steps are refused");
    assert!(err.to_string().contains("[run.sim] dt"), "{err}");
    for (task, controller) in [
        ("whole", ControllerKind::Direct),
        ("com", ControllerKind::Qp),
    ] {
        let model = reduced(task);
        let explicit = run(&plant, &model, controller, Integrator::Explicit, 1e-4);
        let implicit = run(&plant, &model, controller, Integrator::Implicit, 1e-3);
        assert!(
            explicit.success && implicit.success,
            "{task}: a 120 N push is survived"
        );
        let (a, b) = (&explicit.trace, &implicit.trace);
        assert_eq!(a.t.len(), b.t.len(), "{task}: the same samples");
        // The push moves the CoM by centimetres; the two steps agree to a few percent of it.
        let mut moved: f64 = 0.0;
        let mut apart: f64 = 0.0;
        for (ca, cb) in a.com.iter().zip(&b.com) {
            moved = moved.max((ca[0] - a.com[0][0]).abs());
            apart = apart.max((ca[0] - cb[0]).abs());
        }
        assert!(moved > 5e-3, "{task}: the push moves the CoM ({moved} m)");
        assert!(
            apart < 0.05 * moved,
            "{task}: CoM x apart by {apart} m of {moved} m moved"
        );
        let force = (explicit.peak_foot_force - implicit.peak_foot_force).abs();
        assert!(
            force < 0.05 * explicit.peak_foot_force,
            "{task}: peak foot forces {} and {} N",
            explicit.peak_foot_force,
            implicit.peak_foot_force
        );
        eprintln!(
            "{task} {controller:?}: CoM x moved {moved:.4} m, apart {apart:.2e} m; peak foot \
             forces {:.1} / {:.1} N",
            explicit.peak_foot_force, implicit.peak_foot_force
        );
    }
}

/// A controller that cannot compute its torques ends the run as a simulator that cannot step
/// does: the run fails as diverged, at once, with the reason; the study goes on. (A contact
/// sweep's very soft contact once blew a QP run up in the 0.2 s simulated after its failure,
/// and the Cholesky factorisation of the QP's Hessian, failing on that state, stopped the
/// whole study.) With every QP weight zero the Hessian is singular at the first step.
#[test]
fn a_controller_that_cannot_compute_its_torques_fails_the_run_as_diverged() {
    let setup = Setup::new();
    let plant = setup.plant();
    let model = setup.reduced("com");
    for integrator in [Integrator::Implicit, Integrator::Explicit] {
        let mut settings = RunSettings::default();
        settings.sim.integrator = integrator;
        settings.sim.dt = if integrator == Integrator::Implicit {
            1e-3
        } else {
            1e-4
        };
        settings.horizon = 0.05;
        settings.qp.w_u = 0.0;
        settings.qp.w_q_joint = 0.0;
        settings.qp.w_c = 0.0;
        settings.qp.w_tau = 0.0;
        settings.qp.w_f = 0.0;
        let out = run_experiment(
            &plant,
            &model,
            ControllerKind::Qp,
            &MotionSpec::Stand,
            &settings,
        )
        .expect("a run, not an error");
        assert!(!out.success, "{integrator:?}");
        let failure = out.failure.as_ref().unwrap().to_string();
        assert!(
            failure.starts_with("diverged: numerics: QP Hessian is not positive definite"),
            "{integrator:?}: {failure}"
        );
        assert!(
            out.failure_time.unwrap() <= settings.sim.dt,
            "{integrator:?}"
        );
        assert!(out.lift_independent_failure.is_some(), "{integrator:?}");
    }
}
