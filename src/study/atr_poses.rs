//! ATR/UTR Figs. 4 and 6: optimal poses over the CoM height per criterion (least effort, and
//! most symmetric-robust for LQR, ATR, UTR), their CoM locations and stick figures, the bounds of
//! every strategy at every pose, the smaller bound against the steady-state effort, and the
//! paper's robustness claims computed from them.

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::StudyContext;
use super::atr_common::{
    Heights, SweepConfig, bound_settings, claim, gain_percent, model, range, range_matches, verdict,
};
use crate::pendulum::bounds::{run_impulse, scan_impulses};
use crate::pendulum::pose::{Criterion, check_reachable, effort_pose_settings, optimal_pose};
use crate::pendulum::{Bounds, Controller, Model, Settings, SimOptions, Strategy, bounds_of};
use crate::report::Claim;
use crate::report::plot::{Figure, Panel, Series};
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
}

/// Runs every impulse `k step` up to `range * |bound|` at the poses of `families`, for every
/// strategy and both directions: CONVENTIONS.md assumes the recovered impulses form an interval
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
    /// ATR and UTR over LQR at the same pose, every pose family (percent).
    #[serde(deserialize_with = "super::config::value::finite_pair")]
    pub gain_over_lqr_percent: [f64; 2],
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
    /// Why no pose exists (then the other fields are empty / NaN).
    error: Option<String>,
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

/// Most impulses one interval-check scan may run (`range * p_max / step`).
const MAX_SCAN: f64 = 100_000.0;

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

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let m = model(&cfg.model.links, &cfg.settings)?;
    if let Some(ic) = &cfg.sweep.interval_check {
        check_scan_size(ic, &cfg.settings)?;
    }
    for &y in &cfg.sweep.heights.values()? {
        check_reachable(&m, y, &cfg.settings).map_err(|e| anyhow::anyhow!("sweep.heights: {e}"))?;
    }
    let grid = compute(ctx, cfg, &m)?;
    write_poses(ctx, &grid, &cfg.settings)?;
    write_sticks(ctx, &grid, &m, &cfg.sweep.stick_heights)?;
    write_bounds(ctx, &grid)?;
    write_tradeoff(ctx, &grid)?;
    for c in claims(&grid, &cfg.paper) {
        ctx.claim(c);
    }
    if let Some(ic) = &cfg.sweep.interval_check {
        interval_check(ctx, cfg, ic, &m, &grid)?;
    }
    let evals: usize = grid.poses.iter().map(|p| p.evaluations).sum();
    ctx.summary("robust_cost_evaluations", evals.into());
    ctx.summary("heights", serde_json::to_value(&grid.ys)?);
    Ok(())
}

/// The poses of every criterion at every height, then the bounds of every strategy at every
/// pose (full-range bisections, so every entry is computed the same way whatever optimiser
/// found the pose).
fn compute(ctx: &mut StudyContext, cfg: &Config, m: &Model) -> Result<Grid> {
    let s = &cfg.settings;
    let ys = cfg.sweep.heights.values()?;
    let pose_points: Vec<PosePoint> = Grid::cells(ys.len())
        .map(|(c, y)| PosePoint {
            links: &cfg.model.links,
            y_com: ys[y],
            family: c,
            settings: match c {
                Criterion::Sse => effort_pose_settings(s),
                Criterion::Robust(_) => s.clone(),
            },
        })
        .collect();
    let poses: Vec<PoseOut> = ctx.sweep("poses", &pose_points, |p| {
        Ok(match optimal_pose(m, p.y_com, p.family, &p.settings) {
            Ok((q, evaluations)) => PoseOut {
                theta: q.theta,
                x_com: q.x_com,
                y_com: q.y_com,
                effort: q.effort,
                evaluations,
                error: None,
            },
            Err(e) => PoseOut {
                theta: vec![],
                x_com: f64::NAN,
                y_com: p.y_com,
                effort: f64::NAN,
                evaluations: 0,
                error: Some(e.to_string()),
            },
        })
    })?;
    let mut grid = Grid::new(ys, poses);
    let cells: Vec<(Criterion, usize, Strategy)> = Grid::cells(grid.ny())
        .filter(|&(c, y)| grid.pose(c, y).error.is_none())
        .flat_map(|(c, y)| Strategy::ALL.map(|st| (c, y, st)))
        .collect();
    let bs = bound_settings(s);
    let points: Vec<BoundPoint> = cells
        .iter()
        .map(|&(c, y, st)| BoundPoint {
            links: &cfg.model.links,
            theta: &grid.pose(c, y).theta,
            strategy: st,
            settings: &bs,
        })
        .collect();
    let bounds: Vec<BoundOut> = ctx.sweep("bounds", &points, |p| {
        let ctrl = Controller::design(m, p.theta, p.strategy, p.settings)?;
        let b = bounds_of(m, &ctrl, p.settings)?;
        let mut peak: f64 = 0.0;
        for pp in [b.p_plus, b.p_minus] {
            let r = run_impulse(m, &ctrl, p.settings, pp, SimOptions::default())?;
            peak = peak.max(r.max_abs_tau1);
        }
        Ok(BoundOut {
            bounds: b,
            peak_tau1: peak,
        })
    })?;
    for (&(c, y, st), b) in cells.iter().zip(bounds) {
        grid.set_bound(c, y, st, b);
    }
    Ok(grid)
}

#[derive(Serialize, Deserialize)]
struct PoseRow {
    family: Criterion,
    y_com_target_m: f64,
    x_com_m: f64,
    y_com_m: f64,
    theta1_rad: f64,
    theta2_rad: f64,
    theta3_rad: f64,
    #[serde(rename = "effort_N2m2")]
    effort: f64,
    evaluations: usize,
    error: Option<String>,
}

/// Fig. 4a: CoM locations; the CSV has the full poses.
fn write_poses(ctx: &mut StudyContext, grid: &Grid, s: &Settings) -> Result<()> {
    let rows: Vec<PoseRow> = Grid::cells(grid.ny())
        .map(|(c, y)| {
            let p = grid.pose(c, y);
            let th = |k: usize| p.theta.get(k).copied().unwrap_or(f64::NAN);
            PoseRow {
                family: c,
                y_com_target_m: grid.ys[y],
                x_com_m: p.x_com,
                y_com_m: p.y_com,
                theta1_rad: th(0),
                theta2_rad: th(1),
                theta3_rad: th(2),
                effort: p.effort,
                evaluations: p.evaluations,
                error: p.error.clone(),
            }
        })
        .collect();
    ctx.write_table("fig4a_poses.csv", &rows)?;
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
            Panel::new(format!("Fig. 4b: {} poses", label(c)), "x (m)", "y (m)").no_legend();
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
                .series(Series::line(format!("y={:.2}", ys[y]), line).color(k))
                .series(
                    Series::points(format!("CoM y={:.2}", ys[y]), vec![(p.x_com, p.y_com)])
                        .color(k),
                );
        }
        panels.push(panel.hline(0.0, "ground"));
    }
    ctx.write_table("fig4b_sticks.csv", &rows)?;
    ctx.write_figure(
        "fig4b_sticks.svg",
        &Figure::grid("Fig. 4b: optimal poses (ankle at the origin)", 2, panels),
    )
}

#[derive(Serialize, Deserialize)]
struct BoundRow {
    pose_family: Criterion,
    strategy: Strategy,
    y_com_m: f64,
    p_plus_kgm_per_s: f64,
    p_minus_kgm_per_s: f64,
    #[serde(rename = "peak_abs_tau1_Nm")]
    peak_abs_tau1: f64,
}

/// Fig. 4c-f: the bounds of every strategy at the poses of each criterion.
fn write_bounds(ctx: &mut StudyContext, grid: &Grid) -> Result<()> {
    let rows: Vec<BoundRow> = grid
        .bound_cells()
        .into_iter()
        .filter_map(|(c, y, st)| {
            let b = grid.bound(c, y, st)?;
            Some(BoundRow {
                pose_family: c,
                strategy: st,
                y_com_m: grid.ys[y],
                p_plus_kgm_per_s: b.bounds.p_plus,
                p_minus_kgm_per_s: b.bounds.p_minus,
                peak_abs_tau1: b.peak_tau1,
            })
        })
        .collect();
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
        "Fig. 4c: each strategy at its own robust pose",
        &Criterion::Robust,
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
    ctx.write_figure(
        "fig4cf_bounds.svg",
        &Figure::grid("Fig. 4c-f: perturbation bounds", 2, panels),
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
            panel = panel.series(Series::line_points(name, pts).color(k));
            k += 1;
        }
    }
    ctx.write_table("fig6_effort_bound.csv", &rows)?;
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
        let above: Vec<String> = o
            .breaks
            .succeeded_above
            .iter()
            .map(|p| format!("{p}"))
            .collect();
        if !above.is_empty() {
            broken.push(format!(
                "{c} pose {:.2} m, {} {}: fails at {}, recovers {}",
                grid.ys[y],
                st.name().to_uppercase(),
                if sign > 0.0 { "p+" } else { "p-" },
                o.breaks.first_failure.unwrap_or(f64::NAN),
                above.join(", ")
            ));
        }
        rows.push(IntervalRow {
            pose_family: c,
            strategy: st,
            y_com_m: grid.ys[y],
            direction: if sign > 0.0 { "forward" } else { "backward" },
            bisected_bound_kgm_per_s: bound,
            first_failed_grid_impulse_kgm_per_s: o.breaks.first_failure,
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
         bound (CONVENTIONS.md's assumption, not the paper's claim)",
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
}

/// The paper's robustness claims, in report order.
fn claims(grid: &Grid, paper: &Paper) -> Vec<Claim> {
    let mut out = gain_claims(grid, paper);
    out.extend(own_pose_claims(grid, paper));
    out.push(equal_pose_claim(grid, paper));
    out.push(tradeoff_claim(grid, paper));
    out.push(direction_claim(grid, paper));
    out.push(peak_torque_claim(grid, paper));
    out
}

/// Gains over LQR at the same pose, both directions, every family and height with an LQR bound.
fn gain_claims(grid: &Grid, paper: &Paper) -> Vec<Claim> {
    let mut gains = Vec::new();
    let (mut worse, mut compared) = (0usize, 0usize);
    for (c, y) in Grid::cells(grid.ny()) {
        let Some(l) = grid.bounds_at(c, y, Strategy::Lqr) else {
            continue;
        };
        for st in [Strategy::Atr, Strategy::Utr] {
            let Some(b) = grid.bounds_at(c, y, st) else {
                continue;
            };
            for (a, r) in [(b.p_plus, l.p_plus), (-b.p_minus, -l.p_minus)] {
                compared += 1;
                if a < r {
                    worse += 1;
                }
                if r > 0.0 {
                    gains.push(gain_percent(a, r));
                }
            }
        }
    }
    let g = range(gains.iter().copied());
    let [lo, hi] = paper.gain_over_lqr_percent;
    let tol = paper.agreement.gain_points;
    vec![
        claim(
            "atr_gain_range",
            &format!(
                "ATR/UTR take impulses {lo:.0}% to {hi:.0}% larger than LQR (same pose, all pose \
                 families; ends within {tol} points)"
            ),
            format!("{lo:.0}% .. {hi:.0}%"),
            format!("{:.0}% .. {:.0}%", g.0, g.1),
            verdict(!gains.is_empty(), range_matches(g, (lo, hi), tol)),
        ),
        claim(
            "atr_beat_lqr_everywhere",
            "ATR and UTR are at least as robust as LQR at every pose, in both directions",
            "always",
            format!("{worse} of {compared} comparisons worse than LQR"),
            verdict(compared > 0, worse == 0),
        ),
    ]
}

/// Each strategy at its own robust pose against LQR at its own (symmetric bounds, so the
/// smaller magnitude is compared).
fn own_pose_claims(grid: &Grid, paper: &Paper) -> Vec<Claim> {
    let tol = paper.agreement.gain_points;
    let own = &paper.own_pose_gain_percent;
    [(Strategy::Utr, own.utr), (Strategy::Atr, own.atr)]
        .into_iter()
        .map(|(st, [lo, hi])| {
            let v: Vec<f64> = (0..grid.ny())
                .filter_map(|y| {
                    let own = grid
                        .bounds_at(Criterion::Robust(st), y, st)?
                        .min_magnitude();
                    let lqr = grid
                        .bounds_at(Criterion::Robust(Strategy::Lqr), y, Strategy::Lqr)?
                        .min_magnitude();
                    (lqr > 0.0).then(|| gain_percent(own, lqr))
                })
                .collect();
            let r = range(v.iter().copied());
            claim(
                &format!("{}_own_pose_gain", st.name()),
                &format!(
                    "{} at its own robust poses vs LQR at its own (smaller bound; ends within \
                     {tol} points)",
                    st.name().to_uppercase()
                ),
                format!("+{lo:.0}% .. +{hi:.0}%"),
                format!("{:+.0}% .. {:+.0}%", r.0, r.1),
                verdict(!v.is_empty(), range_matches(r, (lo, hi), tol)),
            )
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Verdict;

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
            error: None,
        }
    }

    fn bound(p_plus: f64, p_minus: f64) -> BoundOut {
        BoundOut {
            bounds: Bounds { p_plus, p_minus },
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
        // Gains 55% .. 75%, far from the paper's 10% .. 149%.
        assert_eq!(get("atr_gain_range"), Verdict::Differs);
        assert_eq!(get("atr_beat_lqr_everywhere"), Verdict::Reproduced);
        // Own-pose gains 55% .. 70%: within 10 points of ATR's 51 .. 74, not of UTR's 39 .. 57.
        assert_eq!(get("atr_own_pose_gain"), Verdict::Reproduced);
        assert_eq!(get("utr_own_pose_gain"), Verdict::Differs);
        assert_eq!(get("atr_poses_equal_lqr"), Verdict::Reproduced);
        // Least effort costs less and is no more robust than the ATR-robust pose.
        assert_eq!(get("atr_effort_tradeoff"), Verdict::Reproduced);
        assert_eq!(get("atr_vs_utr_direction"), Verdict::Reproduced);
        assert_eq!(get("atr_peak_ankle_torque"), Verdict::Reproduced);
        let worse = verdicts(&synthetic([0.9, 1.2]));
        assert_eq!(
            worse[1],
            ("atr_beat_lqr_everywhere".into(), Verdict::Differs)
        );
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
}
