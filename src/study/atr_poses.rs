//! ATR/UTR Figs. 4 and 6: optimal poses over the CoM height per criterion (least effort, and
//! most symmetric-robust for LQR, ATR, UTR), their CoM locations and stick figures, the bounds of
//! every strategy at every pose, the smaller bound against the steady-state effort, and the
//! paper's robustness claims computed from them.

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::StudyContext;
use super::atr_common::{
    Heights, SweepConfig, bound_settings, claim, gain_percent, model, points_off, range,
    range_matches, range_offsets, strategy_settings, verdict, write_variant_claims,
};
use crate::pendulum::bounds::{horizon_limited, run_impulse, scan_impulses};
use crate::pendulum::pose::{Criterion, Pose, check_reachable, effort_pose, effort_pose_settings};
use crate::pendulum::robust::{
    FamilyCell, FamilyGrid, RobustPose, continuation_starts, family_grid, robust_pose,
};
use crate::pendulum::{
    Bounds, Controller, Failure, Model, Settings, SimOptions, Strategy, bounds_detail,
};
use crate::report::plot::{Figure, MARKERS, Marker, Panel, Series, Style};
use crate::report::{Claim, ClaimKind};
use crate::search::{IntervalBreaks, interval_breaks};

pub type Config = SweepConfig<Sweep, Paper>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub heights: Heights,
    /// Heights (m) of the stick figures of Fig. 4b (nearest computed heights are drawn).
    #[serde(deserialize_with = "super::config::value::nonempty_finite")]
    pub stick_heights: Vec<f64>,
    /// Check the bisection's assumption on a grid of impulses (off when absent).
    #[serde(default)]
    pub interval_check: Option<IntervalCheck>,
    /// Bisect the bounds again with the foot held and with larger fall limits (off when
    /// absent).
    #[serde(default)]
    pub failure_rule_check: Option<FailureRuleCheck>,
    /// ATR against UTR on smaller and larger feet (off when absent).
    #[serde(default)]
    pub foot_size_check: Option<FootSizeCheck>,
}

/// The paper's Sec. VI: "for a small base of support, the strategy of adapting only the ankle
/// torque (ATR) outperforms the strategy of reducing all joint torques uniformly. In contrast,
/// UTR results in a bigger robustness margin than ATR if the base of support is rather large."
/// It shows no numbers. At the least-effort poses (which do not depend on the foot), the
/// support polygon `foot` and the Region of Trust `rot` are scaled about the ankle by each of
/// `scales`, and ATR's and UTR's bounds bisected again; the robustness margin compared is the
/// range of impulses recovered, `p+ - p-`.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FootSizeCheck {
    /// Factors on the study's `foot` and `rot` (the paper's foot is 1).
    #[serde(deserialize_with = "super::config::value::nonempty_positive")]
    pub scales: Vec<f64>,
}

/// Bisects every bound at the poses of `families` again under other readings of the two
/// failure rules the paper does not state, from the study's bound as the guess: with the foot
/// held (`lift_off = "ignored"`; the paper "assume[s] the foot does not slide or lift off"),
/// and with each of `max_link_angles` as the fall limit (the paper gives none). Whether those
/// rules, which limit most ATR and UTR bounds, decide any, or only name a fall that would come
/// anyway. (Without any fall rule a pendulum that swings over and back counts as recovered,
/// so the recovered impulses stop being an interval: that reading is not offered.)
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FailureRuleCheck {
    #[serde(deserialize_with = "super::config::value::nonempty")]
    pub families: Vec<Criterion>,
    /// Fall limits (rad) to bisect again with, each above the study's `max_link_angle`.
    #[serde(deserialize_with = "super::config::value::nonempty_finite")]
    pub max_link_angles: Vec<f64>,
    /// A bound that moves by more than this share of itself (percent), and more than
    /// `2 p_tol`, is decided by the rule.
    #[serde(default = "one", deserialize_with = "super::config::value::positive")]
    pub tolerance_percent: f64,
    /// Also bisect with the body-on-ground fall rule in place of the link-angle limit
    /// (`ground_fails`, `link_angle_fails = false`), once with the study's contact rule and
    /// once with the foot held too: the paper's assumption with a fall where the body meets
    /// the ground.
    #[serde(default)]
    pub body_on_ground: bool,
}

fn one() -> f64 {
    1.0
}

/// One reading of the rule check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
enum RuleReading {
    /// `lift_off = "ignored"`.
    FootHeld,
    /// `max_link_angle` raised to this (rad).
    MaxLinkAngle(f64),
    /// The body-on-ground fall rule instead of the link-angle limit.
    OnGround,
    /// The foot held and the body-on-ground fall rule.
    FootHeldOnGround,
}

impl RuleReading {
    fn name(self) -> String {
        match self {
            RuleReading::FootHeld => "foot_held".to_string(),
            RuleReading::MaxLinkAngle(a) => format!("max_link_angle_{a}"),
            RuleReading::OnGround => "body_on_ground".to_string(),
            RuleReading::FootHeldOnGround => "foot_held_body_on_ground".to_string(),
        }
    }

    fn settings(self, base: &Settings) -> Settings {
        let held = crate::pendulum::settings::LiftOff::Ignored;
        let on_ground = Settings {
            link_angle_fails: false,
            ground_fails: true,
            ..base.clone()
        };
        match self {
            RuleReading::FootHeld => Settings {
                lift_off: held,
                ..base.clone()
            },
            RuleReading::MaxLinkAngle(a) => Settings {
                max_link_angle: a,
                ..base.clone()
            },
            RuleReading::OnGround => on_ground,
            RuleReading::FootHeldOnGround => Settings {
                lift_off: held,
                ..on_ground
            },
        }
    }
}

/// Runs every impulse `k step` up to `range * |bound|` at the poses of `families`, for every
/// strategy and both directions: docs/conventions.md assumes the recovered impulses form an interval
/// around 0, which is what makes a bisection find the bound.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IntervalCheck {
    #[serde(deserialize_with = "super::config::value::nonempty")]
    pub families: Vec<Criterion>,
    /// Grid step (kg m/s).
    #[serde(deserialize_with = "super::config::value::positive")]
    pub step: f64,
    /// The grid ends at `range` times the bisected bound (at least one step).
    #[serde(
        default = "two",
        deserialize_with = "super::config::value::at_least_one"
    )]
    pub range: f64,
}

fn two() -> f64 {
    2.0
}

/// The paper's numbers (Sec. V, Figs. 4 and 6) that the claims compare with.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    /// ATR and UTR over LQR at the same pose, every pose family (percent; the abstract).
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub gain_over_lqr_percent: [f64; 2],
    /// The same at the least-effort poses (Fig. 4d).
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub gain_sse_percent: [f64; 2],
    /// The same at the LQR-robust poses (Fig. 4e).
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub gain_lqr_pose_percent: [f64; 2],
    /// The largest gain at the UTR-robust poses (Fig. 4f).
    #[serde(deserialize_with = "super::config::value::finite")]
    pub gain_utr_pose_max_percent: f64,
    /// Each strategy at its own robust poses over LQR at its own, smaller bound (percent).
    pub own_pose_gain_percent: OwnPoseGain,
    /// The y_com range (m) where UTR's forward bound need not exceed ATR's.
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub utr_forward_exception_m: [f64; 2],
    /// Largest ankle torque magnitude in the runs at the bounds (N m).
    #[serde(deserialize_with = "super::config::value::finite")]
    pub peak_ankle_torque_nm: f64,
    pub agreement: Agreement,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OwnPoseGain {
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub utr: [f64; 2],
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub atr: [f64; 2],
}

/// How close to the paper counts as reproduced (our choice; the paper reads off its figures).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Agreement {
    /// Each end of a gain range within this many percentage points.
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub gain_points: f64,
    /// CoM locations closer than this (m) are equal.
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub equal_pose_dx_m: f64,
    /// Share of heights at which the effort / robustness trade-off must hold.
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub tradeoff_fraction: f64,
    /// Accepted range of the peak ankle torque (N m).
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub peak_ankle_torque_nm: [f64; 2],
    /// Neighbouring heights' robust bounds may differ by this fraction (our check of the search).
    #[serde(
        default = "tenth",
        deserialize_with = "super::config::value::finite_nonneg"
    )]
    pub smooth_fraction: f64,
}

fn tenth() -> f64 {
    0.1
}

/// A pose to optimise; `settings` holds only what the criterion's optimiser reads.
#[derive(Debug, Serialize)]
struct PosePoint<'a> {
    links: &'a str,
    y_com: f64,
    family: Criterion,
    settings: Settings,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct PoseOut {
    theta: Vec<f64>,
    x_com: f64,
    y_com: f64,
    effort: f64,
    evaluations: usize,
    /// Evaluations of the robust search found horizon-limited (never chosen).
    horizon_limited_evaluations: usize,
    /// Why no pose exists (then the other fields are empty / NaN).
    error: Option<String>,
}

impl PoseOut {
    fn of(q: Pose, evaluations: usize, horizon_limited_evaluations: usize) -> Self {
        PoseOut {
            theta: q.theta,
            x_com: q.x_com,
            y_com: q.y_com,
            effort: q.effort,
            evaluations,
            horizon_limited_evaluations,
            error: None,
        }
    }

    fn failed(y_com: f64, error: String) -> Self {
        PoseOut {
            theta: vec![],
            x_com: f64::NAN,
            y_com,
            effort: f64::NAN,
            evaluations: 0,
            horizon_limited_evaluations: 0,
            error: Some(error),
        }
    }
}

#[derive(Debug, Serialize)]
struct BoundPoint<'a> {
    links: &'a str,
    theta: &'a [f64],
    strategy: Strategy,
    settings: &'a Settings,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct BoundOut {
    bounds: Bounds,
    /// The rule that failed the smallest failed impulse past each bound.
    limit_plus: Option<Failure>,
    limit_minus: Option<Failure>,
    /// A bound set by the convergence rule moves with twice the horizon.
    horizon_limited: bool,
    /// Largest |tau1| (N m) in the two runs at the bounds.
    peak_tau1: f64,
}

#[derive(Debug, Serialize)]
struct IntervalPoint<'a> {
    links: &'a str,
    theta: &'a [f64],
    strategy: Strategy,
    sign: f64,
    upto: f64,
    step: f64,
    settings: &'a Settings,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct IntervalOut {
    breaks: IntervalBreaks,
    trials: usize,
}

/// Every pose and bound of the study, indexed by (criterion, height index, strategy).
struct Grid {
    ys: Vec<f64>,
    /// Horizon-limited cells of the family grids (all heights and strategies).
    grid_limited: usize,
    continuation: Continuation,
    /// In [`Grid::cells`] order.
    poses: Vec<PoseOut>,
    /// Per cell, per strategy in [`Strategy::ALL`] order; `None` where the pose does not exist.
    bounds: Vec<Option<BoundOut>>,
}

impl Grid {
    fn new(ys: Vec<f64>, poses: Vec<PoseOut>) -> Self {
        let n = poses.len() * Strategy::ALL.len();
        Grid {
            ys,
            grid_limited: 0,
            continuation: Continuation::default(),
            poses,
            bounds: vec![None; n],
        }
    }

    /// Every (criterion, height index), criterion-major: the order of `poses`.
    fn cells(ny: usize) -> impl Iterator<Item = (Criterion, usize)> {
        Criterion::ALL
            .into_iter()
            .flat_map(move |c| (0..ny).map(move |y| (c, y)))
    }

    fn ny(&self) -> usize {
        self.ys.len()
    }

    fn pose_slot(&self, c: Criterion, y: usize) -> usize {
        assert!(y < self.ny(), "height index {y} of {}", self.ny());
        c.index() * self.ny() + y
    }

    fn bound_slot(&self, c: Criterion, y: usize, st: Strategy) -> usize {
        let s = Strategy::ALL
            .iter()
            .position(|x| *x == st)
            .expect("Strategy::ALL lists every strategy");
        self.pose_slot(c, y) * Strategy::ALL.len() + s
    }

    fn pose(&self, c: Criterion, y: usize) -> &PoseOut {
        &self.poses[self.pose_slot(c, y)]
    }

    fn bound(&self, c: Criterion, y: usize, st: Strategy) -> Option<&BoundOut> {
        self.bounds[self.bound_slot(c, y, st)].as_ref()
    }

    fn bounds_at(&self, c: Criterion, y: usize, st: Strategy) -> Option<Bounds> {
        self.bound(c, y, st).map(|b| b.bounds)
    }

    fn set_bound(&mut self, c: Criterion, y: usize, st: Strategy, b: BoundOut) {
        let i = self.bound_slot(c, y, st);
        self.bounds[i] = Some(b);
    }

    /// Every (criterion, height index, strategy) that has a bound, in table order.
    fn bound_cells(&self) -> Vec<(Criterion, usize, Strategy)> {
        Grid::cells(self.ny())
            .flat_map(|(c, y)| Strategy::ALL.map(|st| (c, y, st)))
            .filter(|&(c, y, st)| self.bound(c, y, st).is_some())
            .collect()
    }
}

fn label(c: Criterion) -> String {
    match c {
        Criterion::Sse => "least effort (SSE)".to_string(),
        Criterion::Robust(s) => format!("{}-robust", s.name().to_uppercase()),
    }
}

/// Most impulses one interval-check scan may run (`range * p_max / step`): the library's cap,
/// checked here before anything runs.
const MAX_SCAN: f64 = crate::pendulum::bounds::MAX_SCAN_IMPULSES as f64;

/// Refuses an interval check whose scans could run without bound, before anything runs.
fn check_scan_size(ic: &IntervalCheck, s: &Settings) -> Result<()> {
    let worst = ic.range * s.p_max / ic.step;
    anyhow::ensure!(
        worst.is_finite() && worst <= MAX_SCAN,
        "sweep.interval_check: range ({}) x p_max ({} kg m/s) / step ({} kg m/s) allows {worst:e} \
         impulses per scan; expected at most {MAX_SCAN:e} (lower range or p_max, or raise step)",
        ic.range,
        s.p_max,
        ic.step
    );
    Ok(())
}

/// Refuses fall limits that would not loosen the study's, before anything runs.
fn check_rule_limits(rc: &FailureRuleCheck, s: &Settings) -> Result<()> {
    if let Some(a) = rc.max_link_angles.iter().find(|a| **a <= s.max_link_angle) {
        anyhow::bail!(
            "sweep.failure_rule_check.max_link_angles: {a} rad is not above the study's \
             max_link_angle ({} rad); expected only larger limits",
            s.max_link_angle
        );
    }
    Ok(())
}

/// `compute`'s five sweeps for the baseline, the interval check, then `compute`'s sweeps for
/// each variant: the order `run` makes them in (see [`super::stage`]).
pub fn stages(cfg: &Config, _: &super::Source) -> Result<Vec<super::Stage>> {
    const COMPUTE: [&str; 5] = [
        "poses",
        "family_grid",
        "robust_poses",
        "robust_poses_continued",
        "bounds",
    ];
    let mut stages: Vec<super::Stage> = COMPUTE.into_iter().map(super::Stage::first).collect();
    if cfg.sweep.interval_check.is_some() {
        stages.push(super::Stage::first("interval_check"));
    }
    if cfg.sweep.failure_rule_check.is_some() {
        stages.push(super::Stage::first("failure_rule_check"));
    }
    if cfg.sweep.foot_size_check.is_some() {
        stages.push(super::Stage::first("foot_size_check"));
    }
    for (i, (name, _)) in cfg.variants.settings(&cfg.settings)?.iter().enumerate() {
        stages.extend(
            COMPUTE
                .into_iter()
                .map(|label| super::Stage::repeat(name, label, i + 1)),
        );
    }
    Ok(stages)
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let m = model(&cfg.model.links, &cfg.settings)?;
    let variants = cfg.variants.settings(&cfg.settings)?;
    if let Some(ic) = &cfg.sweep.interval_check {
        check_scan_size(ic, &cfg.settings)?;
    }
    if let Some(rc) = &cfg.sweep.failure_rule_check {
        check_rule_limits(rc, &cfg.settings)?;
    }
    if let Some(fc) = &cfg.sweep.foot_size_check {
        for &k in &fc.scales {
            scaled_foot(&cfg.settings, k).validate().map_err(|e| {
                anyhow::anyhow!("sweep.foot_size_check.scales: {k} gives no valid foot: {e}")
            })?;
        }
    }
    let ys = cfg.sweep.heights.values()?;
    for s in std::iter::once(&cfg.settings).chain(variants.iter().map(|v| &v.1)) {
        for &y in &ys {
            check_reachable(&m, y, s).map_err(|e| anyhow::anyhow!("sweep.heights: {e}"))?;
        }
    }
    let links = cfg.model.links.as_str();
    let grid = compute(ctx, links, &cfg.settings, &ys)?;
    write_poses(ctx, &grid, &cfg.settings)?;
    write_sticks(ctx, &grid, &m, &cfg.sweep.stick_heights)?;
    write_bounds(ctx, &grid)?;
    write_gains(ctx, &grid, &cfg.paper)?;
    write_tradeoff(ctx, &grid)?;
    let baseline = claims(&grid, &cfg.paper);
    for c in &baseline {
        ctx.claim(c.clone());
    }
    if let Some(why) = peak_torque_why(&grid, m.total_mass() * m.g() * cfg.settings.rot[1]) {
        ctx.explain("atr_peak_ankle_torque", &why);
    }
    if let Some(why) = equal_pose_why(&grid, cfg.paper.agreement.equal_pose_dx_m) {
        ctx.explain("atr_poses_equal_lqr", &why);
    }
    let lqr_pose = Criterion::Robust(Strategy::Lqr);
    let utr_pose = Criterion::Robust(Strategy::Utr);
    for (id, families) in [
        ("atr_gain_sse", &[Criterion::Sse][..]),
        ("atr_gain_lqr_pose", &[lqr_pose][..]),
        ("atr_gain_utr_pose_max", &[utr_pose][..]),
        ("atr_gain_range", &Criterion::ALL[..]),
    ] {
        if let Some(why) = gain_extremes(&grid, families) {
            ctx.explain(id, &why);
        }
    }
    if let Some(ic) = &cfg.sweep.interval_check {
        interval_check(ctx, cfg, ic, &m, &grid)?;
    }
    if let Some(rc) = &cfg.sweep.failure_rule_check {
        failure_rule_check(ctx, cfg, rc, &m, &grid)?;
    }
    if let Some(fc) = &cfg.sweep.foot_size_check {
        foot_size_check(ctx, cfg, fc, &m, &grid)?;
    }
    let mut by_variant = Vec::new();
    for (name, vs) in &variants {
        let g = compute(ctx, links, vs, &ys)?;
        ctx.write_table(&format!("fig4_bounds_{name}.csv"), &bound_rows(&g))?;
        by_variant.push((name.clone(), claims(&g, &cfg.paper)));
    }
    write_variant_claims(ctx, &baseline, &by_variant)?;
    let evals: usize = grid.poses.iter().map(|p| p.evaluations).sum();
    let limited: usize = grid
        .poses
        .iter()
        .map(|p| p.horizon_limited_evaluations)
        .sum();
    ctx.summary("robust_cost_evaluations", evals.into());
    ctx.summary(
        "continuation_starts",
        serde_json::json!({
            "offered": grid.continuation.offered,
            "searched": grid.continuation.started,
        }),
    );
    ctx.summary(
        "horizon_limited",
        serde_json::json!({
            "robust_search_evaluations": limited,
            "family_grid_cells": grid.grid_limited,
            "bounds": grid.bounds.iter().flatten().filter(|b| b.horizon_limited).count(),
        }),
    );
    ctx.summary("heights", serde_json::to_value(&grid.ys)?);
    let failures = pose_failures(&grid);
    for f in &failures {
        eprintln!(
            "{}: no {} pose at y_com = {} m: {}",
            ctx.name(),
            f["family"].as_str().unwrap_or_default(),
            f["y_com_m"],
            f["error"].as_str().unwrap_or_default()
        );
    }
    ctx.summary("pose_failures", failures.into());
    Ok(())
}

/// Every (family, height) without a pose, and why: their rows are blank, their bounds absent,
/// and the claims are computed over the remaining heights.
fn pose_failures(grid: &Grid) -> Vec<serde_json::Value> {
    Grid::cells(grid.ny())
        .filter_map(|(c, y)| {
            let p = grid.pose(c, y);
            p.error
                .as_ref()
                .map(|e| serde_json::json!({"family": label(c), "y_com_m": grid.ys[y], "error": e}))
        })
        .collect()
}

/// The poses of every criterion at every height, then the bounds of every strategy at every
/// pose (full-range bisections, so every entry is computed the same way whatever search found
/// the pose).
///
/// Robust poses come from one family grid per height shared by the three strategies, a local
/// search per (height, strategy), and a continuation pass that restarts each height's search
/// from its neighbours' optima and keeps the better answer.
fn compute(ctx: &mut StudyContext, links: &str, s: &Settings, ys: &[f64]) -> Result<Grid> {
    let m = model(links, s)?;
    let sse_points: Vec<PosePoint> = ys
        .iter()
        .map(|&y| PosePoint {
            links,
            y_com: y,
            family: Criterion::Sse,
            settings: effort_pose_settings(s),
        })
        .collect();
    let sse: Vec<PoseOut> = ctx.sweep("poses", &sse_points, |p| {
        Ok(match effort_pose(&m, p.y_com, &p.settings) {
            Ok(q) => PoseOut::of(q, 0, 0),
            Err(e) => PoseOut::failed(p.y_com, e.to_string()),
        })
    })?;
    // One grid of poses per height; each strategy's bounds on it are cached on their own, so
    // a variant that changes one strategy recomputes only that one.
    let grid_points: Vec<GridPoint> = Strategy::ALL
        .into_iter()
        .flat_map(|st| ys.iter().map(move |&y| (st, y)))
        .map(|(st, y)| GridPoint {
            links,
            y_com: y,
            strategy: st,
            settings: strategy_settings(&family_grid_settings(s), st),
        })
        .collect();
    let grids: Vec<Option<FamilyGrid>> = ctx.sweep("family_grid", &grid_points, |p| {
        let ps = &p.settings.pose;
        Ok(family_grid(
            &m,
            p.y_com,
            &[p.strategy],
            &p.settings,
            ps.robust_grid,
            ps.grid_p_tol,
        )
        .ok())
    })?;
    let (robust, continuation) = robust_poses(ctx, links, &m, s, ys, &grids)?;
    let mut poses = sse;
    poses.extend(robust);
    let mut grid = Grid::new(ys.to_vec(), poses);
    grid.continuation = continuation;
    grid.grid_limited = grids
        .iter()
        .map(|g| {
            g.as_ref().map_or(0, |g| {
                Strategy::ALL.map(|st| g.horizon_limited(st)).iter().sum()
            })
        })
        .sum();
    bounds(ctx, links, &m, s, &mut grid)?;
    Ok(grid)
}

/// `settings` with the budgets the family grid does not read reset to their defaults.
fn family_grid_settings(s: &Settings) -> Settings {
    let d = crate::pendulum::settings::PoseSettings::default();
    Settings {
        pose: crate::pendulum::settings::PoseSettings {
            robust_grid: s.pose.robust_grid,
            grid_p_tol: s.pose.grid_p_tol,
            link_margin: s.pose.link_margin,
            ..d
        },
        ..s.clone()
    }
}

/// One family grid: a height and the strategy whose bounds it holds.
#[derive(Debug, Serialize)]
struct GridPoint<'a> {
    links: &'a str,
    y_com: f64,
    strategy: Strategy,
    settings: Settings,
}

/// One robust search: a height, a strategy, and the continuation starts (empty in the first
/// pass).
#[derive(Debug, Serialize)]
struct RobustPoint<'a> {
    links: &'a str,
    y_com: f64,
    strategy: Strategy,
    settings: Settings,
    continuation: Vec<FamilyCell>,
}

/// The robust poses of every strategy at every height, in [`Criterion::ALL`] order after the
/// least-effort ones.
fn robust_poses(
    ctx: &mut StudyContext,
    links: &str,
    m: &Model,
    s: &Settings,
    ys: &[f64],
    grids: &[Option<FamilyGrid>],
) -> Result<(Vec<PoseOut>, Continuation)> {
    let cells: Vec<(usize, Strategy)> = Strategy::ALL
        .into_iter()
        .flat_map(|st| (0..ys.len()).map(move |y| (y, st)))
        .collect();
    let search = |p: &RobustPoint, settings: &Settings| -> Result<Option<RobustPose>> {
        let y = ys
            .iter()
            .position(|v| v.to_bits() == p.y_com.to_bits())
            .ok_or_else(|| anyhow::anyhow!("height {} is not in the sweep", p.y_com))?;
        let k = Strategy::ALL
            .iter()
            .position(|st| *st == p.strategy)
            .unwrap_or(0);
        let Some(g) = &grids[k * ys.len() + y] else {
            return Ok(None);
        };
        Ok(robust_pose(m, p.y_com, p.strategy, settings, g, &p.continuation).ok())
    };
    let first_points: Vec<RobustPoint> = cells
        .iter()
        .map(|&(y, st)| RobustPoint {
            links,
            y_com: ys[y],
            strategy: st,
            settings: strategy_settings(s, st),
            continuation: vec![],
        })
        .collect();
    let first: Vec<Option<RobustPose>> =
        ctx.sweep("robust_poses", &first_points, |p| search(p, &p.settings))?;
    // Continuation: restart from the neighbours' optima (same x_com and posture) alone.
    let only_continuation = Settings {
        pose: crate::pendulum::settings::PoseSettings {
            robust_starts: 0,
            ..s.pose.clone()
        },
        ..s.clone()
    };
    let at = |y: usize, st: Strategy| -> Option<&RobustPose> {
        let i = cells.iter().position(|&c| c == (y, st))?;
        first[i].as_ref()
    };
    let mut offered = 0;
    let second_points: Vec<RobustPoint> = cells
        .iter()
        .map(|&(y, st)| {
            let mut neighbours = Vec::new();
            for ny in [y.wrapping_sub(1), y + 1] {
                if let Some(r) = (ny < ys.len()).then(|| at(ny, st)).flatten() {
                    neighbours.push(FamilyCell::of(m, &r.pose.theta));
                }
            }
            offered += neighbours.len();
            let own = at(y, st).map(|r| FamilyCell::of(m, &r.pose.theta));
            let from = continuation_starts(m, &strategy_settings(s, st), own.as_ref(), &neighbours);
            RobustPoint {
                links,
                y_com: ys[y],
                strategy: st,
                settings: strategy_settings(&only_continuation, st),
                continuation: from,
            }
        })
        .collect();
    let second: Vec<Option<RobustPose>> =
        ctx.sweep("robust_poses_continued", &second_points, |p| {
            if p.continuation.is_empty() {
                return Ok(None);
            }
            search(p, &p.settings)
        })?;
    let continuation = Continuation {
        offered,
        started: second_points.iter().map(|p| p.continuation.len()).sum(),
    };
    let poses = first
        .into_iter()
        .zip(second)
        .zip(&cells)
        .map(|((a, b), &(y, _))| {
            let limited =
                |r: &Option<RobustPose>| r.as_ref().map_or(0, |r| r.horizon_limited_evaluations);
            let evals = |r: &Option<RobustPose>| r.as_ref().map_or(0, |r| r.evaluations);
            let (n, hl) = (evals(&a) + evals(&b), limited(&a) + limited(&b));
            let best = match (a, b) {
                (Some(a), Some(b)) => Some(if b.score < a.score { b } else { a }),
                (a, b) => a.or(b),
            };
            match best {
                Some(r) => PoseOut::of(r.pose, n, hl),
                None => PoseOut::failed(ys[y], "no admissible pose with a controller".into()),
            }
        })
        .collect();
    Ok((poses, continuation))
}

/// Neighbouring heights' optima offered as continuation starts, and those searched from
/// (the others lay within `continuation_radius` of a basin already searched).
#[derive(Debug, Clone, Copy, Default)]
struct Continuation {
    offered: usize,
    started: usize,
}

/// The bounds of every strategy at every pose, each with its limiting rules, the horizon
/// check and the peak ankle torque of the runs at the bounds.
fn bounds(
    ctx: &mut StudyContext,
    links: &str,
    m: &Model,
    s: &Settings,
    grid: &mut Grid,
) -> Result<()> {
    let cells: Vec<(Criterion, usize, Strategy)> = Grid::cells(grid.ny())
        .filter(|&(c, y)| grid.pose(c, y).error.is_none())
        .flat_map(|(c, y)| Strategy::ALL.map(|st| (c, y, st)))
        .collect();
    let bs = bound_settings(s);
    let by_strategy: Vec<Settings> = Strategy::ALL
        .iter()
        .map(|&st| strategy_settings(&bs, st))
        .collect();
    let of = |st: Strategy| &by_strategy[Strategy::ALL.iter().position(|x| *x == st).unwrap_or(0)];
    let points: Vec<BoundPoint> = cells
        .iter()
        .map(|&(c, y, st)| BoundPoint {
            links,
            theta: &grid.pose(c, y).theta,
            strategy: st,
            settings: of(st),
        })
        .collect();
    let bounds: Vec<BoundOut> = ctx.sweep("bounds", &points, |p| {
        let ctrl = Controller::design(m, p.theta, p.strategy, p.settings)?;
        let d = bounds_detail(m, &ctrl, p.settings, None)?;
        let b = d.bounds;
        let mut peak: f64 = 0.0;
        for pp in [b.p_plus, b.p_minus] {
            let r = run_impulse(m, &ctrl, p.settings, pp, SimOptions::default())?;
            peak = peak.max(r.max_abs_tau1);
        }
        Ok(BoundOut {
            bounds: b,
            limit_plus: d.limit_plus,
            limit_minus: d.limit_minus,
            horizon_limited: horizon_limited(m, &ctrl, p.settings, &d)?,
            peak_tau1: peak,
        })
    })?;
    for (&(c, y, st), b) in cells.iter().zip(bounds) {
        grid.set_bound(c, y, st, b);
    }
    Ok(())
}

/// A height without a pose has empty cells and its `error`, never NaN.
#[derive(Serialize, Deserialize)]
struct PoseRow {
    family: Criterion,
    y_com_target_m: f64,
    x_com_m: Option<f64>,
    y_com_m: Option<f64>,
    theta1_rad: Option<f64>,
    theta2_rad: Option<f64>,
    theta3_rad: Option<f64>,
    #[serde(rename = "effort_N2m2")]
    effort: Option<f64>,
    evaluations: usize,
    horizon_limited_evaluations: usize,
    error: Option<String>,
}

fn pose_rows(grid: &Grid) -> Vec<PoseRow> {
    Grid::cells(grid.ny())
        .map(|(c, y)| {
            let p = grid.pose(c, y);
            let ok = p.error.is_none();
            let th = |k: usize| p.theta.get(k).copied().filter(|_| ok);
            PoseRow {
                family: c,
                y_com_target_m: grid.ys[y],
                x_com_m: Some(p.x_com).filter(|_| ok),
                y_com_m: Some(p.y_com).filter(|_| ok),
                theta1_rad: th(0),
                theta2_rad: th(1),
                theta3_rad: th(2),
                effort: Some(p.effort).filter(|_| ok),
                evaluations: p.evaluations,
                horizon_limited_evaluations: p.horizon_limited_evaluations,
                error: p.error.clone(),
            }
        })
        .collect()
}

/// Fig. 4a: CoM locations; the CSV has the full poses.
fn write_poses(ctx: &mut StudyContext, grid: &Grid, s: &Settings) -> Result<()> {
    ctx.write_table("fig4a_poses.csv", &pose_rows(grid))?;
    let mut panel = Panel::new("Fig. 4a: optimal CoM locations", "x_com (m)", "y_com (m)");
    for c in Criterion::ALL {
        let pts = (0..grid.ny())
            .map(|y| grid.pose(c, y))
            .filter(|p| p.error.is_none())
            .map(|p| (p.x_com, p.y_com))
            .collect();
        panel = panel.series(Series::line_points(label(c), pts).color(c.index()));
    }
    panel = panel.vline(s.rot[0], "RoT").vline(s.rot[1], "RoT");
    ctx.caption(
        "fig4a_com.svg",
        "The CoM location of the optimal pose of each criterion at every CoM height, with the \
         region of tolerance's edges (RoT). The paper's Fig. 4a shows these locations for its \
         least-effort and robust poses.",
    );
    ctx.write_figure("fig4a_com.svg", &Figure::single(panel))
}

#[derive(Serialize, Deserialize)]
struct StickRow {
    family: Criterion,
    y_com_m: f64,
    joint_index: usize,
    x_m: f64,
    y_m: f64,
}

/// Fig. 4b: stick figures at the computed heights nearest to `stick_heights`.
fn write_sticks(
    ctx: &mut StudyContext,
    grid: &Grid,
    m: &Model,
    stick_heights: &[f64],
) -> Result<()> {
    let ys = &grid.ys;
    let nearest: Vec<usize> = stick_heights
        .iter()
        .map(|h| {
            (0..ys.len())
                .min_by(|&a, &b| (ys[a] - h).abs().total_cmp(&(ys[b] - h).abs()))
                .unwrap_or(0)
        })
        .collect();
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for c in Criterion::ALL {
        let mut panel =
            Panel::new(format!("Fig. 4b: {} poses", label(c)), "x (m)", "y (m)").equal_aspect();
        for (k, &y) in nearest.iter().enumerate() {
            let p = grid.pose(c, y);
            if p.error.is_some() {
                continue;
            }
            let joints = m.joint_positions(&p.theta)?;
            rows.extend(joints.iter().enumerate().map(|(j, q)| StickRow {
                family: c,
                y_com_m: ys[y],
                joint_index: j,
                x_m: q.x,
                y_m: q.y,
            }));
            let line = joints.iter().map(|q| (q.x, q.y)).collect();
            panel = panel
                .series(Series::line(format!("y_com {:.2} m", ys[y]), line).color(k))
                .series(Series::points("", vec![(p.x_com, p.y_com)]).color(k));
        }
        panels.push(panel.hline(0.0, "ground"));
    }
    ctx.write_table("fig4b_sticks.csv", &rows)?;
    ctx.caption(
        "fig4b_sticks.svg",
        "Stick figures of each criterion's optimal poses at a few CoM heights (dots: the CoM), \
         on equal axes. The paper's Fig. 4b draws the least-effort and robust poses the same way.",
    );
    let rows = panels.len().div_ceil(2) as u32;
    ctx.write_figure(
        "fig4b_sticks.svg",
        &Figure::grid("Fig. 4b: optimal poses (ankle at the origin)", 2, panels)
            .size(1120, 720 * rows + 40),
    )
}

#[derive(Serialize, Deserialize)]
struct BoundRow {
    pose_family: Criterion,
    strategy: Strategy,
    y_com_m: f64,
    p_plus_kgm_per_s: f64,
    p_minus_kgm_per_s: f64,
    /// The rule that failed the first impulse past each bound.
    limit_plus: Option<Failure>,
    limit_minus: Option<Failure>,
    horizon_limited: bool,
    #[serde(rename = "peak_abs_tau1_Nm")]
    peak_abs_tau1: f64,
}

fn bound_rows(grid: &Grid) -> Vec<BoundRow> {
    grid.bound_cells()
        .into_iter()
        .filter_map(|(c, y, st)| {
            let b = grid.bound(c, y, st)?;
            Some(BoundRow {
                pose_family: c,
                strategy: st,
                y_com_m: grid.ys[y],
                p_plus_kgm_per_s: b.bounds.p_plus,
                p_minus_kgm_per_s: b.bounds.p_minus,
                limit_plus: b.limit_plus,
                limit_minus: b.limit_minus,
                horizon_limited: b.horizon_limited,
                peak_abs_tau1: b.peak_tau1,
            })
        })
        .collect()
}

/// The robust pose the paper evaluates a strategy at: its own, except ATR at LQR's ("its optimal
/// poses are the same as the robustness optimizing poses for normal LQR controllers").
fn paper_pose(st: Strategy) -> Criterion {
    match st {
        Strategy::Atr => Criterion::Robust(Strategy::Lqr),
        other => Criterion::Robust(other),
    }
}

/// Fig. 4c-f: the bounds of every strategy at the poses of each criterion.
fn write_bounds(ctx: &mut StudyContext, grid: &Grid) -> Result<()> {
    let rows = bound_rows(grid);
    ctx.write_table("fig4_bounds.csv", &rows)?;
    // One panel per pose choice: each strategy at its own robust pose, then each criterion.
    let strat_series = |title: &str, pose_of: &dyn Fn(Strategy) -> Criterion| {
        let mut panel = Panel::new(title, "y_com (m)", "impulse bound (kg m/s)");
        for (k, st) in Strategy::ALL.into_iter().enumerate() {
            let c = pose_of(st);
            let of = |f: fn(&Bounds) -> f64| {
                (0..grid.ny())
                    .filter_map(|y| grid.bounds_at(c, y, st).map(|b| (grid.ys[y], f(&b))))
                    .collect()
            };
            let name = st.name().to_uppercase();
            panel = panel
                .series(Series::line(format!("{name} p+"), of(|b| b.p_plus)).color(k))
                .series(Series::dashed(format!("{name} p-"), of(|b| b.p_minus)).color(k));
        }
        panel
    };
    let mut panels = vec![strat_series(
        "Fig. 4c: each at its robust pose (ATR at LQR's)",
        &paper_pose,
    )];
    let titles = [
        "Fig. 4d: least-effort poses",
        "Fig. 4e: LQR-robust poses",
        "Fig. 4e': ATR-robust poses",
        "Fig. 4f: UTR-robust poses",
    ];
    for (title, c) in titles.into_iter().zip(Criterion::ALL) {
        panels.push(strat_series(title, &move |_| c));
    }
    ctx.caption(
        "fig4cf_bounds.svg",
        "Impulse bounds p+ (solid) and p- (dashed) of LQR, ATR and UTR against the CoM height, \
         one panel per pose choice. The paper's Figs. 4c-f show the same bounds; its gains over \
         LQR are in fig4_gains.svg.",
    );
    ctx.write_figure(
        "fig4cf_bounds.svg",
        &Figure::grid("Fig. 4c-f: perturbation bounds", 2, panels),
    )
}

/// The gains over LQR behind the claims of Figs. 4d-f, against the paper's ranges.
fn write_gains(ctx: &mut StudyContext, grid: &Grid, paper: &Paper) -> Result<()> {
    let [lo, hi] = paper.gain_over_lqr_percent;
    let ranges = [
        ("Fig. 4d", paper.gain_sse_percent),
        ("Fig. 4e", paper.gain_lqr_pose_percent),
        ("abstract", [lo, hi]),
        ("Fig. 4f", [lo, paper.gain_utr_pose_max_percent]),
    ];
    let mut panels = Vec::new();
    for (c, (fig, [plo, phi])) in Criterion::ALL.into_iter().zip(ranges) {
        let mut panel = Panel::new(
            format!("{} poses", label(c)),
            "y_com (m)",
            "gain over LQR at the same pose (%)",
        )
        .paper_hband(plo, phi, format!("paper ({fig}): {plo:.0}-{phi:.0} %"));
        for (k, st) in [Strategy::Atr, Strategy::Utr].into_iter().enumerate() {
            let of = |f: fn(&Bounds, &Bounds) -> (f64, f64)| -> Vec<(f64, f64)> {
                (0..grid.ny())
                    .filter_map(|y| {
                        let b = grid.bounds_at(c, y, st)?;
                        let l = grid.bounds_at(c, y, Strategy::Lqr)?;
                        let (a, r) = f(&b, &l);
                        (r > 0.0).then(|| (grid.ys[y], gain_percent(a, r)))
                    })
                    .collect()
            };
            let name = st.name().to_uppercase();
            panel = panel
                .series(
                    Series::line_points(format!("{name} p+"), of(|b, l| (b.p_plus, l.p_plus)))
                        .color(k + 1),
                )
                .series(
                    Series::new(
                        format!("{name} |p-|"),
                        of(|b, l| (-b.p_minus, -l.p_minus)),
                        Style::Dashed,
                    )
                    .color(k + 1),
                );
        }
        panels.push(panel);
    }
    ctx.caption(
        "fig4_gains.svg",
        &format!(
            "How much larger an impulse ATR and UTR take than LQR at the same pose, per pose \
             family, with the paper's range shaded: {lo:.0}-{hi:.0} % over all poses (abstract), \
             {:.0}-{:.0} % at least-effort poses (Fig. 4d), {:.0}-{:.0} % at LQR-robust poses \
             (Fig. 4e), up to {:.0} % at UTR-robust poses (Fig. 4f).",
            paper.gain_sse_percent[0],
            paper.gain_sse_percent[1],
            paper.gain_lqr_pose_percent[0],
            paper.gain_lqr_pose_percent[1],
            paper.gain_utr_pose_max_percent
        ),
    );
    ctx.write_figure(
        "fig4_gains.svg",
        &Figure::grid("Fig. 4: gains over LQR against the paper's", 2, panels),
    )
}

#[derive(Serialize, Deserialize)]
struct TradeoffRow {
    strategy: Strategy,
    pose_family: Criterion,
    y_com_m: f64,
    #[serde(rename = "effort_N2m2")]
    effort: f64,
    min_bound_kgm_per_s: f64,
}

/// Fig. 6: the smaller bound against the steady-state effort.
fn write_tradeoff(ctx: &mut StudyContext, grid: &Grid) -> Result<()> {
    let mut rows = Vec::new();
    let mut panel = Panel::new(
        "Fig. 6: smaller bound vs steady-state effort",
        "steady-state effort Phi^T Phi (N^2 m^2)",
        "min(p+, |p-|) (kg m/s)",
    );
    let poses = [
        Criterion::Robust(Strategy::Atr),
        Criterion::Robust(Strategy::Utr),
        Criterion::Sse,
    ];
    let mut k = 0;
    for st in [Strategy::Atr, Strategy::Utr, Strategy::Lqr] {
        for c in poses {
            let start = rows.len();
            rows.extend((0..grid.ny()).filter_map(|y| {
                let b = grid.bounds_at(c, y, st)?;
                Some(TradeoffRow {
                    strategy: st,
                    pose_family: c,
                    y_com_m: grid.ys[y],
                    effort: grid.pose(c, y).effort,
                    min_bound_kgm_per_s: b.min_magnitude(),
                })
            }));
            let pts = rows[start..]
                .iter()
                .map(|r| (r.effort, r.min_bound_kgm_per_s))
                .collect();
            let name = format!("{} str., {} pose", st.name().to_uppercase(), label(c));
            // The heights are not ordered along the effort: markers only, colour by pose,
            // shape by strategy.
            let shape = [Marker::Circle, Marker::Triangle, Marker::Square][k / poses.len()];
            panel = panel.series(
                Series::points(name, pts)
                    .color(k % poses.len())
                    .marker(shape),
            );
            k += 1;
        }
    }
    ctx.write_table("fig6_effort_bound.csv", &rows)?;
    ctx.caption(
        "fig6_tradeoff.svg",
        "The smaller impulse bound against the steady-state effort, one marker per CoM height, \
         for each strategy (shape) at each pose family (colour). The paper's Fig. 6 shows the \
         same trade-off: more robust poses cost more effort.",
    );
    ctx.write_figure("fig6_tradeoff.svg", &Figure::single(panel))
}

#[derive(Serialize, Deserialize)]
struct IntervalRow {
    pose_family: Criterion,
    strategy: Strategy,
    y_com_m: f64,
    direction: &'static str,
    bisected_bound_kgm_per_s: f64,
    first_failed_grid_impulse_kgm_per_s: Option<f64>,
    /// Space-separated impulses.
    recovered_above_it_kgm_per_s: String,
}

/// The grid check of [`IntervalCheck`]: `bound_intervals.csv` and a claims row.
fn interval_check(
    ctx: &mut StudyContext,
    cfg: &Config,
    ic: &IntervalCheck,
    m: &Model,
    grid: &Grid,
) -> Result<()> {
    let bs = bound_settings(&cfg.settings);
    let mut cases = Vec::new();
    for &c in &ic.families {
        for y in 0..grid.ny() {
            for st in Strategy::ALL {
                let Some(b) = grid.bounds_at(c, y, st) else {
                    continue;
                };
                for (sign, bound) in [(1.0, b.p_plus), (-1.0, b.p_minus)] {
                    cases.push((c, y, st, sign, bound));
                }
            }
        }
    }
    let points: Vec<IntervalPoint> = cases
        .iter()
        .map(|&(c, y, st, sign, bound)| IntervalPoint {
            links: &cfg.model.links,
            theta: &grid.pose(c, y).theta,
            strategy: st,
            sign,
            upto: (ic.range * bound.abs()).max(ic.step),
            step: ic.step,
            settings: &bs,
        })
        .collect();
    let outs: Vec<IntervalOut> = ctx.sweep("interval_check", &points, |p| {
        let ctrl = Controller::design(m, p.theta, p.strategy, p.settings)?;
        let scan = scan_impulses(m, &ctrl, p.settings, p.sign, p.step, p.upto)?;
        Ok(IntervalOut {
            breaks: interval_breaks(&scan),
            trials: scan.len(),
        })
    })?;
    let mut rows = Vec::new();
    let mut broken = Vec::new();
    for (&(c, y, st, sign, bound), o) in cases.iter().zip(&outs) {
        // Signed like the bound (backward impulses negative); the scan works in magnitudes.
        let first_failure = o.breaks.first_failure.map(|f| sign * f);
        let above: Vec<String> = o
            .breaks
            .succeeded_above
            .iter()
            .map(|p| format!("{}", sign * p))
            .collect();
        if !above.is_empty() {
            broken.push(format!(
                "{c} pose {:.2} m, {} {}: fails at {}, recovers {}",
                grid.ys[y],
                st.name().to_uppercase(),
                if sign > 0.0 { "p+" } else { "p-" },
                first_failure.unwrap_or(f64::NAN),
                above.join(", ")
            ));
        }
        rows.push(IntervalRow {
            pose_family: c,
            strategy: st,
            y_com_m: grid.ys[y],
            direction: if sign > 0.0 { "forward" } else { "backward" },
            bisected_bound_kgm_per_s: bound,
            first_failed_grid_impulse_kgm_per_s: first_failure,
            recovered_above_it_kgm_per_s: above.join(" "),
        });
    }
    ctx.write_table("bound_intervals.csv", &rows)?;
    let trials: usize = outs.iter().map(|o| o.trials).sum();
    ctx.claim(interval_claim(ic, outs.len(), trials, &broken));
    Ok(())
}

fn interval_claim(ic: &IntervalCheck, checked: usize, trials: usize, broken: &[String]) -> Claim {
    let families: Vec<&str> = ic.families.iter().map(|c| c.name()).collect();
    claim(
        "atr_impulse_interval",
        "the impulses a strategy recovers from form an interval around 0, so bisection finds the \
         bound (docs/conventions.md's assumption, not the paper's claim)",
        "-",
        if broken.is_empty() {
            format!(
                "an interval on a {} kg m/s grid up to {}x the bound in all {checked} cases \
                 (poses: {}; {trials} runs)",
                ic.step,
                ic.range,
                families.join(", ")
            )
        } else {
            format!(
                "not an interval in {} of {checked} cases: {}",
                broken.len(),
                broken.join("; ")
            )
        },
        verdict(checked > 0, broken.is_empty()),
    )
    .kind(ClaimKind::Check)
    .table("bound_intervals.csv")
}

#[derive(Debug, Serialize)]
struct RulePoint<'a> {
    links: &'a str,
    theta: &'a [f64],
    strategy: Strategy,
    guess: Bounds,
    settings: &'a Settings,
}

#[derive(Serialize, Deserialize)]
struct RuleRow {
    reading: String,
    pose_family: Criterion,
    strategy: Strategy,
    y_com_m: f64,
    direction: &'static str,
    bound_kgm_per_s: f64,
    limit: Option<Failure>,
    bound_again_kgm_per_s: f64,
    limit_again: Option<Failure>,
    shift_kgm_per_s: f64,
}

impl RuleRow {
    fn shift(&self) -> f64 {
        self.shift_kgm_per_s
    }

    /// "UTR p+ at the least effort (SSE) poses, 0.56 m", for the claims.
    fn label(&self) -> String {
        let side = if self.direction == "forward" {
            "p+"
        } else {
            "p-"
        };
        format!(
            "{} {side} at the {} poses, {:.2} m",
            self.strategy.name().to_uppercase(),
            label(self.pose_family),
            self.y_com_m
        )
    }
}

/// The check of [`FailureRuleCheck`]: `failure_rules.csv` and one claims row per rule.
fn failure_rule_check(
    ctx: &mut StudyContext,
    cfg: &Config,
    rc: &FailureRuleCheck,
    m: &Model,
    grid: &Grid,
) -> Result<()> {
    let mut readings = vec![RuleReading::FootHeld];
    readings.extend(
        rc.max_link_angles
            .iter()
            .map(|&a| RuleReading::MaxLinkAngle(a)),
    );
    if rc.body_on_ground {
        readings.extend([RuleReading::OnGround, RuleReading::FootHeldOnGround]);
    }
    let base = bound_settings(&cfg.settings);
    // Per reading, per strategy in `Strategy::ALL` order.
    let settings: Vec<Vec<Settings>> = readings
        .iter()
        .map(|r| {
            let s = r.settings(&base);
            Strategy::ALL.map(|st| strategy_settings(&s, st)).to_vec()
        })
        .collect();
    let mut cells = Vec::new();
    for (ri, _) in readings.iter().enumerate() {
        for &c in &rc.families {
            for y in 0..grid.ny() {
                for (si, st) in Strategy::ALL.into_iter().enumerate() {
                    if let Some(b) = grid.bound(c, y, st) {
                        cells.push((ri, c, y, st, si, b));
                    }
                }
            }
        }
    }
    let points: Vec<RulePoint> = cells
        .iter()
        .map(|&(ri, c, y, st, si, b)| RulePoint {
            links: &cfg.model.links,
            theta: &grid.pose(c, y).theta,
            strategy: st,
            guess: b.bounds,
            settings: &settings[ri][si],
        })
        .collect();
    let outs: Vec<crate::pendulum::BoundsDetail> =
        ctx.sweep("failure_rule_check", &points, |p| {
            let ctrl = Controller::design(m, p.theta, p.strategy, p.settings)?;
            Ok(bounds_detail(m, &ctrl, p.settings, Some(p.guess))?)
        })?;
    // Rows reading by reading (the order of `cells`), each reading's a contiguous span.
    let mut rows = Vec::new();
    let mut spans = Vec::new();
    for (ri, reading) in readings.iter().enumerate() {
        let name = reading.name();
        let start = rows.len();
        for (&(_, c, y, st, _, b), d) in cells.iter().zip(&outs).filter(|(k, _)| k.0 == ri) {
            let sides = [
                (
                    "forward",
                    b.bounds.p_plus,
                    b.limit_plus,
                    d.bounds.p_plus,
                    d.limit_plus,
                ),
                (
                    "backward",
                    b.bounds.p_minus,
                    b.limit_minus,
                    d.bounds.p_minus,
                    d.limit_minus,
                ),
            ];
            for (direction, bound, limit, again, limit_again) in sides {
                rows.push(RuleRow {
                    reading: name.clone(),
                    pose_family: c,
                    strategy: st,
                    y_com_m: grid.ys[y],
                    direction,
                    bound_kgm_per_s: bound,
                    limit,
                    bound_again_kgm_per_s: again,
                    limit_again,
                    shift_kgm_per_s: again - bound,
                });
            }
        }
        spans.push(start..rows.len());
    }
    ctx.write_table("failure_rules.csv", &rows)?;
    let names: Vec<String> = readings.iter().map(|r| r.name()).collect();
    write_rule_shifts(ctx, &names, &rows)?;
    let tol = RuleTolerance {
        percent: rc.tolerance_percent,
        p_tol: cfg.settings.p_tol,
    };
    // A reading's rows, found by the reading (each was bisected once, so once in `readings`).
    let rows_of = |r: RuleReading| {
        readings
            .iter()
            .position(|x| *x == r)
            .map(|i| &rows[spans[i].clone()])
    };
    ctx.claim(lift_off_claim(
        &rc.families,
        tol,
        rows_of(RuleReading::FootHeld).unwrap_or_default(),
    ));
    let mut by_rule: Vec<(String, &[RuleRow])> = rc
        .max_link_angles
        .iter()
        .filter_map(|&a| {
            Some((
                format!("at {a} rad"),
                rows_of(RuleReading::MaxLinkAngle(a))?,
            ))
        })
        .collect();
    if let Some(on_ground) = rows_of(RuleReading::OnGround) {
        by_rule.push((
            "with the body-on-ground rule instead".to_string(),
            on_ground,
        ));
    }
    ctx.claim(link_angle_claim(
        &rc.families,
        tol,
        cfg.settings.max_link_angle,
        &by_rule,
    ));
    if let Some(both) = rows_of(RuleReading::FootHeldOnGround) {
        ctx.claim(both_rules_claim(tol, both));
    }
    Ok(())
}

/// `failure_rules.svg`: how far each bound moves under each reading, one panel per strategy and
/// direction, one point per pose family and height.
fn write_rule_shifts(ctx: &mut StudyContext, readings: &[String], rows: &[RuleRow]) -> Result<()> {
    let mut panels = Vec::new();
    for st in Strategy::ALL {
        for (direction, side) in [("forward", "p+"), ("backward", "p-")] {
            let mut panel = Panel::new(
                format!("{} {side}", st.name().to_uppercase()),
                "y_com (m)",
                "shift of the bound (kg m/s)",
            );
            // At least +-1 kg m/s, so shifts of bisection-tolerance size sit on zero instead of
            // filling a panel of their own.
            let (lo, hi) = rows
                .iter()
                .filter(|r| r.strategy == st && r.direction == direction)
                .map(|r| r.shift())
                .filter(|d| d.is_finite())
                .fold((-1.0_f64, 1.0_f64), |(lo, hi), d| (lo.min(d), hi.max(d)));
            let pad = 0.05 * (hi - lo);
            panel = panel.y_range(lo - pad, hi + pad);
            for (k, reading) in readings.iter().enumerate() {
                let points = rows
                    .iter()
                    .filter(|r| {
                        &r.reading == reading && r.strategy == st && r.direction == direction
                    })
                    .map(|r| (r.y_com_m, r.shift()))
                    .collect();
                // Readings often move a bound alike: shapes keep coinciding points apart.
                let shape = MARKERS[k % MARKERS.len()];
                panel = panel.series(
                    Series::points(reading.as_str(), points)
                        .color(k)
                        .marker(shape),
                );
            }
            panels.push(panel.hline(0.0, ""));
        }
    }
    ctx.caption(
        "failure_rules.svg",
        "How far each impulse bound moves when it is bisected again under another reading of \
         the failure rules the paper does not state (failure_rules.csv): the foot held, a later \
         link-angle limit, a fall only where the body meets the ground. One point per pose \
         family and CoM height; at zero the study's rule does not decide the bound (each axis \
         spans at least +-1 kg m/s, so shifts of the bisection tolerance's size sit on zero). A \
         shift of the backward bound p- below zero is a larger backward push recovered.",
    );
    ctx.write_figure(
        "failure_rules.svg",
        &Figure::grid(
            "Failure rules: the shift of each bound under other readings",
            2,
            panels,
        ),
    )
}

/// `settings` with the foot and the Region of Trust scaled about the ankle by `k`.
fn scaled_foot(settings: &Settings, k: f64) -> Settings {
    Settings {
        foot: settings.foot.map(|x| k * x),
        rot: settings.rot.map(|x| k * x),
        ..settings.clone()
    }
}

#[derive(Serialize)]
struct FootPoint<'a> {
    links: &'a str,
    theta: &'a [f64],
    strategy: Strategy,
    settings: &'a Settings,
}

/// One row of `foot_size.csv`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct FootRow {
    scale: f64,
    rot_min_m: f64,
    rot_max_m: f64,
    y_com_m: f64,
    x_com_m: f64,
    strategy: Strategy,
    p_plus_kgm_per_s: f64,
    p_minus_kgm_per_s: f64,
    range_kgm_per_s: f64,
}

/// The check of [`FootSizeCheck`]: `foot_size.csv`, `foot_size.svg` and the claim
/// `atr_foot_size`.
fn foot_size_check(
    ctx: &mut StudyContext,
    cfg: &Config,
    fc: &FootSizeCheck,
    m: &Model,
    grid: &Grid,
) -> Result<()> {
    let base = bound_settings(&cfg.settings);
    // Per scale, per strategy in `Strategy::ALL` order.
    let settings: Vec<Vec<Settings>> = fc
        .scales
        .iter()
        .map(|&k| {
            let s = scaled_foot(&base, k);
            Strategy::ALL.map(|st| strategy_settings(&s, st)).to_vec()
        })
        .collect();
    // A pose whose CoM lies outside the scaled RoT cannot stand still there: left out.
    let mut cells = Vec::new();
    for (ki, s) in settings.iter().enumerate() {
        for y in 0..grid.ny() {
            let pose = grid.pose(Criterion::Sse, y);
            let [lo, hi] = s[0].rot;
            if pose.error.is_none() && pose.x_com > lo && pose.x_com < hi {
                for (si, st) in Strategy::ALL.into_iter().enumerate() {
                    cells.push((ki, y, si, st));
                }
            }
        }
    }
    let points: Vec<FootPoint> = cells
        .iter()
        .map(|&(ki, y, si, st)| FootPoint {
            links: &cfg.model.links,
            theta: &grid.pose(Criterion::Sse, y).theta,
            strategy: st,
            settings: &settings[ki][si],
        })
        .collect();
    let outs: Vec<Bounds> = ctx.sweep("foot_size_check", &points, |p| {
        let ctrl = Controller::design(m, p.theta, p.strategy, p.settings)?;
        Ok(bounds_detail(m, &ctrl, p.settings, None)?.bounds)
    })?;
    let rows: Vec<FootRow> = cells
        .iter()
        .zip(&outs)
        .map(|(&(ki, y, si, st), b)| {
            let [lo, hi] = settings[ki][si].rot;
            FootRow {
                scale: fc.scales[ki],
                rot_min_m: lo,
                rot_max_m: hi,
                y_com_m: grid.ys[y],
                x_com_m: grid.pose(Criterion::Sse, y).x_com,
                strategy: st,
                p_plus_kgm_per_s: b.p_plus,
                p_minus_kgm_per_s: b.p_minus,
                range_kgm_per_s: b.p_plus - b.p_minus,
            }
        })
        .collect();
    ctx.write_table("foot_size.csv", &rows)?;
    let cmp = foot_comparisons(&fc.scales, &rows);
    write_foot_size(ctx, &cmp, &rows)?;
    ctx.claim(foot_size_claim(&cmp));
    if let Some(why) = foot_size_why(&cmp, &rows) {
        ctx.explain("atr_foot_size", &why);
    }
    Ok(())
}

/// The heights of `rows`, ascending, each once.
fn foot_heights(rows: &[FootRow]) -> Vec<f64> {
    let mut ys: Vec<f64> = rows.iter().map(|r| r.y_com_m).collect();
    ys.sort_by(f64::total_cmp);
    ys.dedup();
    ys
}

/// Where UTR's range is the larger, scale by scale, as runs of neighbouring heights: the
/// crossing depends on the height.
fn foot_size_why(cmp: &[FootComparison], rows: &[FootRow]) -> Option<String> {
    let ys = foot_heights(rows);
    let parts: Vec<String> = cmp
        .iter()
        .filter(|c| c.heights > 0)
        .map(|c| {
            // Runs of consecutive heights (in the swept order) where UTR's range is larger.
            let mut runs: Vec<(f64, f64)> = Vec::new();
            let mut open = false;
            for &y in &ys {
                let utr = c.utr_larger_at.contains(&y);
                match (utr, open, runs.last_mut()) {
                    (true, true, Some(last)) => last.1 = y,
                    (true, _, _) => runs.push((y, y)),
                    _ => {}
                }
                open = utr;
            }
            let at = if runs.is_empty() {
                "nowhere".to_string()
            } else {
                runs.iter()
                    .map(|&(a, b)| {
                        if a == b {
                            format!("{a:.2} m")
                        } else {
                            format!("{a:.2}-{b:.2} m")
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            format!("x{}: {at}", c.scale)
        })
        .collect();
    (!parts.is_empty()).then(|| {
        format!(
            "Where UTR's range is the larger, by the scale of the foot: {}. The upright poses \
             cross first: the claim's scale is a matter of the height, and the paper names \
             neither.",
            parts.join("; ")
        )
    })
}

/// At one scale: at how many heights ATR's range beats UTR's and at which UTR's beats ATR's
/// (ties counted in neither), out of how many heights both were run.
#[derive(Debug, Clone, PartialEq)]
struct FootComparison {
    scale: f64,
    atr_larger: usize,
    utr_larger_at: Vec<f64>,
    heights: usize,
}

impl FootComparison {
    fn utr_larger(&self) -> usize {
        self.utr_larger_at.len()
    }
}

fn foot_comparisons(scales: &[f64], rows: &[FootRow]) -> Vec<FootComparison> {
    let mut sorted: Vec<f64> = scales.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    sorted
        .into_iter()
        .map(|k| {
            let at = |st: Strategy| {
                rows.iter()
                    .filter(move |r| r.scale == k && r.strategy == st)
                    .map(|r| (r.y_com_m.to_bits(), r.range_kgm_per_s))
            };
            let utr: std::collections::HashMap<u64, f64> = at(Strategy::Utr).collect();
            let (mut a, mut u, mut n) = (0, Vec::new(), 0);
            for (y, ra) in at(Strategy::Atr) {
                if let Some(&ru) = utr.get(&y) {
                    n += 1;
                    a += usize::from(ra > ru);
                    if ru > ra {
                        u.push(f64::from_bits(y));
                    }
                }
            }
            FootComparison {
                scale: k,
                atr_larger: a,
                utr_larger_at: u,
                heights: n,
            }
        })
        .collect()
}

/// `foot_size.svg`: at how many heights each strategy's range is the larger, against the
/// foot's scale, and ATR's and UTR's ranges at every height.
fn write_foot_size(ctx: &mut StudyContext, cmp: &[FootComparison], rows: &[FootRow]) -> Result<()> {
    let share = |f: fn(&FootComparison) -> usize| {
        cmp.iter()
            .filter(|c| c.heights > 0)
            .map(|c| (c.scale, 100.0 * f(c) as f64 / c.heights as f64))
            .collect()
    };
    let counts = Panel::new(
        "Which strategy recovers the wider range of impulses",
        "scale of the foot and the RoT (the paper's = 1)",
        "heights where it is larger (%)",
    )
    .series(Series::line_points("ATR larger", share(|c| c.atr_larger)).color(1))
    .series(Series::line_points("UTR larger", share(FootComparison::utr_larger)).color(2))
    .vline(1.0, "the paper's foot")
    .y_range(0.0, 100.0);
    let mut ranges = Panel::new(
        "Range p+ - p- at the least-effort poses",
        "scale of the foot and the RoT (the paper's = 1)",
        "range of impulses recovered (kg m/s)",
    );
    // Three heights (lowest, middle, highest) keep the panel readable; the CSV has all.
    let ys = foot_heights(rows);
    let picks: Vec<f64> = match ys.len() {
        0 => Vec::new(),
        n => {
            let mut p = vec![ys[0], ys[n / 2], ys[n - 1]];
            p.dedup();
            p
        }
    };
    for (k, st) in Strategy::ALL.into_iter().enumerate() {
        for (j, &y) in picks.iter().enumerate() {
            let points = rows
                .iter()
                .filter(|r| r.strategy == st && r.y_com_m == y)
                .map(|r| (r.scale, r.range_kgm_per_s))
                .collect();
            let name = format!("{} at {y:.2} m", st.name().to_uppercase());
            let style = [Style::Line, Style::Dashed, Style::LinePoints][j % 3];
            ranges = ranges.series(Series::new(name, points, style).color(k));
        }
    }
    ctx.caption(
        "foot_size.svg",
        "The paper's Sec. VI: ATR outperforms UTR on a small base of support, UTR has the \
         bigger robustness margin on a large one. The foot and the Region of Trust are scaled \
         about the ankle; at the least-effort poses (which do not depend on the foot) the \
         range of impulses recovered, p+ - p-, is bisected again for every strategy \
         (foot_size.csv). Left: the share of heights at which each strategy's range is the \
         larger; right: the ranges at the lowest, middle and highest height.",
    );
    ctx.write_figure(
        "foot_size.svg",
        &Figure::grid(
            "Sec. VI: ATR against UTR on smaller and larger feet",
            2,
            vec![counts, ranges],
        ),
    )
}

/// "ATR outperforms UTR for a small base of support, UTR for a large one": at the smallest
/// scale ATR's range is the larger at more than half of the heights, and at the largest UTR's.
fn foot_size_claim(cmp: &[FootComparison]) -> Claim {
    let run: Vec<&FootComparison> = cmp.iter().filter(|c| c.heights > 0).collect();
    let text = |c: &FootComparison| {
        format!(
            "x{}: ATR larger at {} of {} heights, UTR at {}",
            c.scale,
            c.atr_larger,
            c.heights,
            c.utr_larger()
        )
    };
    let (ours, holds) = match (run.first(), run.last()) {
        (Some(small), Some(large)) if run.len() >= 2 => {
            let holds =
                2 * small.atr_larger > small.heights && 2 * large.utr_larger() > large.heights;
            let cross = run.iter().find(|c| 2 * c.utr_larger() > c.heights).map_or(
                "UTR's range is the larger at no scale".to_string(),
                |c| {
                    format!(
                        "UTR's range is the larger at most heights from x{}",
                        c.scale
                    )
                },
            );
            (
                format!(
                    "{}; {cross}",
                    run.iter().map(|c| text(c)).collect::<Vec<_>>().join("; ")
                ),
                Some(holds),
            )
        }
        _ => ("fewer than two scales run".to_string(), None),
    };
    claim(
        "atr_foot_size",
        "Sec. VI: ATR outperforms UTR for a small base of support; UTR has the bigger \
         robustness margin (range p+ - p- at the least-effort poses) for a large one (each at \
         more than half of the heights, at the smallest and the largest scale swept)",
        "ATR on small feet, UTR on large",
        ours,
        verdict(holds.is_some(), holds.unwrap_or(false)),
    )
    .table("foot_size.csv")
    .figure("foot_size.svg")
}

/// When a bound counts as moved: by more than `percent` of itself and more than `2 p_tol`.
#[derive(Debug, Clone, Copy)]
struct RuleTolerance {
    percent: f64,
    p_tol: f64,
}

impl RuleTolerance {
    fn moved(self, k: &RuleRow) -> bool {
        let d = k.shift().abs();
        d > 2.0 * self.p_tol && d > self.percent / 100.0 * k.bound_kgm_per_s.abs()
    }
}

/// How the bounds moved under one reading: how many moved, the first few, the largest shift.
fn rule_moves(tol: RuleTolerance, cases: &[RuleRow]) -> (usize, String) {
    let moved: Vec<&RuleRow> = cases.iter().filter(|k| tol.moved(k)).collect();
    let largest = cases
        .iter()
        .max_by(|a, b| a.shift().abs().total_cmp(&b.shift().abs()))
        .filter(|k| k.shift() != 0.0);
    let Some(k) = largest else {
        return (0, "every bound is the same number".to_string());
    };
    let name = |l: Option<Failure>| l.map_or("none (p_max recovered)", Failure::name);
    let mut text = if moved.is_empty() {
        format!("none moves by more than {}% (and 2 p_tol)", tol.percent)
    } else {
        format!(
            "{} of {} move by more than {}% (and 2 p_tol)",
            moved.len(),
            cases.len(),
            tol.percent
        )
    };
    text.push_str(&format!(
        "; the largest shift is {:+.3} kg m/s ({}: {:.2}, limited by {}, -> {:.2}, then by {})",
        k.shift(),
        k.label(),
        k.bound_kgm_per_s,
        name(k.limit),
        k.bound_again_kgm_per_s,
        name(k.limit_again)
    ));
    (moved.len(), text)
}

/// Where the bounds that move under one reading lie, how they move and what ends them before
/// and after: the Why of a failure-rule check (None when nothing moves).
fn moves_why(tol: RuleTolerance, reading: &str, cases: &[RuleRow]) -> Option<String> {
    let moved: Vec<&RuleRow> = cases.iter().filter(|k| tol.moved(k)).collect();
    if moved.is_empty() {
        return None;
    }
    let name = |l: Option<Failure>| l.map_or("none (p_max recovered)", Failure::name);
    let sides = crate::report::counted(moved.iter().map(|k| {
        let side = if k.direction == "forward" { "p+" } else { "p-" };
        format!("{} {side}", k.strategy.name().to_uppercase())
    }));
    let (y_lo, y_hi) = moved
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| {
            (lo.min(k.y_com_m), hi.max(k.y_com_m))
        });
    let mut families: Vec<String> = Vec::new();
    for k in &moved {
        let f = label(k.pose_family);
        if !families.contains(&f) {
            families.push(f);
        }
    }
    let (d_lo, d_hi) = moved
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| {
            (lo.min(k.shift()), hi.max(k.shift()))
        });
    let farther = moved
        .iter()
        .filter(|k| k.bound_again_kgm_per_s.abs() > k.bound_kgm_per_s.abs())
        .count();
    let how = match farther {
        f if f == moved.len() => "each a larger push recovered",
        0 => "each a smaller push recovered",
        _ => "some a larger push recovered, some a smaller",
    };
    let range = |lo: String, hi: String| {
        if lo == hi {
            lo
        } else {
            format!("{lo} to {hi}")
        }
    };
    let heights = range(format!("{y_lo:.2}"), format!("{y_hi:.2}"));
    let shifts = range(format!("{d_lo:+.2}"), format!("{d_hi:+.2}"));
    let which = if moved.len() == 1 {
        "the one bound that moves is".to_string()
    } else {
        format!("the {} bounds that move are", moved.len())
    };
    Some(format!(
        "{reading}, {which} {sides}, at CoM heights {heights} m, at the {} poses, {how} \
         (shifts {shifts} kg m/s). Under the study's rules they end by {}; under this reading \
         by {}.",
        families.join(", "),
        crate::report::counted(moved.iter().map(|k| name(k.limit).to_string())),
        crate::report::counted(moved.iter().map(|k| name(k.limit_again).to_string())),
    ))
}

fn families_named(families: &[Criterion]) -> String {
    families
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

fn limited_by(cases: &[RuleRow], f: Failure) -> usize {
    cases.iter().filter(|k| k.limit == Some(f)).count()
}

fn lift_off_claim(families: &[Criterion], tol: RuleTolerance, cases: &[RuleRow]) -> Claim {
    let (moved, text) = rule_moves(tol, cases);
    let mut c = claim(
        "atr_rule_lift_off",
        "the rule that the feet keep contact (fy > 0; the paper assumes the foot does not lift \
         off and states no test) decides no bound: with the foot held, the same bounds",
        "-",
        format!(
            "{} of {} bounds at the {} poses end in lost contact; with the foot held {text}",
            limited_by(cases, Failure::GroundContactLost),
            cases.len(),
            families_named(families)
        ),
        verdict(!cases.is_empty(), moved == 0),
    )
    .kind(ClaimKind::Check)
    .table("failure_rules.csv")
    .figure("failure_rules.svg");
    if let Some(why) = moves_why(tol, "With the foot held", cases) {
        c.explain(&why);
    }
    c
}

/// `by_rule`: each other fall rule's rows, after the words that name it.
fn link_angle_claim(
    families: &[Criterion],
    tol: RuleTolerance,
    limit: f64,
    by_rule: &[(String, &[RuleRow])],
) -> Claim {
    let mut parts = Vec::new();
    let mut any_moved = false;
    let mut compared = false;
    for (rule, cases) in by_rule {
        let (moved, text) = rule_moves(tol, cases);
        any_moved |= moved > 0;
        compared |= !cases.is_empty();
        parts.push(format!("{rule} {text}"));
    }
    let first = by_rule.first().map_or(&[][..], |(_, c)| *c);
    let mut c = claim(
        "atr_rule_link_angle",
        &format!(
            "the fall rule's link-angle limit ({limit:.4} rad; the paper gives none) decides no \
             bound: with a larger limit, the same bounds"
        ),
        "-",
        format!(
            "{} of {} bounds at the {} poses end at the limit; {}",
            limited_by(first, Failure::LinkAngle),
            first.len(),
            families_named(families),
            parts.join("; ")
        ),
        verdict(compared, !any_moved),
    )
    .kind(ClaimKind::Check)
    .table("failure_rules.csv")
    .figure("failure_rules.svg");
    for (rule, cases) in by_rule {
        let mut rule = rule.clone();
        rule[..1].make_ascii_uppercase();
        if let Some(why) = moves_why(tol, &rule, cases) {
            c.explain(&why);
        }
    }
    c
}

/// Both rules at once in the reading closest to the paper's words: the foot holds, and a run
/// fails (besides the CoP leaving the RoT) only when it falls, the body meeting the ground.
fn both_rules_claim(tol: RuleTolerance, cases: &[RuleRow]) -> Claim {
    let (moved, text) = rule_moves(tol, cases);
    let mut c = claim(
        "atr_rule_paper_reading",
        "the two failure rules the paper does not state decide no bound together: with the foot \
         held and a fall only where the body meets the ground, the same bounds",
        "-",
        format!(
            "{} of {} bounds end in lost contact or at the link-angle limit; with the foot held \
             and the body-on-ground rule {text}; {} then end on the ground",
            cases
                .iter()
                .filter(|k| matches!(
                    k.limit,
                    Some(Failure::GroundContactLost | Failure::LinkAngle)
                ))
                .count(),
            cases.len(),
            cases
                .iter()
                .filter(|k| k.limit_again == Some(Failure::BodyOnGround))
                .count()
        ),
        verdict(!cases.is_empty(), moved == 0),
    )
    .kind(ClaimKind::Check)
    .table("failure_rules.csv")
    .figure("failure_rules.svg");
    if let Some(why) = moves_why(tol, "With the foot held and the body-on-ground rule", cases) {
        c.explain(&why);
    }
    c
}

/// The paper's robustness claims, in report order, then our checks.
fn claims(grid: &Grid, paper: &Paper) -> Vec<Claim> {
    let mut out = gain_claims(grid, paper);
    out.extend(own_pose_claims(grid, paper));
    out.push(equal_pose_claim(grid, paper));
    out.push(tradeoff_claim(grid, paper));
    out.push(direction_claim(grid, paper));
    out.push(peak_torque_claim(grid, paper));
    out.push(pooled_gain_claim(grid, paper));
    out.push(smoothness_claim(grid, paper));
    out
}

/// One comparison of ATR or UTR with LQR at the same pose and direction: where, and the two
/// bounds (magnitudes, kg m/s).
struct GainAt {
    family: Criterion,
    y: usize,
    strategy: Strategy,
    side: &'static str,
    bound: f64,
    lqr: f64,
}

impl GainAt {
    /// The gain over LQR (percent); defined where LQR's bound is positive.
    fn percent(&self) -> Option<f64> {
        (self.lqr > 0.0).then(|| gain_percent(self.bound, self.lqr))
    }
}

/// Every comparison of ATR and UTR with LQR at the poses of `families`, in table order.
fn comparisons(grid: &Grid, families: &[Criterion]) -> Vec<GainAt> {
    let mut out = Vec::new();
    for (c, y) in Grid::cells(grid.ny()).filter(|(c, _)| families.contains(c)) {
        let Some(l) = grid.bounds_at(c, y, Strategy::Lqr) else {
            continue;
        };
        for st in [Strategy::Atr, Strategy::Utr] {
            let Some(b) = grid.bounds_at(c, y, st) else {
                continue;
            };
            for (side, bound, lqr) in [("p+", b.p_plus, l.p_plus), ("p-", -b.p_minus, -l.p_minus)] {
                out.push(GainAt {
                    family: c,
                    y,
                    strategy: st,
                    side,
                    bound,
                    lqr,
                });
            }
        }
    }
    out
}

/// Gains of ATR and UTR over LQR at the same pose, both directions, at the poses of
/// `families`; and how many comparisons were worse than LQR, of how many.
fn gains(grid: &Grid, families: &[Criterion]) -> (Vec<f64>, usize, usize) {
    let all = comparisons(grid, families);
    let worse = all.iter().filter(|g| g.bound < g.lqr).count();
    let gains = all.iter().filter_map(GainAt::percent).collect();
    (gains, worse, all.len())
}

/// Where the smallest and the largest gain of `families` are: strategy, direction, pose
/// family, height and the two bounds, for the Why of a gain claim.
fn gain_extremes(grid: &Grid, families: &[Criterion]) -> Option<String> {
    let all: Vec<(f64, GainAt)> = comparisons(grid, families)
        .into_iter()
        .filter_map(|g| g.percent().map(|p| (p, g)))
        .collect();
    let lo = all.iter().min_by(|a, b| a.0.total_cmp(&b.0))?;
    let hi = all.iter().max_by(|a, b| a.0.total_cmp(&b.0))?;
    let at = |(percent, g): &(f64, GainAt)| {
        format!(
            "{percent:.0}% ({} {} at the {} poses, {:.2} m: {:.2} against LQR's {:.2} kg m/s)",
            g.strategy.name().to_uppercase(),
            g.side,
            label(g.family),
            grid.ys[g.y],
            g.bound,
            g.lqr
        )
    };
    Some(format!(
        "The smallest gain is {}, the largest {}.",
        at(lo),
        at(hi)
    ))
}

/// The paper's gains per figure (Figs. 4d, 4e, 4f) and "better than LQR everywhere".
fn gain_claims(grid: &Grid, paper: &Paper) -> Vec<Claim> {
    let tol = paper.agreement.gain_points;
    let mut out = Vec::new();
    for (id, fig, family, [lo, hi]) in [
        ("atr_gain_sse", "4d", Criterion::Sse, paper.gain_sse_percent),
        (
            "atr_gain_lqr_pose",
            "4e",
            Criterion::Robust(Strategy::Lqr),
            paper.gain_lqr_pose_percent,
        ),
    ] {
        let (g, _, _) = gains(grid, &[family]);
        let r = range(g.iter().copied());
        out.push(claim(
            id,
            &format!(
                "Fig. {fig} ({}): ATR/UTR take impulses {lo:.0}% to {hi:.0}% larger than LQR at \
                 the same pose, both directions (ends within {tol} points)",
                label(family)
            ),
            format!("{lo:.0}% .. {hi:.0}%"),
            format!(
                "{:.0}% .. {:.0}% ({})",
                r.0,
                r.1,
                range_offsets(r, (lo, hi))
            ),
            verdict(!g.is_empty(), range_matches(r, (lo, hi), tol)),
        )
        .figure("fig4cf_bounds.svg")
        .table("fig4_bounds.csv"));
    }
    let (g, _, _) = gains(grid, &[Criterion::Robust(Strategy::Utr)]);
    let top = range(g.iter().copied()).1;
    let want = paper.gain_utr_pose_max_percent;
    out.push(
        claim(
            "atr_gain_utr_pose_max",
            &format!(
                "Fig. 4f (UTR-robust poses): the largest gain over LQR is {want:.0}% (within {tol} \
             points)"
            ),
            format!("{want:.0}%"),
            format!("{top:.0}% ({:.0} points off)", points_off(top, want)),
            verdict(!g.is_empty(), (top - want).abs() <= tol),
        )
        .figure("fig4cf_bounds.svg")
        .table("fig4_bounds.csv"),
    );
    let (_, worse, compared) = gains(grid, &Criterion::ALL);
    out.push(
        claim(
            "atr_beat_lqr_everywhere",
            "ATR and UTR are at least as robust as LQR at every pose, in both directions",
            "always",
            format!("{worse} of {compared} comparisons worse than LQR"),
            verdict(compared > 0, worse == 0),
        )
        .figure("fig4cf_bounds.svg")
        .table("fig4_bounds.csv"),
    );
    out
}

/// Our check: the gains pooled over all four pose families, against the abstract's range.
fn pooled_gain_claim(grid: &Grid, paper: &Paper) -> Claim {
    let (g, _, _) = gains(grid, &Criterion::ALL);
    let r = range(g.iter().copied());
    let [lo, hi] = paper.gain_over_lqr_percent;
    let tol = paper.agreement.gain_points;
    claim(
        "atr_gain_range",
        &format!(
            "Our check, pooled over all four pose families and both directions: the abstract's \
             {lo:.0}% to {hi:.0}% (ends within {tol} points)"
        ),
        format!("{lo:.0}% .. {hi:.0}%"),
        format!(
            "{:.0}% .. {:.0}% ({})",
            r.0,
            r.1,
            range_offsets(r, (lo, hi))
        ),
        verdict(!g.is_empty(), range_matches(r, (lo, hi), tol)),
    )
    .kind(ClaimKind::Check)
    .figure("fig4cf_bounds.svg")
    .table("fig4_bounds.csv")
}

/// Our check of the robust search: at each strategy's paper pose, neighbouring heights' bounds
/// differ by less than `smooth_fraction`, unless the rule that limits the bound changes or the
/// pose moved on along its path (same direction, no more than twice the adjacent steps).
fn smoothness_claim(grid: &Grid, paper: &Paper) -> Claim {
    let frac = paper.agreement.smooth_fraction;
    let (mut jumps, mut by_rule, mut by_slope, mut pairs) = (Vec::new(), 0usize, Vec::new(), 0);
    for st in Strategy::ALL {
        let c = paper_pose(st);
        // How the chosen pose moves between neighbouring heights. A bound that steps while
        // its pose moves no more than twice the larger adjacent step, in the same direction as
        // the adjacent steps, follows a continuous path of poses (its own slope, which may
        // steepen, as near full knee extension); a spike or a zigzag reverses direction and is
        // the search jumping between basins.
        let delta = |y: usize| -> Option<Vec<f64>> {
            if y == 0 || y >= grid.ny() {
                return None;
            }
            let (a, b) = (grid.pose(c, y - 1), grid.pose(c, y));
            (a.error.is_none() && b.error.is_none() && a.theta.len() == b.theta.len())
                .then(|| a.theta.iter().zip(&b.theta).map(|(p, q)| q - p).collect())
        };
        let size = |d: &[f64]| d.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        // (this step, the larger adjacent step) when the pose keeps its direction, else None.
        let continuous = |y: usize| -> Option<(f64, f64)> {
            let d = delta(y)?;
            let adjacent: Vec<Vec<f64>> =
                [delta(y - 1), delta(y + 1)].into_iter().flatten().collect();
            if adjacent.is_empty() || adjacent.iter().any(|a| dot(&d, a) <= 0.0) {
                return None;
            }
            Some((
                size(&d),
                adjacent.iter().map(|a| size(a)).fold(0.0, f64::max),
            ))
        };
        for y in 1..grid.ny() {
            let (Some(a), Some(b)) = (grid.bound(c, y - 1, st), grid.bound(c, y, st)) else {
                continue;
            };
            for (dir, pa, pb, la, lb) in [
                (
                    "p+",
                    a.bounds.p_plus,
                    b.bounds.p_plus,
                    a.limit_plus,
                    b.limit_plus,
                ),
                (
                    "p-",
                    a.bounds.p_minus,
                    b.bounds.p_minus,
                    a.limit_minus,
                    b.limit_minus,
                ),
            ] {
                pairs += 1;
                let rel = (pb - pa).abs() / pa.abs().max(pb.abs()).max(f64::MIN_POSITIVE);
                if rel <= frac {
                    continue;
                }
                let what = format!(
                    "{} {dir} at the {} poses {:.2}->{:.2} m: {pa:.1} -> {pb:.1}",
                    st.name().to_uppercase(),
                    label(c),
                    grid.ys[y - 1],
                    grid.ys[y]
                );
                let path = continuous(y);
                let moved = match path {
                    Some((d, near)) => format!(
                        "(the pose moved {d:.3} rad, the adjacent steps up to {near:.3} rad, \
                         same direction)"
                    ),
                    None => format!(
                        "(the pose moved {:.3} rad, reversing or without neighbours)",
                        delta(y).map_or(f64::NAN, |d| size(&d))
                    ),
                };
                if la != lb {
                    by_rule += 1;
                } else if path.is_some_and(|(d, near)| d <= 2.0 * near) {
                    by_slope.push(format!("{what} {moved}"));
                } else {
                    jumps.push(format!("{what} {moved}"));
                }
            }
        }
    }
    let mut ours = if jumps.is_empty() {
        format!(
            "{pairs} neighbour pairs; no step larger than {:.0}% without a reason",
            100.0 * frac
        )
    } else {
        format!(
            "{} unexplained steps of {pairs}: {}",
            jumps.len(),
            jumps.join("; ")
        )
    };
    ours.push_str(&format!(
        "; {by_rule} larger steps at a change of limiting rule"
    ));
    if !by_slope.is_empty() {
        ours.push_str(&format!(
            "; {} where the pose moved on, in the direction and no more than twice the size of \
             its adjacent steps: {}",
            by_slope.len(),
            by_slope.join("; ")
        ));
    }
    claim(
        "atr_robust_bounds_smooth",
        &format!(
            "Our check of the pose search: neighbouring heights' bounds at the robust poses \
             differ by < {:.0}% unless the limiting rule changes or the pose moved on, in the \
             direction and no more than twice the size of its adjacent steps (a continuous path \
             of poses, not a jump between basins)",
            100.0 * frac
        ),
        "-",
        ours,
        verdict(pairs > 0, jumps.is_empty()),
    )
    .kind(ClaimKind::Check)
    .figure("fig4cf_bounds.svg")
    .table("fig4_bounds.csv")
}

/// Each strategy at its robust pose against LQR at its own (symmetric bounds, so the smaller
/// magnitude is compared). ATR is evaluated at the LQR-robust poses as the paper does; its own
/// robust poses are our extra family.
fn own_pose_claims(grid: &Grid, paper: &Paper) -> Vec<Claim> {
    let tol = paper.agreement.gain_points;
    let own = &paper.own_pose_gain_percent;
    [
        (
            "utr_own_pose_gain",
            Strategy::Utr,
            Criterion::Robust(Strategy::Utr),
            own.utr,
            "its own robust poses",
        ),
        (
            "atr_own_pose_gain",
            Strategy::Atr,
            Criterion::Robust(Strategy::Lqr),
            own.atr,
            "the LQR-robust poses (the paper's)",
        ),
        (
            "atr_own_pose_gain_atr_poses",
            Strategy::Atr,
            Criterion::Robust(Strategy::Atr),
            own.atr,
            "its own ATR-robust poses (our extra family)",
        ),
    ]
    .into_iter()
    .map(|(id, st, family, [lo, hi], where_)| {
        let v: Vec<f64> = (0..grid.ny())
            .filter_map(|y| {
                let own = grid.bounds_at(family, y, st)?.min_magnitude();
                let lqr = grid
                    .bounds_at(Criterion::Robust(Strategy::Lqr), y, Strategy::Lqr)?
                    .min_magnitude();
                (lqr > 0.0).then(|| gain_percent(own, lqr))
            })
            .collect();
        let r = range(v.iter().copied());
        claim(
            id,
            &format!(
                "Fig. 4c: {} at {where_} vs LQR at its own (smaller bound; ends within {tol} \
                 points)",
                st.name().to_uppercase()
            ),
            format!("+{lo:.0}% .. +{hi:.0}%"),
            format!(
                "{:+.0}% .. {:+.0}% ({})",
                r.0,
                r.1,
                range_offsets(r, (lo, hi))
            ),
            verdict(!v.is_empty(), range_matches(r, (lo, hi), tol)),
        )
        // ATR's own robust poses are a family of ours, not the paper's.
        .kind(if id.ends_with("_atr_poses") {
            ClaimKind::Check
        } else {
            ClaimKind::Paper
        })
        .figure("fig4cf_bounds.svg")
        .table("fig4_bounds.csv")
    })
    .collect()
}

/// ATR's robust poses equal LQR's.
fn equal_pose_claim(grid: &Grid, paper: &Paper) -> Claim {
    let tol = paper.agreement.equal_pose_dx_m;
    let dx: Vec<f64> = (0..grid.ny())
        .filter_map(|y| {
            let a = grid.pose(Criterion::Robust(Strategy::Atr), y);
            let l = grid.pose(Criterion::Robust(Strategy::Lqr), y);
            (a.error.is_none() && l.error.is_none()).then(|| (a.x_com - l.x_com).abs())
        })
        .collect();
    let max_dx = range(dx.iter().copied()).1;
    claim(
        "atr_poses_equal_lqr",
        &format!(
            "ATR-robust CoM locations equal the LQR-robust ones (max |dx_com| <= {} mm)",
            1e3 * tol
        ),
        "equal within resolution",
        format!("max |dx_com| = {:.1} mm", 1e3 * max_dx),
        verdict(!dx.is_empty(), max_dx <= tol),
    )
    .figure("fig4a_com.svg")
    .table("fig4a_poses.csv")
}

/// Where ATR's and LQR's robust CoM locations part: at how many heights they agree within the
/// tolerance, and the height of the largest difference.
fn equal_pose_why(grid: &Grid, tol: f64) -> Option<String> {
    let (atr, lqr) = (
        Criterion::Robust(Strategy::Atr),
        Criterion::Robust(Strategy::Lqr),
    );
    let both: Vec<(usize, f64, f64)> = (0..grid.ny())
        .filter_map(|y| {
            let (a, l) = (grid.pose(atr, y), grid.pose(lqr, y));
            (a.error.is_none() && l.error.is_none()).then_some((y, a.x_com, l.x_com))
        })
        .collect();
    let &(y, a, l) = both
        .iter()
        .max_by(|p, q| (p.1 - p.2).abs().total_cmp(&(q.1 - q.2).abs()))?;
    let within = both.iter().filter(|p| (p.1 - p.2).abs() <= tol).count();
    Some(format!(
        "Within {} mm at {within} of {} heights; the largest difference at {:.2} m (ATR's x_com \
         {:.1} mm, LQR's {:.1} mm).",
        1e3 * tol,
        both.len(),
        grid.ys[y],
        1e3 * a,
        1e3 * l
    ))
}

/// Effort / robustness trade-off (ATR strategy): the least-effort pose costs less and is less
/// robust than the ATR-robust one.
fn tradeoff_claim(grid: &Grid, paper: &Paper) -> Claim {
    let frac = paper.agreement.tradeoff_fraction;
    let (sse, atr) = (Criterion::Sse, Criterion::Robust(Strategy::Atr));
    let (mut holds, mut n) = (0, 0);
    for y in 0..grid.ny() {
        let (Some(bs), Some(ba)) = (
            grid.bounds_at(sse, y, Strategy::Atr),
            grid.bounds_at(atr, y, Strategy::Atr),
        ) else {
            continue;
        };
        n += 1;
        let (es, ea) = (grid.pose(sse, y).effort, grid.pose(atr, y).effort);
        if es <= ea && bs.min_magnitude() <= ba.min_magnitude() {
            holds += 1;
        }
    }
    claim(
        "atr_effort_tradeoff",
        &format!(
            "Least-effort poses need less effort but have smaller bounds than ATR-robust poses \
             (ATR; >= {:.0}% of heights)",
            100.0 * frac
        ),
        "trade-off",
        format!("holds at {holds} of {n} heights"),
        verdict(n > 0, holds as f64 >= frac * n as f64),
    )
    .figure("fig6_tradeoff.svg")
    .table("fig6_effort_bound.csv")
}

/// Direction preference at the least-effort poses.
fn direction_claim(grid: &Grid, paper: &Paper) -> Claim {
    let [lo, hi] = paper.utr_forward_exception_m;
    let (mut neg, mut pos, mut n) = (0, 0, 0);
    for y in 0..grid.ny() {
        let (Some(a), Some(u)) = (
            grid.bounds_at(Criterion::Sse, y, Strategy::Atr),
            grid.bounds_at(Criterion::Sse, y, Strategy::Utr),
        ) else {
            continue;
        };
        n += 1;
        neg += usize::from(-a.p_minus >= -u.p_minus);
        pos += usize::from(u.p_plus >= a.p_plus || (lo..=hi).contains(&grid.ys[y]));
    }
    claim(
        "atr_vs_utr_direction",
        &format!(
            "At least-effort poses ATR takes larger backward impulses than UTR; UTR larger \
             forward ones except for y_com in [{lo:.2}, {hi:.2}]"
        ),
        "always",
        format!("backward: {neg} of {n} heights; forward: {pos} of {n}"),
        verdict(n > 0, neg == n && pos == n),
    )
    .figure("fig4cf_bounds.svg")
    .table("fig4_bounds.csv")
}

fn peak_torque_claim(grid: &Grid, paper: &Paper) -> Claim {
    let [lo, hi] = paper.agreement.peak_ankle_torque_nm;
    let peak = grid
        .bounds
        .iter()
        .flatten()
        .map(|b| b.peak_tau1)
        .fold(0.0, f64::max);
    claim(
        "atr_peak_ankle_torque",
        &format!(
            "Largest ankle torque magnitude in the runs at the bounds is close to {:.0} N m \
             ({lo:.0}..{hi:.0})",
            paper.peak_ankle_torque_nm
        ),
        format!("~{:.0} N m", paper.peak_ankle_torque_nm),
        format!("{peak:.0} N m"),
        verdict(peak > 0.0, (lo..=hi).contains(&peak)),
    )
    .table("fig4a_poses.csv")
}

/// Where the largest ankle torques of [`peak_torque_claim`] come from: the largest per strategy
/// (at which pose family and height), and per strategy at its own robust poses.
fn peak_torque_why(grid: &Grid, weight_moment: f64) -> Option<String> {
    let mut parts = Vec::new();
    for st in Strategy::ALL {
        let mut best: Option<(f64, Criterion, usize)> = None;
        for (c, y) in Grid::cells(grid.ny()) {
            if let Some(b) = grid.bound(c, y, st)
                && best.is_none_or(|(p, _, _)| b.peak_tau1 > p)
            {
                best = Some((b.peak_tau1, c, y));
            }
        }
        let (peak, c, y) = best?;
        let own = Grid::cells(grid.ny())
            .filter(|&(c, _)| c == Criterion::Robust(st))
            .filter_map(|(c, y)| grid.bound(c, y, st).map(|b| b.peak_tau1))
            .fold(f64::NAN, f64::max);
        let own = if own.is_nan() {
            "no bound".to_string()
        } else {
            format!("{own:.0} N m")
        };
        parts.push(format!(
            "{} {peak:.0} N m (at the {} poses, {:.2} m; {own} at its own robust poses)",
            st.name().to_uppercase(),
            label(c),
            grid.ys[y]
        ));
    }
    Some(format!(
        "The largest |tau1| in the runs at the bounds, per strategy: {}. The CoP stays in the \
         RoT (xi = -tau1 / fy), so a torque above m g x 0.18 m = {:.0} N m comes with fy above \
         the body weight.",
        parts.join("; "),
        weight_moment
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Verdict;

    #[test]
    fn a_fall_limit_that_does_not_loosen_the_study_s_is_refused() {
        let rc: FailureRuleCheck =
            toml::from_str("families = [\"sse\"]\nmax_link_angles = [2.2, 1.5]").unwrap();
        assert_eq!(rc.tolerance_percent, 1.0);
        let err = check_rule_limits(&rc, &Settings::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("max_link_angles: 1.5 rad") && err.contains("max_link_angle (1.57"),
            "{err}"
        );
        let ok: FailureRuleCheck =
            toml::from_str("families = [\"sse\"]\nmax_link_angles = [1.8]").unwrap();
        assert!(check_rule_limits(&ok, &Settings::default()).is_ok());
        assert!(toml::from_str::<FailureRuleCheck>("families = [\"sse\"]").is_err());
    }

    #[test]
    fn a_bound_is_decided_by_a_rule_only_past_both_tolerances() {
        let tol = RuleTolerance {
            percent: 1.0,
            p_tol: 0.01,
        };
        let fam = [Criterion::Sse];
        let case = |bound: f64, again: f64, limit: Failure| RuleRow {
            reading: "foot_held".to_string(),
            pose_family: Criterion::Sse,
            strategy: Strategy::Atr,
            y_com_m: 0.7,
            direction: "forward",
            bound_kgm_per_s: bound,
            limit: Some(limit),
            bound_again_kgm_per_s: again,
            limit_again: Some(Failure::NotConverged),
            shift_kgm_per_s: again - bound,
        };
        assert_eq!(lift_off_claim(&fam, tol, &[]).verdict, Verdict::NotRun);
        let same = lift_off_claim(&fam, tol, &[case(40.0, 40.0, Failure::GroundContactLost)]);
        assert_eq!(same.verdict, Verdict::Reproduced);
        assert_eq!(same.why, None, "nothing moves, nothing to explain");
        assert!(
            same.ours.starts_with("1 of 1 bounds") && same.ours.contains("the same number"),
            "{}",
            same.ours
        );
        // 0.3 kg m/s on 40 is under 1%; 0.015 on 1.0 is 1.5% but under 2 p_tol.
        let small = [
            case(40.0, 40.3, Failure::GroundContactLost),
            case(1.0, 1.015, Failure::CopOutsideRot),
        ];
        let c = lift_off_claim(&fam, tol, &small);
        assert_eq!(c.verdict, Verdict::Reproduced, "{}", c.ours);
        assert!(c.ours.contains("largest shift is +0.300"), "{}", c.ours);
        assert!(
            c.ours.contains(
                "(ATR p+ at the least effort (SSE) poses, 0.70 m: 40.00, limited by \
                 ground_contact_lost, -> 40.30, then by not_converged)"
            ),
            "{}",
            c.ours
        );
        let moved = [
            case(40.0, 41.0, Failure::LinkAngle),
            case(-20.0, -20.0, Failure::LinkAngle),
        ];
        let c = link_angle_claim(
            &fam,
            tol,
            1.5,
            &[
                ("at 2 rad".to_string(), &small),
                ("at 2.5 rad".to_string(), &moved),
            ],
        );
        assert_eq!(c.verdict, Verdict::Differs, "{}", c.ours);
        assert!(c.ours.starts_with("0 of 2 bounds"), "{}", c.ours);
        // The Why names only the reading under which bounds move.
        let why = c.why.clone().unwrap_or_default();
        assert!(
            why.starts_with("At 2.5 rad, the one bound that moves") && !why.contains("At 2 rad"),
            "{why}"
        );
        assert!(
            c.ours.contains("at 2.5 rad 1 of 2 move by more than 1%"),
            "{}",
            c.ours
        );
        // Both rules at once: one bound ended by each unstated rule, one of them moves, and
        // the one left ending on the ground is counted as such.
        let mut both = [
            case(40.0, 41.0, Failure::LinkAngle),
            case(-20.0, -20.0, Failure::GroundContactLost),
            case(10.0, 10.0, Failure::CopOutsideRot),
        ];
        both[0].limit_again = Some(Failure::BodyOnGround);
        let c = both_rules_claim(tol, &both);
        assert_eq!(c.verdict, Verdict::Differs, "{}", c.ours);
        assert_eq!(
            c.why.as_deref(),
            Some(
                "With the foot held and the body-on-ground rule, the one bound that moves is \
                 ATR p+ 1, at CoM heights 0.70 m, at the least effort (SSE) poses, each a \
                 larger push recovered (shifts +1.00 kg m/s). Under the study's rules they end \
                 by link_angle 1; under this reading by body_on_ground 1."
            )
        );
        assert!(
            c.ours
                .starts_with("2 of 3 bounds end in lost contact or at the link-angle limit")
                && c.ours.contains("1 of 3 move by more than 1%")
                && c.ours.ends_with("; 1 then end on the ground"),
            "{}",
            c.ours
        );
        assert_eq!(
            both_rules_claim(tol, &both[1..]).verdict,
            Verdict::Reproduced
        );
        assert_eq!(both_rules_claim(tol, &[]).verdict, Verdict::NotRun);
    }

    #[test]
    fn the_foot_size_claim_compares_the_ranges_at_the_smallest_and_largest_scale() {
        let row = |scale: f64, y: f64, st: Strategy, range: f64| FootRow {
            scale,
            rot_min_m: -0.04 * scale,
            rot_max_m: 0.18 * scale,
            y_com_m: y,
            x_com_m: 0.01,
            strategy: st,
            p_plus_kgm_per_s: range / 2.0,
            p_minus_kgm_per_s: -range / 2.0,
            range_kgm_per_s: range,
        };
        let (a, u) = (Strategy::Atr, Strategy::Utr);
        // Small foot: ATR wins at both heights; large foot: UTR wins at 0.9 m only, a tie at
        // 0.6 m (counted for neither), so UTR is not the larger at more than half.
        let mut rows = vec![
            row(0.5, 0.6, a, 30.0),
            row(0.5, 0.6, u, 20.0),
            row(0.5, 0.9, a, 25.0),
            row(0.5, 0.9, u, 24.0),
            row(2.0, 0.6, a, 50.0),
            row(2.0, 0.6, u, 50.0),
            row(2.0, 0.9, a, 40.0),
            row(2.0, 0.9, u, 45.0),
        ];
        let cmp = foot_comparisons(&[2.0, 0.5], &rows);
        assert_eq!(
            cmp,
            vec![
                FootComparison {
                    scale: 0.5,
                    atr_larger: 2,
                    utr_larger_at: vec![],
                    heights: 2
                },
                FootComparison {
                    scale: 2.0,
                    atr_larger: 0,
                    utr_larger_at: vec![0.9],
                    heights: 2
                },
            ]
        );
        let c = foot_size_claim(&cmp);
        assert_eq!(c.verdict, Verdict::Differs, "{}", c.ours);
        assert!(
            c.ours.ends_with("UTR's range is the larger at no scale"),
            "{}",
            c.ours
        );
        assert_eq!(
            foot_size_why(&cmp, &rows).unwrap(),
            "Where UTR's range is the larger, by the scale of the foot: x0.5: nowhere; x2: \
             0.90 m. The upright poses cross first: the claim's scale is a matter of the \
             height, and the paper names neither."
        );
        rows[5].range_kgm_per_s = 51.0;
        let cmp = foot_comparisons(&[0.5, 2.0], &rows);
        let c = foot_size_claim(&cmp);
        assert_eq!(c.verdict, Verdict::Reproduced, "{}", c.ours);
        assert!(c.ours.contains("at most heights from x2"), "{}", c.ours);
        assert!(
            foot_size_why(&cmp, &rows)
                .unwrap()
                .contains("x2: 0.60-0.90 m")
        );
        assert_eq!(foot_size_claim(&cmp[..1]).verdict, Verdict::NotRun);
        let s = Settings::default();
        let big = scaled_foot(&s, 2.0);
        assert_eq!((big.foot, big.rot), ([-0.1, 0.4], [-0.08, 0.36]));
        assert!(big.validate().is_ok());
        assert!(scaled_foot(&s, 0.0).validate().is_err());
        // A scale of 0 or below is refused where it is read, so the error names its line.
        for bad in ["scales = [1.0, 0.0]", "scales = [-1.0]", "scales = []"] {
            assert!(toml::from_str::<FootSizeCheck>(bad).is_err(), "{bad}");
        }
        assert!(toml::from_str::<FootSizeCheck>("scales = [0.5, 4.0]").is_ok());
    }

    #[test]
    fn an_interval_check_over_zero_cases_is_not_run() {
        let ic = IntervalCheck {
            families: vec![Criterion::Sse],
            step: 1.0,
            range: 2.0,
        };
        assert_eq!(interval_claim(&ic, 0, 0, &[]).verdict, Verdict::NotRun);
        assert_eq!(interval_claim(&ic, 4, 9, &[]).verdict, Verdict::Reproduced);
    }

    const PAPER: &str = r#"
        gain_over_lqr_percent = [10.0, 149.0]
        gain_sse_percent = [10.0, 77.0]
        gain_lqr_pose_percent = [10.0, 77.0]
        gain_utr_pose_max_percent = 149.0
        own_pose_gain_percent = { utr = [39.0, 57.0], atr = [51.0, 74.0] }
        utr_forward_exception_m = [0.90, 0.96]
        peak_ankle_torque_nm = 200.0
        [agreement]
        gain_points = 10.0
        equal_pose_dx_m = 0.005
        tradeoff_fraction = 0.9
        peak_ankle_torque_nm = [150.0, 250.0]
    "#;

    fn paper() -> Paper {
        toml::from_str(PAPER).unwrap()
    }

    #[test]
    fn a_typo_in_the_paper_table_is_an_error() {
        let bad = PAPER.replace("gain_points", "gain_pionts");
        let err = toml::from_str::<Paper>(&bad).unwrap_err().to_string();
        assert!(err.contains("gain_pionts"), "{err}");
        let bad = PAPER.replace("utr = [39.0, 57.0]", "utr = [39.0, 57.0], lqr = [0.0, 0.0]");
        assert!(toml::from_str::<Paper>(&bad).is_err());
    }

    #[test]
    fn interval_families_keep_their_spelling() {
        let ic: IntervalCheck =
            toml::from_str("families = [\"sse\", \"utr\"]\nstep = 0.5").unwrap();
        assert_eq!(
            ic.families,
            [Criterion::Sse, Criterion::Robust(Strategy::Utr)]
        );
        assert_eq!(ic.range, 2.0);
        let err = toml::from_str::<IntervalCheck>("families = [\"ssf\"]\nstep = 0.5")
            .unwrap_err()
            .to_string();
        assert!(err.contains("ssf"), "{err}");
    }

    fn pose(x_com: f64, effort: f64) -> PoseOut {
        PoseOut {
            theta: vec![0.1, 0.2, 0.3],
            x_com,
            y_com: 0.8,
            effort,
            evaluations: 1,
            horizon_limited_evaluations: 0,
            error: None,
        }
    }

    fn bound(p_plus: f64, p_minus: f64) -> BoundOut {
        BoundOut {
            bounds: Bounds { p_plus, p_minus },
            limit_plus: Some(Failure::CopOutsideRot),
            limit_minus: Some(Failure::CopOutsideRot),
            horizon_limited: false,
            peak_tau1: 180.0,
        }
    }

    #[test]
    fn the_grid_index_round_trips() {
        let ny = 3;
        let poses: Vec<PoseOut> = Grid::cells(ny)
            .map(|(c, y)| pose(c.index() as f64, y as f64))
            .collect();
        let mut grid = Grid::new(vec![0.6, 0.7, 0.8], poses);
        let mut seen = std::collections::HashSet::new();
        for (c, y) in Grid::cells(ny) {
            assert_eq!(grid.pose(c, y).x_com, c.index() as f64);
            assert_eq!(grid.pose(c, y).effort, y as f64);
            for st in Strategy::ALL {
                assert!(seen.insert(grid.bound_slot(c, y, st)));
                let p = (c.index() * 100 + y * 10) as f64 + st.name().len() as f64;
                grid.set_bound(c, y, st, bound(p, -1.0));
            }
        }
        assert_eq!(seen.len(), grid.bounds.len());
        for (c, y, st) in grid.bound_cells() {
            let p = (c.index() * 100 + y * 10) as f64 + st.name().len() as f64;
            assert_eq!(grid.bounds_at(c, y, st).unwrap().p_plus, p);
        }
        assert_eq!(grid.bound_cells().len(), 4 * 3 * 3);
    }

    /// Two heights; LQR 20 / -20 everywhere, ATR and UTR `gain[y]` times that (and 1 kg m/s
    /// more backward for ATR, forward for UTR). ATR's and LQR's robust poses 2 mm apart.
    fn synthetic(gain: [f64; 2]) -> Grid {
        let poses = Grid::cells(2)
            .map(|(c, _)| match c {
                Criterion::Sse => pose(0.02, 1.0),
                Criterion::Robust(Strategy::Lqr) => pose(0.05, 2.0),
                Criterion::Robust(Strategy::Atr) => pose(0.052, 2.0),
                Criterion::Robust(Strategy::Utr) => pose(0.06, 3.0),
            })
            .collect();
        let mut grid = Grid::new(vec![0.7, 0.8], poses);
        for (c, y) in Grid::cells(2) {
            let g = 20.0 * gain[y];
            grid.set_bound(c, y, Strategy::Lqr, bound(20.0, -20.0));
            grid.set_bound(c, y, Strategy::Atr, bound(g, -g - 1.0));
            grid.set_bound(c, y, Strategy::Utr, bound(g + 1.0, -g));
        }
        grid
    }

    #[test]
    fn the_peak_torque_why_names_each_strategy_s_largest_and_its_own_poses() {
        let mut grid = synthetic([1.5, 1.6]);
        let mut set = |c: Criterion, y: usize, st: Strategy, peak: f64| {
            let mut b = grid.bound(c, y, st).unwrap().clone();
            b.peak_tau1 = peak;
            grid.set_bound(c, y, st, b);
        };
        set(Criterion::Robust(Strategy::Lqr), 1, Strategy::Utr, 390.0);
        set(Criterion::Robust(Strategy::Utr), 0, Strategy::Utr, 300.0);
        set(Criterion::Sse, 0, Strategy::Atr, 250.0);
        let why = peak_torque_why(&grid, 155.0).unwrap();
        assert!(
            why.contains("UTR 390 N m (at the LQR-robust poses, 0.80 m; 300 N m at its own"),
            "{why}"
        );
        assert!(
            why.contains("ATR 250 N m (at the least effort (SSE) poses, 0.70 m; 180 N m"),
            "{why}"
        );
        assert!(why.contains("LQR 180 N m"), "{why}");
        assert!(why.contains("= 155 N m"), "{why}");
    }

    #[test]
    fn the_gain_why_names_where_the_smallest_and_largest_gains_are() {
        // LQR 20 / -20; ATR 30 / -31 at 0.7 m and 32 / -33 at 0.8 m; UTR one more forward (a
        // tie at 65%, ATR p- and UTR p+: the later one in table order is named).
        let grid = synthetic([1.5, 1.6]);
        let why = gain_extremes(&grid, &[Criterion::Sse]).unwrap();
        assert!(
            why.starts_with(
                "The smallest gain is 50% (ATR p+ at the least effort (SSE) poses, 0.70 m: 30.00 \
                 against LQR's 20.00 kg m/s)"
            ),
            "{why}"
        );
        assert!(why.ends_with("the largest 65% (UTR p+ at the least effort (SSE) poses, 0.80 m: 33.00 against LQR's 20.00 kg m/s)."), "{why}");
        let empty = Grid::new(vec![0.7], Grid::cells(1).map(|_| pose(0.0, 0.0)).collect());
        assert_eq!(gain_extremes(&empty, &Criterion::ALL), None);
    }

    #[test]
    fn the_equal_pose_why_counts_heights_within_the_tolerance() {
        // ATR's and LQR's robust x_com 2 mm apart at both heights.
        let grid = synthetic([1.5, 1.6]);
        let why = equal_pose_why(&grid, 0.005).unwrap();
        assert!(why.starts_with("Within 5 mm at 2 of 2 heights"), "{why}");
        assert!(
            why.contains("(ATR's x_com 52.0 mm, LQR's 50.0 mm)"),
            "{why}"
        );
        assert!(
            equal_pose_why(&grid, 0.001)
                .unwrap()
                .starts_with("Within 1 mm at 0 of 2")
        );
    }

    fn verdicts(grid: &Grid) -> Vec<(String, Verdict)> {
        claims(grid, &paper())
            .into_iter()
            .map(|c| (c.id, c.verdict))
            .collect()
    }

    #[test]
    fn claims_follow_the_synthetic_results() {
        let v = verdicts(&synthetic([1.55, 1.70]));
        let get = |id: &str| v.iter().find(|(i, _)| i == id).unwrap().1;
        // Gains 55% .. 75%, far from the paper's 10% .. 149% and from Fig. 4d's 10% .. 77%.
        assert_eq!(get("atr_gain_range"), Verdict::Differs);
        assert_eq!(get("atr_gain_sse"), Verdict::Differs);
        assert_eq!(get("atr_gain_utr_pose_max"), Verdict::Differs);
        assert_eq!(get("atr_beat_lqr_everywhere"), Verdict::Reproduced);
        // Bounds 31 -> 34 from one height to the next: within 10%.
        assert_eq!(get("atr_robust_bounds_smooth"), Verdict::Reproduced);
        // Own-pose gains 55% .. 70%: within 10 points of ATR's 51 .. 74, not of UTR's 39 .. 57.
        assert_eq!(get("atr_own_pose_gain"), Verdict::Reproduced);
        assert_eq!(get("utr_own_pose_gain"), Verdict::Differs);
        assert_eq!(get("atr_poses_equal_lqr"), Verdict::Reproduced);
        // Least effort costs less and is no more robust than the ATR-robust pose.
        assert_eq!(get("atr_effort_tradeoff"), Verdict::Reproduced);
        assert_eq!(get("atr_vs_utr_direction"), Verdict::Reproduced);
        assert_eq!(get("atr_peak_ankle_torque"), Verdict::Reproduced);
        let worse = verdicts(&synthetic([0.9, 1.2]));
        let get = |id: &str| worse.iter().find(|(i, _)| i == id).unwrap().1;
        assert_eq!(get("atr_beat_lqr_everywhere"), Verdict::Differs);
        // 18 -> 24: a 25% step with the same limiting rule.
        assert_eq!(get("atr_robust_bounds_smooth"), Verdict::Differs);
        // Gains 10% .. 80% at every family: within 10 points of Fig. 4d and 4e.
        let g = verdicts(&synthetic([1.1, 1.75]));
        let get = |id: &str| g.iter().find(|(i, _)| i == id).unwrap().1;
        assert_eq!(get("atr_gain_sse"), Verdict::Reproduced);
        assert_eq!(get("atr_gain_lqr_pose"), Verdict::Reproduced);
    }

    /// Eight heights, every pose moving 0.01 rad per height and every bound 1% per height,
    /// except one 15% step of p+: explained when its pose moved as the adjacent steps did, not
    /// when the pose jumped 0.1 rad (another basin).
    fn stepped(jump_rad: f64) -> Grid {
        zigzag(jump_rad, false)
    }

    /// [`stepped`], the jump at height 4 only (`spike`: back on the path at 5).
    fn zigzag(jump_rad: f64, spike: bool) -> Grid {
        let ny = 8;
        let poses = Grid::cells(ny)
            .map(|(_, y)| {
                let jumped = if spike { y == 4 } else { y >= 4 };
                let d = 0.01 * y as f64 + if jumped { jump_rad } else { 0.0 };
                PoseOut {
                    theta: vec![0.1 + d, 0.2, 0.3],
                    ..pose(0.05, 1.0)
                }
            })
            .collect();
        let mut grid = Grid::new((0..ny).map(|y| 0.6 + 0.01 * y as f64).collect(), poses);
        for (c, y) in Grid::cells(ny) {
            let f = 1.0 + 0.01 * y as f64;
            let plus = if y >= 4 { 20.0 * f * 0.85 } else { 20.0 * f };
            for st in Strategy::ALL {
                grid.set_bound(c, y, st, bound(plus, -20.0 * f));
            }
        }
        grid
    }

    #[test]
    fn a_step_where_the_pose_moved_as_usual_is_the_bounds_slope() {
        let smooth = |g: &Grid| {
            claims(g, &paper())
                .into_iter()
                .find(|c| c.id == "atr_robust_bounds_smooth")
                .unwrap()
        };
        let c = smooth(&stepped(0.0));
        assert_eq!(c.verdict, Verdict::Reproduced, "{}", c.ours);
        assert!(c.ours.contains("moved on"), "{}", c.ours);
        let c = smooth(&stepped(0.1));
        assert_eq!(c.verdict, Verdict::Differs, "{}", c.ours);
        assert!(c.ours.contains("unexplained"), "{}", c.ours);
        // A pose that jumps off its path and back: the steps are as large as each other, but
        // they reverse, so the bound's step is not explained.
        let c = smooth(&zigzag(0.015, true));
        assert_eq!(c.verdict, Verdict::Differs, "{}", c.ours);
        assert!(c.ours.contains("reversing"), "{}", c.ours);
    }

    #[test]
    fn claims_without_results_are_not_run() {
        let failed = PoseOut {
            error: Some("unreachable".into()),
            ..pose(f64::NAN, f64::NAN)
        };
        let grid = Grid::new(vec![0.8], vec![failed; Criterion::ALL.len()]);
        for (id, v) in verdicts(&grid) {
            assert_eq!(v, Verdict::NotRun, "{id}");
        }
    }

    #[test]
    fn a_height_without_a_pose_is_blank_and_listed_not_nan() {
        let failed = PoseOut::failed(0.8, "no admissible pose with a controller".into());
        let mut poses = vec![pose(0.01, 0.8); Criterion::ALL.len()];
        poses[1] = failed;
        let grid = Grid::new(vec![0.8], poses);
        let rows = pose_rows(&grid);
        let bad = rows.iter().filter(|r| r.error.is_some()).count();
        assert_eq!(bad, 1);
        for r in &rows {
            let blank = r.error.is_some();
            let cells = [r.x_com_m, r.y_com_m, r.theta1_rad, r.effort];
            assert!(cells.iter().all(|c| c.is_none() == blank), "{cells:?}");
            assert!(cells.iter().flatten().all(|v| v.is_finite()));
        }
        let listed = pose_failures(&grid);
        assert_eq!(listed.len(), 1);
        assert_eq!(listed[0]["error"], "no admissible pose with a controller");
    }
}
