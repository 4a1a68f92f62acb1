//! The largest load a system survives: bisection of a pass/fail trial on `[0, max]`, and the grid
//! scan that checks the bisection's assumption that the survived loads form an interval.
//!
//! A trial is any deterministic run at a load `x` (an impulse, a push force) that either
//! survives or fails with a reason `F`; it may also fail to run at all (`E`).

use serde::{Deserialize, Serialize};

/// The finest resolution, relative to the largest load, that a study may ask a bisection or a
/// bracket for. Below it the trials' own rounding decides the boundary, and a bracket grown
/// from a finer step takes up to a thousand doublings to reach the load's scale.
pub const MIN_RELATIVE_TOL: f64 = 1e-12;

/// Refuses a resolution `value` (a tolerance or a step, in `unit`) finer than
/// [`MIN_RELATIVE_TOL`] of the largest load `max`, with a message naming its `key` and `of`,
/// the setting that gives `max`.
pub fn check_resolution(
    key: &str,
    value: f64,
    (of, max): (&str, f64),
    unit: &str,
) -> Result<(), String> {
    let finest = max * MIN_RELATIVE_TOL;
    if value < finest {
        return Err(format!(
            "{key} ({value:e} {unit}) is below {of} x {MIN_RELATIVE_TOL:e} = {finest:e} {unit}; \
             expected at least that: a finer resolution is below the rounding of a simulated \
             bound and only multiplies the trials"
        ));
    }
    Ok(())
}

/// The verdict of one trial.
#[derive(Debug, Clone, PartialEq)]
pub enum Trial<F> {
    Survived,
    Failed(F),
}

impl<F> Trial<F> {
    pub fn is_survived(&self) -> bool {
        matches!(self, Trial::Survived)
    }
}

impl Trial<()> {
    /// A trial with no failure reason.
    pub fn from_bool(survived: bool) -> Self {
        if survived {
            Trial::Survived
        } else {
            Trial::Failed(())
        }
    }
}

/// A survived load below a failed one, with the failure at the failed load.
#[derive(Debug, Clone, PartialEq)]
pub struct Bracket<F> {
    pub survived: f64,
    pub failed: f64,
    pub failure: F,
}

/// Where the boundary between survived and failed loads lies on `[0, max]`.
#[derive(Debug, Clone, PartialEq)]
pub enum Boundary<F> {
    /// `max` itself survived.
    AllSurvived,
    /// Even the zero load failed, like this.
    ZeroFails(F),
    /// The boundary lies in the bracket (narrower than the tolerance once bisected).
    Between(Bracket<F>),
}

/// The largest load in `[0, max]` that survives, to `tol`, assuming the survived loads form an
/// interval `[0, f*]`. Tries `max` first (a robust system needs one trial), then `0`, then
/// bisects; the failure kept is the one at the smallest failed load.
pub fn largest_survived<F, E>(
    mut trial: impl FnMut(f64) -> Result<Trial<F>, E>,
    max: f64,
    tol: f64,
) -> Result<Boundary<F>, E> {
    let Trial::Failed(failure) = trial(max)? else {
        return Ok(Boundary::AllSurvived);
    };
    if let Trial::Failed(f) = trial(0.0)? {
        return Ok(Boundary::ZeroFails(f));
    }
    let bracket = Bracket {
        survived: 0.0,
        failed: max,
        failure,
    };
    bisect(trial, bracket, tol).map(Boundary::Between)
}

/// [`largest_survived`] for a caller that already knows the zero load survives, optionally
/// starting from a `guess` of the boundary: the bracket grows from the guess in steps of
/// `step` (at least `tol`), doubling, instead of starting from `[0, max]`. A guess outside
/// `(0, max)` is ignored. With a guess the answer is the same boundary to `tol` on an interval
/// but not bit-identical to the unguessed one.
pub fn largest_survived_from<F, E>(
    mut trial: impl FnMut(f64) -> Result<Trial<F>, E>,
    max: f64,
    tol: f64,
    guess: Option<(f64, f64)>,
) -> Result<Boundary<F>, E> {
    let bracket = match guess.filter(|(g, _)| *g > 0.0 && *g < max) {
        None => match trial(max)? {
            Trial::Survived => return Ok(Boundary::AllSurvived),
            Trial::Failed(failure) => Bracket {
                survived: 0.0,
                failed: max,
                failure,
            },
        },
        Some((g, step)) => match bracket_around(&mut trial, g, step.max(tol), max)? {
            Some(b) => b,
            None => return Ok(Boundary::AllSurvived),
        },
    };
    bisect(trial, bracket, tol).map(Boundary::Between)
}

/// A bracket grown from the guess `g` (None: `max` survived), assuming the zero load survives.
fn bracket_around<F, E>(
    trial: &mut impl FnMut(f64) -> Result<Trial<F>, E>,
    g: f64,
    mut step: f64,
    max: f64,
) -> Result<Option<Bracket<F>>, E> {
    match trial(g)? {
        Trial::Survived => {
            let mut lo = g;
            loop {
                let next = (lo + step).min(max);
                if let Trial::Failed(failure) = trial(next)? {
                    return Ok(Some(Bracket {
                        survived: lo,
                        failed: next,
                        failure,
                    }));
                }
                if next >= max {
                    return Ok(None);
                }
                lo = next;
                step *= 2.0;
            }
        }
        Trial::Failed(mut failure) => {
            let mut hi = g;
            let survived = loop {
                let next = (hi - step).max(0.0);
                // The zero load is known to survive: no trial there.
                if next <= 0.0 {
                    break next;
                }
                match trial(next)? {
                    Trial::Survived => break next,
                    Trial::Failed(f) => failure = f,
                }
                hi = next;
                step *= 2.0;
            };
            Ok(Some(Bracket {
                survived,
                failed: hi,
                failure,
            }))
        }
    }
}

/// Halves the bracket until it is no wider than `tol`, or until no double lies between its
/// ends (a `tol` below their spacing would otherwise loop for ever on the same midpoint).
pub fn bisect<F, E>(
    mut trial: impl FnMut(f64) -> Result<Trial<F>, E>,
    mut b: Bracket<F>,
    tol: f64,
) -> Result<Bracket<F>, E> {
    while b.failed - b.survived > tol {
        let mid = 0.5 * (b.survived + b.failed);
        if !(b.survived < mid && mid < b.failed) {
            break;
        }
        match trial(mid)? {
            Trial::Survived => b.survived = mid,
            Trial::Failed(f) => {
                b.failed = mid;
                b.failure = f;
            }
        }
    }
    Ok(b)
}

/// The loads `k step`, k = 1, 2, ..., up to `upto` (a little rounding past `upto` included);
/// empty unless `step` is finite and > 0.
pub fn grid(step: f64, upto: f64) -> Vec<f64> {
    if !(step > 0.0 && step.is_finite()) {
        return Vec::new();
    }
    let count = (upto / step + 1e-9).floor().max(0.0) as usize;
    (1..=count).map(|k| k as f64 * step).collect()
}

/// Every load of [`grid`]`(step, upto)` and its trial's result, in ascending order.
pub fn scan<T>(step: f64, upto: f64, trial: impl FnMut(f64) -> T) -> Vec<(f64, T)> {
    let mut trial = trial;
    grid(step, upto)
        .into_iter()
        .map(|x| (x, trial(x)))
        .collect()
}

/// Where a grid of trials `(x, success)`, x ascending, stops being the interval `[0, x*]` that
/// a bisection assumes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntervalBreaks {
    /// The smallest x that failed.
    pub first_failure: Option<f64>,
    /// Every x above it that succeeded again (empty: the successes form an interval).
    pub succeeded_above: Vec<f64>,
}

pub fn interval_breaks(grid: &[(f64, bool)]) -> IntervalBreaks {
    let first_failure = grid.iter().find(|(_, ok)| !ok).map(|(x, _)| *x);
    let succeeded_above = grid
        .iter()
        .filter(|(x, ok)| *ok && first_failure.is_some_and(|f| *x > f))
        .map(|(x, _)| *x)
        .collect();
    IntervalBreaks {
        first_failure,
        succeeded_above,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::convert::Infallible;

    /// A threshold trial that counts its runs and names the load it failed at.
    fn threshold(
        at: f64,
        runs: &mut Vec<f64>,
    ) -> impl FnMut(f64) -> Result<Trial<f64>, Infallible> {
        move |x| {
            runs.push(x);
            Ok(if x <= at {
                Trial::Survived
            } else {
                Trial::Failed(x)
            })
        }
    }

    #[test]
    fn a_tolerance_below_the_spacing_of_doubles_stops_at_adjacent_ends() {
        for tol in [0.0, 1e-300] {
            let mut runs = Vec::new();
            let b = largest_survived(threshold(37.3, &mut runs), 100.0, tol).unwrap();
            let Boundary::Between(b) = b else {
                panic!("{b:?}")
            };
            assert!(b.survived <= 37.3 && 37.3 < b.failed, "{b:?}");
            assert_eq!(b.failed, b.survived.next_up(), "adjacent doubles: {b:?}");
            // 100 / 2^k reaches the spacing of doubles near 37 (2^-47) after 53 halvings.
            assert!(runs.len() <= 2 + 54, "{} trials", runs.len());
        }
    }

    #[test]
    fn bisection_finds_a_threshold_within_tol_in_the_expected_number_of_trials() {
        let mut runs = Vec::new();
        let b = largest_survived(threshold(37.3, &mut runs), 100.0, 0.5).unwrap();
        let Boundary::Between(b) = b else {
            panic!("{b:?}")
        };
        assert!(b.survived <= 37.3 && 37.3 < b.failed && b.failed - b.survived <= 0.5);
        assert_eq!(b.failure, b.failed);
        // max, 0, then ceil(log2(100 / 0.5)) = 8 halvings.
        assert_eq!(runs.len(), 2 + 8);
        assert_eq!(&runs[..3], &[100.0, 0.0, 50.0]);
    }

    #[test]
    fn max_survives_and_zero_fails_take_one_and_two_trials() {
        let mut runs = Vec::new();
        let b = largest_survived(threshold(500.0, &mut runs), 100.0, 0.5).unwrap();
        assert_eq!((b, runs.len()), (Boundary::AllSurvived, 1));
        let mut runs = Vec::new();
        let b = largest_survived(threshold(-1.0, &mut runs), 100.0, 0.5).unwrap();
        assert_eq!((b, runs), (Boundary::ZeroFails(0.0), vec![100.0, 0.0]));
    }

    #[test]
    fn a_trial_error_stops_the_search() {
        let e = largest_survived(
            |x| {
                if x > 0.0 {
                    Ok(Trial::Failed(()))
                } else {
                    Err("ran")
                }
            },
            1.0,
            0.1,
        );
        assert_eq!(e, Err("ran"));
    }

    #[test]
    fn a_guess_brackets_upwards_and_downwards_to_the_same_boundary() {
        let mut plain = Vec::new();
        let b0 = largest_survived_from(threshold(37.3, &mut plain), 100.0, 0.5, None).unwrap();
        // Without a guess: max, then the halvings (the zero load is known to survive).
        assert_eq!(plain.len(), 1 + 8);
        for g in [30.0, 40.0, 37.0] {
            let mut runs = Vec::new();
            let b = largest_survived_from(threshold(37.3, &mut runs), 100.0, 0.5, Some((g, 1.0)))
                .unwrap();
            let Boundary::Between(b) = b else {
                panic!("{b:?}")
            };
            assert!(b.survived <= 37.3 && 37.3 < b.failed && b.failed - b.survived <= 0.5);
            // A guess near the boundary saves trials; a far one may not.
            assert!(g == 30.0 || runs.len() < plain.len(), "guess {g}: {runs:?}");
            assert!(!runs.contains(&0.0), "the zero load is never tried");
        }
        // Upwards from 30: 31, 33, 37, 45 (fails), then bisection of [37, 45].
        let mut runs = Vec::new();
        largest_survived_from(threshold(37.3, &mut runs), 100.0, 0.5, Some((30.0, 1.0))).unwrap();
        assert_eq!(&runs[..5], &[30.0, 31.0, 33.0, 37.0, 45.0]);
        // Growing to max that survives, and a guess outside (0, max), which is ignored.
        let mut runs = Vec::new();
        let b = largest_survived_from(threshold(500.0, &mut runs), 100.0, 0.5, Some((90.0, 5.0)));
        assert_eq!(
            (b.unwrap(), runs),
            (Boundary::AllSurvived, vec![90.0, 95.0, 100.0])
        );
        let mut runs = Vec::new();
        let b = largest_survived_from(threshold(37.3, &mut runs), 100.0, 0.5, Some((100.0, 1.0)));
        assert_eq!(b.unwrap(), b0);
        assert_eq!(runs, plain);
    }

    #[test]
    fn a_downward_bracket_stops_at_zero_without_trying_it() {
        let mut runs = Vec::new();
        let b =
            largest_survived_from(threshold(0.2, &mut runs), 100.0, 0.5, Some((3.0, 1.0))).unwrap();
        // 3 fails, 2 fails, 0 is not tried: bracket [0, 2], then halvings to [0, 0.5].
        assert_eq!(&runs[..2], &[3.0, 2.0]);
        assert!(!runs.contains(&0.0));
        let Boundary::Between(b) = b else {
            panic!("{b:?}")
        };
        assert_eq!((b.survived, b.failed, b.failure), (0.0, 0.5, 0.5));
    }

    #[test]
    fn scan_and_interval_breaks_find_a_survival_above_a_failure() {
        // Survives below 25 and again in [40, 50]: not an interval.
        let out = scan(10.0, 60.0, |x| x < 25.0 || (40.0..=50.0).contains(&x));
        assert_eq!(
            out.iter().map(|p| p.0).collect::<Vec<_>>(),
            [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
        );
        let b = interval_breaks(&out);
        assert_eq!(b.first_failure, Some(30.0));
        assert_eq!(b.succeeded_above, [40.0, 50.0]);
        let all = interval_breaks(&[(1.0, true), (2.0, true)]);
        assert_eq!((all.first_failure, all.succeeded_above.len()), (None, 0));
        // A step that divides the end up to rounding still reaches it; a bad step scans nothing.
        assert_eq!(grid(0.1, 0.3).len(), 3);
        assert!(grid(0.0, 1.0).is_empty() && grid(f64::NAN, 1.0).is_empty());
        assert!(grid(1.0, -1.0).is_empty());
    }
}
