//! Outcomes as functions of the failure rules' `lift_height`, the one number of the rules that
//! neither paper gives. The simulation does not depend on it (the rules only judge), so one run
//! that is judged to its horizon tells its outcome at every height, and a claim over several
//! runs holds on one interval of heights, found exactly instead of on a grid.

use serde::{Deserialize, Serialize};

/// How a run's outcome under one lift rule depends on `lift_height`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum LiftThreshold {
    /// The run succeeds for every `lift_height` at or above this (m), the highest lift the rule
    /// measured over the whole horizon, and fails below it.
    From(f64),
    /// The run fails at every `lift_height`: a rule that does not depend on it (foot force, CoM
    /// drop) broke, or the simulator diverged.
    Never,
    /// Not known: a lift failed the run and it stopped before its horizon (the run's
    /// `lift_sweep` was off).
    #[default]
    Unknown,
}

impl LiftThreshold {
    /// The outcome at `lift_height` (m), when known. The rules fail a lift strictly above the
    /// height, so a run succeeds at exactly its highest lift.
    pub fn success_at(self, lift_height: f64) -> Option<bool> {
        match self {
            LiftThreshold::From(h) => Some(lift_height >= h),
            LiftThreshold::Never => Some(false),
            LiftThreshold::Unknown => None,
        }
    }

    /// The heights at which the run's outcome is `success`, when known.
    pub fn range(self, success: bool) -> Option<LiftRange> {
        Some(match (self, success) {
            (LiftThreshold::From(h), true) => LiftRange::new(h, f64::INFINITY),
            (LiftThreshold::From(h), false) => LiftRange::new(0.0, h),
            (LiftThreshold::Never, true) => LiftRange::EMPTY,
            (LiftThreshold::Never, false) => LiftRange::ALL,
            (LiftThreshold::Unknown, _) => return None,
        })
    }
}

/// The lift heights `from <= h < below` (m); `below` may be infinite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LiftRange {
    pub from: f64,
    pub below: f64,
}

impl LiftRange {
    pub const ALL: LiftRange = LiftRange {
        from: 0.0,
        below: f64::INFINITY,
    };
    pub const EMPTY: LiftRange = LiftRange {
        from: 0.0,
        below: 0.0,
    };

    pub fn new(from: f64, below: f64) -> Self {
        LiftRange { from, below }
    }

    pub fn is_empty(&self) -> bool {
        self.below <= self.from
    }

    pub fn contains(&self, h: f64) -> bool {
        self.from <= h && h < self.below
    }

    pub fn intersect(&self, other: &LiftRange) -> LiftRange {
        LiftRange::new(self.from.max(other.from), self.below.min(other.below))
    }

    /// Where every one of `wanted` (a threshold and the outcome wanted of it) holds; None when
    /// one of the thresholds is unknown.
    pub fn all_of(wanted: impl IntoIterator<Item = (LiftThreshold, bool)>) -> Option<LiftRange> {
        let mut out = LiftRange::ALL;
        for (t, success) in wanted {
            out = out.intersect(&t.range(success)?);
        }
        Some(if out.is_empty() {
            LiftRange::EMPTY
        } else {
            out
        })
    }

    /// The range as prose in millimetres: "every lift_height", "lift_height >= 3.1 mm",
    /// "2.0 mm <= lift_height < 7.5 mm" or "no lift_height".
    pub fn describe(&self) -> String {
        let mm = |h: f64| format!("{:.1} mm", h * 1e3);
        match (self.is_empty(), self.from > 0.0, self.below.is_finite()) {
            (true, _, _) => "no lift_height".to_string(),
            (false, false, false) => "every lift_height".to_string(),
            (false, true, false) => format!("lift_height >= {}", mm(self.from)),
            (false, false, true) => format!("lift_height < {}", mm(self.below)),
            (false, true, true) => format!("{} <= lift_height < {}", mm(self.from), mm(self.below)),
        }
    }
}

/// How many of `ranges` contain each height: the piecewise-constant count as consecutive
/// segments `(range, count)` that cover `[0, inf)`, neighbours with equal counts merged.
pub fn coverage(ranges: &[LiftRange]) -> Vec<(LiftRange, usize)> {
    let mut cuts: Vec<f64> = vec![0.0];
    for r in ranges.iter().filter(|r| !r.is_empty()) {
        cuts.push(r.from);
        cuts.push(r.below);
    }
    cuts.retain(|c| c.is_finite());
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    cuts.push(f64::INFINITY);
    let mut out: Vec<(LiftRange, usize)> = Vec::new();
    for w in cuts.windows(2) {
        let seg = LiftRange::new(w[0], w[1]);
        let n = ranges.iter().filter(|r| r.contains(seg.from)).count();
        match out.last_mut() {
            Some((last, m)) if *m == n => last.below = seg.below,
            _ => out.push((seg, n)),
        }
    }
    out
}

/// The largest count of [`coverage`] and the segments that reach it.
pub fn best(ranges: &[LiftRange]) -> (usize, Vec<LiftRange>) {
    let cov = coverage(ranges);
    let top = cov.iter().map(|c| c.1).max().unwrap_or(0);
    (
        top,
        cov.into_iter()
            .filter(|c| c.1 == top)
            .map(|c| c.0)
            .collect(),
    )
}

/// Several runs' outcomes as functions of `lift_height`: consecutive segments that cover
/// `[0, inf)`, on each of which every run's outcome is constant, with those outcomes (in the
/// order of `thresholds`); neighbours with the same outcomes merged. None when a threshold is
/// unknown.
pub fn outcomes_over_heights(thresholds: &[LiftThreshold]) -> Option<Vec<(LiftRange, Vec<bool>)>> {
    let mut cuts: Vec<f64> = vec![0.0];
    for t in thresholds {
        match t {
            LiftThreshold::From(h) => cuts.push(*h),
            LiftThreshold::Never => {}
            LiftThreshold::Unknown => return None,
        }
    }
    cuts.retain(|c| c.is_finite() && *c >= 0.0);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    cuts.push(f64::INFINITY);
    let mut out: Vec<(LiftRange, Vec<bool>)> = Vec::new();
    for w in cuts.windows(2) {
        let seg = LiftRange::new(w[0], w[1]);
        let outcomes: Vec<bool> = thresholds
            .iter()
            .map(|t| t.success_at(seg.from) == Some(true))
            .collect();
        match out.last_mut() {
            Some((last, o)) if *o == outcomes => last.below = seg.below,
            _ => out.push((seg, outcomes)),
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_threshold_splits_the_heights_where_the_rules_do() {
        let t = LiftThreshold::From(0.004);
        // The rules fail a lift strictly above the height.
        assert_eq!(t.success_at(0.004), Some(true));
        assert_eq!(t.success_at(0.0039999), Some(false));
        assert!(t.range(true).unwrap().contains(0.004));
        assert!(!t.range(false).unwrap().contains(0.004));
        assert!(t.range(false).unwrap().contains(0.0));
        assert_eq!(LiftThreshold::Never.success_at(1.0), Some(false));
        assert_eq!(LiftThreshold::Unknown.success_at(1.0), None);
        assert!(LiftThreshold::Never.range(true).unwrap().is_empty());
    }

    #[test]
    fn a_claim_over_runs_holds_on_the_intersection() {
        use LiftThreshold::*;
        // One run must succeed (lifts 3 mm), one must fail (lifts 8 mm): 3 <= h < 8 mm.
        let r = LiftRange::all_of([(From(0.003), true), (From(0.008), false)]).unwrap();
        assert_eq!(r, LiftRange::new(0.003, 0.008));
        assert_eq!(r.describe(), "3.0 mm <= lift_height < 8.0 mm");
        // The other way round: the one that must fail lifts less than the one that must
        // succeed, and no height separates them.
        let r = LiftRange::all_of([(From(0.008), true), (From(0.003), false)]).unwrap();
        assert!(r.is_empty());
        assert_eq!(r.describe(), "no lift_height");
        assert_eq!(
            LiftRange::all_of([(Never, false)]).unwrap().describe(),
            "every lift_height"
        );
        assert_eq!(
            LiftRange::all_of([(From(0.0021), true)])
                .unwrap()
                .describe(),
            "lift_height >= 2.1 mm"
        );
        assert_eq!(
            LiftRange::all_of([(From(0.0021), false)])
                .unwrap()
                .describe(),
            "lift_height < 2.1 mm"
        );
        assert_eq!(
            LiftRange::all_of([(From(0.003), true), (Unknown, false)]),
            None
        );
    }

    #[test]
    fn coverage_counts_every_height_once() {
        let ranges = [
            LiftRange::new(0.002, f64::INFINITY),
            LiftRange::new(0.0, 0.005),
            LiftRange::new(0.003, 0.004),
            LiftRange::EMPTY,
        ];
        let cov = coverage(&ranges);
        let want = [
            (0.0, 0.002, 1),
            (0.002, 0.003, 2),
            (0.003, 0.004, 3),
            (0.004, 0.005, 2),
            (0.005, f64::INFINITY, 1),
        ];
        assert_eq!(cov.len(), want.len(), "{cov:?}");
        for ((r, n), (a, b, m)) in cov.iter().zip(want) {
            assert_eq!((r.from, r.below, *n), (a, b, m));
        }
        // The segments tile [0, inf) and each count is what a direct count gives.
        for h in [0.0, 0.001, 0.002, 0.0035, 0.0049, 0.005, 1.0] {
            let direct = ranges.iter().filter(|r| r.contains(h)).count();
            let seg = cov.iter().find(|(r, _)| r.contains(h)).unwrap();
            assert_eq!(seg.1, direct, "at {h}");
        }
        let (top, at) = best(&ranges);
        assert_eq!((top, at), (3, vec![LiftRange::new(0.003, 0.004)]));
        assert_eq!(best(&[]), (0, vec![LiftRange::ALL]));
    }

    #[test]
    fn outcomes_over_heights_are_each_runs_outcome_on_each_segment() {
        use LiftThreshold::{From, Never, Unknown};
        let t = [From(0.003), Never, From(0.0), From(0.001), From(0.003)];
        let segs = outcomes_over_heights(&t).unwrap();
        let ranges: Vec<LiftRange> = segs.iter().map(|s| s.0).collect();
        assert_eq!(
            ranges,
            vec![
                LiftRange::new(0.0, 0.001),
                LiftRange::new(0.001, 0.003),
                LiftRange::new(0.003, f64::INFINITY)
            ]
        );
        // Every height of a segment gives its outcomes, the ends included.
        for (seg, outcomes) in &segs {
            for h in [
                seg.from,
                0.5 * (seg.from + seg.below.min(1.0)),
                seg.below.min(1.0) * (1.0 - 1e-12),
            ] {
                let at: Vec<bool> = t.iter().map(|x| x.success_at(h).unwrap()).collect();
                assert_eq!(&at, outcomes, "at {h}");
            }
        }
        assert_eq!(segs[0].1, vec![false, false, true, false, false]);
        // No lift at all: one segment.
        assert_eq!(outcomes_over_heights(&[From(0.0), Never]).unwrap().len(), 1);
        assert!(outcomes_over_heights(&[From(0.002), Unknown]).is_none());
        assert_eq!(
            outcomes_over_heights(&[]).unwrap(),
            vec![(LiftRange::ALL, vec![])]
        );
    }
}
