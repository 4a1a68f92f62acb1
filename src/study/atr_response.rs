//! ATR/UTR Fig. 5: joint torques, CoP and CoM over time after a forward impulse at the
//! least-effort pose, for ATR and UTR (and LQR for reference).

use anyhow::Result;
use serde::Deserialize;

use super::StudyContext;
use super::atr_common::{ModelConfig, model};
use crate::pendulum::bounds::run_impulse;
use crate::pendulum::pose::effort_pose;
use crate::pendulum::{Controller, Settings, SimOptions, SimResult, Strategy};
use crate::report::plot::{Figure, Panel, Series};
use crate::report::{Cell, Verdict};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub model: ModelConfig,
    pub response: Response,
    #[serde(default)]
    pub settings: Settings,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Response {
    /// CoM height of the least-effort pose (m).
    pub y_com: f64,
    /// Impulses (kg m/s); the first is the paper's.
    pub impulses: Vec<f64>,
    pub strategies: Vec<Strategy>,
    /// Keep every n-th RK4 step in the tables.
    pub record_every: usize,
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let s = &cfg.settings;
    let m = model(&cfg.model.links, s)?;
    let pose = effort_pose(&m, cfg.response.y_com, s)?;
    let opts = SimOptions {
        record: true,
        record_every: cfg.response.record_every.max(1),
    };
    let mut results: Vec<(f64, Strategy, SimResult)> = Vec::new();
    for &p in &cfg.response.impulses {
        for &st in &cfg.response.strategies {
            let ctrl = Controller::design(&m, &pose.theta, st, s)?;
            results.push((p, st, run_impulse(&m, &ctrl, s, p, opts)?));
        }
    }
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for &p in &cfg.response.impulses {
        let mut torques = Panel::new(
            format!("Fig. 5a: joint torques, p = {p} kg m/s"),
            "t (s)",
            "torque (N m)",
        );
        let mut cop = Panel::new(
            format!("Fig. 5b: CoP and x_com, p = {p} kg m/s"),
            "t (s)",
            "x (m)",
        );
        for (c, (_, st, r)) in results.iter().filter(|r| r.0 == p).enumerate() {
            let Some(tr) = &r.trajectory else { continue };
            let name = st.name().to_uppercase();
            for (i, &t) in tr.t.iter().enumerate() {
                let tau = |k: usize| tr.tau[i].get(k).copied().unwrap_or(f64::NAN);
                rows.push(vec![
                    Cell::from(p),
                    st.name().into(),
                    t.into(),
                    tau(0).into(),
                    tau(1).into(),
                    tau(2).into(),
                    tr.cop[i].into(),
                    tr.x_com[i].into(),
                    tr.adapted[i].into(),
                ]);
            }
            if *st == Strategy::Lqr {
                continue;
            }
            for k in 0..m.n() {
                let pts = tr.t.iter().zip(&tr.tau).map(|(t, u)| (*t, u[k])).collect();
                let series = Series::new(
                    format!("{name} tau{}", k + 1),
                    pts,
                    if c % 2 == 0 {
                        crate::report::plot::Style::Line
                    } else {
                        crate::report::plot::Style::Dashed
                    },
                );
                torques = torques.series(series.color(k));
            }
            cop = cop
                .series(
                    Series::line(
                        format!("{name} CoP"),
                        tr.t.iter().copied().zip(tr.cop.iter().copied()).collect(),
                    )
                    .color(2 * c),
                )
                .series(
                    Series::dashed(
                        format!("{name} x_com"),
                        tr.t.iter().copied().zip(tr.x_com.iter().copied()).collect(),
                    )
                    .color(2 * c + 1),
                );
        }
        panels.push(torques);
        panels.push(cop.hline(s.rot[1], "RoT edge").hline(s.rot[0], "RoT edge"));
    }
    ctx.write_csv(
        "fig5_response.csv",
        &[
            "impulse_kgm_per_s",
            "strategy",
            "t_s",
            "tau1_Nm",
            "tau2_Nm",
            "tau3_Nm",
            "cop_m",
            "x_com_m",
            "adapted",
        ],
        &rows,
    )?;
    ctx.write_figure(
        "fig5_response.svg",
        &Figure::grid(
            format!(
                "Fig. 5: response at y_com = {} m (least-effort pose)",
                cfg.response.y_com
            ),
            2,
            panels,
        ),
    )?;

    // Claims on the paper's impulse (the first one).
    let p0 = cfg.response.impulses.first().copied().unwrap_or(f64::NAN);
    let outcome = |st: Strategy| {
        results
            .iter()
            .find(|r| r.0 == p0 && r.1 == st)
            .map(|r| r.2.success())
    };
    let (atr, utr, lqr) = (
        outcome(Strategy::Atr),
        outcome(Strategy::Utr),
        outcome(Strategy::Lqr),
    );
    let show = |o: Option<bool>| o.map_or("not run", |b| if b { "recovers" } else { "fails" });
    ctx.claim_with(
        "atr_fig5_recovery",
        "ATR/UTR",
        &format!("At y_com = {} m (least-effort pose) ATR and UTR recover from {p0} kg m/s while LQR fails", cfg.response.y_com),
        "ATR recovers, UTR recovers, LQR fails",
        format!("ATR {}, UTR {}, LQR {}", show(atr), show(utr), show(lqr)),
        match (atr, utr, lqr) {
            (Some(a), Some(u), Some(l)) => Verdict::from_bool(a && u && !l),
            _ => Verdict::NotRun,
        },
    );
    // While adapting, the CoP sits on the edge; and UTR hands back earlier than ATR.
    let mut worst: f64 = 0.0;
    let mut last_adapted = |st: Strategy| -> Option<f64> {
        let r = results.iter().find(|r| r.0 == p0 && r.1 == st)?;
        let tr = r.2.trajectory.as_ref()?;
        let mut last = None;
        for i in 0..tr.t.len() {
            if tr.adapted[i] {
                let edge = if tr.cop[i] > 0.5 * (s.rot[0] + s.rot[1]) {
                    s.rot[1]
                } else {
                    s.rot[0]
                };
                worst = worst.max((tr.cop[i] - edge).abs());
                last = Some(tr.t[i]);
            }
        }
        last
    };
    let (ta, tu) = (last_adapted(Strategy::Atr), last_adapted(Strategy::Utr));
    ctx.claim_with(
        "atr_fig5_cop_on_edge",
        "ATR/UTR",
        "While a reduction strategy is active the CoP is exactly at the RoT edge (0.18 m) (|error| <= 1e-9 m)",
        "exactly at the edge",
        format!("max |CoP - edge| = {worst:.1e} m"),
        if ta.is_some() || tu.is_some() { Verdict::from_bool(worst <= 1e-9) } else { Verdict::NotRun },
    );
    ctx.claim_with(
        "atr_fig5_switch_back",
        "ATR/UTR",
        "UTR switches back to LQR about 0.05 s earlier than ATR (within 0.05 s)",
        "0.05 s earlier",
        match (ta, tu) {
            (Some(a), Some(u)) => format!(
                "{:.3} s earlier (ATR last adapted at {a:.3} s, UTR at {u:.3} s)",
                a - u
            ),
            _ => "no adaptation recorded".into(),
        },
        match (ta, tu) {
            (Some(a), Some(u)) => Verdict::from_bool(((a - u) - 0.05).abs() <= 0.05),
            _ => Verdict::NotRun,
        },
    );
    ctx.summary("pose_theta_rad", serde_json::to_value(&pose.theta)?);
    ctx.summary("pose_x_com_m", pose.x_com.into());
    Ok(())
}
