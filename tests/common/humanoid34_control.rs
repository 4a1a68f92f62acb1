//! humanoid34 linearised in its standing pose and the reduced models of `tmsr_sim` (MSR at the
//! study's `pole_tol = 1e-8`), for the closed-loop tests; the includer also includes
//! `benches/common/humanoid34.rs` as `humanoid34`.

use super::humanoid34;
use stance::humanoid::closed_loop::Plant;
use stance::humanoid::control::ReducedModel;
use stance::humanoid::{
    LinearModel, LinearizeOptions, MinimalModel, Robot, linearize, minimal_realization, task_output,
};
use stance::linalg::to_na;
use stance::lti::{MsrOptions, StateSpace, msr};

pub struct Setup {
    pub robot: Robot,
    pub lin: LinearModel,
    pub min: MinimalModel,
}

impl Setup {
    pub fn new() -> Self {
        let robot = humanoid34::robot();
        let lin = linearize(&robot, &LinearizeOptions::default()).unwrap();
        let min = minimal_realization(&lin).unwrap();
        Setup { robot, lin, min }
    }

    /// MSR's reduced model of a Table I task ("com", "lower", "upper", "whole").
    pub fn reduced(&self, task: &str) -> ReducedModel {
        let opts = MsrOptions {
            pole_tol: 1e-8,
            ..MsrOptions::default()
        };
        let (_, spec) = humanoid34::tasks()
            .into_iter()
            .find(|(n, _)| *n == task)
            .unwrap();
        let out = task_output(&self.lin, task, &spec).unwrap();
        let sys = StateSpace::new(
            self.min.a.clone(),
            self.min.b.clone(),
            self.min.output(&out.c),
        )
        .unwrap();
        ReducedModel::from_msr(&msr(&sys, &opts).unwrap(), &self.min.um)
    }

    pub fn plant(&self) -> Plant<'_> {
        let lin = &self.lin;
        Plant::new(&self.robot, &lin.tau0, &lin.fc0, &to_na(lin.jc.as_ref())).unwrap()
    }
}
