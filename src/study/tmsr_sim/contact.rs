//! `[contact_sweep]`: every experiment again on a grid of the compliant contact's parameters
//! (sole size, spring stiffness, damping, friction), which the paper does not give: the study's
//! values are docs/conventions.md's. Says on which settings each paper outcome, each comparison and all
//! paper outcomes at once hold, at the study's `lift_height` and, when `[lift_sweep]` judged the
//! runs to their horizons, at any lift height.

use super::{
    Config, Experiment, Point, StudyContext, comparison_wants, contact_check, controller_name,
    experiment_claim_kind, lift, motion_window, outcome_word, run_experiments,
};
use crate::humanoid::closed_loop::{Failure, LiftThreshold, Outcome, Plant, RunSettings};
use crate::humanoid::lift_sweep::{LiftRange, best};
use crate::humanoid::sim::{ContactSettings, Integrator};
use crate::report::plot::{Corner, Figure, MARKERS, Marker, Panel, Scale, Series};
use crate::report::{Cell, Claim, ClaimKind, Verdict};
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// `[contact_sweep]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSweep {
    pub enabled: bool,
    /// Factors on every contact spring, normal and tangential. The dampers follow by the
    /// factor's square root, so that each point's damping ratio stays (default `[1.0]`).
    #[serde(
        default = "unit",
        deserialize_with = "crate::serde_checks::nonempty_positive"
    )]
    pub stiffness_scales: Vec<f64>,
    /// Factors on every damper, on top of the stiffness's square root (default `[1.0]`).
    #[serde(
        default = "unit",
        deserialize_with = "crate::serde_checks::nonempty_nonneg"
    )]
    pub damping_scales: Vec<f64>,
    /// Coulomb friction coefficients (default: the study's alone).
    #[serde(default, deserialize_with = "crate::serde_checks::list_nonneg")]
    pub friction: Vec<f64>,
    /// Factors on the sole rectangle (`sole_front`, `sole_back`, `sole_half_width`), about the
    /// sole frame (default `[1.0]`). The controllers do not see the sole: only the simulated
    /// contact points move.
    #[serde(
        default = "unit",
        deserialize_with = "crate::serde_checks::nonempty_positive"
    )]
    pub sole_scales: Vec<f64>,
    /// Every sole and stiffness of the grid again under this reference integrator and step,
    /// at the check's dampings and frictions (by default damping x1 and the study's friction,
    /// each the grid's first when the grid lacks it): `[integrator_check]` checks the study's
    /// step at the study's own contact only.
    #[serde(default)]
    pub integrator_check: Option<StepReference>,
}

/// `integrator_check = { integrator = "explicit", dt = 1e-4, confirm_dt = 5e-5 }`: the
/// reference step, and a finer one of the same integrator that decides each disagreement.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(try_from = "StepReferenceFields")]
pub struct StepReference {
    pub integrator: Integrator,
    /// The reference's step (s).
    pub dt: f64,
    /// Every run that the study's step and the reference end differently is run once more at
    /// this step (s, below `dt`): one reference step alone cannot tell which of the two is
    /// wrong, and where the finer step ends the run as the study's step does, the reference
    /// was the one that had not converged.
    pub confirm_dt: Option<f64>,
    /// Each disagreement is also run under the reference integrator at these fractions of
    /// `confirm_dt` (each in (0, 1); needs `confirm_dt`): whether the finer step has itself
    /// converged there. Where its two smallest steps end a run differently, or with peak foot
    /// forces more than 2 % apart, the finer step decides nothing about that run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub confirm_dt_fractions: Vec<f64>,
    /// Each disagreement is also run with the study's own integrator at these fractions of the
    /// study's step (each in (0, 1); needs `confirm_dt`, whose runs they are compared with):
    /// whether a smaller study step would end it as the converged step does.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub study_dt_fractions: Vec<f64>,
    /// The grid's damping scales to check at (default: x1, or the grid's first).
    #[serde(default, skip_serializing_if = "GridValues::is_default")]
    pub damping_scales: GridValues,
    /// The grid's friction coefficients to check at (default: the study's, or the grid's
    /// first).
    #[serde(default, skip_serializing_if = "GridValues::is_default")]
    pub friction: GridValues,
}

/// Which of a grid axis's values the integrator check runs at: its default one, `"all"` of
/// them (whatever the grid is, so also under `[quick]`'s smaller grid), or a list, each value of
/// which must be on the grid.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub enum GridValues {
    #[default]
    Default,
    All,
    Listed(Vec<f64>),
}

impl GridValues {
    fn is_default(&self) -> bool {
        *self == GridValues::Default
    }

    /// The values to check at, from the grid's (`grid`, in grid order) and the default one.
    pub(super) fn pick(&self, grid: &[f64], default: f64) -> Vec<f64> {
        match self {
            GridValues::Default => vec![default],
            GridValues::All => grid.to_vec(),
            GridValues::Listed(v) => v.clone(),
        }
    }
}

impl<'de> Deserialize<'de> for GridValues {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = GridValues;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"all\" or a list of numbers >= 0 on the grid")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<GridValues, E> {
                match v {
                    "all" => Ok(GridValues::All),
                    _ => Err(E::custom(format!(
                        "expected \"all\" or a list of numbers >= 0 on the grid, got \"{v}\""
                    ))),
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> Result<GridValues, A::Error> {
                let mut v = crate::serde_checks::nonempty_nonneg(
                    serde::de::value::SeqAccessDeserializer::new(seq),
                )?;
                v.sort_by(f64::total_cmp);
                v.dedup();
                Ok(GridValues::Listed(v))
            }
        }
        d.deserialize_any(Visitor)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StepReferenceFields {
    integrator: Integrator,
    #[serde(deserialize_with = "crate::serde_checks::positive")]
    dt: f64,
    #[serde(default, deserialize_with = "crate::serde_checks::positive_opt")]
    confirm_dt: Option<f64>,
    #[serde(default)]
    confirm_dt_fractions: Vec<f64>,
    #[serde(default)]
    study_dt_fractions: Vec<f64>,
    #[serde(default)]
    damping_scales: GridValues,
    #[serde(default)]
    friction: GridValues,
}

impl TryFrom<StepReferenceFields> for StepReference {
    type Error = String;

    fn try_from(f: StepReferenceFields) -> Result<Self, String> {
        if let Some(c) = f.confirm_dt
            && c >= f.dt
        {
            return Err(format!(
                "confirm_dt = {c:e} s must be below dt = {:e} s: it is the finer step that \
                 decides where the study's step and the reference disagree",
                f.dt
            ));
        }
        // Largest first: the report reads the smallest steps of each.
        let confirm_dt = f.confirm_dt;
        let fractions = |key: &str, of: &str, mut v: Vec<f64>| -> Result<Vec<f64>, String> {
            if let Some(x) = v
                .iter()
                .find(|x| !(x.is_finite() && **x > 0.0 && **x < 1.0))
            {
                return Err(format!(
                    "{key}: {x} is not a fraction of {of}; expected numbers strictly between 0 \
                     and 1 (0.5 halves the step)"
                ));
            }
            if !v.is_empty() && confirm_dt.is_none() {
                return Err(format!(
                    "{key} needs confirm_dt: its runs are compared with the finer step's"
                ));
            }
            v.sort_by(|a, b| b.total_cmp(a));
            v.dedup();
            Ok(v)
        };
        let study_dt_fractions = fractions(
            "study_dt_fractions",
            "the study's step",
            f.study_dt_fractions,
        )?;
        let confirm_dt_fractions =
            fractions("confirm_dt_fractions", "confirm_dt", f.confirm_dt_fractions)?;
        Ok(StepReference {
            integrator: f.integrator,
            dt: f.dt,
            confirm_dt: f.confirm_dt,
            confirm_dt_fractions,
            study_dt_fractions,
            damping_scales: f.damping_scales,
            friction: f.friction,
        })
    }
}

/// `[contact_sweep]`, with the integrator check's dampings and frictions refused unless they
/// are on the grid: the check reruns runs of the sweep, it adds none.
pub(super) fn checked_sweep<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<ContactSweep>, D::Error> {
    use serde::de::Error;
    let Some(sweep) = Option::<ContactSweep>::deserialize(d)? else {
        return Ok(None);
    };
    if let Some(check) = &sweep.integrator_check {
        if let GridValues::Listed(v) = &check.damping_scales
            && let Some(x) = v.iter().find(|x| !sweep.damping_scales.contains(x))
        {
            return Err(D::Error::custom(format!(
                "integrator_check: damping_scales has {x}, which is not on the grid; expected \
                 some of damping_scales = {:?}, or \"all\"",
                sweep.damping_scales
            )));
        }
        if let GridValues::Listed(v) = &check.friction {
            if sweep.friction.is_empty() {
                return Err(D::Error::custom(
                    "integrator_check: friction needs [contact_sweep] friction; without it the \
                     grid has the study's friction alone, which the check uses by default",
                ));
            }
            if let Some(x) = v.iter().find(|x| !sweep.friction.contains(x)) {
                return Err(D::Error::custom(format!(
                    "integrator_check: friction has {x}, which is not on the grid; expected \
                     some of friction = {:?}, or \"all\"",
                    sweep.friction
                )));
            }
        }
    }
    Ok(Some(sweep))
}

fn unit() -> Vec<f64> {
    vec![1.0]
}

/// More runs than this in one sweep is a mistyped grid, not a study (the shipped one is 2700).
const MAX_RUNS: usize = 100_000;

/// One point of the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Setting {
    pub sole_scale: f64,
    pub stiffness_scale: f64,
    pub damping_scale: f64,
    pub friction: f64,
}

impl Setting {
    /// `base` at this setting.
    pub fn apply(&self, base: &ContactSettings) -> ContactSettings {
        let damping = self.damping_scale * self.stiffness_scale.sqrt();
        ContactSettings {
            normal_stiffness: base.normal_stiffness * self.stiffness_scale,
            tangential_stiffness: base.tangential_stiffness * self.stiffness_scale,
            normal_damping: base.normal_damping * damping,
            tangential_damping: base.tangential_damping * damping,
            friction: self.friction,
            sole_front: base.sole_front * self.sole_scale,
            sole_back: base.sole_back * self.sole_scale,
            sole_half_width: base.sole_half_width * self.sole_scale,
            ..base.clone()
        }
    }

    /// Whether this is the study's own contact (`friction0` its coefficient).
    fn is_study(&self, friction0: f64) -> bool {
        self.sole_scale == 1.0
            && self.stiffness_scale == 1.0
            && self.damping_scale == 1.0
            && self.friction == friction0
    }

    fn describe(&self) -> String {
        format!(
            "sole x{}, stiffness x{}, damping x{}, friction {}",
            self.sole_scale, self.stiffness_scale, self.damping_scale, self.friction
        )
    }
}

impl ContactSweep {
    /// Refuses a grid of more than [`MAX_RUNS`] runs of `experiments` experiments, before any
    /// run.
    pub(super) fn check(&self, experiments: usize) -> Result<()> {
        let n = self.sole_scales.len()
            * self.stiffness_scales.len()
            * self.damping_scales.len()
            * self.friction.len().max(1);
        if n.saturating_mul(experiments) > MAX_RUNS {
            anyhow::bail!(
                "[contact_sweep]: {n} settings x {experiments} experiments is more than \
                 {MAX_RUNS} runs; shorten sole_scales, stiffness_scales, damping_scales or \
                 friction"
            );
        }
        Ok(())
    }

    /// The grid, the sole slowest, then stiffness and damping, friction fastest; `friction0` is
    /// the study's coefficient.
    pub(super) fn settings(&self, friction0: f64) -> Vec<Setting> {
        let friction = if self.friction.is_empty() {
            vec![friction0]
        } else {
            self.friction.clone()
        };
        let mut out = Vec::new();
        for &sole_scale in &self.sole_scales {
            for &stiffness_scale in &self.stiffness_scales {
                for &damping_scale in &self.damping_scales {
                    for &friction in &friction {
                        out.push(Setting {
                            sole_scale,
                            stiffness_scale,
                            damping_scale,
                            friction,
                        });
                    }
                }
            }
        }
        out
    }
}

/// Every experiment of `points` under each of `runs`, the run slowest.
pub(super) fn at_runs<'a>(runs: &'a [RunSettings], points: &[Point<'a>]) -> Vec<Point<'a>> {
    runs.iter()
        .flat_map(|run| points.iter().map(move |p| Point { run, ..*p }))
        .collect()
}

/// The most paper outcomes that hold at one of the settings `among`, and the settings where
/// that many do (None when `among` is empty).
fn most_holding(tallies: &[Tally], among: &[usize]) -> Option<(usize, Vec<usize>)> {
    let most = among
        .iter()
        .map(|&k| tallies[k].paper_holding.len())
        .max()?;
    let at = among
        .iter()
        .copied()
        .filter(|&k| tallies[k].paper_holding.len() == most)
        .collect();
    Some((most, at))
}

/// Where `at` lies among `of` settings: `every` when it is all of them.
fn where_text(settings: &[Setting], at: &[usize], of: usize, every: &str) -> String {
    if at.len() == of {
        every.to_string()
    } else {
        subset_text(settings, at)
    }
}

/// Whether a run failed before its motion started: standing on the contact under its
/// controller alone.
pub(super) fn fails_before_motion(e: &Experiment, o: &Outcome) -> bool {
    match (o.failure_time, motion_window(&e.motion)) {
        (Some(t), Some((start, _, _))) => t < start,
        _ => false,
    }
}

/// A failure's kind, for prose.
fn failure_kind(f: &Failure) -> &'static str {
    match f {
        Failure::Diverged(_) => "the step diverged",
        Failure::EdgeLift { .. } => "a sole edge lifted",
        Failure::Lift { .. } => "a contact point lifted",
        Failure::FootForce { .. } => "a foot's normal force above its limit",
        Failure::ComDrop { .. } => "the CoM dropped",
    }
}

/// Per stiffness scale with any, the runs that fail before their motion starts, as prose.
fn standing_failures(
    cfg: &Config,
    settings: &[Setting],
    per_setting: &[&[Outcome]],
) -> Vec<String> {
    let mut out = Vec::new();
    for sc in stiffness_scales(settings) {
        let (mut n, mut latest) = (0, 0.0f64);
        let mut kinds = BTreeSet::new();
        // Per controller: (failed standing, runs).
        let mut by_controller: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
        for k in (0..settings.len()).filter(|&k| settings[k].stiffness_scale == sc) {
            for (e, o) in cfg.experiments.iter().zip(per_setting[k].iter()) {
                let c = by_controller
                    .entry(controller_name(e.controller))
                    .or_default();
                c.1 += 1;
                if let (true, Some(f), Some(t)) =
                    (fails_before_motion(e, o), &o.failure, o.failure_time)
                {
                    n += 1;
                    c.0 += 1;
                    latest = latest.max(t);
                    kinds.insert(failure_kind(f));
                }
            }
        }
        if n == 0 {
            continue;
        }
        let total: usize = by_controller.values().map(|c| c.1).sum();
        let split: Vec<String> = by_controller
            .iter()
            .map(|(name, (f, t))| format!("{name} {f} of {t}"))
            .collect();
        out.push(format!(
            "at stiffness x{sc}, {n} of {total} runs ({}), all by {:.0} ms ({})",
            split.join(", "),
            latest * 1e3,
            kinds.into_iter().collect::<Vec<_>>().join(", ")
        ));
    }
    out
}

/// One run of the sweep as the tally reads it: whether it succeeded at the study's lift height
/// and its lift threshold (Unknown when it was not judged to its horizon).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Run {
    pub success: bool,
    pub threshold: LiftThreshold,
}

/// What one setting reproduces.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Tally {
    /// Paper outcomes that hold at the study's lift height, by index into the paper list.
    pub paper_holding: Vec<usize>,
    /// Comparisons that hold at the study's lift height, by index.
    pub comparisons_holding: Vec<usize>,
    /// The most paper outcomes that hold at one lift height, and the heights where they do
    /// (None: some threshold unknown).
    pub over_lift: Option<(usize, Vec<LiftRange>)>,
}

/// `paper`: (run index, the paper's outcome) of each paper experiment; `comparisons`: per
/// comparison, (run index, wanted outcome) pairs; `runs`: one setting's runs, in the study's
/// experiment order.
pub(super) fn tally(
    paper: &[(usize, bool)],
    comparisons: &[Vec<(usize, bool)>],
    runs: &[Run],
) -> Tally {
    let paper_holding = paper
        .iter()
        .enumerate()
        .filter(|(_, (i, want))| runs[*i].success == *want)
        .map(|(k, _)| k)
        .collect();
    let comparisons_holding = comparisons
        .iter()
        .enumerate()
        .filter(|(_, c)| c.iter().all(|(i, want)| runs[*i].success == *want))
        .map(|(k, _)| k)
        .collect();
    let ranges: Option<Vec<LiftRange>> = paper
        .iter()
        .map(|(i, want)| runs[*i].threshold.range(*want))
        .collect();
    Tally {
        paper_holding,
        comparisons_holding,
        over_lift: ranges.map(|r| best(&r)),
    }
}

/// The distinct values of one parameter over the grid, in its order.
fn distinct(settings: &[Setting], f: fn(&Setting) -> f64) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for s in settings {
        if !out.contains(&f(s)) {
            out.push(f(s));
        }
    }
    out
}

/// A subset of the grid (`at`, indices into `settings`) as prose: per sole scale (when the
/// grid has several), by stiffness scale, as in [`stiffness_text`].
fn subset_text(settings: &[Setting], at: &[usize]) -> String {
    let soles = distinct(settings, |s| s.sole_scale);
    if soles.len() == 1 {
        return stiffness_text(settings, at, &(0..settings.len()).collect::<Vec<_>>());
    }
    let (mut parts, mut none) = (Vec::new(), Vec::new());
    for &sole in &soles {
        let of_sole: Vec<usize> = (0..settings.len())
            .filter(|&k| settings[k].sole_scale == sole)
            .collect();
        let held = of_sole.iter().filter(|k| at.contains(k)).count();
        if held == 0 {
            none.push(format!("x{sole}"));
        } else if held == of_sole.len() {
            parts.push(format!("sole x{sole}: every setting"));
        } else {
            parts.push(format!(
                "sole x{sole}: {}",
                stiffness_text(settings, at, &of_sole)
            ));
        }
    }
    let mut text = parts.join("; ");
    if !none.is_empty() && !parts.is_empty() {
        text.push_str(&format!(" (none with sole {})", none.join(", ")));
    }
    text
}

/// The part of `at` among the settings `within`, as prose by stiffness scale: the scales where
/// it is every damping and friction, those where it is some (listed when few), and those
/// where it is none.
fn stiffness_text(settings: &[Setting], at: &[usize], within: &[usize]) -> String {
    const LISTED: usize = 4;
    let scales = stiffness_scales(settings);
    let varies = |f: fn(&Setting) -> f64| settings.iter().any(|s| f(s) != f(&settings[0]));
    let (vary_d, vary_f) = (varies(|s| s.damping_scale), varies(|s| s.friction));
    let pair = |s: &Setting| match (vary_d, vary_f) {
        (true, true) => format!("damping x{} and friction {}", s.damping_scale, s.friction),
        (true, false) => format!("damping x{}", s.damping_scale),
        _ => format!("friction {}", s.friction),
    };
    let every = match (vary_d, vary_f) {
        (true, true) => " with every damping and friction",
        (true, false) => " with every damping",
        (false, true) => " with every friction",
        (false, false) => "",
    };
    let (mut all, mut some, mut none) = (Vec::new(), Vec::new(), Vec::new());
    for &sc in &scales {
        let of_scale: Vec<usize> = within
            .iter()
            .copied()
            .filter(|&k| settings[k].stiffness_scale == sc)
            .collect();
        let held: Vec<usize> = of_scale
            .iter()
            .copied()
            .filter(|k| at.contains(k))
            .collect();
        if held.is_empty() {
            none.push(format!("x{sc}"));
        } else if held.len() == of_scale.len() {
            all.push(format!("x{sc}"));
        } else if let Some(items) = some_pairs(settings, &of_scale, &held, vary_f, &pair)
            .filter(|items| items.len() <= LISTED)
        {
            some.push(format!("x{sc} with {}", items.join(" or ")));
        } else {
            some.push(format!("x{sc} at {} of its {}", held.len(), of_scale.len()));
        }
    }
    let mut parts = Vec::new();
    if !all.is_empty() {
        parts.push(format!("stiffness {}{every}", all.join(", ")));
    }
    if !some.is_empty() {
        parts.push(format!("stiffness {}", some.join("; ")));
    }
    let mut text = parts.join("; ");
    if !none.is_empty() && !parts.is_empty() {
        text.push_str(&format!(" (none at stiffness {})", none.join(", ")));
    }
    text
}

/// The `held` settings among `of_scale` (one stiffness) as prose items: a damping scale at
/// which every friction holds as one item, the rest pair by pair (`pair`). None: nothing held.
fn some_pairs(
    settings: &[Setting],
    of_scale: &[usize],
    held: &[usize],
    vary_f: bool,
    pair: &dyn Fn(&Setting) -> String,
) -> Option<Vec<String>> {
    let mut items = Vec::new();
    for d in distinct(settings, |s| s.damping_scale) {
        let all: Vec<usize> = of_scale
            .iter()
            .copied()
            .filter(|&k| settings[k].damping_scale == d)
            .collect();
        let got: Vec<usize> = all.iter().copied().filter(|k| held.contains(k)).collect();
        if got.is_empty() {
            continue;
        }
        if vary_f && got.len() == all.len() && all.len() > 1 {
            items.push(format!("damping x{d} (every friction)"));
        } else {
            items.extend(got.iter().map(|&k| pair(&settings[k])));
        }
    }
    (!items.is_empty()).then_some(items)
}

/// The grid's extent, for prose.
fn grid_text(sweep: &ContactSweep, settings: &[Setting]) -> String {
    let span = |v: &[f64]| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if lo == hi {
            format!("{lo}")
        } else {
            format!("{lo}-{hi}")
        }
    };
    let friction: Vec<f64> = settings.iter().map(|s| s.friction).collect();
    format!(
        "{} contact settings: sole x{}, stiffness x{}, damping x{} (on top of the stiffness's \
         square root), friction {}",
        settings.len(),
        span(&sweep.sole_scales),
        span(&sweep.stiffness_scales),
        span(&sweep.damping_scales),
        span(&friction)
    )
}

/// Runs the sweep and writes `contact_sweep.csv`, `contact_sweep_settings.csv`,
/// `contact_sweep.svg`, the claim `tmsr_sim_contact_sweep` and a line in each experiment's and
/// comparison's Why.
pub(super) fn contact_sweep(
    ctx: &mut StudyContext,
    cfg: &Config,
    sweep: &ContactSweep,
    (plant, models): (&Plant, &super::Models),
    points: &[Point],
) -> Result<()> {
    let base = lift::judged(cfg, false);
    let friction0 = base.sim.contact.friction;
    let settings = sweep.settings(friction0);
    let runs: Vec<RunSettings> = settings
        .iter()
        .map(|s| {
            let mut run = base.clone();
            run.sim.contact = s.apply(&base.sim.contact);
            run
        })
        .collect();
    let results = run_experiments(ctx, "contact_sweep", &at_runs(&runs, points), plant, models)?;
    let ne = cfg.experiments.len();
    let per_setting: Vec<&[Outcome]> = results.chunks(ne).collect();

    // The paper experiments (each outcome at the paper's order where the file runs both) and
    // the comparisons, as run indices.
    let paper: Vec<(usize, bool)> = cfg
        .experiments
        .iter()
        .enumerate()
        .filter(|(_, e)| experiment_claim_kind(cfg, e) == ClaimKind::Paper)
        .filter_map(|(i, e)| e.paper_success.map(|p| (i, p)))
        .collect();
    let comparisons = cfg
        .comparisons
        .iter()
        .map(|c| comparison_wants(cfg, c))
        .collect::<Result<Vec<_>>>()?;
    let as_runs = |os: &[Outcome]| -> Vec<Run> {
        os.iter()
            .map(|o| Run {
                success: o.success,
                threshold: lift::threshold(cfg, o),
            })
            .collect()
    };
    let tallies: Vec<Tally> = per_setting
        .iter()
        .map(|os| tally(&paper, &comparisons, &as_runs(os)))
        .collect();

    write_runs(ctx, cfg, &settings, &runs, &per_setting)?;
    write_settings(
        ctx,
        &settings,
        &runs,
        &tallies,
        paper.len(),
        comparisons.len(),
    )?;
    let checked = match &sweep.integrator_check {
        Some(reference) => Some(contact_check::run(
            ctx,
            cfg,
            reference,
            &settings,
            &runs,
            &per_setting,
            points,
            (plant, models),
            friction0,
        )?),
        None => None,
    };
    write_figure(
        ctx,
        cfg,
        &settings,
        (&tallies, &per_setting),
        paper.len(),
        checked.as_ref().map(|c| &c.pairs[..]),
    )?;

    let grid = grid_text(sweep, &settings);
    let n_set = settings.len();
    // Each experiment's and comparison's Why: on how many settings it holds.
    for (i, e) in cfg.experiments.iter().enumerate() {
        let Some(want) = e.paper_success else {
            continue;
        };
        let at: Vec<usize> = (0..n_set)
            .filter(|&k| per_setting[k][i].success == want)
            .collect();
        ctx.explain(
            &format!("tmsr_sim_{}", e.name),
            &holds_text("the paper's outcome", &settings, &at, &grid),
        );
    }
    for (c, wanted) in cfg.comparisons.iter().zip(&comparisons) {
        let at: Vec<usize> = (0..n_set)
            .filter(|&k| wanted.iter().all(|(i, w)| per_setting[k][*i].success == *w))
            .collect();
        ctx.explain(&c.id, &holds_text("it", &settings, &at, &grid));
    }
    if paper.is_empty() {
        return Ok(());
    }
    let n = paper.len();
    let all: Vec<usize> = (0..n_set).collect();
    let (top, at_top) = most_holding(&tallies, &all).unwrap_or_default();
    let study = settings.iter().position(|s| s.is_study(friction0));
    let here = match study {
        Some(k) => format!(
            "; {} of {n} at the study's own contact",
            tallies[k].paper_holding.len()
        ),
        None => String::new(),
    };
    let h0 = cfg.run.rules.lift_height;
    let mut claim = Claim::new(
        "tmsr_sim_contact_sweep",
        "TMSR",
        &format!(
            "one contact setting reproduces every experiment outcome the paper reports (the \
             compliant contact's stiffness, damping and friction and the sole's size, which \
             the paper does not give, swept over {n_set} settings; at the study's lift_height \
             of {:.1} mm; each outcome at the paper's order where the file runs both)",
            h0 * 1e3
        ),
        format!("all {n}"),
        format!(
            "at most {top} of {n}, at {}{here}",
            where_text(&settings, &at_top, n_set, "every setting")
        ),
        Verdict::from_bool(top == n),
    )
    .kind(ClaimKind::Derived)
    .table("contact_sweep_settings.csv")
    .figure("contact_sweep.svg");
    claim.explain(&format!("The grid: {grid}."));
    for (what, same) in [
        (
            "the damping scale",
            insensitive(&settings, &per_setting, |a, b| {
                a.sole_scale == b.sole_scale
                    && a.stiffness_scale == b.stiffness_scale
                    && a.friction == b.friction
            }),
        ),
        (
            "the friction coefficient",
            insensitive(&settings, &per_setting, |a, b| {
                a.sole_scale == b.sole_scale
                    && a.stiffness_scale == b.stiffness_scale
                    && a.damping_scale == b.damping_scale
            }),
        ),
    ] {
        if let Some(true) = same {
            claim.explain(&format!(
                "No run's outcome changes with {what} alone, at any point of the grid."
            ));
        }
    }
    // The paper experiments no setting reproduces.
    let never: Vec<&str> = paper
        .iter()
        .enumerate()
        .filter(|(k, _)| tallies.iter().all(|t| !t.paper_holding.contains(k)))
        .map(|(_, (i, _))| cfg.experiments[*i].name.as_str())
        .collect();
    if !never.is_empty() {
        claim.explain(&format!(
            "No setting reproduces the paper's outcome of {}.",
            never.join(", ")
        ));
    }
    let standing = standing_failures(cfg, &settings, &per_setting);
    if !standing.is_empty() {
        let reference = match &checked {
            Some(c) if c.standing.0 > 0 => format!(
                " Under the reference step ({}), {} of the {} such runs it reran fail before \
                 their motion too (tmsr_sim_contact_sweep_integrator).",
                c.reference, c.standing.1, c.standing.0
            ),
            _ => String::new(),
        };
        claim.explain(&format!(
            "Some runs fail before their motion starts, standing on the contact under their \
             controller alone: {}. These are failures to stand, not to recover from the push, \
             swing or rock (fails_before_motion in contact_sweep.csv).{reference}",
            standing.join("; ")
        ));
    }
    if let Some(c) = checked
        .as_ref()
        .filter(|c| c.pairs.iter().any(|p| p.differ > 0))
    {
        let trusted: Vec<usize> = (0..n_set).filter(|&k| c.trusted(&settings[k])).collect();
        let over = match most_holding(&tallies, &trusted) {
            Some((b, at)) => format!(
                "On the {} settings whose sole and stiffness pass the check, at most {b} of {n} \
                 hold together, at {}.",
                trusted.len(),
                where_text(&settings, &at, trusted.len(), "every one of them")
            ),
            None => "No setting's sole and stiffness pass the check.".to_string(),
        };
        let text = contact_check::disagreement_text(&c.pairs, c.finer.as_deref());
        let whose = match &c.finer {
            None => "there an outcome is the integrator's, not the contact's".to_string(),
            Some(f) => format!(
                "where {f} sides with the reference, an outcome is the integrator's, not the \
                 contact's, and where it sides with the study's step, the reference's"
            ),
        };
        claim.explain(&format!(
            "The study's step and the reference ({}) end runs differently at {text}: {whose} \
             (contact_sweep_integrator_check.csv). {over}",
            c.reference
        ));
    }
    // With every run judged to its horizon, the best a setting and a lift height do together.
    let over: Option<Vec<(usize, &[LiftRange])>> = tallies
        .iter()
        .map(|t| t.over_lift.as_ref().map(|(m, r)| (*m, r.as_slice())))
        .collect();
    if let Some(over) = over {
        let most = over.iter().map(|o| o.0).max().unwrap_or(0);
        let at_most: Vec<usize> = (0..n_set).filter(|&k| over[k].0 == most).collect();
        // The lowest lift height from which the most hold, and at which setting.
        let lowest = at_most
            .iter()
            .flat_map(|&k| over[k].1.iter().map(move |r| (r.from, k)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let from = match lowest {
            Some((h, k)) => format!(
                "; the lowest lift height they hold at is {:.1} mm ({})",
                h * 1e3,
                settings[k].describe()
            ),
            None => String::new(),
        };
        claim.explain(&format!(
            "With the lift height free as well (every run judged to its horizon), at most \
             {most} of {n} hold together, at {}{from} (contact_sweep_settings.csv).",
            if at_most.len() == n_set {
                "every setting".to_string()
            } else {
                subset_text(&settings, &at_most)
            }
        ));
    }
    ctx.claim(claim);
    ctx.summary(
        "contact_sweep",
        serde_json::json!({
            "settings": n_set,
            "paper_outcomes": n,
            "most_paper_outcomes_holding": top,
            "study_setting_paper_outcomes_holding": study.map(|k| tallies[k].paper_holding.len()),
        }),
    );
    Ok(())
}

/// Whether every run's outcome is the same at any two settings that `same` pairs (None: the
/// grid pairs none, so there is nothing to tell).
fn insensitive(
    settings: &[Setting],
    per_setting: &[&[Outcome]],
    same: impl Fn(&Setting, &Setting) -> bool,
) -> Option<bool> {
    let mut paired = false;
    for a in 0..settings.len() {
        for b in a + 1..settings.len() {
            if same(&settings[a], &settings[b]) {
                paired = true;
                let equal = per_setting[a]
                    .iter()
                    .zip(per_setting[b])
                    .all(|(x, y)| x.success == y.success);
                if !equal {
                    return Some(false);
                }
            }
        }
    }
    paired.then_some(true)
}

/// "<what> holds at k of N contact settings: <where>".
fn holds_text(what: &str, settings: &[Setting], at: &[usize], grid: &str) -> String {
    let n = settings.len();
    let detail = if at.is_empty() || at.len() == n {
        String::new()
    } else {
        format!(": {}", subset_text(settings, at))
    };
    format!(
        "Over the contact model's parameters, {what} holds at {} of {n}{detail} ({grid}; the \
         paper gives none).",
        at.len()
    )
}

/// The columns that name a setting, first in both tables.
pub(super) const SETTING_COLUMNS: [&str; 6] = [
    "sole_scale",
    "stiffness_scale",
    "damping_scale",
    "friction",
    "normal_stiffness_N_per_m",
    "normal_damping_N_s_per_m",
];

/// A setting's [`SETTING_COLUMNS`]; `c` is the contact it gives.
pub(super) fn setting_cells(s: &Setting, c: &ContactSettings) -> Vec<Cell> {
    vec![
        Cell::from(s.sole_scale),
        Cell::from(s.stiffness_scale),
        Cell::from(s.damping_scale),
        Cell::from(s.friction),
        Cell::from(c.normal_stiffness),
        Cell::from(c.normal_damping),
    ]
}

/// `contact_sweep.csv`: one row per setting and experiment.
fn write_runs(
    ctx: &mut StudyContext,
    cfg: &Config,
    settings: &[Setting],
    runs: &[RunSettings],
    per_setting: &[&[Outcome]],
) -> Result<()> {
    let mut rows = Vec::new();
    for ((s, run), os) in settings.iter().zip(runs).zip(per_setting) {
        let c = &run.sim.contact;
        for (e, o) in cfg.experiments.iter().zip(os.iter()) {
            let mut row = setting_cells(s, c);
            row.extend([
                Cell::from(e.name.as_str()),
                Cell::from(match experiment_claim_kind(cfg, e) {
                    ClaimKind::Paper => "paper",
                    _ => "derived",
                }),
                Cell::from(e.paper_success.map_or("", outcome_word)),
                Cell::from(outcome_word(o.success)),
                Cell::from(super::failure_text(o.failure.as_ref())),
                o.failure_time.map_or(Cell::from(""), Cell::from),
                Cell::from(o.peak_foot_force),
                Cell::from(lift::threshold_text(lift::threshold(cfg, o))),
                e.paper_success
                    .map_or(Cell::from(""), |p| Cell::from(p == o.success)),
                Cell::from(fails_before_motion(e, o)),
            ]);
            rows.push(row);
        }
    }
    ctx.write_csv(
        "contact_sweep.csv",
        &[
            SETTING_COLUMNS.as_slice(),
            &[
                "experiment",
                "claim_kind",
                "paper_outcome",
                "outcome",
                "failure",
                "failure_time_s",
                "peak_foot_force_N",
                "succeeds_from_lift_height_m",
                "paper_outcome_holds",
                "fails_before_motion",
            ],
        ]
        .concat(),
        &rows,
    )
}

/// `contact_sweep_settings.csv`: one row per setting.
fn write_settings(
    ctx: &mut StudyContext,
    settings: &[Setting],
    runs: &[RunSettings],
    tallies: &[Tally],
    n_paper: usize,
    n_comparisons: usize,
) -> Result<()> {
    let rows: Vec<Vec<Cell>> = settings
        .iter()
        .zip(runs)
        .zip(tallies)
        .map(|((s, run), t)| {
            let c = &run.sim.contact;
            let (most, at) = match &t.over_lift {
                Some((m, r)) => (
                    Cell::from(*m),
                    Cell::from(
                        r.iter()
                            .map(LiftRange::describe)
                            .collect::<Vec<_>>()
                            .join(" or "),
                    ),
                ),
                None => (Cell::from(""), Cell::from("")),
            };
            let mut row = setting_cells(s, c);
            row.extend([
                Cell::from(t.paper_holding.len()),
                Cell::from(n_paper),
                Cell::from(t.comparisons_holding.len()),
                Cell::from(n_comparisons),
                most,
                at,
            ]);
            row
        })
        .collect();
    ctx.write_csv(
        "contact_sweep_settings.csv",
        &[
            SETTING_COLUMNS.as_slice(),
            &[
                "paper_outcomes_holding",
                "paper_outcomes",
                "comparisons_holding",
                "comparisons",
                "most_paper_outcomes_over_lift_heights",
                "at_lift_heights",
            ],
        ]
        .concat(),
        &rows,
    )
}

/// The stiffness scales of the grid, in its order.
fn stiffness_scales(settings: &[Setting]) -> Vec<f64> {
    distinct(settings, |s| s.stiffness_scale)
}

/// The points of a sole's curve (stiffness scale, count) at whose stiffness the integrator
/// check found the reference ending some run on that sole otherwise than the study's step (and
/// the finer step, where the check has one, siding with the reference).
fn disagreeing(curve: &[(f64, f64)], pairs: &[contact_check::Pair], sole: f64) -> Vec<(f64, f64)> {
    curve
        .iter()
        .filter(|(sc, _)| {
            pairs.iter().any(|p| {
                p.sole_scale == sole && p.stiffness_scale == *sc && p.differ > p.reference_wrong
            })
        })
        .copied()
        .collect()
}

/// `contact_sweep.svg`, against the stiffness scale, one column per sole scale: how many paper
/// outcomes hold (the fewest and the most over the damping and friction settings at each
/// stiffness; with the lift height free too), and below, for each experiment whose outcome
/// moves somewhere on that sole's grid, the share of the damping and friction settings at which
/// the paper's outcome holds. With the integrator check, a ring marks each sole and stiffness
/// where the reference step ends some checked run differently.
fn write_figure(
    ctx: &mut StudyContext,
    cfg: &Config,
    settings: &[Setting],
    (tallies, per_setting): (&[Tally], &[&[Outcome]]),
    n_paper: usize,
    checked: Option<&[contact_check::Pair]>,
) -> Result<()> {
    let scales = stiffness_scales(settings);
    let soles = distinct(settings, |s| s.sole_scale);
    let (lo, hi) = scales
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &s| (l.min(s), h.max(s)));
    let h0 = cfg.run.rules.lift_height;
    let x_label = "contact stiffness scale (dampers by its square root)";
    let mut counts = Vec::new();
    let mut shares = Vec::new();
    for &sole in &soles {
        let of = |sc: f64| -> Vec<usize> {
            (0..settings.len())
                .filter(|&k| settings[k].sole_scale == sole && settings[k].stiffness_scale == sc)
                .collect()
        };
        let per_scale = |f: &dyn Fn(&[usize]) -> Option<f64>| -> Vec<(f64, f64)> {
            scales
                .iter()
                .filter_map(|&sc| f(&of(sc)).map(|y| (sc, y)))
                .collect()
        };
        let count = |k: usize| tallies[k].paper_holding.len() as f64;
        let fewest = per_scale(&|ks| ks.iter().map(|&k| count(k)).reduce(f64::min));
        let most = per_scale(&|ks| ks.iter().map(|&k| count(k)).reduce(f64::max));
        let rings = checked.map_or(Vec::new(), |pairs| disagreeing(&most, pairs, sole));
        let free = per_scale(&|ks| {
            ks.iter()
                .map(|&k| tallies[k].over_lift.as_ref().map(|o| o.0 as f64))
                .collect::<Option<Vec<f64>>>()?
                .into_iter()
                .reduce(f64::max)
        });
        let title = if soles.len() > 1 {
            format!(
                "Sole x{sole}{}: paper outcomes that hold",
                if sole == 1.0 { " (the study's)" } else { "" }
            )
        } else {
            "Paper outcomes that hold".to_string()
        };
        let mut panel = Panel::new(title, x_label, "paper outcomes that hold")
            .x_scale(Scale::Log10)
            .x_range(lo / 1.5, hi * 1.5)
            .y_range(0.0, n_paper as f64 + 0.5)
            .integer_y()
            .vline(1.0, "study's contact")
            .paper_hline(n_paper as f64, format!("all {n_paper}"))
            .legend_at(Corner::Auto)
            .series(
                Series::line_points(format!("most, at lift_height {:.1} mm", h0 * 1e3), most)
                    .color(0)
                    .marker(MARKERS[0]),
            )
            .series(
                Series::line_points(format!("fewest, at lift_height {:.1} mm", h0 * 1e3), fewest)
                    .color(1)
                    .marker(MARKERS[1]),
            );
        if !free.is_empty() {
            panel = panel.series(
                Series::dashed("most, at any lift_height", free)
                    .color(2)
                    .marker(MARKERS[2]),
            );
        }
        if !rings.is_empty() {
            panel = panel.series(
                Series::points("integrator check: the reference ends runs otherwise", rings)
                    .color(3)
                    .marker(Marker::Ring),
            );
        }
        counts.push(panel);
        let mut panel = Panel::new(
            if soles.len() > 1 {
                format!("Sole x{sole}: experiments whose outcome moves")
            } else {
                "Experiments whose outcome moves".to_string()
            },
            x_label,
            "share of settings where the paper's outcome holds",
        )
        .x_scale(Scale::Log10)
        .x_range(lo / 1.5, hi * 1.5)
        .y_range(-0.05, 1.05)
        .vline(1.0, "study's contact")
        .legend_at(Corner::Outside);
        let mut moving = 0;
        // Each experiment keeps its colour and shape in every column.
        for (ordinal, (i, e)) in cfg
            .experiments
            .iter()
            .enumerate()
            .filter(|(_, e)| e.paper_success.is_some())
            .enumerate()
        {
            let Some(want) = e.paper_success else {
                continue;
            };
            let holds = |k: usize| per_setting[k][i].success == want;
            let of_sole: Vec<usize> = (0..settings.len())
                .filter(|&k| settings[k].sole_scale == sole)
                .collect();
            if of_sole.iter().all(|&k| holds(k)) || !of_sole.iter().any(|&k| holds(k)) {
                continue;
            }
            let pts = per_scale(&|ks| {
                Some(ks.iter().filter(|&&k| holds(k)).count() as f64 / ks.len() as f64)
            });
            panel = panel.series(
                Series::line_points(e.name.clone(), pts)
                    .color(ordinal)
                    .marker(MARKERS[ordinal % MARKERS.len()]),
            );
            moving += 1;
        }
        shares.push((panel, moving > 0));
    }
    ctx.caption(
        "contact_sweep.svg",
        "Top: how many of the experiment outcomes the paper reports hold when the compliant \
         contact's springs are scaled (x axis; the dampers follow by the square root, keeping \
         the damping ratio), at the fewest and the most of the damping and friction settings \
         swept at each stiffness (where the two coincide, damping and friction change no \
         count), and with the failure rules' lift_height free as well (dashed); one column per \
         sole size when several are swept. Below: each experiment whose outcome changes \
         somewhere on that sole's grid, as the share of the damping and friction settings at \
         each stiffness at which the paper's outcome holds. The paper gives none of these \
         parameters; the vertical line is the study's contact. Rings (with the sweep's \
         integrator_check): the soles and stiffnesses at which the reference step ends some \
         of the checked runs (at the check's damping and friction, by default x1 and the \
         study's) otherwise than the study's \
         step, and the finer step (confirm_dt, where set) ends them as the reference does, so \
         that there a count is the integrator's as much as the contact's \
         (contact_sweep_integrator_check.csv).",
    );
    let cols = soles.len();
    let with_shares = shares.iter().any(|s| s.1);
    let mut panels = counts;
    if with_shares {
        panels.extend(shares.into_iter().map(|s| s.0));
    }
    // The shares' legends sit outside their panels: room for the names.
    let (width, rows) = if with_shares {
        (760 * cols as u32, 2)
    } else {
        (560 * cols as u32, 1)
    };
    ctx.write_figure(
        "contact_sweep.svg",
        &Figure::grid(
            "Paper outcomes against the contact model's parameters",
            cols,
            panels,
        )
        .size(width, 440 * rows + 40),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(success: bool, threshold: LiftThreshold) -> Run {
        Run { success, threshold }
    }

    #[test]
    fn the_grid_scales_springs_and_dampers_and_keeps_the_damping_ratio() {
        let sweep = ContactSweep {
            enabled: true,
            stiffness_scales: vec![0.25, 4.0],
            damping_scales: vec![1.0, 2.0],
            friction: vec![],
            sole_scales: vec![1.0],
            integrator_check: None,
        };
        let grid = sweep.settings(0.8);
        assert_eq!(grid.len(), 4);
        assert!(grid.iter().all(|s| s.friction == 0.8));
        let base = ContactSettings::default();
        let c = grid[3].apply(&base);
        assert_eq!(c.normal_stiffness, 4.0 * base.normal_stiffness);
        assert_eq!(c.tangential_stiffness, 4.0 * base.tangential_stiffness);
        assert_eq!(c.normal_damping, 2.0 * 2.0 * base.normal_damping);
        // zeta = c / (2 sqrt(k m)): unchanged at damping scale 1.
        let c1 = grid[2].apply(&base);
        let zeta = |k: f64, d: f64| d / k.sqrt();
        let z0 = zeta(base.normal_stiffness, base.normal_damping);
        assert!((zeta(c1.normal_stiffness, c1.normal_damping) - z0).abs() < 1e-12 * z0);
        assert_eq!(
            (c.sole_front, c.points_along),
            (base.sole_front, base.points_along)
        );
        // The study's own point is recognised, and an explicit friction list replaces it.
        let own = ContactSweep {
            friction: vec![0.5, 0.8],
            stiffness_scales: vec![1.0],
            ..sweep
        };
        let grid = own.settings(0.8);
        assert_eq!(grid.len(), 4);
        assert_eq!(
            grid.iter().filter(|s| s.is_study(0.8)).count(),
            1,
            "{grid:?}"
        );
        assert_eq!(grid[1].apply(&base), base);
    }

    #[test]
    fn the_tally_counts_paper_outcomes_and_comparisons() {
        use LiftThreshold::{From, Never, Unknown};
        // Three paper experiments: 0 succeeds, 1 fails, 2 succeeds; one comparison wants
        // 0 to succeed and 1 to fail.
        let paper = [(0, true), (1, false), (2, true)];
        let comparisons = vec![vec![(0, true), (1, false)]];
        let runs = [
            run(true, From(0.004)),
            run(true, From(0.003)),
            run(false, From(0.008)),
        ];
        let t = tally(&paper, &comparisons, &runs);
        assert_eq!(t.paper_holding, vec![0]);
        assert!(t.comparisons_holding.is_empty());
        // Over heights the three hold from 4 mm, below 3 mm and from 8 mm: at most two
        // together (0 and 2), from 8 mm.
        let (most, at) = t.over_lift.unwrap();
        assert_eq!(most, 2);
        assert_eq!(at, vec![LiftRange::new(0.008, f64::INFINITY)]);
        // An outcome that fails at every height, and an unknown threshold.
        let runs = [run(true, From(0.0)), run(false, Never), run(true, Unknown)];
        let t = tally(&paper, &comparisons, &runs);
        assert_eq!(t.paper_holding, vec![0, 1, 2]);
        assert_eq!(t.comparisons_holding, vec![0]);
        assert!(t.over_lift.is_none());
    }

    #[test]
    fn whys_describe_a_subset_by_stiffness() {
        let sweep = ContactSweep {
            enabled: true,
            stiffness_scales: vec![0.1, 1.0, 10.0],
            damping_scales: vec![1.0],
            friction: vec![0.5, 0.8, 1.2],
            sole_scales: vec![1.0],
            integrator_check: None,
        };
        let s = sweep.settings(0.8);
        let grid = grid_text(&sweep, &s);
        assert!(
            grid.starts_with("9 contact settings: sole x1, stiffness x0.1-10, damping x1 "),
            "{grid}"
        );
        // Indices 0-2 are stiffness x0.1, 3-5 x1, 6-8 x10 (friction fastest).
        let text = holds_text("it", &s, &[3, 4, 5, 6, 7, 8], &grid);
        assert!(
            text.contains(
                "it holds at 6 of 9: stiffness x1, x10 with every friction (none at stiffness \
                 x0.1) ("
            ),
            "{text}"
        );
        let text = holds_text("it", &s, &[0, 4, 5], &grid);
        assert!(
            text.contains(
                "holds at 3 of 9: stiffness x0.1 with friction 0.5; x1 with friction 0.8 or \
                 friction 1.2 (none at stiffness x10) ("
            ),
            "{text}"
        );
        let all: Vec<usize> = (0..9).collect();
        assert!(holds_text("it", &s, &all, &grid).contains("holds at 9 of 9 ("));
        assert!(holds_text("it", &s, &[], &grid).contains("holds at 0 of 9 ("));
        // One setting per stiffness: no "with every ...".
        let one = ContactSweep {
            friction: vec![],
            ..sweep
        };
        let s = one.settings(0.8);
        assert_eq!(
            subset_text(&s, &[1, 2]),
            "stiffness x1, x10 (none at stiffness x0.1)"
        );
    }

    #[test]
    fn the_sole_scales_about_its_frame_and_groups_the_prose() {
        let sweep = ContactSweep {
            enabled: true,
            stiffness_scales: vec![0.3, 1.0],
            damping_scales: vec![1.0],
            friction: vec![],
            sole_scales: vec![1.0, 1.5],
            integrator_check: None,
        };
        let grid = sweep.settings(0.8);
        assert_eq!(grid.len(), 4);
        let base = ContactSettings::default();
        let c = grid[2].apply(&base);
        assert_eq!(grid[2].sole_scale, 1.5);
        assert_eq!(c.sole_front, 1.5 * base.sole_front);
        assert_eq!(c.sole_back, 1.5 * base.sole_back);
        assert_eq!(c.sole_half_width, 1.5 * base.sole_half_width);
        assert_eq!(c.normal_stiffness, 0.3 * base.normal_stiffness);
        assert_eq!(
            grid.iter().filter(|s| s.is_study(0.8)).count(),
            1,
            "only sole x1 at stiffness x1"
        );
        // Settings: 0 (sole 1, x0.3), 1 (sole 1, x1), 2 (sole 1.5, x0.3), 3 (sole 1.5, x1).
        assert_eq!(
            subset_text(&grid, &[1, 2, 3]),
            "sole x1: stiffness x1 (none at stiffness x0.3); sole x1.5: every setting"
        );
        assert_eq!(
            subset_text(&grid, &[2]),
            "sole x1.5: stiffness x0.3 (none at stiffness x1) (none with sole x1)"
        );
        // A damping scale at which every friction holds is one item.
        let pairs = ContactSweep {
            enabled: true,
            stiffness_scales: vec![1.0],
            damping_scales: vec![1.0, 2.0],
            friction: vec![0.5, 0.8],
            sole_scales: vec![1.0],
            integrator_check: None,
        };
        let grid = pairs.settings(0.8);
        assert_eq!(
            subset_text(&grid, &[2, 3]),
            "stiffness x1 with damping x2 (every friction)"
        );
        assert_eq!(
            subset_text(&grid, &[0, 2, 3]),
            "stiffness x1 with damping x1 and friction 0.5 or damping x2 (every friction)"
        );
    }

    #[test]
    fn rings_mark_the_stiffnesses_where_the_steps_disagree_on_that_sole() {
        let pair = |sole_scale: f64, stiffness_scale: f64, differ: usize, reference_wrong| {
            contact_check::Pair {
                sole_scale,
                stiffness_scale,
                runs: 15,
                differ,
                only_ours_fail: 0,
                reference_wrong,
                unconverged: 0,
            }
        };
        let pairs = [
            pair(1.0, 0.1, 2, 1),
            pair(1.0, 1.0, 0, 0),
            pair(1.5, 1.0, 1, 0),
            pair(1.0, 10.0, 5, 4),
            // Every disagreement the finer step settles for the study's step: no ring.
            pair(1.5, 10.0, 3, 3),
        ];
        let curve = [(0.1, 7.0), (1.0, 8.0), (10.0, 9.0)];
        assert_eq!(
            disagreeing(&curve, &pairs, 1.0),
            vec![(0.1, 7.0), (10.0, 9.0)]
        );
        assert_eq!(
            disagreeing(&curve, &pairs, 1.5),
            vec![(1.0, 8.0)],
            "none at x10"
        );
        assert!(disagreeing(&curve, &pairs, 0.75).is_empty());
    }

    #[test]
    fn a_grid_of_more_runs_than_the_cap_is_refused() {
        let grid = |n: usize| ContactSweep {
            enabled: true,
            stiffness_scales: vec![1.0; n],
            damping_scales: vec![1.0; 10],
            friction: vec![],
            sole_scales: vec![1.0; 10],
            integrator_check: None,
        };
        // 100 n settings of 15 experiments.
        assert!(grid(66).check(15).is_ok());
        let err = grid(67).check(15).unwrap_err().to_string();
        assert!(
            err.contains("[contact_sweep]: 6700 settings x 15 experiments")
                && err.contains("stiffness_scales"),
            "{err}"
        );
    }
}
