//! `[lift_sweep]`: the experiment, comparison and success-map claims and the push scan as
//! functions of the failure rules' `lift_height`, the one number of the rules that neither paper
//! gives (the default 5 mm is a convention). Every run is judged to its horizon, so its outcome
//! at every height is known exactly (`humanoid::lift_sweep`), and each claim holds on one
//! interval of heights.

use super::{
    Config, StudyContext, comparison_wants, controller_name, experiment_claim_kind, paper_push,
    push_list,
};
use crate::humanoid::closed_loop::{ControllerKind, LiftRule, LiftThreshold, Outcome, RunSettings};
use crate::humanoid::lift_sweep::{LiftRange, best, coverage, outcomes_over_heights};
use crate::report::plot::{Corner, Figure, Panel, Scale, Series};
use crate::report::{Cell, Claim, ClaimKind, Verdict};
use crate::search::interval_breaks;
use anyhow::Result;
use serde::{Deserialize, Serialize};

/// `[lift_sweep]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LiftSweep {
    /// Judge the experiments and the push scan (`[push_bounds] scan_step`) to their horizons.
    pub enabled: bool,
    /// Also judge every success-map cell to its horizon (a failed cell then simulates to the
    /// end), so that each map claim says on how many cells it holds at every height.
    #[serde(default)]
    pub success_maps: bool,
}

/// Whether the study judges its runs to their horizons: the experiments, or (`maps`) the
/// success maps.
pub(super) fn sweeps(cfg: &Config, maps: bool) -> bool {
    cfg.lift_sweep
        .as_ref()
        .is_some_and(|s| s.enabled && (s.success_maps || !maps))
}

/// The study's run settings, judged to the horizon when [`sweeps`].
pub(super) fn judged(cfg: &Config, maps: bool) -> RunSettings {
    let mut run = cfg.run.clone();
    run.lift_sweep = sweeps(cfg, maps);
    run
}

/// A threshold as the tables print it: the height (m), "never", or empty when not known.
pub(super) fn threshold_text(t: LiftThreshold) -> String {
    match t {
        LiftThreshold::From(h) => h.to_string(),
        LiftThreshold::Never => "never".to_string(),
        LiftThreshold::Unknown => String::new(),
    }
}

fn mm(h: f64) -> String {
    format!("{:.1} mm", h * 1e3)
}

/// What the study's lift rule lifts, for prose.
fn lifted(rule: LiftRule) -> &'static str {
    match rule {
        LiftRule::Edge => "a whole sole edge",
        LiftRule::Corner => "a contact point",
    }
}

/// What the study's lift rule measures, for prose.
fn measured(rule: LiftRule) -> String {
    format!("lift of {}", lifted(rule))
}

/// A bound of a range as a table cell: empty when unbounded.
fn bound(v: f64) -> Cell {
    if v.is_finite() {
        Cell::from(v)
    } else {
        Cell::from("")
    }
}

/// A run's threshold under the study's lift rule.
pub(super) fn threshold(cfg: &Config, o: &Outcome) -> LiftThreshold {
    o.under(cfg.run.rules.lift_rule)
        .map_or(LiftThreshold::Unknown, |r| r.lift_threshold)
}

/// Why a run's threshold is what it is.
fn reason(cfg: &Config, o: &Outcome) -> String {
    match threshold(cfg, o) {
        LiftThreshold::From(h) if h > 0.0 => format!(
            "its highest {} is {}",
            measured(cfg.run.rules.lift_rule),
            mm(h)
        ),
        LiftThreshold::From(_) => format!("it never lifts {}", lifted(cfg.run.rules.lift_rule)),
        LiftThreshold::Never => match &o.lift_independent_failure {
            Some((f, t)) => format!("it fails at every height: {f} at {t:.2} s"),
            None => "it fails at every height".to_string(),
        },
        LiftThreshold::Unknown => "it was not judged to its horizon".to_string(),
    }
}

/// What a [`Ranged`] claim is.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// An experiment the paper reports (counted by `tmsr_sim_lift_sweep`).
    PaperExperiment,
    /// The same experiment at MSR's order beside the paper's.
    DerivedExperiment,
    Comparison,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::PaperExperiment => "paper experiment",
            Kind::DerivedExperiment => "derived experiment",
            Kind::Comparison => "comparison",
        }
    }
}

/// One claim of the study as a function of the lift height.
struct Ranged {
    id: String,
    kind: Kind,
    /// What the paper says, in a few words.
    paper: String,
    range: Option<LiftRange>,
}

/// The experiments' and comparisons' whys, `lift_sweep.csv`, `lift_sweep.svg` and the claim
/// whether one lift height reproduces every paper outcome of the experiments.
pub(super) fn report(ctx: &mut StudyContext, cfg: &Config, outcomes: &[Outcome]) -> Result<()> {
    let h0 = cfg.run.rules.lift_height;
    let rule = cfg.run.rules.lift_rule;
    let study = format!(
        "the study's lift_height is {} under the {} rule; neither paper gives one",
        mm(h0),
        rule.name()
    );
    let mut ranged = Vec::new();
    for (e, o) in cfg.experiments.iter().zip(outcomes) {
        let Some(paper) = e.paper_success else {
            continue;
        };
        let range = threshold(cfg, o).range(paper);
        let id = format!("tmsr_sim_{}", e.name);
        if let Some(r) = range {
            ctx.explain(
                &id,
                &format!(
                    "Over lift heights the paper's outcome holds for {} ({}; {study}).",
                    r.describe(),
                    reason(cfg, o)
                ),
            );
        }
        ranged.push(Ranged {
            id,
            kind: match experiment_claim_kind(cfg, e) {
                ClaimKind::Paper => Kind::PaperExperiment,
                _ => Kind::DerivedExperiment,
            },
            paper: if paper { "succeeds" } else { "fails" }.to_string(),
            range,
        });
    }
    for c in &cfg.comparisons {
        let wanted = comparison_wants(cfg, c)?
            .into_iter()
            .map(|(i, want)| (threshold(cfg, &outcomes[i]), want));
        let range = LiftRange::all_of(wanted);
        if let Some(r) = range {
            ctx.explain(
                &c.id,
                &format!(
                    "Over lift heights it holds for {} (each run's {} decides it; {study}).",
                    r.describe(),
                    measured(rule)
                ),
            );
        }
        ranged.push(Ranged {
            id: c.id.clone(),
            kind: Kind::Comparison,
            paper: "holds".to_string(),
            range,
        });
    }
    write_table(ctx, &ranged, h0)?;
    let paper: Vec<&Ranged> = ranged
        .iter()
        .filter(|r| r.kind == Kind::PaperExperiment)
        .collect();
    let known: Vec<LiftRange> = paper.iter().filter_map(|r| r.range).collect();
    if paper.is_empty() || known.len() < paper.len() {
        return Ok(());
    }
    let comparisons: Vec<LiftRange> = ranged
        .iter()
        .filter(|r| r.kind == Kind::Comparison)
        .filter_map(|r| r.range)
        .collect();
    write_figure(ctx, &known, &comparisons, h0)?;
    let n = known.len();
    let (top, at) = best(&known);
    let here = known.iter().filter(|r| r.contains(h0)).count();
    let segments: Vec<String> = at.iter().map(LiftRange::describe).collect();
    let mut claim = Claim::new(
        "tmsr_sim_lift_sweep",
        "TMSR",
        "one lift height reproduces every experiment outcome the paper reports (the failure \
         rules' lift_height, which neither paper gives, swept exactly; each outcome at the \
         paper's order where the file runs both)",
        format!("all {n}"),
        format!(
            "at most {top} of {n}, for {}; {here} of {n} at the study's {}",
            segments.join(" or "),
            mm(h0)
        ),
        Verdict::from_bool(top == n),
    )
    .kind(ClaimKind::Derived)
    .table("lift_sweep.csv")
    .figure("lift_sweep.svg");
    if top < n
        && let Some(first) = at.first()
    {
        let missing: Vec<&str> = paper
            .iter()
            .filter(|r| r.range.is_some_and(|x| !x.contains(first.from)))
            .map(|r| r.id.as_str())
            .collect();
        claim.explain(&format!(
            "Where the most hold ({}{}), these do not: {}.",
            first.describe(),
            if at.len() > 1 {
                ", the first such range"
            } else {
                ""
            },
            missing.join(", ")
        ));
    }
    ctx.claim(claim);
    Ok(())
}

/// `lift_sweep.csv`: each claim's range of lift heights.
fn write_table(ctx: &mut StudyContext, ranged: &[Ranged], h0: f64) -> Result<()> {
    let rows: Vec<Vec<Cell>> = ranged
        .iter()
        .map(|r| {
            let (some, from, below, here) = match r.range {
                Some(x) if !x.is_empty() => (
                    Cell::from(true),
                    bound(x.from),
                    bound(x.below),
                    Cell::from(x.contains(h0)),
                ),
                Some(_) => (
                    Cell::from(false),
                    Cell::from(""),
                    Cell::from(""),
                    Cell::from(false),
                ),
                None => (
                    Cell::from(""),
                    Cell::from(""),
                    Cell::from(""),
                    Cell::from(""),
                ),
            };
            vec![
                Cell::from(r.id.as_str()),
                Cell::from(r.kind.name()),
                Cell::from(r.paper.as_str()),
                some,
                from,
                below,
                here,
            ]
        })
        .collect();
    ctx.write_csv(
        "lift_sweep.csv",
        &[
            "claim",
            "kind",
            "paper",
            "holds_somewhere",
            "holds_from_lift_height_m",
            "holds_below_lift_height_m",
            "holds_at_study_lift_height",
        ],
        &rows,
    )
}

/// A value per range of heights, as steps over the lift-height axis (mm) from `lo` to `hi` (m).
fn steps(values: impl IntoIterator<Item = (LiftRange, f64)>, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (seg, y) in values {
        let (a, b) = (seg.from.max(lo), seg.below.min(hi));
        if a < b {
            out.push((a * 1e3, y));
            out.push((b * 1e3, y));
        }
    }
    out
}

/// How many of `ranges` hold, as [`steps`].
fn count_steps(ranges: &[LiftRange], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    steps(
        coverage(ranges).into_iter().map(|(seg, n)| (seg, n as f64)),
        lo,
        hi,
    )
}

/// A logarithmic lift-height axis (m) around the ends of `ranges` and the study's `h0`: from
/// half the smallest positive end to twice the largest finite one.
fn log_span(ranges: impl IntoIterator<Item = LiftRange>, h0: f64) -> (f64, f64) {
    let cuts: Vec<f64> = ranges
        .into_iter()
        .flat_map(|r| [r.from, r.below])
        .chain([h0])
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let lo = cuts.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0;
    let hi = cuts.iter().cloned().fold(0.0, f64::max) * 2.0;
    (lo, hi)
}

fn write_figure(
    ctx: &mut StudyContext,
    paper: &[LiftRange],
    comparisons: &[LiftRange],
    h0: f64,
) -> Result<()> {
    let (lo, hi) = log_span(paper.iter().chain(comparisons).copied(), h0);
    let mut panel = Panel::new(
        "Claims that hold against the failure rules' lift_height",
        "lift_height (mm)",
        "claims that hold",
    )
    .x_scale(Scale::Log10)
    .x_range(lo * 1e3, hi * 1e3)
    .integer_y()
    .series(Series::line(
        format!("experiment outcomes the paper reports (of {})", paper.len()),
        count_steps(paper, lo, hi),
    ))
    .vline(h0 * 1e3, "study's lift_height")
    .paper_hline(
        paper.len() as f64,
        format!("all {} experiment outcomes", paper.len()),
    )
    .legend_at(Corner::CenterRight);
    if !comparisons.is_empty() {
        panel = panel.series(Series::dashed(
            format!("comparisons (of {})", comparisons.len()),
            count_steps(comparisons, lo, hi),
        ));
    }
    ctx.caption(
        "lift_sweep.svg",
        "How many of the experiments' paper outcomes (solid) and of the comparisons between \
         experiments (dashed) hold at each lift_height of the failure rules. Every run was \
         judged to its horizon, so the steps are exact: a run fails at a lift height below its \
         highest lift and succeeds at or above it, unless a rule that does not depend on the \
         height fails it anyway. The vertical line is the study's setting.",
    );
    ctx.write_figure("lift_sweep.svg", &Figure::single(panel))
}

/// A map claim's `why` over lift heights, and `file`: on how many cells the pattern holds
/// at each height. `want` is the pattern as (series, succeeds) pairs; `thresholds[series][cell]`.
pub(super) fn explain_map(
    ctx: &mut StudyContext,
    cfg: &Config,
    claim: &mut Claim,
    file: &str,
    want: &[(usize, bool)],
    thresholds: &[Vec<LiftThreshold>],
) -> Result<()> {
    let ncell = thresholds.first().map_or(0, Vec::len);
    let cells: Option<Vec<LiftRange>> = (0..ncell)
        .map(|c| LiftRange::all_of(want.iter().map(|&(s, ok)| (thresholds[s][c], ok))))
        .collect();
    let Some(cells) = cells else {
        return Ok(());
    };
    let h0 = cfg.run.rules.lift_height;
    let rows: Vec<Vec<Cell>> = coverage(&cells)
        .into_iter()
        .map(|(seg, n)| vec![Cell::from(seg.from), bound(seg.below), Cell::from(n)])
        .collect();
    ctx.write_csv(
        file,
        &[
            "lift_height_from_m",
            "lift_height_below_m",
            "cells_where_pattern_holds",
        ],
        &rows,
    )?;
    let (top, at) = best(&cells);
    if top == 0 {
        claim.explain(&format!(
            "Nor does it at any other lift_height of the failure rules ({file})."
        ));
        return Ok(());
    }
    let here = cells.iter().filter(|r| r.contains(h0)).count();
    claim.explain(&format!(
        "Over lift heights (the study's is {}; neither paper gives one) the pattern holds on at \
         most {top} of {ncell} cells, for {}; {here} at the study's ({file}).",
        mm(h0),
        at.iter()
            .map(LiftRange::describe)
            .collect::<Vec<_>>()
            .join(" or ")
    ));
    Ok(())
}

/// One lift-height segment of one push setup's scan.
struct ScanSegment {
    range: LiftRange,
    /// The largest grid push below the first that fails (None: the smallest fails).
    largest_survived: Option<f64>,
    first_failure: Option<f64>,
    survived_above: Vec<f64>,
}

/// A push setup's scan over lift heights, from its grid `(push, threshold)`; None when a
/// threshold is unknown.
fn scan_segments(grid: &[(f64, LiftThreshold)]) -> Option<Vec<ScanSegment>> {
    let thresholds: Vec<LiftThreshold> = grid.iter().map(|g| g.1).collect();
    Some(
        outcomes_over_heights(&thresholds)?
            .into_iter()
            .map(|(range, ok)| {
                let at: Vec<(f64, bool)> = grid.iter().map(|g| g.0).zip(ok).collect();
                let breaks = interval_breaks(&at);
                let largest_survived = at.iter().take_while(|(_, ok)| *ok).map(|(f, _)| *f).last();
                ScanSegment {
                    range,
                    largest_survived,
                    first_failure: breaks.first_failure,
                    survived_above: breaks.succeeded_above,
                }
            })
            .collect(),
    )
}

/// `push_scan_lift_sweep.csv` and `.svg`, each push setup's scan as a function of the lift
/// height, and the interval claim's why: at which heights the survived pushes form an interval
/// for every setup. `names` are each setup's (controller, task, model label); `grids` each
/// setup's scan as `(push, threshold)`.
pub(super) fn explain_push_scan(
    ctx: &mut StudyContext,
    cfg: &Config,
    claim: &mut Claim,
    names: &[(ControllerKind, &str, String)],
    grids: &[super::ScanGrid],
    step: f64,
) -> Result<()> {
    let Some(segments) = grids
        .iter()
        .map(|g| scan_segments(g))
        .collect::<Option<Vec<Vec<ScanSegment>>>>()
    else {
        return Ok(());
    };
    let h0 = cfg.run.rules.lift_height;
    let mut rows = Vec::new();
    for ((controller, task, model), segs) in names.iter().zip(&segments) {
        for seg in segs {
            rows.push(vec![
                Cell::from(controller_name(*controller)),
                Cell::from(*task),
                Cell::from(model.as_str()),
                Cell::from(seg.range.from),
                bound(seg.range.below),
                seg.largest_survived.map_or(Cell::from(""), Cell::from),
                seg.first_failure.map_or(Cell::from(""), Cell::from),
                Cell::from(push_list(&seg.survived_above)),
                Cell::from(seg.survived_above.is_empty()),
            ]);
        }
    }
    let file = "push_scan_lift_sweep.csv";
    ctx.write_csv(
        file,
        &[
            "controller",
            "task",
            "model",
            "lift_height_from_m",
            "lift_height_below_m",
            "largest_survived_push_N",
            "first_failed_push_N",
            "survived_above_it_N",
            "interval",
        ],
        &rows,
    )?;
    // Where each setup's survived pushes form an interval: disjoint ranges per setup, so the
    // coverage counts setups.
    let intervals: Vec<LiftRange> = segments
        .iter()
        .flatten()
        .filter(|s| s.survived_above.is_empty())
        .map(|s| s.range)
        .collect();
    let n = names.len();
    let (top, at) = best(&intervals);
    let here = segments
        .iter()
        .filter(|segs| {
            segs.iter()
                .any(|s| s.range.contains(h0) && s.survived_above.is_empty())
        })
        .count();
    let never: Vec<String> = names
        .iter()
        .zip(&segments)
        .filter(|(_, segs)| segs.iter().all(|s| !s.survived_above.is_empty()))
        .map(|((c, _, m), _)| format!("{} {m}", controller_name(*c)))
        .collect();
    let ranges = at
        .iter()
        .map(LiftRange::describe)
        .collect::<Vec<_>>()
        .join(" or ");
    let mut why = format!(
        "Over lift heights (the study's is {}; neither paper gives one), on the {step} N grid ",
        mm(h0)
    );
    if top == n {
        why += &format!("every configuration's survived pushes form an interval for {ranges}");
    } else {
        why += &format!(
            "they form an interval for at most {top} of {n} configurations at once, for {ranges}"
        );
    }
    why += &format!("; {here} of {n} at the study's ({file}).");
    if !never.is_empty() {
        why += &format!(" Not an interval at any height: {}.", never.join(", "));
    }
    claim.explain(&why);
    write_push_figure(ctx, names, &segments, h0)
}

/// `push_scan_lift_sweep.svg`: the largest push each setup survives on the grid below its first
/// failure, against the lift height; one panel per controller.
fn write_push_figure(
    ctx: &mut StudyContext,
    names: &[(ControllerKind, &str, String)],
    segments: &[Vec<ScanSegment>],
    h0: f64,
) -> Result<()> {
    let (lo, hi) = log_span(segments.iter().flatten().map(|s| s.range), h0);
    let mut controllers: Vec<ControllerKind> = names.iter().map(|n| n.0).collect();
    controllers.dedup();
    // A task keeps its colour across the panels, and the colour it has in push_scan.svg (the
    // order of `[push_bounds] tasks`, which is the setups' order).
    let mut tasks: Vec<&str> = Vec::new();
    for (_, t, _) in names {
        if !tasks.contains(t) {
            tasks.push(t);
        }
    }
    let mut panels = Vec::new();
    for c in controllers {
        let (push, label) = paper_push(c);
        let mut panel = Panel::new(
            controller_name(c),
            "lift_height (mm)",
            "largest survived push (N)",
        )
        .x_scale(Scale::Log10)
        .x_range(lo * 1e3, hi * 1e3)
        .vline(h0 * 1e3, "study's lift_height")
        .paper_hline(push, label)
        .legend_at(Corner::Auto);
        for ((_, task, model), segs) in names.iter().zip(segments).filter(|(n, _)| n.0 == c) {
            let pts = steps(
                segs.iter()
                    .map(|s| (s.range, s.largest_survived.unwrap_or(0.0))),
                lo,
                hi,
            );
            let colour = tasks.iter().position(|t| t == task).unwrap_or(0);
            panel = panel.series(Series::line(model.as_str(), pts).color(colour));
        }
        panels.push(panel);
    }
    ctx.caption(
        "push_scan_lift_sweep.svg",
        &format!(
            "The largest push on the scan's grid that each model survives, below its first \
             failed push, against the failure rules' lift_height (every push judged to its \
             horizon, so the steps are exact), one panel per controller. The vertical line is \
             the study's setting ({}); black, the single pushes the paper's Figs. 4-7 survive. \
             push_scan_lift_sweep.csv also lists the pushes survived above the first failure.",
            mm(h0)
        ),
    );
    ctx.write_figure(
        "push_scan_lift_sweep.svg",
        &Figure::grid("Largest survived push against lift_height", 2, panels),
    )
}
