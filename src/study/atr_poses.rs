//! ATR/UTR Figs. 4 and 6: optimal poses over the CoM height per criterion (least effort, and
//! most symmetric-robust for LQR, ATR, UTR), their CoM locations and stick figures, the bounds of
//! every strategy at every pose, the smaller bound against the steady-state effort, and the
//! paper's robustness claims computed from them.

// Index loops mirror the textbook formulas over links and stages.
#![allow(clippy::needless_range_loop)]

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::atr_common::{Heights, ModelConfig, gain_percent, model, range, range_matches};
use super::{IntervalBreaks, StudyContext, interval_breaks};
use crate::pendulum::bounds::run_impulse;
use crate::pendulum::pose::{effort_pose, robust_pose};
use crate::pendulum::{Bounds, Controller, Settings, SimOptions, Strategy, bounds_of};
use crate::report::plot::{Figure, Panel, Series};
use crate::report::{Cell, Verdict};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub model: ModelConfig,
    pub sweep: Sweep,
    #[serde(default)]
    pub settings: Settings,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub heights: Heights,
    /// Heights (m) of the stick figures of Fig. 4b (nearest computed heights are drawn).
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
    #[serde(deserialize_with = "families")]
    pub families: Vec<String>,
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

fn families<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec<String>, D::Error> {
    let v = Vec::<String>::deserialize(d)?;
    match v.iter().find(|f| !FAMILIES.contains(&f.as_str())) {
        Some(bad) => Err(serde::de::Error::custom(format!(
            "unknown pose family '{bad}', expected some of {}",
            FAMILIES.join(", ")
        ))),
        None => Ok(v),
    }
}

fn two() -> f64 {
    2.0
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

/// Pose families: least effort, then robust per strategy.
const FAMILIES: [&str; 4] = ["sse", "lqr", "atr", "utr"];

#[derive(Debug, Serialize)]
struct PosePoint<'a> {
    links: &'a str,
    y_com: f64,
    family: &'a str,
    settings: &'a Settings,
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

fn strategy_of(family: &str) -> Option<Strategy> {
    family.parse().ok()
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let s = &cfg.settings;
    let m = model(&cfg.model.links, s)?;
    let ys = cfg.sweep.heights.values()?;
    let pose_points: Vec<PosePoint> = FAMILIES
        .iter()
        .flat_map(|f| ys.iter().map(move |&y| (f, y)))
        .map(|(f, y)| PosePoint {
            links: &cfg.model.links,
            y_com: y,
            family: f,
            settings: s,
        })
        .collect();
    let poses: Vec<PoseOut> = ctx.sweep("poses", &pose_points, |p| {
        let res = match strategy_of(p.family) {
            None => effort_pose(&m, p.y_com, s).map(|q| (q, 0)),
            Some(st) => robust_pose(&m, p.y_com, st, s).map(|r| (r.pose, r.evaluations)),
        };
        Ok(match res {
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
    // Bounds of every strategy at every pose (full-range bisections, so every entry is computed
    // the same way whatever optimiser found the pose).
    let mut bound_points = Vec::new();
    for (i, p) in poses.iter().enumerate() {
        if p.error.is_none() {
            for st in Strategy::ALL {
                bound_points.push((i, st));
            }
        }
    }
    let bp: Vec<BoundPoint> = bound_points
        .iter()
        .map(|&(i, st)| BoundPoint {
            links: &cfg.model.links,
            theta: &poses[i].theta,
            strategy: st,
            settings: s,
        })
        .collect();
    let bounds: Vec<BoundOut> = ctx.sweep("bounds", &bp, |p| {
        let ctrl = Controller::design(&m, p.theta, p.strategy, s)?;
        let b = bounds_of(&m, &ctrl, s)?;
        let peak = [b.p_plus, b.p_minus]
            .iter()
            .map(|&pp| run_impulse(&m, &ctrl, s, pp, SimOptions::default()).map(|r| r.max_abs_tau1))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok(BoundOut {
            bounds: b,
            peak_tau1: peak.into_iter().fold(0.0, f64::max),
        })
    })?;
    // Index: (family index, height index, strategy) -> bounds.
    let nf = FAMILIES.len();
    let ny = ys.len();
    let mut table: Vec<Option<BoundOut>> = vec![None; nf * ny * 3];
    let sidx = |st: Strategy| Strategy::ALL.iter().position(|x| *x == st).unwrap_or(0);
    for (&(i, st), b) in bound_points.iter().zip(&bounds) {
        table[i * 3 + sidx(st)] = Some(b.clone());
    }
    let get = |f: usize, y: usize, st: Strategy| {
        table[(f * ny + y) * 3 + sidx(st)]
            .as_ref()
            .map(|b| b.bounds)
    };
    let pose = |f: usize, y: usize| &poses[f * ny + y];

    // Fig. 4a: CoM locations; CSV with the full poses.
    let mut rows = Vec::new();
    for f in 0..nf {
        for y in 0..ny {
            let p = pose(f, y);
            let th = |k: usize| p.theta.get(k).copied().unwrap_or(f64::NAN);
            rows.push(vec![
                Cell::from(FAMILIES[f]),
                ys[y].into(),
                p.x_com.into(),
                p.y_com.into(),
                th(0).into(),
                th(1).into(),
                th(2).into(),
                p.effort.into(),
                p.evaluations.into(),
                p.error.clone().unwrap_or_default().into(),
            ]);
        }
    }
    ctx.write_csv(
        "fig4a_poses.csv",
        &[
            "family",
            "y_com_target_m",
            "x_com_m",
            "y_com_m",
            "theta1_rad",
            "theta2_rad",
            "theta3_rad",
            "effort_N2m2",
            "evaluations",
            "error",
        ],
        &rows,
    )?;
    let label = |f: &str| match f {
        "sse" => "least effort (SSE)".to_string(),
        other => format!("{}-robust", other.to_uppercase()),
    };
    let mut panel = Panel::new("Fig. 4a: optimal CoM locations", "x_com (m)", "y_com (m)");
    for (f, fam) in FAMILIES.iter().enumerate() {
        let pts = (0..ny)
            .map(|y| pose(f, y))
            .filter(|p| p.error.is_none())
            .map(|p| (p.x_com, p.y_com))
            .collect();
        panel = panel.series(Series::line_points(label(fam), pts).color(f));
    }
    panel = panel.vline(s.rot[0], "RoT").vline(s.rot[1], "RoT");
    ctx.write_figure("fig4a_com.svg", &Figure::single(panel))?;

    // Fig. 4b: stick figures at the requested heights.
    let nearest: Vec<usize> = cfg
        .sweep
        .stick_heights
        .iter()
        .map(|h| {
            (0..ny)
                .min_by(|&a, &b| (ys[a] - h).abs().total_cmp(&(ys[b] - h).abs()))
                .unwrap_or(0)
        })
        .collect();
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for (f, fam) in FAMILIES.iter().enumerate() {
        let mut panel =
            Panel::new(format!("Fig. 4b: {} poses", label(fam)), "x (m)", "y (m)").no_legend();
        for (k, &y) in nearest.iter().enumerate() {
            let p = pose(f, y);
            if p.error.is_some() {
                continue;
            }
            let joints = m.joint_positions(&p.theta)?;
            for (j, q) in joints.iter().enumerate() {
                rows.push(vec![
                    Cell::from(*fam),
                    ys[y].into(),
                    j.into(),
                    q.x.into(),
                    q.y.into(),
                ]);
            }
            panel = panel.series(
                Series::line(
                    format!("y={:.2}", ys[y]),
                    joints.iter().map(|q| (q.x, q.y)).collect(),
                )
                .color(k),
            );
            panel = panel.series(
                Series::points(format!("CoM y={:.2}", ys[y]), vec![(p.x_com, p.y_com)]).color(k),
            );
        }
        panels.push(panel.hline(0.0, "ground"));
    }
    ctx.write_csv(
        "fig4b_sticks.csv",
        &["family", "y_com_m", "joint_index", "x_m", "y_m"],
        &rows,
    )?;
    ctx.write_figure(
        "fig4b_sticks.svg",
        &Figure::grid("Fig. 4b: optimal poses (ankle at the origin)", 2, panels),
    )?;

    // Fig. 4c-f: bounds.
    let mut rows = Vec::new();
    for f in 0..nf {
        for y in 0..ny {
            for st in Strategy::ALL {
                if let Some(b) = table[(f * ny + y) * 3 + sidx(st)].as_ref() {
                    rows.push(vec![
                        Cell::from(FAMILIES[f]),
                        st.name().into(),
                        ys[y].into(),
                        b.bounds.p_plus.into(),
                        b.bounds.p_minus.into(),
                        b.peak_tau1.into(),
                    ]);
                }
            }
        }
    }
    ctx.write_csv(
        "fig4_bounds.csv",
        &[
            "pose_family",
            "strategy",
            "y_com_m",
            "p_plus_kgm_per_s",
            "p_minus_kgm_per_s",
            "peak_abs_tau1_Nm",
        ],
        &rows,
    )?;
    let strat_series = |panel: Panel, f_of: &dyn Fn(Strategy) -> usize| {
        let mut panel = panel;
        for (c, st) in Strategy::ALL.iter().enumerate() {
            let f = f_of(*st);
            let plus = (0..ny)
                .filter_map(|y| get(f, y, *st).map(|b| (ys[y], b.p_plus)))
                .collect();
            let minus = (0..ny)
                .filter_map(|y| get(f, y, *st).map(|b| (ys[y], b.p_minus)))
                .collect();
            panel = panel
                .series(Series::line(format!("{} p+", st.name().to_uppercase()), plus).color(c))
                .series(Series::dashed(format!("{} p-", st.name().to_uppercase()), minus).color(c));
        }
        panel
    };
    let fam = |name: &str| FAMILIES.iter().position(|f| *f == name).unwrap_or(0);
    let mut panels = vec![strat_series(
        Panel::new(
            "Fig. 4c: each strategy at its own robust pose",
            "y_com (m)",
            "impulse bound (kg m/s)",
        ),
        &|st: Strategy| fam(st.name()),
    )];
    for (title, f) in [
        ("Fig. 4d: least-effort poses", "sse"),
        ("Fig. 4e: LQR-robust poses", "lqr"),
        ("Fig. 4e': ATR-robust poses", "atr"),
        ("Fig. 4f: UTR-robust poses", "utr"),
    ] {
        let fi = fam(f);
        panels.push(strat_series(
            Panel::new(title, "y_com (m)", "impulse bound (kg m/s)"),
            &move |_| fi,
        ));
    }
    ctx.write_figure(
        "fig4cf_bounds.svg",
        &Figure::grid("Fig. 4c-f: perturbation bounds", 2, panels),
    )?;

    // Fig. 6: the smaller bound against the steady-state effort.
    let mut rows = Vec::new();
    let mut panel = Panel::new(
        "Fig. 6: smaller bound vs steady-state effort",
        "steady-state effort Phi^T Phi (N^2 m^2)",
        "min(p+, |p-|) (kg m/s)",
    );
    let mut c = 0;
    for st in [Strategy::Atr, Strategy::Utr, Strategy::Lqr] {
        for f in ["atr", "utr", "sse"] {
            let fi = fam(f);
            let pts: Vec<(f64, f64)> = (0..ny)
                .filter_map(|y| get(fi, y, st).map(|b| (pose(fi, y).effort, b.min_magnitude())))
                .collect();
            for (y, &(e, b)) in pts.iter().enumerate() {
                rows.push(vec![
                    Cell::from(st.name()),
                    f.into(),
                    ys[y].into(),
                    e.into(),
                    b.into(),
                ]);
            }
            panel = panel.series(
                Series::line_points(
                    format!("{} str., {} pose", st.name().to_uppercase(), label(f)),
                    pts,
                )
                .color(c),
            );
            c += 1;
        }
    }
    ctx.write_csv(
        "fig6_effort_bound.csv",
        &[
            "strategy",
            "pose_family",
            "y_com_m",
            "effort_N2m2",
            "min_bound_kgm_per_s",
        ],
        &rows,
    )?;
    ctx.write_figure("fig6_tradeoff.svg", &Figure::single(panel))?;

    claims(ctx, &ys, &poses, &table, nf, ny)?;
    if let Some(ic) = &cfg.sweep.interval_check {
        interval_check(ctx, cfg, ic, &m, &ys, &poses, &table)?;
    }
    let evals: usize = poses.iter().map(|p| p.evaluations).sum();
    ctx.summary("robust_cost_evaluations", evals.into());
    ctx.summary("heights", serde_json::to_value(&ys)?);
    Ok(())
}

/// The grid check of [`IntervalCheck`]: `bound_intervals.csv` and a claims row.
fn interval_check(
    ctx: &mut StudyContext,
    cfg: &Config,
    ic: &IntervalCheck,
    m: &crate::pendulum::Model,
    ys: &[f64],
    poses: &[PoseOut],
    table: &[Option<BoundOut>],
) -> Result<()> {
    let s = &cfg.settings;
    let ny = ys.len();
    let mut rows_of = Vec::new();
    for fam in &ic.families {
        let Some(f) = FAMILIES.iter().position(|x| x == fam) else {
            anyhow::bail!(
                "sweep.interval_check.families: unknown family '{fam}' (expected one of {})",
                FAMILIES.join(", ")
            );
        };
        for y in 0..ny {
            for (k, st) in Strategy::ALL.iter().enumerate() {
                let Some(b) = table[(f * ny + y) * 3 + k].as_ref() else {
                    continue;
                };
                for (sign, bound) in [(1.0, b.bounds.p_plus), (-1.0, b.bounds.p_minus)] {
                    rows_of.push((f, y, *st, sign, bound));
                }
            }
        }
    }
    let points: Vec<IntervalPoint> = rows_of
        .iter()
        .map(|&(f, y, st, sign, bound)| IntervalPoint {
            links: &cfg.model.links,
            theta: &poses[f * ny + y].theta,
            strategy: st,
            sign,
            upto: (ic.range * bound.abs()).max(ic.step),
            step: ic.step,
            settings: s,
        })
        .collect();
    let outs: Vec<IntervalOut> = ctx.sweep("interval_check", &points, |p| {
        let ctrl = Controller::design(m, p.theta, p.strategy, s)?;
        let grid = crate::pendulum::bounds::scan_impulses(m, &ctrl, s, p.sign, p.step, p.upto)?;
        Ok(IntervalOut {
            breaks: interval_breaks(&grid),
            trials: grid.len(),
        })
    })?;
    let mut rows = Vec::new();
    let mut broken = Vec::new();
    for (&(f, y, st, sign, bound), o) in rows_of.iter().zip(&outs) {
        let above: Vec<String> = o
            .breaks
            .succeeded_above
            .iter()
            .map(|p| format!("{p}"))
            .collect();
        if !above.is_empty() {
            broken.push(format!(
                "{} pose {:.2} m, {} {}: fails at {}, recovers {}",
                FAMILIES[f],
                ys[y],
                st.name().to_uppercase(),
                if sign > 0.0 { "p+" } else { "p-" },
                o.breaks.first_failure.unwrap_or(f64::NAN),
                above.join(", ")
            ));
        }
        rows.push(vec![
            Cell::from(FAMILIES[f]),
            st.name().into(),
            ys[y].into(),
            Cell::from(if sign > 0.0 { "forward" } else { "backward" }),
            bound.into(),
            o.breaks.first_failure.map_or(Cell::from(""), Cell::from),
            Cell::from(above.join(" ")),
        ]);
    }
    ctx.write_csv(
        "bound_intervals.csv",
        &[
            "pose_family",
            "strategy",
            "y_com_m",
            "direction",
            "bisected_bound_kgm_per_s",
            "first_failed_grid_impulse_kgm_per_s",
            "recovered_above_it_kgm_per_s",
        ],
        &rows,
    )?;
    let checked = outs.len();
    let trials: usize = outs.iter().map(|o| o.trials).sum();
    ctx.claim_with(
        "atr_impulse_interval",
        "ATR/UTR",
        "the impulses a strategy recovers from form an interval around 0, so bisection finds the \
         bound (CONVENTIONS.md's assumption, not the paper's claim)",
        "-",
        if broken.is_empty() {
            format!(
                "an interval on a {} kg m/s grid up to {}x the bound in all {checked} cases \
                 (poses: {}; {trials} runs)",
                ic.step,
                ic.range,
                ic.families.join(", ")
            )
        } else {
            format!(
                "not an interval in {} of {checked} cases: {}",
                broken.len(),
                broken.join("; ")
            )
        },
        Verdict::from_bool(broken.is_empty()),
    );
    Ok(())
}

fn claims(
    ctx: &mut StudyContext,
    ys: &[f64],
    poses: &[PoseOut],
    table: &[Option<BoundOut>],
    nf: usize,
    ny: usize,
) -> Result<()> {
    let sidx = |st: Strategy| Strategy::ALL.iter().position(|x| *x == st).unwrap_or(0);
    let get = |f: usize, y: usize, st: Strategy| {
        table[(f * ny + y) * 3 + sidx(st)]
            .as_ref()
            .map(|b| b.bounds)
    };
    let paper = "ATR/UTR";
    // Gains over LQR at the same pose, both directions, every family and height with an LQR bound.
    let mut gains = Vec::new();
    let (mut worse, mut compared) = (0usize, 0usize);
    for f in 0..nf {
        for y in 0..ny {
            let Some(l) = get(f, y, Strategy::Lqr) else {
                continue;
            };
            for st in [Strategy::Atr, Strategy::Utr] {
                let Some(b) = get(f, y, st) else { continue };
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
    }
    let g = range(gains.iter().copied());
    ctx.claim_with(
        "atr_gain_range",
        paper,
        "ATR/UTR take impulses 10% to 149% larger than LQR (same pose, all pose families; ends within 10 points)",
        "10% .. 149%",
        format!("{:.0}% .. {:.0}%", g.0, g.1),
        if gains.is_empty() { Verdict::NotRun } else { Verdict::from_bool(range_matches(g, (10.0, 149.0), 10.0)) },
    );
    ctx.claim_with(
        "atr_beat_lqr_everywhere",
        paper,
        "ATR and UTR are at least as robust as LQR at every pose, in both directions",
        "always",
        format!("{worse} of {compared} comparisons worse than LQR"),
        if compared == 0 {
            Verdict::NotRun
        } else {
            Verdict::from_bool(worse == 0)
        },
    );
    // Each strategy at its own robust pose (symmetric bounds, so compare the smaller magnitude).
    let fam = |name: &str| FAMILIES.iter().position(|f| *f == name).unwrap_or(0);
    for (st, lo, hi) in [(Strategy::Utr, 39.0, 57.0), (Strategy::Atr, 51.0, 74.0)] {
        let v: Vec<f64> = (0..ny)
            .filter_map(|y| {
                let own = get(fam(st.name()), y, st)?.min_magnitude();
                let lqr = get(fam("lqr"), y, Strategy::Lqr)?.min_magnitude();
                (lqr > 0.0).then(|| gain_percent(own, lqr))
            })
            .collect();
        let r = range(v.iter().copied());
        ctx.claim_with(
            &format!("{}_own_pose_gain", st.name()),
            paper,
            &format!("{} at its own robust poses vs LQR at its own (smaller bound; ends within 10 points)", st.name().to_uppercase()),
            format!("+{lo:.0}% .. +{hi:.0}%"),
            format!("{:+.0}% .. {:+.0}%", r.0, r.1),
            if v.is_empty() { Verdict::NotRun } else { Verdict::from_bool(range_matches(r, (lo, hi), 10.0)) },
        );
    }
    // ATR's robust poses equal LQR's.
    let dx: Vec<f64> = (0..ny)
        .filter_map(|y| {
            let (a, l) = (&poses[fam("atr") * ny + y], &poses[fam("lqr") * ny + y]);
            (a.error.is_none() && l.error.is_none()).then(|| (a.x_com - l.x_com).abs())
        })
        .collect();
    let max_dx = range(dx.iter().copied()).1;
    ctx.claim_with(
        "atr_poses_equal_lqr",
        paper,
        "ATR-robust CoM locations equal the LQR-robust ones (max |dx_com| <= 5 mm)",
        "equal within resolution",
        format!("max |dx_com| = {:.1} mm", 1e3 * max_dx),
        if dx.is_empty() {
            Verdict::NotRun
        } else {
            Verdict::from_bool(max_dx <= 0.005)
        },
    );
    // Effort / robustness trade-off (ATR strategy): the least-effort pose costs less and is less robust.
    let mut holds = 0;
    let mut n = 0;
    for y in 0..ny {
        let (Some(bs), Some(ba)) = (
            get(fam("sse"), y, Strategy::Atr),
            get(fam("atr"), y, Strategy::Atr),
        ) else {
            continue;
        };
        n += 1;
        let (es, ea) = (
            poses[fam("sse") * ny + y].effort,
            poses[fam("atr") * ny + y].effort,
        );
        if es <= ea && bs.min_magnitude() <= ba.min_magnitude() {
            holds += 1;
        }
    }
    ctx.claim_with(
        "atr_effort_tradeoff",
        paper,
        "Least-effort poses need less effort but have smaller bounds than ATR-robust poses (ATR; >= 90% of heights)",
        "trade-off",
        format!("holds at {holds} of {n} heights"),
        if n == 0 { Verdict::NotRun } else { Verdict::from_bool(holds as f64 >= 0.9 * n as f64) },
    );
    // Direction preference at the least-effort poses.
    let (mut neg, mut pos, mut n) = (0, 0, 0);
    for y in 0..ny {
        let (Some(a), Some(u)) = (
            get(fam("sse"), y, Strategy::Atr),
            get(fam("sse"), y, Strategy::Utr),
        ) else {
            continue;
        };
        n += 1;
        neg += usize::from(-a.p_minus >= -u.p_minus);
        pos += usize::from(u.p_plus >= a.p_plus || ys[y] >= 0.90);
    }
    ctx.claim_with(
        "atr_vs_utr_direction",
        paper,
        "At least-effort poses ATR takes larger backward impulses than UTR; UTR larger forward ones except for y_com in [0.90, 0.96]",
        "always",
        format!("backward: {neg} of {n} heights; forward: {pos} of {n}"),
        if n == 0 { Verdict::NotRun } else { Verdict::from_bool(neg == n && pos == n) },
    );
    let peak = table
        .iter()
        .flatten()
        .map(|b| b.peak_tau1)
        .fold(0.0, f64::max);
    ctx.claim_with(
        "atr_peak_ankle_torque",
        paper,
        "Largest ankle torque magnitude in the runs at the bounds is close to 200 N m (150..250)",
        "~200 N m",
        format!("{peak:.0} N m"),
        if peak > 0.0 {
            Verdict::from_bool((150.0..=250.0).contains(&peak))
        } else {
            Verdict::NotRun
        },
    );
    Ok(())
}
