//! The push trial of TMSR Sec. V-D as a pass/fail test: one push on the standing robot, and the
//! largest push a controller survives.

use super::HumanoidError;
use super::closed_loop::{ControllerKind, Failure, Outcome, Plant, RunSettings, run_experiment};
use super::control::ReducedModel;
use super::motions::MotionSpec;
use crate::search::{self, Boundary, Trial};
use serde::{Deserialize, Serialize};

/// A controller on a reduced model, pushed on the standing robot.
#[derive(Clone, Copy)]
pub struct PushTrial<'a> {
    pub plant: &'a Plant<'a>,
    pub model: &'a ReducedModel,
    pub controller: ControllerKind,
    pub run: &'a RunSettings,
    /// Simulated time per trial (s).
    pub horizon: f64,
}

impl PushTrial<'_> {
    /// One push of `force` N (the study file's push defaults) over the horizon.
    pub fn run(&self, force: f64) -> Result<Outcome, HumanoidError> {
        let mut settings = self.run.clone();
        settings.horizon = self.horizon;
        settings.log_dt = settings.horizon;
        // Only the outcome counts here: stop at the first broken rule (the experiments run on
        // for their plots).
        settings.rules.after_failure = 0.0;
        run_experiment(
            self.plant,
            self.model,
            self.controller,
            &MotionSpec::push(force),
            &settings,
        )
    }

    /// The push's verdict.
    pub fn trial(&self, force: f64) -> Result<Trial<Failure>, HumanoidError> {
        Ok(verdict(self.run(force)?))
    }

    /// The largest push in `[0, max_force]` survived, to `tolerance` N, by bisection (assumes
    /// the survived pushes form an interval `[0, f*]`).
    pub fn largest_survived(
        &self,
        max_force: f64,
        tolerance: f64,
    ) -> Result<PushBound, HumanoidError> {
        let b = search::largest_survived(|f| self.trial(f), max_force, tolerance)?;
        Ok(match b {
            Boundary::AllSurvived => PushBound::AllSurvived { max_force },
            Boundary::ZeroFails(_) => PushBound::FailsWithoutPush,
            Boundary::Between(b) => PushBound::Between {
                survived: b.survived,
                failed: b.failed,
                failure: b.failure,
            },
        })
    }
}

/// A run survived when it broke no rule.
pub fn verdict(o: Outcome) -> Trial<Failure> {
    match o.failure {
        None => Trial::Survived,
        Some(f) => Trial::Failed(f),
    }
}

/// What the push bisection found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PushBound {
    /// The largest push tried was survived.
    AllSurvived { max_force: f64 },
    /// The robot fails standing still.
    FailsWithoutPush,
    /// The largest push survived, the smallest failed (within the tolerance) and how it failed.
    Between {
        survived: f64,
        failed: f64,
        failure: Failure,
    },
}

impl PushBound {
    /// The largest push survived (N; NaN when even no push is survived).
    pub fn survived(&self) -> f64 {
        match self {
            PushBound::AllSurvived { max_force } => *max_force,
            PushBound::FailsWithoutPush => f64::NAN,
            PushBound::Between { survived, .. } => *survived,
        }
    }

    /// The smallest push failed (N; none when every push was survived).
    pub fn failed(&self) -> Option<f64> {
        match self {
            PushBound::AllSurvived { .. } => None,
            PushBound::FailsWithoutPush => Some(0.0),
            PushBound::Between { failed, .. } => Some(*failed),
        }
    }

    /// How the smallest failed push failed, as the tables print it.
    pub fn failure_text(&self) -> String {
        match self {
            PushBound::AllSurvived { .. } => String::new(),
            PushBound::FailsWithoutPush => "fails without a push".to_string(),
            PushBound::Between { failure, .. } => failure.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_push_bound_reads_as_the_table_columns() {
        let all = PushBound::AllSurvived { max_force: 400.0 };
        assert_eq!((all.survived(), all.failed()), (400.0, None));
        assert_eq!(all.failure_text(), "");
        let none = PushBound::FailsWithoutPush;
        assert!(none.survived().is_nan());
        assert_eq!(none.failed(), Some(0.0));
        assert_eq!(none.failure_text(), "fails without a push");
        let between = PushBound::Between {
            survived: 118.75,
            failed: 120.0,
            failure: Failure::ComDrop { drop: 0.25 },
        };
        assert_eq!(
            (between.survived(), between.failed()),
            (118.75, Some(120.0))
        );
        assert_eq!(between.failure_text(), "CoM dropped 0.25 m");
        let json = serde_json::to_string(&between).unwrap();
        assert_eq!(serde_json::from_str::<PushBound>(&json).unwrap(), between);
    }
}
