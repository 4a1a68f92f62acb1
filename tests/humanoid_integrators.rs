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

/// On a soft contact (springs x0.3, dampers x0.3^0.5, the contact sweep's scaling) the reduced
/// LQR asks for more than the 300 N m limits when it takes over from `tau0`, because the feet
/// have sunk 4 mm. The 1 ms implicit step must then hold a joint at its limit only where its
/// torque at the step's end passes it: held for the whole step whenever the command at the
/// step's start passed it, the torques went bang-bang at the step's period and rocked the feet
/// off the ground within 12 ms, where the 0.1 ms reference stands (README, contact sweep).
#[test]
fn on_a_soft_contact_the_1_ms_step_stands_through_saturated_torques_as_the_reference_does() {
    let setup = Setup::new();
    let plant = setup.plant();
    let model = setup.reduced("whole");
    let stand = |integrator: Integrator, dt: f64| {
        let mut settings = RunSettings::default();
        settings.sim.integrator = integrator;
        settings.sim.dt = dt;
        settings.horizon = 0.3;
        settings.observer.max_rate = 150.0;
        let c = &mut settings.sim.contact;
        c.normal_stiffness *= 0.3;
        c.tangential_stiffness *= 0.3;
        c.normal_damping *= 0.3f64.sqrt();
        c.tangential_damping *= 0.3f64.sqrt();
        run_experiment(
            &plant,
            &model,
            ControllerKind::Direct,
            &MotionSpec::Stand,
            &settings,
        )
        .unwrap()
    };
    let reference = stand(Integrator::Explicit, 1e-4);
    let implicit = stand(Integrator::Implicit, 1e-3);
    let half = stand(Integrator::Implicit, 5e-4);
    for (name, out) in [
        ("reference", &reference),
        ("1 ms", &implicit),
        ("0.5 ms", &half),
    ] {
        assert!(
            out.success,
            "{name}: {:?} at {:?}",
            out.failure, out.failure_time
        );
    }
    // Not vacuous: the limits bind when the controller starts (the 1 ms step's first step
    // may end with every joint back inside its limits, so the reference's 0.1 ms steps show it).
    assert!(reference.trace.saturated[0] > 0, "no joint saturated");
    // The start's transient is where the first-order implicit step is least accurate: it damps
    // the peak foot force (409 N at 1 ms against 557 N; 558 N at an explicit 0.05 ms), and
    // comes closer as the step shrinks.
    let (r, one, half) = (
        reference.peak_foot_force,
        implicit.peak_foot_force,
        half.peak_foot_force,
    );
    assert!(
        one < half && half < r && r - one < 0.35 * r,
        "peak foot forces: 1 ms {one} N, 0.5 ms {half} N, reference {r} N"
    );
}
