//! `[contact_sweep] integrator_check`: the study's step (the 1 ms implicit one) was checked
//! against its reference only at the study's own contact (`[integrator_check]`). The contact
//! sweep changes the contact's stiffness tenfold each way and the sole's size, so each sole and
//! stiffness of its grid is run again under the reference integrator and step, at one damping
//! and one friction, and the report says where the two steps disagree: there a run's outcome
//! is the step's, not the contact's.

use super::contact::{
    SETTING_COLUMNS, Setting, StepReference, at_runs, fails_before_motion, setting_cells,
};
use super::{
    COMPARED_COLUMNS, Config, Point, StudyContext, compared_cells, failure_text, integrator_text,
    outcome_word, run_experiments,
};
use crate::humanoid::closed_loop::{Failure, Outcome, Plant, RunSettings};
use crate::report::{Cell, Claim, ClaimKind, Verdict};
use anyhow::Result;

/// Where the reference was run and what it found.
pub(super) struct Checked {
    /// Per sole and stiffness of the grid: whether every checked run there ended as under
    /// the reference.
    pub pairs: Vec<Pair>,
    /// The reference's integrator and step, and the finer step's, as prose.
    pub reference: String,
    pub finer: Option<String>,
    /// Failures before the motion starts under the study's step among the checked runs, and
    /// how many of them the reference also fails before the motion.
    pub standing: (usize, usize),
}

/// One sole and stiffness of the grid.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Pair {
    pub sole_scale: f64,
    pub stiffness_scale: f64,
    /// Runs checked, and how many ended differently under the reference.
    pub runs: usize,
    pub differ: usize,
    /// Of those that differ: the study's step fails and the reference succeeds.
    pub only_ours_fail: usize,
    /// Of those that differ, rerun at the check's finer step (`confirm_dt`): how many it ends
    /// as the study's step does, so that there the reference had not converged. A run at which
    /// the finer step has [not converged](finer_converged) does not count.
    pub reference_wrong: usize,
    /// Of those that differ: how many the finer step has not converged on.
    pub unconverged: usize,
}

/// One run the study's step and the reference end differently, under every step it was run at.
#[derive(Clone, Debug)]
pub(super) struct Disagreement {
    pub setting: Setting,
    pub experiment: String,
    pub ours: Ended,
    pub reference: Ended,
    /// At the check's finer step (`confirm_dt`), where it has one.
    pub finer: Option<Ended>,
    /// Under the reference integrator at each of `confirm_dt_fractions` of the finer step,
    /// largest step first: the step (s) and how the run ended.
    pub finest: Vec<(f64, Ended)>,
    /// With the study's integrator at each of `study_dt_fractions` of its step, largest step
    /// first: the step (s) and how the run ended.
    pub smaller: Vec<(f64, Ended)>,
}

/// How a run ended, as the check's Why reads it.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Ended {
    pub success: bool,
    pub peak_foot_force: f64,
    /// On a failure, the kind of the first rule broken ("toe edge lift", "foot force").
    pub failure: Option<String>,
    /// On a failure, when it happened (s).
    pub failure_time: Option<f64>,
    /// The step the run was made with (s).
    pub dt: f64,
}

impl Ended {
    /// How `o`, run with step `dt`, ended.
    pub fn of(o: &Outcome, dt: f64) -> Ended {
        Ended {
            success: o.success,
            peak_foot_force: o.peak_foot_force,
            failure: if o.success {
                None
            } else {
                o.failure.as_ref().map(failure_kind)
            },
            failure_time: if o.success { None } else { o.failure_time },
            dt,
        }
    }
}

/// A failure's kind without its numbers, so that runs can be counted by it.
fn failure_kind(f: &Failure) -> String {
    match f {
        Failure::Diverged(_) => "divergence".into(),
        Failure::EdgeLift { edge, .. } => format!("{} edge lift", edge.name()),
        Failure::Lift { .. } => "point lift".into(),
        Failure::FootForce { .. } => "foot force".into(),
        Failure::ComDrop { .. } => "CoM drop".into(),
    }
}

impl Checked {
    /// Whether the reference agrees at this setting's sole and stiffness, or the finer step
    /// sides with the study's on every run where it does not (true where the grid has no
    /// check, which cannot happen: every pair is checked).
    pub fn trusted(&self, s: &Setting) -> bool {
        self.pairs
            .iter()
            .find(|p| p.sole_scale == s.sole_scale && p.stiffness_scale == s.stiffness_scale)
            .is_none_or(|p| p.differ == p.reference_wrong)
    }
}

/// The settings the check runs: every sole and stiffness at each of `dampings` and
/// `frictions`.
pub(super) fn checked_settings(
    settings: &[Setting],
    dampings: &[f64],
    frictions: &[f64],
) -> Vec<usize> {
    (0..settings.len())
        .filter(|&k| {
            dampings.contains(&settings[k].damping_scale)
                && frictions.contains(&settings[k].friction)
        })
        .collect()
}

/// The damping scales and frictions the check runs at: the check's own where it names them
/// (the file's loader has kept them on the grid), else x1 and the study's friction where the
/// grid has them, else the grid's first.
pub(super) fn check_grid(
    settings: &[Setting],
    friction0: f64,
    reference: &StepReference,
) -> (Vec<f64>, Vec<f64>) {
    let axis = |value: fn(&Setting) -> f64| {
        let mut v: Vec<f64> = Vec::new();
        for s in settings {
            if !v.contains(&value(s)) {
                v.push(value(s));
            }
        }
        v
    };
    let (dampings, frictions) = (axis(|s| s.damping_scale), axis(|s| s.friction));
    let or_first = |v: &[f64], want: f64| if v.contains(&want) { want } else { v[0] };
    (
        reference
            .damping_scales
            .pick(&dampings, or_first(&dampings, 1.0)),
        reference
            .friction
            .pick(&frictions, or_first(&frictions, friction0)),
    )
}

/// "damping x1, friction 0.8"; several values joined by slashes: "damping x0.5/x1/x2".
fn sub_grid_text(dampings: &[f64], frictions: &[f64]) -> String {
    let join = |v: &[f64], prefix: &str| {
        v.iter()
            .map(|x| format!("{prefix}{x}"))
            .collect::<Vec<_>>()
            .join("/")
    };
    format!(
        "damping {}, friction {}",
        join(dampings, "x"),
        join(frictions, "")
    )
}

/// Adds one checked setting's runs to its sole and stiffness's pair (in the order first seen).
fn add_pair(pairs: &mut Vec<Pair>, p: Pair) {
    match pairs
        .iter_mut()
        .find(|q| q.sole_scale == p.sole_scale && q.stiffness_scale == p.stiffness_scale)
    {
        Some(q) => {
            q.runs += p.runs;
            q.differ += p.differ;
            q.only_ours_fail += p.only_ours_fail;
            q.reference_wrong += p.reference_wrong;
            q.unconverged += p.unconverged;
        }
        None => pairs.push(p),
    }
}

/// One checked setting's sole and stiffness, with each experiment's success under the study's
/// step, under the reference and, where the two differ and the check has a finer step, under
/// that (`success`), with whether the finer step has converged there (`None`: not tested).
pub(super) fn pair(
    s: &Setting,
    success: impl IntoIterator<Item = (bool, bool, Option<bool>, Option<bool>)>,
) -> Pair {
    let mut p = Pair {
        sole_scale: s.sole_scale,
        stiffness_scale: s.stiffness_scale,
        runs: 0,
        differ: 0,
        only_ours_fail: 0,
        reference_wrong: 0,
        unconverged: 0,
    };
    for (a, b, finer, converged) in success {
        p.runs += 1;
        if a != b {
            p.differ += 1;
            if b {
                p.only_ours_fail += 1;
            }
            if converged == Some(false) {
                p.unconverged += 1;
            } else if finer == Some(a) {
                p.reference_wrong += 1;
            }
        }
    }
    p
}

/// The disagreements as prose, grouped by stiffness: "stiffness x0.3: sole x1 5 of 15, ...";
/// `finer` names the check's finer step, when it has one.
pub(super) fn disagreement_text(pairs: &[Pair], finer: Option<&str>) -> String {
    let mut stiffnesses: Vec<f64> = pairs.iter().map(|p| p.stiffness_scale).collect();
    stiffnesses.sort_by(f64::total_cmp);
    stiffnesses.dedup();
    let mut parts = Vec::new();
    for k in stiffnesses {
        let at: Vec<&Pair> = pairs
            .iter()
            .filter(|p| p.stiffness_scale == k && p.differ > 0)
            .collect();
        if at.is_empty() {
            continue;
        }
        let d: usize = at.iter().map(|p| p.differ).sum();
        let ours: usize = at.iter().map(|p| p.only_ours_fail).sum();
        let soles: Vec<String> = at
            .iter()
            .map(|p| format!("sole x{} {} of {}", p.sole_scale, p.differ, p.runs))
            .collect();
        let decided = finer.map_or(String::new(), |f| {
            let wrong: usize = at.iter().map(|p| p.reference_wrong).sum();
            let unconverged: usize = at.iter().map(|p| p.unconverged).sum();
            let not = if unconverged > 0 {
                format!(" and has not converged on {unconverged}")
            } else {
                String::new()
            };
            format!("; {f} sides with the study's step on {wrong} of the {d}{not}")
        });
        parts.push(format!(
            "stiffness x{k}: {} (the study's step alone fails {ours}, the reference alone {}\
             {decided})",
            soles.join(", "),
            d - ours
        ));
    }
    parts.join("; ")
}

/// How runs end, as prose: "fail 3 (toe edge lift 2, foot force 1) and survive 1", "survive
/// all 7".
fn ends_text<'a>(ended: impl IntoIterator<Item = &'a Ended>) -> String {
    let (failures, survived): (Vec<&Ended>, Vec<&Ended>) =
        ended.into_iter().partition(|e| !e.success);
    let (failed, survived) = (failures.len(), survived.len());
    let by_kind = crate::report::counted(
        failures
            .iter()
            .map(|e| e.failure.clone().unwrap_or_else(|| "unknown".into())),
    );
    match (failed, survived) {
        (0, n) => format!("survive all {n}"),
        (n, 0) => format!("fail all {n} ({by_kind})"),
        (f, n) => format!("fail {f} ({by_kind}) and survive {n}"),
    }
}

/// Ratios as a percentage range: "62-80 %", or "71 %" for one value. Ratios above 10 (a step
/// whose forces blow up: an explicit step past its stability limit reaches 1e70 N) are not
/// printed as numbers but counted: "97 % to over 1000 % (5 of them)".
fn percent_range(ratios: impl IntoIterator<Item = f64>) -> String {
    const CAP: f64 = 10.0;
    let ratios: Vec<f64> = ratios.into_iter().collect();
    // NaN (a peak of a run that blew up) counts as over the cap.
    let within = |r: f64| r <= CAP;
    let over = ratios.iter().filter(|r| !within(**r)).count();
    let (lo, hi) = ratios
        .iter()
        .filter(|r| within(**r))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
    if over > 0 {
        let over_text = format!("over {:.0} %", CAP * 100.0);
        return if lo.is_finite() {
            format!("{:.0} % to {over_text} ({over} of them)", lo * 100.0)
        } else {
            over_text
        };
    }
    let (lo, hi) = (format!("{:.0}", lo * 100.0), format!("{:.0}", hi * 100.0));
    if lo == hi {
        format!("{lo} %")
    } else {
        format!("{lo}-{hi} %")
    }
}

/// Runs named by experiment, stiffness and sole, each once, with how many of the checked
/// dampings and frictions it stands for when more than one: "push_qp_r1 at stiffness x1, sole
/// x0.75 (3 dampings and frictions)".
fn runs_text<'a>(runs: impl IntoIterator<Item = &'a Disagreement>) -> String {
    crate::report::tally(runs.into_iter().map(|x| {
        format!(
            "{} at stiffness x{}, sole x{}",
            x.experiment, x.setting.stiffness_scale, x.setting.sole_scale
        )
    }))
    .iter()
    .map(|(k, n)| match n {
        1 => k.clone(),
        n => format!("{k} ({n} dampings and frictions)"),
    })
    .collect::<Vec<_>>()
    .join("; ")
}

/// Where runs are, by stiffness and damping: "11 at stiffness x10, damping x2; 1 at stiffness
/// x0.1, damping x1", most first.
fn where_text<'a>(runs: impl IntoIterator<Item = &'a Disagreement>) -> String {
    let mut at = crate::report::tally(
        runs.into_iter()
            .map(|x| (x.setting.stiffness_scale, x.setting.damping_scale)),
    );
    at.sort_by_key(|a| std::cmp::Reverse(a.1));
    at.iter()
        .map(|((k, d), n)| format!("{n} at stiffness x{k}, damping x{d}"))
        .collect::<Vec<_>>()
        .join("; ")
}

/// How close (relative) two runs of one integrator at its two smallest steps must end for it
/// to count as settled there (the study's own, and the reference's finer step): survived runs
/// in their peak foot forces, failed ones in their failure times.
const SETTLED: f64 = 0.02;

/// The rule of [`settles`], as the Why states it.
const ALIKE: &str = "alike (survived with peak foot forces within 2 % of each other, or failed \
                     by the same rule within 2 % of the failure time)";

/// Whether two runs of one integrator at neighbouring steps end alike: both survive with peak
/// foot forces within [`SETTLED`] of each other, or both fail by the same kind of rule at
/// failure times within [`SETTLED`] of each other (at least one step of the larger, the
/// resolution of a failure time). A failed run's peak is taken up to its failure, where the
/// force often climbs fast, so the same failure a few steps apart can leave peaks several per
/// cent apart; and two peaks that agree say nothing when the failures are seconds apart.
fn settles(a: &Ended, b: &Ended) -> bool {
    match (a.success, b.success) {
        (true, true) => {
            let (pa, pb) = (a.peak_foot_force, b.peak_foot_force);
            (pa - pb).abs() <= SETTLED * pa.abs().max(pb.abs())
        }
        (false, false) => match (a.failure_time, b.failure_time) {
            (Some(ta), Some(tb)) => {
                a.failure == b.failure
                    && (ta - tb).abs() <= (SETTLED * ta.max(tb)).max(a.dt.max(b.dt))
            }
            _ => false,
        },
        _ => false,
    }
}

/// Whether the study's integrator ends `x` as the study's step does at its two smallest steps,
/// and [alike](settles) at both.
fn settled_on_own(x: &Disagreement) -> bool {
    let [.., (_, a), (_, b)] = &x.smaller[..] else {
        return false;
    };
    a.success == x.ours.success && settles(a, b)
}

/// Whether the finer step has converged on `x`: its reference integrator's two smallest steps
/// (the finer one and `confirm_dt_fractions` of it) [settle](settles). `None` where it was not
/// tested (no finer step, or no fractions of it).
pub(super) fn finer_converged(x: &Disagreement) -> Option<bool> {
    finer_last_two(x).map(|(a, b)| settles(a, b))
}

/// The reference integrator's two smallest steps on `x`, larger first, where it has a finer
/// step and fractions of it.
fn finer_last_two(x: &Disagreement) -> Option<(&Ended, &Ended)> {
    let finer = x.finer.as_ref()?;
    let (_, last) = x.finest.last()?;
    let before = match &x.finest[..] {
        [.., (_, b), _] => b,
        _ => finer,
    };
    Some((before, last))
}

/// The check's verdict: reproduced when the finer step, converged, sides with the study's step
/// on every disagreement (`all_reference_wrong`); differs when some disagreement counts against
/// the study's step (there is no finer step, or it sides with the reference without being found
/// [unconverged](finer_converged), and the study's integrator has not [settled](settled_on_own)
/// on its own outcome); else undecided.
fn check_verdict(d: &[Disagreement], all_reference_wrong: bool) -> Verdict {
    if all_reference_wrong {
        return Verdict::Reproduced;
    }
    let against = |x: &Disagreement| match &x.finer {
        None => true,
        Some(f) => {
            f.success != x.ours.success && finer_converged(x) != Some(false) && !settled_on_own(x)
        }
    };
    if d.iter().any(against) {
        Verdict::Differs
    } else {
        Verdict::Undecided
    }
}

/// The check's Why, from the disagreements the finer step decided: whether it has converged
/// on them, on which side it comes down, where, how the runs end under the step it finds
/// wrong, that step's peak foot forces against its own, and how the study's `integrator` ends
/// them at smaller steps. `steps` names the reference and the finer step.
pub(super) fn why_text(d: &[Disagreement], integrator: &str, steps: (&str, &str)) -> String {
    let (reference, finer) = steps;
    let mut parts = Vec::new();
    // A finer step that moves again when refined decides nothing; those runs are told apart
    // and left out of the rest.
    let (converged, unconverged): (Vec<&Disagreement>, Vec<&Disagreement>) = d
        .iter()
        .filter(|x| finer_converged(x).is_some())
        .partition(|x| finer_converged(x) == Some(true));
    if let Some(x) = converged.first().or(unconverged.first()) {
        let dts: Vec<String> = x
            .finest
            .iter()
            .map(|(dt, _)| format!("{}", dt * 1e3))
            .collect();
        let (c, t) = (converged.len(), converged.len() + unconverged.len());
        let at = format!(
            "Rerun under the reference integrator at {} ms",
            dts.join(" and ")
        );
        let mut text = if c > 0 {
            format!(
                "{at}, {c} of the {t} disagreements end as at the next larger step, and \
                 {ALIKE}: there the finer step has converged."
            )
        } else {
            format!(
                "{at}, none of the {t} disagreements ends as at the next larger step, and {ALIKE}."
            )
        };
        if !unconverged.is_empty() {
            let two: Vec<(&Ended, &Ended)> = unconverged
                .iter()
                .filter_map(|x| finer_last_two(x))
                .collect();
            // Where both steps fail, how far the failure moved.
            let times: Vec<f64> = two
                .iter()
                .filter_map(|(a, b)| Some(b.failure_time? / a.failure_time?))
                .collect();
            let times = if times.is_empty() {
                String::new()
            } else {
                format!(
                    " and, where both fail, failure times {} of its",
                    percent_range(times)
                )
            };
            text.push_str(&format!(
                " On {} it has not converged ({}): at {} ms they {}, with peak foot forces {} of \
                 the next larger step's{times}, so the finer step decides {}.",
                if c == 0 {
                    "all".to_string()
                } else {
                    unconverged.len().to_string()
                },
                where_text(unconverged.iter().copied()),
                dts[dts.len() - 1],
                ends_text(two.iter().map(|(_, b)| *b)),
                percent_range(
                    two.iter()
                        .map(|(a, b)| b.peak_foot_force / a.peak_foot_force)
                ),
                if c == 0 {
                    "none of them"
                } else {
                    "nothing about them, and they are left out below"
                },
            ));
        }
        parts.push(text);
    }
    // Each decided disagreement with its finer run.
    type Decided<'a> = (&'a Disagreement, &'a Ended);
    let decided: Vec<Decided> = d
        .iter()
        .filter(|x| finer_converged(x) != Some(false))
        .filter_map(|x| x.finer.as_ref().map(|f| (x, f)))
        .collect();
    let (with_ours, with_ref): (Vec<Decided>, Vec<Decided>) = decided
        .iter()
        .partition(|(x, f)| f.success == x.ours.success);
    let n = decided.len();
    if !with_ours.is_empty() {
        let mut at = crate::report::tally(with_ours.iter().map(|(x, _)| x.setting.stiffness_scale));
        at.sort_by(|a, b| a.0.total_cmp(&b.0));
        let at = at
            .iter()
            .map(|(k, c)| format!("{c} at stiffness x{k}"))
            .collect::<Vec<_>>()
            .join(", ");
        parts.push(format!(
            "The finer step ({finer}) ends {} of the {n} disagreements as the study's step \
             does ({at}): there the reference ({reference}) had not converged. Under it they \
             {}, with peak foot forces {} of the finer step's.",
            with_ours.len(),
            ends_text(with_ours.iter().map(|(x, _)| &x.reference)),
            percent_range(
                with_ours
                    .iter()
                    .map(|(x, f)| x.reference.peak_foot_force / f.peak_foot_force)
            )
        ));
    }
    if !with_ref.is_empty() {
        let which = runs_text(with_ref.iter().map(|(x, _)| *x));
        let ratios: Vec<f64> = with_ref
            .iter()
            .map(|(x, f)| x.ours.peak_foot_force / f.peak_foot_force)
            .collect();
        let damps = if ratios.iter().all(|&r| r < 1.0) {
            ", below it in every one: the study's step damps the force transient that the \
             converged step shows"
        } else {
            ""
        };
        parts.push(format!(
            "The finer step ends {} of the {n} as the reference does, so there the study's \
             step is wrong: {which}. Under the study's step they {}, with peak foot forces {} \
             of the finer step's{damps}.",
            with_ref.len(),
            ends_text(with_ref.iter().map(|(x, _)| &x.ours)),
            percent_range(ratios.iter().copied()),
        ));
    }
    // Where the study's integrator, refined, keeps its own outcome and stops moving, the
    // finer step's verdict is one integrator's limit against the other's, not a converged
    // answer against an unconverged one.
    let settled: Vec<&Decided> = with_ref.iter().filter(|(x, _)| settled_on_own(x)).collect();
    if let Some((x, _)) = settled.first()
        && let [.., (dt_a, _), (dt_b, _)] = x.smaller[..]
    {
        parts.push(format!(
            "In {} of those {} the study's integrator ends the run as the study's step does at \
             its two smallest steps ({} and {} ms too), and {ALIKE}, with peak foot forces {} of \
             the finer step's ({}): there it has settled, on another \
             outcome than the finer step's, so the two integrators part in the limit and the \
             check cannot say which one is right.",
            settled.len(),
            with_ref.len(),
            dt_a * 1e3,
            dt_b * 1e3,
            percent_range(settled.iter().map(|(x, f)| {
                x.smaller[x.smaller.len() - 1].1.peak_foot_force / f.peak_foot_force
            })),
            where_text(settled.iter().map(|(x, _)| *x)),
        ));
    }
    // How many end as the finer step does at each smaller step, largest step first.
    let n_small = decided.first().map_or(0, |(x, _)| x.smaller.len());
    let mut settled_from = None;
    let mut at_steps = Vec::new();
    for s in 0..n_small {
        let dt = decided[0].0.smaller[s].0;
        let agree = |xs: &[Decided]| {
            xs.iter()
                .filter(|(x, f)| x.smaller[s].1.success == f.success)
                .count()
        };
        let (a, b) = (agree(&with_ours), agree(&with_ref));
        let of_ref = if with_ref.is_empty() {
            String::new()
        } else {
            format!(
                " ({b} of the {} it ends as the reference does)",
                with_ref.len()
            )
        };
        at_steps.push(format!("{} ms: {} of {n}{of_ref}", dt * 1e3, a + b));
        if a + b == n {
            settled_from.get_or_insert(dt);
        } else {
            settled_from = None;
        }
    }
    if n_small > 0 {
        parts.push(format!(
            "The disagreements the study's integrator ({integrator}) ends as the finer step \
             does, at smaller steps: {}. {}",
            at_steps.join("; "),
            match settled_from {
                Some(dt) => format!(
                    "From {} ms down every disagreement ends as the finer step does (the runs \
                     the two steps agree on were not rerun at the smaller steps; \
                     contact_sweep_integrator_steps.csv).",
                    dt * 1e3
                ),
                None => "The smallest step tried does not end every disagreement as the finer \
                         step does (contact_sweep_integrator_steps.csv)."
                    .to_string(),
            }
        ));
    }
    parts.join(" ")
}

/// Each disagreement (`disagree`: checked setting, experiment) rerun at each of `fractions` of
/// its checked setting's step in `base` (one run per checked setting), in sweep `label`:
/// per disagreement, the step (s) and outcome at each fraction, in the order given. Nothing
/// is run, and no sweep made, without fractions.
fn at_fractions(
    ctx: &mut StudyContext,
    label: &str,
    (base, fractions): (&[RunSettings], &[f64]),
    disagree: &[(usize, usize)],
    points: &[Point],
    (plant, models): (&Plant, &super::Models),
) -> Result<Vec<Vec<(f64, Outcome)>>> {
    let mut out = vec![Vec::new(); disagree.len()];
    if fractions.is_empty() {
        return Ok(out);
    }
    // [fraction][checked setting]
    let runs: Vec<Vec<RunSettings>> = fractions
        .iter()
        .map(|f| {
            base.iter()
                .map(|r| {
                    let mut run = r.clone();
                    run.sim.dt *= f;
                    run
                })
                .collect()
        })
        .collect();
    let at: Vec<Point> = runs
        .iter()
        .flat_map(|runs| {
            disagree.iter().map(move |&(j, i)| Point {
                run: &runs[j],
                ..points[i]
            })
        })
        .collect();
    // Fraction by fraction, each a span of the disagreements in order.
    for (n, o) in run_experiments(ctx, label, &at, plant, models)?
        .into_iter()
        .enumerate()
    {
        let (f, d) = (n / disagree.len(), n % disagree.len());
        out[d].push((runs[f][disagree[d].0].sim.dt, o));
    }
    Ok(out)
}

/// Runs the check, writes `contact_sweep_integrator_check.csv` and its claim.
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    ctx: &mut StudyContext,
    cfg: &Config,
    reference: &StepReference,
    settings: &[Setting],
    runs: &[RunSettings],
    per_setting: &[&[Outcome]],
    points: &[Point],
    (plant, models): (&Plant, &super::Models),
    friction0: f64,
) -> Result<Checked> {
    let (dampings, frictions) = check_grid(settings, friction0, reference);
    let at = checked_settings(settings, &dampings, &frictions);
    let refs: Vec<RunSettings> = at
        .iter()
        .map(|&k| {
            let mut run = runs[k].clone();
            run.sim.integrator = reference.integrator;
            run.sim.dt = reference.dt;
            run
        })
        .collect();
    let results = run_experiments(
        ctx,
        "contact_sweep_integrator_check",
        &at_runs(&refs, points),
        plant,
        models,
    )?;
    let ne = cfg.experiments.len();
    let theirs: Vec<&[Outcome]> = results.chunks(ne).collect();
    let ours: Vec<&[Outcome]> = at.iter().map(|&k| per_setting[k]).collect();

    let disagree: Vec<(usize, usize)> = (0..at.len())
        .flat_map(|j| (0..ne).map(move |i| (j, i)))
        .filter(|&(j, i)| ours[j][i].success != theirs[j][i].success)
        .collect();
    // Each disagreement once more at the finer step, and with the study's integrator at
    // smaller steps.
    let mut finer: Vec<Vec<Option<Outcome>>> = vec![vec![None; ne]; at.len()];
    let mut finer_text = None;
    let mut smaller: Vec<Vec<(f64, Outcome)>> = vec![Vec::new(); disagree.len()];
    let mut finest: Vec<Vec<(f64, Outcome)>> = vec![Vec::new(); disagree.len()];
    if let Some(confirm_dt) = reference.confirm_dt {
        let fine: Vec<RunSettings> = refs
            .iter()
            .map(|r| {
                let mut run = r.clone();
                run.sim.dt = confirm_dt;
                run
            })
            .collect();
        let confirm_points: Vec<Point> = disagree
            .iter()
            .map(|&(j, i)| Point {
                run: &fine[j],
                ..points[i]
            })
            .collect();
        let outcomes = run_experiments(
            ctx,
            "contact_sweep_integrator_confirm",
            &confirm_points,
            plant,
            models,
        )?;
        for (&(j, i), o) in disagree.iter().zip(outcomes) {
            finer[j][i] = Some(o);
        }
        finer_text = Some(integrator_text(&fine[0]));

        // Made even when nothing disagrees: a staged run expects every declared stage.
        let rerun = |ctx: &mut StudyContext, label, base: &[RunSettings], fractions: &[f64]| {
            at_fractions(
                ctx,
                label,
                (base, fractions),
                &disagree,
                points,
                (plant, models),
            )
        };
        finest = rerun(
            ctx,
            "contact_sweep_integrator_confirm_steps",
            &fine,
            &reference.confirm_dt_fractions,
        )?;
        let study: Vec<RunSettings> = at.iter().map(|&k| runs[k].clone()).collect();
        smaller = rerun(
            ctx,
            "contact_sweep_integrator_steps",
            &study,
            &reference.study_dt_fractions,
        )?;
    }

    let ended = |runs: &[(f64, Outcome)]| {
        runs.iter()
            .map(|(dt, o)| (*dt, Ended::of(o, *dt)))
            .collect()
    };
    let disagreements: Vec<Disagreement> = disagree
        .iter()
        .zip(smaller.iter().zip(&finest))
        .map(|(&(j, i), (small, still))| Disagreement {
            setting: settings[at[j]],
            experiment: cfg.experiments[i].name.clone(),
            ours: Ended::of(&ours[j][i], runs[at[j]].sim.dt),
            reference: Ended::of(&theirs[j][i], reference.dt),
            finer: finer[j][i]
                .as_ref()
                .zip(reference.confirm_dt)
                .map(|(o, dt)| Ended::of(o, dt)),
            finest: ended(still),
            smaller: ended(small),
        })
        .collect();
    // [checked setting][experiment]: whether the finer step has converged (None: not tested).
    let mut converged: Vec<Vec<Option<bool>>> = vec![vec![None; ne]; at.len()];
    for (&(j, i), x) in disagree.iter().zip(&disagreements) {
        converged[j][i] = finer_converged(x);
    }

    let mut rows = Vec::new();
    let mut standing = (0, 0);
    // Every damping and friction checked at a sole and stiffness counts in its pair.
    let mut pairs = Vec::new();
    for (j, &k) in at.iter().enumerate() {
        let c = &runs[k].sim.contact;
        add_pair(
            &mut pairs,
            pair(
                &settings[k],
                (0..ne).map(|i| {
                    (
                        ours[j][i].success,
                        theirs[j][i].success,
                        finer[j][i].as_ref().map(|o| o.success),
                        converged[j][i],
                    )
                }),
            ),
        );
        for (i, ((e, a), b)) in cfg
            .experiments
            .iter()
            .zip(ours[j])
            .zip(theirs[j])
            .enumerate()
        {
            let (fa, fb) = (fails_before_motion(e, a), fails_before_motion(e, b));
            if fa {
                standing.0 += 1;
                if fb {
                    standing.1 += 1;
                }
            }
            let mut row = setting_cells(&settings[k], c);
            row.push(Cell::from(e.name.as_str()));
            row.extend(compared_cells(a, b));
            row.extend([
                Cell::from(a.success == b.success),
                Cell::from(fa),
                Cell::from(fb),
            ]);
            let f = finer[j][i].as_ref();
            row.extend([
                f.map_or(Cell::from(""), |o| Cell::from(outcome_word(o.success))),
                f.and_then(|o| o.failure_time)
                    .map_or(Cell::from(""), Cell::from),
                converged[j][i].map_or(Cell::from(""), Cell::from),
            ]);
            rows.push(row);
        }
    }
    ctx.write_csv(
        "contact_sweep_integrator_check.csv",
        &[
            SETTING_COLUMNS.as_slice(),
            &["experiment"],
            &COMPARED_COLUMNS,
            &[
                "same_outcome",
                "fails_before_motion",
                "reference_fails_before_motion",
                "finer_outcome",
                "finer_failure_time_s",
                "finer_converged",
            ],
        ]
        .concat(),
        &rows,
    )?;

    // Every step each disagreement was run at, the study's first.
    let mut step_rows = Vec::new();
    for (&(j, i), (small, still)) in disagree.iter().zip(smaller.iter().zip(&finest)) {
        let k = at[j];
        let (study, theirs_run) = (&runs[k].sim, &refs[j].sim);
        // (step, integrator, dt, outcome)
        let mut steps = vec![("study", study.integrator, study.dt, &ours[j][i])];
        for (dt, o) in small {
            steps.push(("study, smaller step", study.integrator, *dt, o));
        }
        steps.push((
            "reference",
            theirs_run.integrator,
            theirs_run.dt,
            &theirs[j][i],
        ));
        if let (Some(o), Some(dt)) = (&finer[j][i], reference.confirm_dt) {
            steps.push(("finer", theirs_run.integrator, dt, o));
        }
        for (dt, o) in still {
            steps.push(("finer, smaller step", theirs_run.integrator, *dt, o));
        }
        for (role, integrator, dt, o) in steps {
            let mut row = setting_cells(&settings[k], &runs[k].sim.contact);
            row.extend([
                Cell::from(cfg.experiments[i].name.as_str()),
                Cell::from(role),
                Cell::from(integrator.name()),
                Cell::from(dt),
                Cell::from(outcome_word(o.success)),
                Cell::from(failure_text(o.failure.as_ref())),
                o.failure_time.map_or(Cell::from(""), Cell::from),
                Cell::from(o.peak_foot_force),
            ]);
            step_rows.push(row);
        }
    }
    ctx.write_csv(
        "contact_sweep_integrator_steps.csv",
        &[
            SETTING_COLUMNS.as_slice(),
            &[
                "experiment",
                "step",
                "integrator",
                "dt_s",
                "outcome",
                "failure",
                "failure_time_s",
                "peak_foot_force_N",
            ],
        ]
        .concat(),
        &step_rows,
    )?;

    let (ours_text, theirs_text) = (integrator_text(&cfg.run), integrator_text(&refs[0]));
    let n: usize = pairs.iter().map(|p| p.runs).sum();
    let d: usize = pairs.iter().map(|p| p.differ).sum();
    let wrong: usize = pairs.iter().map(|p| p.reference_wrong).sum();
    let unconverged: usize = pairs.iter().map(|p| p.unconverged).sum();
    let bad = pairs.iter().filter(|p| p.differ > 0).count();
    let mut claim = Claim::new(
        "tmsr_sim_contact_sweep_integrator",
        "TMSR",
        &format!(
            "every run of the contact sweep ends the same with the study's step ({ours_text}) as \
             with the reference ({theirs_text}{}), at each sole and stiffness of the grid \
             ({}; our check of the simulator, not a claim of the paper)",
            finer_text.as_ref().map_or(String::new(), |f| format!(
                "; where the two disagree, a run at {f} decides which one had not converged"
            )),
            sub_grid_text(&dampings, &frictions)
        ),
        "-",
        format!(
            "{}{}",
            if d == 0 {
                format!("{n} of {n} agree, at {} soles and stiffnesses", pairs.len())
            } else {
                format!(
                    "{d} of {n} differ, at {bad} of {} soles and stiffnesses: {}{}",
                    pairs.len(),
                    disagreement_text(&pairs, finer_text.as_deref()),
                    finer_text.as_ref().map_or(String::new(), |f| format!(
                        "; at {f}, {wrong} of the {d} end as under the study's step (the \
                         reference's error) and {} as under the reference{}",
                        d - wrong - unconverged,
                        if unconverged > 0 {
                            format!(
                                ", and on {unconverged} the finer step has not converged \
                                 (it moves again at a smaller step)"
                            )
                        } else {
                            String::new()
                        }
                    ))
                )
            },
            // A run that fails standing under one step and later under the other ends the
            // same, but not for the same reason.
            if standing.0 > 0 {
                format!(
                    "; of the {} checked runs that fail before their motion starts under the \
                     study's step, the reference fails {} before it",
                    standing.0, standing.1
                )
            } else {
                String::new()
            }
        ),
        // A disagreement the finer step settles in the study's favour is the reference's; where
        // every other one has the study's integrator settled on its own outcome, the two
        // integrators part and nothing says which is right.
        check_verdict(&disagreements, d == wrong),
    )
    .kind(ClaimKind::Check)
    .table("contact_sweep_integrator_check.csv");
    if let Some(f) = &finer_text
        && !disagreements.is_empty()
    {
        claim.explain(&why_text(
            &disagreements,
            cfg.run.sim.integrator.name(),
            (&theirs_text, f),
        ));
    }
    ctx.claim(claim);
    ctx.summary(
        "contact_sweep_integrator_check",
        serde_json::json!({
            "reference": theirs_text,
            "damping_scales": dampings,
            "friction": frictions,
            "runs": n,
            "differ": d,
            "finer": finer_text,
            "reference_wrong": wrong,
            "finer_unconverged": unconverged,
            "confirm_dt_fractions": reference.confirm_dt_fractions,
        }),
    );
    Ok(Checked {
        pairs,
        reference: theirs_text,
        finer: finer_text,
        standing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setting(sole_scale: f64, stiffness_scale: f64, damping_scale: f64) -> Setting {
        Setting {
            sole_scale,
            stiffness_scale,
            damping_scale,
            friction: 0.8,
        }
    }

    #[test]
    fn the_check_runs_at_unit_damping_and_the_study_friction_unless_it_names_its_own() {
        let mut settings = Vec::new();
        for sole in [1.0, 1.5] {
            for k in [0.3, 1.0] {
                for d in [0.5, 1.0] {
                    for f in [0.5, 0.8] {
                        settings.push(Setting {
                            friction: f,
                            ..setting(sole, k, d)
                        });
                    }
                }
            }
        }
        let by_default: StepReference =
            toml::from_str("integrator = \"explicit\"\ndt = 1e-4").unwrap();
        let (d, f) = check_grid(&settings, 0.8, &by_default);
        assert_eq!((&d[..], &f[..]), (&[1.0][..], &[0.8][..]));
        let at = checked_settings(&settings, &d, &f);
        assert_eq!(at.len(), 4, "two soles x two stiffnesses");
        assert!(
            at.iter()
                .all(|&k| settings[k].damping_scale == 1.0 && settings[k].friction == 0.8)
        );
        assert_eq!(sub_grid_text(&d, &f), "damping x1, friction 0.8");
        // Without x1 or the study's friction on the grid, the grid's first of each.
        let only_half: Vec<Setting> = settings
            .iter()
            .copied()
            .filter(|s| s.damping_scale == 0.5 && s.friction == 0.5)
            .collect();
        assert_eq!(
            check_grid(&only_half, 0.8, &by_default),
            (vec![0.5], vec![0.5])
        );
        // The check's own lists, sorted and without repeats, select exactly their settings,
        // and "all" every value of the grid's axis, whatever the grid.
        let reference = |extra: &str| -> StepReference {
            toml::from_str(&format!("integrator = \"explicit\"\ndt = 1e-4\n{extra}")).unwrap()
        };
        let named = reference("damping_scales = [1.0, 0.5, 1.0]\nfriction = [0.8]");
        let (d, f) = check_grid(&settings, 0.8, &named);
        assert_eq!((&d[..], &f[..]), (&[0.5, 1.0][..], &[0.8][..]));
        assert_eq!(
            checked_settings(&settings, &d, &f).len(),
            settings.len() / 2
        );
        let all = reference("damping_scales = \"all\"\nfriction = \"all\"");
        let (d, f) = check_grid(&settings, 0.8, &all);
        assert_eq!((&d[..], &f[..]), (&[0.5, 1.0][..], &[0.5, 0.8][..]));
        assert_eq!(checked_settings(&settings, &d, &f).len(), settings.len());
        assert_eq!(sub_grid_text(&d, &f), "damping x0.5/x1, friction 0.5/0.8");
        assert_eq!(check_grid(&only_half, 0.8, &all), (vec![0.5], vec![0.5]));
        for (bad, says) in [
            ("damping_scales = \"every\"", "got \"every\""),
            ("damping_scales = []", "non-empty list"),
            ("friction = [0.8, -1.0]", "numbers >= 0"),
            ("friction = 0.8", "\"all\" or a list"),
        ] {
            let e = toml::from_str::<StepReference>(&format!(
                "integrator = \"explicit\"\ndt = 1e-4\n{bad}"
            ))
            .unwrap_err()
            .to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn a_pair_counts_every_checked_damping_and_friction_at_its_sole_and_stiffness() {
        let mut pairs = Vec::new();
        for (sole, k, runs) in [
            (
                1.0,
                0.3,
                [(true, false, Some(true), None), (true, true, None, None)],
            ),
            (
                1.0,
                0.3,
                [(false, true, Some(true), None), (true, true, None, None)],
            ),
            (
                1.5,
                0.3,
                [
                    (true, true, None, None),
                    (true, false, Some(true), Some(false)),
                ],
            ),
        ] {
            add_pair(&mut pairs, pair(&setting(sole, k, 1.0), runs));
        }
        assert_eq!(
            pairs,
            vec![
                Pair {
                    sole_scale: 1.0,
                    stiffness_scale: 0.3,
                    runs: 4,
                    differ: 2,
                    only_ours_fail: 1,
                    reference_wrong: 1,
                    unconverged: 0,
                },
                Pair {
                    sole_scale: 1.5,
                    stiffness_scale: 0.3,
                    runs: 2,
                    differ: 1,
                    only_ours_fail: 0,
                    reference_wrong: 0,
                    unconverged: 1,
                },
            ]
        );
    }

    #[test]
    fn disagreements_are_counted_per_sole_and_stiffness_with_their_direction() {
        // (study's step, reference, finer step where the two differ, whether the finer step
        // has converged there) per experiment.
        let p = vec![
            pair(
                &setting(1.0, 0.3, 1.0),
                [
                    (false, true, Some(false), Some(true)),
                    (false, false, None, None),
                    (true, true, None, None),
                ],
            ),
            pair(
                &setting(1.0, 1.0, 1.0),
                [
                    (true, true, None, None),
                    (false, false, None, None),
                    (true, true, None, None),
                ],
            ),
            pair(
                &setting(1.5, 0.3, 1.0),
                [
                    (false, true, Some(true), None),
                    (true, true, None, None),
                    (true, false, Some(true), None),
                ],
            ),
            // The finer step sides with the study's step here, but moves again when refined.
            pair(
                &setting(1.5, 1.0, 1.0),
                [
                    (true, false, Some(true), Some(false)),
                    (true, true, None, None),
                    (true, true, None, None),
                ],
            ),
        ];
        assert_eq!(p.len(), 4);
        assert_eq!(
            (
                p[0].runs,
                p[0].differ,
                p[0].only_ours_fail,
                p[0].reference_wrong
            ),
            (3, 1, 1, 1)
        );
        assert_eq!((p[1].differ, p[1].only_ours_fail), (0, 0));
        assert_eq!(
            (p[2].differ, p[2].only_ours_fail, p[2].reference_wrong),
            (2, 1, 1),
            "the finer step sides with the study's step on the second"
        );
        assert_eq!(
            (p[3].differ, p[3].reference_wrong, p[3].unconverged),
            (1, 0, 1),
            "an unconverged finer step decides nothing"
        );
        assert_eq!(
            disagreement_text(&p, None),
            "stiffness x0.3: sole x1 1 of 3, sole x1.5 2 of 3 (the study's step alone fails \
             2, the reference alone 1); stiffness x1: sole x1.5 1 of 3 (the study's step alone \
             fails 0, the reference alone 1)"
        );
        assert_eq!(
            disagreement_text(&p, Some("explicit 0.05 ms")),
            "stiffness x0.3: sole x1 1 of 3, sole x1.5 2 of 3 (the study's step alone fails \
             2, the reference alone 1; explicit 0.05 ms sides with the study's step on 2 of \
             the 3); stiffness x1: sole x1.5 1 of 3 (the study's step alone fails 0, the \
             reference alone 1; explicit 0.05 ms sides with the study's step on 0 of the 1 \
             and has not converged on 1)"
        );
        let checked = Checked {
            pairs: p,
            reference: "explicit 0.1 ms".into(),
            finer: Some("explicit 0.05 ms".into()),
            standing: (0, 0),
        };
        // Sole x1 at x0.3: its one disagreement the finer step settles for the study's step.
        assert!(checked.trusted(&setting(1.0, 0.3, 2.0)), "any damping");
        assert!(checked.trusted(&setting(1.0, 1.0, 0.5)));
        assert!(
            !checked.trusted(&setting(1.5, 0.3, 1.0)),
            "one of its two the finer step ends as the reference does"
        );
        assert!(
            !checked.trusted(&setting(1.5, 1.0, 1.0)),
            "an unconverged finer step does not clear the study's step"
        );
    }

    /// A run with step 0.1 ms; one that fails does so at 1 s.
    fn ended(success: bool, peak_foot_force: f64, failure: Option<&str>) -> Ended {
        Ended {
            success,
            peak_foot_force,
            failure: failure.map(String::from),
            failure_time: (!success).then_some(1.0),
            dt: 1e-4,
        }
    }

    /// A disagreement at `stiffness`: the study's step survives, the reference fails by a foot
    /// force (or the other way round when `ours` is false), and the finer step and the smaller
    /// study steps end as `finer` and `smaller` say.
    fn disagreement(
        stiffness: f64,
        ours: bool,
        (peak_ours, peak_ref, peak_finer): (f64, f64, f64),
        finer: bool,
        smaller: &[bool],
    ) -> Disagreement {
        let end = |success: bool, peak: f64| {
            ended(
                success,
                peak,
                (!success).then_some(if peak > 500.0 {
                    "foot force"
                } else {
                    "toe edge lift"
                }),
            )
        };
        Disagreement {
            setting: setting(1.25, stiffness, 1.0),
            experiment: format!("e{stiffness}"),
            ours: end(ours, peak_ours),
            reference: end(!ours, peak_ref),
            finer: Some(end(finer, peak_finer)),
            finest: Vec::new(),
            smaller: [5e-4, 2.5e-4]
                .iter()
                .zip(smaller)
                .map(|(&dt, &s)| (dt, end(s, peak_ours)))
                .collect(),
        }
    }

    #[test]
    fn a_run_end_is_told_by_its_first_broken_rule_without_its_numbers() {
        assert_eq!(
            failure_kind(&Failure::EdgeLift {
                foot: "left".into(),
                edge: crate::humanoid::sim::Edge::Toe,
                height: 0.007,
            }),
            "toe edge lift"
        );
        assert_eq!(
            failure_kind(&Failure::FootForce {
                force: 900.0,
                limit: 800.0
            }),
            "foot force"
        );
        let runs = [
            ended(false, 1.0, Some("toe edge lift")),
            ended(true, 1.0, None),
            ended(false, 1.0, Some("foot force")),
            ended(false, 1.0, Some("toe edge lift")),
        ];
        assert_eq!(
            ends_text(&runs),
            "fail 3 (toe edge lift 2, foot force 1) and survive 1"
        );
        assert_eq!(ends_text(&runs[1..2]), "survive all 1");
        assert_eq!(
            ends_text(&runs[2..]),
            "fail all 2 (foot force 1, toe edge lift 1)"
        );
        assert_eq!(percent_range([0.62, 0.8, 0.7]), "62-80 %");
        assert_eq!(percent_range([0.714]), "71 %");
        assert_eq!(
            percent_range([0.97, 1.2, 1.07e72, 15.0]),
            "97 % to over 1000 % (2 of them)"
        );
        assert_eq!(percent_range([f64::INFINITY]), "over 1000 %");
        assert_eq!(
            percent_range([f64::NAN, 0.5]),
            "50 % to over 1000 % (1 of them)"
        );
    }

    #[test]
    fn a_run_checked_at_several_dampings_and_frictions_is_named_once() {
        let a = disagreement(10.0, true, (1.0, 2.0, 1.0), true, &[]);
        let mut b = a.clone();
        b.setting.damping_scale = 2.0;
        let c = disagreement(0.1, true, (1.0, 2.0, 1.0), true, &[]);
        assert_eq!(
            runs_text([&a, &c, &b]),
            "e10 at stiffness x10, sole x1.25 (2 dampings and frictions); \
             e0.1 at stiffness x0.1, sole x1.25"
        );
    }

    #[test]
    fn the_why_says_which_step_the_finer_one_sides_with_and_which_smaller_study_step_settles_it() {
        // Two the finer step decides for the study's step (the reference fails on a force
        // spike), one for the reference (the study's step survives with a lower peak).
        let d = vec![
            disagreement(10.0, true, (400.0, 900.0, 450.0), true, &[true, true]),
            disagreement(10.0, true, (420.0, 840.0, 420.0), true, &[true, true]),
            disagreement(0.1, true, (300.0, 480.0, 500.0), false, &[true, false]),
        ];
        let why = why_text(&d, "implicit", ("explicit 0.1 ms", "explicit 0.05 ms"));
        assert_eq!(
            why,
            "The finer step (explicit 0.05 ms) ends 2 of the 3 disagreements as the study's \
             step does (2 at stiffness x10): there the reference (explicit 0.1 ms) had not \
             converged. Under it they fail all 2 (foot force 2), with peak foot forces 200 % of \
             the finer step's. The finer step ends 1 of the 3 as the reference does, so there \
             the study's step is wrong: e0.1 at stiffness x0.1, sole x1.25. Under the study's \
             step they survive all 1, with peak foot forces 60 % of the finer step's, below it \
             in every one: the study's step damps the force transient that the converged step \
             shows. The disagreements the study's integrator (implicit) ends as the finer step \
             does, at smaller steps: 0.5 ms: 2 of 3 (0 of the 1 it ends as the reference does); \
             0.25 ms: 3 of 3 (1 of the 1 it ends as the reference does). From 0.25 ms down every \
             disagreement ends as the finer step does (the runs the two steps agree on were not \
             rerun at the smaller steps; contact_sweep_integrator_steps.csv)."
        );
        // The study's integrator keeps its outcome and its peak at both smaller steps: it has
        // settled, on the other outcome.
        let d = vec![
            disagreement(10.0, true, (400.0, 900.0, 450.0), true, &[true, true]),
            disagreement(0.1, true, (300.0, 480.0, 500.0), false, &[true, true]),
        ];
        let why = why_text(&d, "implicit", ("explicit 0.1 ms", "explicit 0.05 ms"));
        assert!(
            why.contains(
                "In 1 of those 1 the study's integrator ends the run as the study's step does at \
                 its two smallest steps (0.5 and 0.25 ms too), and alike (survived with peak \
                 foot forces within 2 % of each other, or failed by the same rule within 2 % of \
                 the failure time), with peak foot forces 60 % of the finer step's (1 at \
                 stiffness x0.1, damping x1): there it has settled, on another outcome than the \
                 finer step's"
            ),
            "{why}"
        );
        // A peak still moving by more than 2 % is not settled.
        let mut moving = d[1].clone();
        moving.smaller[1].1.peak_foot_force *= 1.03;
        assert!(!settled_on_own(&moving));
        assert!(settled_on_own(&d[1]));
        // Every disagreement against the study's step settled on its own outcome: undecided;
        // one that is not: differs; none against it: reproduced.
        assert_eq!(check_verdict(&d, false), Verdict::Undecided);
        assert_eq!(
            check_verdict(&[d[0].clone(), d[1].clone(), moving], false),
            Verdict::Differs
        );
        assert_eq!(check_verdict(&d[..1], true), Verdict::Reproduced);
        // The larger smaller step ends it as the finer step does, the smallest does not:
        // nothing is settled from a step down.
        let d = vec![disagreement(
            0.1,
            true,
            (300.0, 480.0, 500.0),
            false,
            &[false, true],
        )];
        let why = why_text(&d, "implicit", ("explicit 0.1 ms", "explicit 0.05 ms"));
        assert!(
            why.ends_with(
                "0.5 ms: 1 of 1 (1 of the 1 it ends as the reference does); 0.25 ms: 0 of 1 (0 \
                 of the 1 it ends as the reference does). The smallest step tried does not end \
                 every disagreement as the finer step does (contact_sweep_integrator_steps.csv)."
            ),
            "{why}"
        );
    }

    #[test]
    fn a_finer_step_that_moves_again_when_refined_decides_nothing() {
        // The finer step sides with the study's step on the first and with the reference on
        // the second and third, which it fails by a toe lift at 1 s; rerun at 0.025 ms, it
        // holds on the first two (the second's peak 10 % higher, at the same failure) and
        // moves on the third (the failure half a second later, at a peak 1 % higher).
        let mut d = vec![
            disagreement(10.0, true, (400.0, 900.0, 450.0), true, &[true, true]),
            disagreement(0.1, true, (300.0, 480.0, 500.0), false, &[false, false]),
            disagreement(0.3, true, (300.0, 480.0, 500.0), false, &[false, false]),
        ];
        assert_eq!(finer_converged(&d[0]), None, "not tested without fractions");
        for (x, (peak, at)) in d.iter_mut().zip([(455.0, 1.0), (550.0, 1.0), (505.0, 1.5)]) {
            let success = x.finer.as_ref().unwrap().success;
            let failure = (!success).then_some("toe edge lift");
            let mut end = ended(success, peak, failure);
            end.failure_time = end.failure_time.map(|_| at);
            end.dt = 2.5e-5;
            x.finest = vec![(2.5e-5, end)];
        }
        assert_eq!(
            d.iter().map(finer_converged).collect::<Vec<_>>(),
            [Some(true), Some(true), Some(false)]
        );
        let mut flipped = d[0].clone();
        flipped.finest[0].1.success = false;
        assert_eq!(finer_converged(&flipped), Some(false), "another outcome");
        let mut moved = d[0].clone();
        moved.finest[0].1.peak_foot_force = 500.0;
        assert_eq!(
            finer_converged(&moved),
            Some(false),
            "a survived peak 10 % away"
        );
        // A failure by another rule at the same time has moved; one within 2 % of its time, or
        // one step of the larger even when that is more, has not.
        let fail_at = |x: &Disagreement, failure: &str, at: f64| {
            let mut x = x.clone();
            let end = &mut x.finest[0].1;
            end.failure = Some(failure.into());
            end.failure_time = Some(at);
            x
        };
        let other = fail_at(&d[1], "heel edge lift", 1.0);
        assert_eq!(finer_converged(&other), Some(false), "another rule");
        assert_eq!(
            finer_converged(&fail_at(&d[1], "toe edge lift", 1.0199)),
            Some(true)
        );
        assert_eq!(
            finer_converged(&fail_at(&d[1], "toe edge lift", 0.9795)),
            Some(false)
        );
        let mut early = fail_at(&d[1], "toe edge lift", 0.0031);
        early.finer.as_mut().unwrap().failure_time = Some(0.003);
        assert_eq!(
            finer_converged(&early),
            Some(true),
            "within one 0.1 ms step"
        );
        early.finest[0].1.failure_time = Some(0.0032);
        assert_eq!(finer_converged(&early), Some(false), "two steps off");
        // With two fractions, the two smallest steps decide, not the finer step.
        let mut two = d[2].clone();
        let mut last = ended(false, 552.0, Some("toe edge lift"));
        last.failure_time = Some(1.5);
        two.finest.push((1.25e-5, last));
        assert_eq!(finer_converged(&two), Some(true));
        assert!(ALIKE.contains(&format!("within {:.0} % of each other", SETTLED * 100.0)));

        let why = why_text(&d, "implicit", ("explicit 0.1 ms", "explicit 0.05 ms"));
        assert!(
            why.starts_with(
                "Rerun under the reference integrator at 0.025 ms, 2 of the 3 disagreements end \
                 as at the next larger step, and alike (survived with peak foot forces within 2 \
                 % of each other, or failed by the same rule within 2 % of the failure time): \
                 there the finer step has converged. On 1 it has not converged (1 at stiffness \
                 x0.3, damping x1): at 0.025 ms they fail all 1 (toe edge lift 1)"
            ),
            "{why}"
        );
        assert!(
            why.contains(
                "with peak foot forces 101 % of the next larger step's and, where both fail, \
                 failure times 150 % of its, so the finer step decides nothing about them, and \
                 they are left out below. The finer step (explicit"
            ),
            "{why}"
        );
        let alone = why_text(&d[2..], "implicit", ("explicit 0.1 ms", "explicit 0.05 ms"));
        assert!(
            alone.starts_with(
                "Rerun under the reference integrator at 0.025 ms, none of the 1 disagreements \
                 ends as at the next larger step, and alike (survived with peak foot forces \
                 within 2 % of each other, or failed by the same rule within 2 % of the failure \
                 time). On all it has not converged"
            ) && alone.ends_with("so the finer step decides none of them."),
            "{alone}"
        );
        // The rest counts the two it decided only.
        assert!(
            why.contains("The finer step ends 1 of the 2 as the reference does"),
            "{why}"
        );
        // The converged one against the study's step, not settled: differs. Without it, the
        // unconverged one alone against the study's step: undecided.
        assert_eq!(check_verdict(&d, false), Verdict::Differs);
        assert_eq!(
            check_verdict(&[d[0].clone(), d[2].clone()], false),
            Verdict::Undecided
        );
    }
}
