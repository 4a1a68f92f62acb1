//! ATR/UTR Fig. 7: the joint-locked one-link model with ATR against the unlocked three-link
//! model with LQR, at the least-effort poses: bounds, and the recovery effort (integral of
//! squared torques until the state stays converged) at the unlocked LQR bound.

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::StudyContext;
use super::atr_common::{Heights, SweepConfig, claim, gain_percent, model, range, verdict};
use crate::pendulum::bounds::run_impulse;
use crate::pendulum::pose::{effort_pose, effort_pose_settings};
use crate::pendulum::{Bounds, Controller, Model, Settings, SimOptions, Strategy, bounds_of};
use crate::report::Claim;
use crate::report::plot::{Figure, Panel, Series, Style};

pub type Config = SweepConfig<Sweep, Paper>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub heights: Heights,
}

/// The paper's number (Sec. V, Fig. 7) that the claims compare with.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    /// Joint-locked ATR's bounds over unlocked LQR's, at least (percent).
    #[serde(deserialize_with = "super::config::value::finite")]
    pub locked_gain_percent: f64,
    pub agreement: Agreement,
}

/// How close to the paper counts as reproduced (our choice).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Agreement {
    /// The smallest gain (percent) that reproduces the paper's.
    #[serde(deserialize_with = "super::config::value::finite")]
    pub min_locked_gain_percent: f64,
}

/// One height; `settings` without the robust optimiser's budgets, which nothing here reads.
#[derive(Debug, Serialize)]
struct Point<'a> {
    links: &'a str,
    y_com: f64,
    settings: Settings,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Out {
    theta: Vec<f64>,
    unlocked_lqr: Bounds,
    locked_lqr: Bounds,
    locked_atr: Bounds,
    /// Recovery efforts (N^2 m^2 s) at p = unlocked LQR p+; NaN if that run fails.
    effort_unlocked_lqr: f64,
    effort_locked_atr: f64,
    effort_locked_lqr: f64,
}

/// At the least-effort pose: bounds of the unlocked LQR, and of LQR and ATR on the locked
/// one-link model, and the recovery efforts at the unlocked LQR's `p+`.
fn locked_comparison(m: &Model, y_com: f64, s: &Settings) -> Result<Out> {
    let pose = effort_pose(m, y_com, s)?;
    let (lm, lth) = m.locked(&pose.theta)?;
    let ul = Controller::design(m, &pose.theta, Strategy::Lqr, s)?;
    let ll = Controller::design(&lm, &[lth], Strategy::Lqr, s)?;
    let la = ll.with_strategy(Strategy::Atr);
    let unlocked_lqr = bounds_of(m, &ul, s)?;
    let p = unlocked_lqr.p_plus;
    let effort = |mm: &Model, c: &Controller| -> Result<f64> {
        let r = run_impulse(mm, c, s, p, SimOptions::default())?;
        Ok(if r.success() {
            r.effort_recovery
        } else {
            f64::NAN
        })
    };
    Ok(Out {
        theta: pose.theta.clone(),
        unlocked_lqr,
        locked_lqr: bounds_of(&lm, &ll, s)?,
        locked_atr: bounds_of(&lm, &la, s)?,
        effort_unlocked_lqr: effort(m, &ul)?,
        effort_locked_atr: effort(&lm, &la)?,
        effort_locked_lqr: effort(&lm, &ll)?,
    })
}

#[derive(Serialize, Deserialize)]
struct LockedRow {
    y_com_m: f64,
    unlocked_lqr_p_plus_kgm_per_s: f64,
    unlocked_lqr_p_minus_kgm_per_s: f64,
    locked_lqr_p_plus_kgm_per_s: f64,
    locked_lqr_p_minus_kgm_per_s: f64,
    locked_atr_p_plus_kgm_per_s: f64,
    locked_atr_p_minus_kgm_per_s: f64,
    #[serde(rename = "effort_unlocked_lqr_N2m2s")]
    effort_unlocked_lqr: f64,
    #[serde(rename = "effort_locked_lqr_N2m2s")]
    effort_locked_lqr: f64,
    #[serde(rename = "effort_locked_atr_N2m2s")]
    effort_locked_atr: f64,
}

/// The baseline's sweep, then each variant's (see [`super::stage`]): `run`'s order.
pub fn stages(cfg: &Config, _: &super::Source) -> Result<Vec<super::Stage>> {
    let variants = cfg.variants.settings(&cfg.settings)?;
    let mut stages = vec![super::Stage::first("locked")];
    for (i, (name, _)) in variants.iter().enumerate() {
        stages.push(super::Stage::repeat(name, "locked", i + 1));
    }
    Ok(stages)
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let m = model(&cfg.model.links, &cfg.settings)?;
    let variants = cfg.variants.settings(&cfg.settings)?;
    let ys = cfg.sweep.heights.values()?;
    let outs = compute(ctx, cfg, &m, &cfg.settings, &ys)?;
    let rows: Vec<LockedRow> = ys
        .iter()
        .zip(&outs)
        .map(|(&y, o)| LockedRow {
            y_com_m: y,
            unlocked_lqr_p_plus_kgm_per_s: o.unlocked_lqr.p_plus,
            unlocked_lqr_p_minus_kgm_per_s: o.unlocked_lqr.p_minus,
            locked_lqr_p_plus_kgm_per_s: o.locked_lqr.p_plus,
            locked_lqr_p_minus_kgm_per_s: o.locked_lqr.p_minus,
            locked_atr_p_plus_kgm_per_s: o.locked_atr.p_plus,
            locked_atr_p_minus_kgm_per_s: o.locked_atr.p_minus,
            effort_unlocked_lqr: o.effort_unlocked_lqr,
            effort_locked_lqr: o.effort_locked_lqr,
            effort_locked_atr: o.effort_locked_atr,
        })
        .collect();
    ctx.write_table("fig7_locked.csv", &rows)?;
    write_figure(ctx, &ys, &outs, &cfg.paper)?;
    let baseline = claims(&outs, &cfg.paper);
    for c in &baseline {
        ctx.claim(c.clone());
    }
    let mut by_variant = Vec::new();
    for (name, vs) in &variants {
        let outs = compute(ctx, cfg, &m, vs, &ys)?;
        by_variant.push((name.clone(), claims(&outs, &cfg.paper)));
    }
    super::atr_common::write_variant_claims(ctx, &baseline, &by_variant)
}

/// The locked and unlocked comparison at every height under `s`.
fn compute(
    ctx: &mut StudyContext,
    cfg: &Config,
    m: &crate::pendulum::Model,
    s: &Settings,
    ys: &[f64],
) -> Result<Vec<Out>> {
    let settings = Settings {
        pose: effort_pose_settings(s).pose,
        ..s.clone()
    };
    let points: Vec<Point> = ys
        .iter()
        .map(|&y| Point {
            links: &cfg.model.links,
            y_com: y,
            settings: settings.clone(),
        })
        .collect();
    ctx.sweep("locked", &points, |p| {
        locked_comparison(m, p.y_com, &p.settings)
    })
}

fn write_figure(ctx: &mut StudyContext, ys: &[f64], outs: &[Out], paper: &Paper) -> Result<()> {
    let series = |f: &dyn Fn(&Out) -> f64| {
        ys.iter()
            .zip(outs)
            .map(|(&y, o)| (y, f(o)))
            .collect::<Vec<_>>()
    };
    let a = Panel::new(
        "Fig. 7a: bounds at least-effort poses",
        "y_com (m)",
        "impulse bound (kg m/s)",
    )
    .series(Series::line("unlocked LQR p+", series(&|o| o.unlocked_lqr.p_plus)).color(0))
    .series(Series::dashed("unlocked LQR p-", series(&|o| o.unlocked_lqr.p_minus)).color(0))
    .series(Series::line("locked LQR p+", series(&|o| o.locked_lqr.p_plus)).color(1))
    .series(Series::dashed("locked LQR p-", series(&|o| o.locked_lqr.p_minus)).color(1))
    .series(Series::line("locked ATR p+", series(&|o| o.locked_atr.p_plus)).color(2))
    .series(Series::dashed("locked ATR p-", series(&|o| o.locked_atr.p_minus)).color(2))
    // Where the paper puts locked ATR at the least: its gain over unlocked LQR, on both sides.
    .series(
        Series::new(
            format!(
                "paper: unlocked LQR x {:.2}",
                1.0 + paper.locked_gain_percent / 100.0
            ),
            series(&|o| o.unlocked_lqr.p_plus * (1.0 + paper.locked_gain_percent / 100.0)),
            Style::Dotted,
        )
        .color(6),
    )
    .series(
        Series::new(
            "",
            series(&|o| o.unlocked_lqr.p_minus * (1.0 + paper.locked_gain_percent / 100.0)),
            Style::Dotted,
        )
        .color(6),
    );
    let b = Panel::new(
        "Fig. 7b: recovery effort at the unlocked LQR bound p+",
        "y_com (m)",
        "int |tau|^2 dt (N^2 m^2 s)",
    )
    .series(Series::line_points("unlocked LQR", series(&|o| o.effort_unlocked_lqr)).color(0))
    .series(Series::line_points("locked ATR", series(&|o| o.effort_locked_atr)).color(2));
    ctx.caption(
        "fig7_locked.svg",
        &format!(
            "Impulse bounds of the unlocked LQR, the joint-locked LQR and the joint-locked ATR \
         against the CoM height (left), and the effort of recovering from the unlocked LQR's \
         bound (right). The paper's Fig. 7 shows locked ATR's bounds at least {:.0} % above \
         unlocked LQR's (black dotted) at lower effort.",
            paper.locked_gain_percent
        ),
    );
    ctx.write_figure(
        "fig7_locked.svg",
        &Figure::grid("Fig. 7: joint-locked ATR vs unlocked LQR", 2, vec![a, b]).size(1400, 460),
    )
}

fn claims(outs: &[Out], paper: &Paper) -> Vec<Claim> {
    let gains: Vec<f64> = outs
        .iter()
        .flat_map(|o| {
            [
                gain_percent(o.locked_atr.p_plus, o.unlocked_lqr.p_plus),
                gain_percent(-o.locked_atr.p_minus, -o.unlocked_lqr.p_minus),
            ]
        })
        .collect();
    let g = range(gains.iter().copied());
    let (want, ours_min) = (
        paper.locked_gain_percent,
        paper.agreement.min_locked_gain_percent,
    );
    let cmp: Vec<bool> = outs
        .iter()
        .filter(|o| o.effort_unlocked_lqr.is_finite())
        .map(|o| o.effort_locked_atr < o.effort_unlocked_lqr)
        .collect();
    let ratio = range(
        outs.iter()
            .map(|o| o.effort_locked_atr / o.effort_unlocked_lqr),
    );
    let smaller = cmp.iter().filter(|b| **b).count();
    vec![
        claim(
            "atr_locked_gain",
            &format!(
                "Joint-locked ATR takes impulses at least {want:.0}% larger than unlocked LQR \
                 (least-effort poses, both directions; ours >= {ours_min:.0}%)"
            ),
            format!(">= {want:.0}%"),
            format!("{:+.0}% .. {:+.0}%", g.0, g.1),
            verdict(!g.0.is_nan(), g.0 >= ours_min),
        )
        .figure("fig7_locked.svg")
        .table("fig7_locked.csv"),
        claim(
            "atr_locked_effort",
            "Joint-locked ATR recovers from the unlocked LQR bound p+ with less effort than \
             unlocked LQR (every height)",
            "significantly smaller",
            format!(
                "smaller at {smaller} of {} heights; ratio {:.2} .. {:.2}",
                cmp.len(),
                ratio.0,
                ratio.1
            ),
            verdict(!cmp.is_empty(), smaller == cmp.len()),
        )
        .figure("fig7_locked.svg")
        .table("fig7_locked.csv"),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Verdict;

    const FILE: &str = r#"
        [model]
        links = "atlas3"
        [sweep]
        heights = { from = 0.66, to = 0.86, count = 2 }
        [settings]
        p_tol = 1.0
        [paper]
        locked_gain_percent = 46.0
        [paper.agreement]
        min_locked_gain_percent = 36.0
    "#;

    #[test]
    fn config_parses_and_a_typo_is_an_error() {
        let cfg: Config = toml::from_str(FILE).unwrap();
        assert_eq!(cfg.sweep.heights.values().unwrap(), [0.66, 0.86]);
        assert_eq!(cfg.settings.p_tol, 1.0);
        assert_eq!(cfg.paper.agreement.min_locked_gain_percent, 36.0);
        for (from, to) in [
            ("locked_gain_percent", "locked_gain_pct"),
            ("p_tol", "p_toll"),
            ("[sweep]", "[sweeps]"),
        ] {
            let err = toml::from_str::<Config>(&FILE.replace(from, to)).unwrap_err();
            assert!(
                err.to_string().contains(to.trim_matches(['[', ']'])),
                "{err}"
            );
        }
    }

    fn out(gain: f64, effort_ratio: f64) -> Out {
        let b = |p: f64| Bounds {
            p_plus: p,
            p_minus: -p,
        };
        Out {
            theta: vec![0.1, 0.2, 0.3],
            unlocked_lqr: b(20.0),
            locked_lqr: b(25.0),
            locked_atr: b(20.0 * (1.0 + gain / 100.0)),
            effort_unlocked_lqr: 100.0,
            effort_locked_atr: 100.0 * effort_ratio,
            effort_locked_lqr: 50.0,
        }
    }

    #[test]
    fn claims_follow_the_synthetic_results() {
        let paper: Paper = toml::from_str::<Config>(FILE).unwrap().paper;
        let verdicts = |outs: &[Out]| -> Vec<Verdict> {
            claims(outs, &paper).iter().map(|c| c.verdict).collect()
        };
        assert_eq!(
            verdicts(&[out(50.0, 0.1), out(40.0, 0.5)]),
            [Verdict::Reproduced, Verdict::Reproduced]
        );
        assert_eq!(
            verdicts(&[out(50.0, 0.1), out(30.0, 1.5)]),
            [Verdict::Differs, Verdict::Differs]
        );
        assert_eq!(verdicts(&[]), [Verdict::NotRun, Verdict::NotRun]);
        let text = &claims(&[out(50.0, 0.1)], &paper)[0];
        assert_eq!(text.paper_value, ">= 46%");
        assert!(text.claim.contains("ours >= 36%"), "{}", text.claim);
    }
}
